"""Running a study file for ``ofrf run``, ``ofrf vehicle ride`` and ``ofrf vehicle handling``: the progress
display, the per-step lines (or JSON) and the steps' statuses for the exit code; the options they share."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from .. import _json

__all__ = ["ForceOpt", "NoReportOpt", "OutOpt", "QuietOpt", "StudyArg", "run_study_file"]

StudyArg = Annotated[Path, typer.Argument(help="Study file (TOML, version = 1).", show_default=False)]
OutOpt = Annotated[Path, typer.Option("--out", help="Output folder (created; re-runs resume in it).")]
ForceOpt = Annotated[bool, typer.Option("--force", help="Recompute every step, cached or not.")]
NoReportOpt = Annotated[bool, typer.Option("--no-report", help="Do not write report.html.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", help="No progress display.")]


def run_study_file(study: Path, out: Path, *, force: bool = False, no_report: bool = False, quiet: bool = False,
                   as_json: bool = False, kinds: tuple[str, ...] | None = None, compute: Any = None) -> list[Any]:
    """Run a study file's steps into ``out`` and print one line per step (or the run as JSON).

    Parameters
    ----------
    study
        Study file (TOML).
    out
        Output folder (created; a re-run resumes in it).
    force
        Recompute every step, cached or not.
    no_report
        Do not write ``report.html``.
    quiet
        No progress display (there is none either when stderr is not a terminal or with ``as_json``).
    as_json
        Print the run as JSON instead of lines.
    kinds
        Run only the steps of these kinds and the design steps they use (``None``: every step).
    compute
        Where the steps run (:class:`ofrf.compute.Compute`; ``None``: the study's ``[compute]``, else here).

    Returns
    -------
    list of Status
        One status per step, for :func:`ofrf.status.exit_code`.

    Raises
    ------
    typer.Exit
        With code 130 after an interruption (finished steps are kept in ``out``).
    """
    from ..studies.runner import run_study

    show = not (quiet or as_json) and sys.stderr.isatty()
    try:
        if show:
            progress, hook = _progress_display()
            with progress:
                res = run_study(study, out, force=force, report=not no_report, progress=hook, kinds=kinds,
                                compute=compute)
        else:
            res = run_study(study, out, force=force, report=not no_report, kinds=kinds, compute=compute)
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
    return [s.status for s in res.steps]


def _progress_display() -> tuple[Any, Any]:
    """A rich progress display on stderr and the runner's hook ``(event, name, done, total)`` that drives it."""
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

    return progress, hook
