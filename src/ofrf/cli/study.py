"""Command ``ofrf run STUDY.toml --out DIR``: every step of a study file, cached, with a manifest and report."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from .. import _json
from ..status import exit_code
from .app import JsonOpt, app

__all__ = ["run_command", "vehicle_ride", "vehicle_handling"]

PANEL = "Studies and reports"


def _run(study: Path, out: Path, force: bool, no_report: bool, quiet: bool, as_json: bool,
         kinds: tuple[str, ...] | None) -> None:
    from ..studies.runner import run_study

    show = not (quiet or as_json) and sys.stderr.isatty()
    hook = None
    progress: Any = None
    if show:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

        progress = Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                            TextColumn("{task.fields[state]}"), TimeElapsedColumn(),
                            console=Console(stderr=True), transient=False)
        tasks: dict[str, Any] = {}

        def hook(event: str, name: str, done: int, total: int) -> None:
            if name not in tasks:
                tasks[name] = progress.add_task(name, total=max(total, 1), state="")
            t = tasks[name]
            if event == "cached":
                progress.update(t, completed=1, total=1, state="cached")
            elif event == "start":
                progress.update(t, state="running")
            elif event == "progress":
                progress.update(t, completed=done, total=max(total, 1))
            elif event == "done":
                progress.update(t, completed=progress.tasks[t].total, state="done")

    try:
        if show:
            with progress:
                res = run_study(study, out, force=force, report=not no_report, progress=hook, kinds=kinds)
        else:
            res = run_study(study, out, force=force, report=not no_report, kinds=kinds)
    except KeyboardInterrupt:
        typer.echo(f"interrupted: finished steps are kept in {out}; run the same command again to resume",
                   err=True)
        raise typer.Exit(130) from None
    if as_json:
        typer.echo(_json.dumps({"out": str(res.out), "report": None if res.report is None else str(res.report),
                               "status": res.status.value, "computed": res.computed,
                               "steps": [s.to_dict() for s in res.steps]}, indent=2))
    else:
        for s in res.steps:
            how = "cached" if s.cached else f"{s.seconds:.2f} s"
            typer.echo(f"{s.name:<24} {s.kind:<17} {s.status.value:<15} {how:>9}  {s.message}")
            for w in s.warnings[:3]:
                typer.echo(f"{'':<24} warning: {w}")
        where = f"report: {res.report}" if res.report is not None else f"results: {res.out}"
        typer.echo(f"{where} ({len(res.steps) - len(res.computed)} of {len(res.steps)} steps cached; "
                   f"manifest: {res.out / 'manifest.json'})")
    raise typer.Exit(exit_code([s.status for s in res.steps]))


StudyArg = Annotated[Path, typer.Argument(help="Study file (TOML, version = 1).", show_default=False)]
OutOpt = Annotated[Path, typer.Option("--out", help="Output folder (created; re-runs resume in it).")]
ForceOpt = Annotated[bool, typer.Option("--force", help="Recompute every step, cached or not.")]
NoReportOpt = Annotated[bool, typer.Option("--no-report", help="Do not write report.html.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", help="No progress display.")]

vehicle_app = typer.Typer(help="Vehicle studies: rides over roads and handling manoeuvres.", no_args_is_help=True)
app.add_typer(vehicle_app, name="vehicle", rich_help_panel="Vehicles")


@vehicle_app.command("ride")
def vehicle_ride(study: StudyArg, out: OutOpt, force: ForceOpt = False, no_report: NoReportOpt = False,
                 quiet: QuietOpt = False, as_json: JsonOpt = False) -> None:
    """Run a study's ride steps (and the design steps they use): metrics per speed, lift-off warnings."""
    _run(study, out, force, no_report, quiet, as_json, ("ride",))


@vehicle_app.command("handling")
def vehicle_handling(study: StudyArg, out: OutOpt, force: ForceOpt = False, no_report: NoReportOpt = False,
                     quiet: QuietOpt = False, as_json: JsonOpt = False) -> None:
    """Run a study's handling steps (steady circle, step steer) and the design steps they use."""
    _run(study, out, force, no_report, quiet, as_json, ("handling",))


@app.command("run", rich_help_panel=PANEL)
def run_command(study: StudyArg, out: OutOpt, force: ForceOpt = False, no_report: NoReportOpt = False,
                quiet: QuietOpt = False, as_json: JsonOpt = False) -> None:
    """Run a study's steps (steady state, sweep, GFRF, OFRF, design, transmissibility) into DIR.

    Finished steps are cached by content hash: a re-run (after an interruption
    or a change to the file) recomputes only the steps whose inputs changed.
    DIR holds manifest.json, report.html and steps/<name>/ with tables (CSV,
    Markdown), datasets (NetCDF) and figures (PNG, SVG). Exit code 1 when a
    step ends with any status other than converged.
    """
    _run(study, out, force, no_report, quiet, as_json, None)
