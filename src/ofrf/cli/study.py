"""Commands ``ofrf demo`` (thesis table 3.1), ``ofrf run STUDY.toml --out DIR`` (every step of a study file,
cached, with a manifest and report) and ``ofrf reproduce thesis`` (chapters 2, 3 and 4 in one report)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from .. import _json
from ..status import exit_code
from .options import JsonOpt, SchedulerOpt, WorkersOpt, compute_option
from .runs import ForceOpt, NoReportOpt, OutOpt, QuietOpt, StudyArg, run_study_file

__all__ = ["PANEL", "demo", "register", "reproduce_command", "run_command"]

PANEL = "Studies and reports"


def register(app: typer.Typer) -> None:
    """Add ``demo``, ``run`` and ``reproduce`` to ``app``.

    Parameters
    ----------
    app
        The ``ofrf`` application.
    """
    app.command("demo", rich_help_panel=PANEL)(demo)
    app.command("run", rich_help_panel=PANEL)(run_command)
    app.command("reproduce", rich_help_panel=PANEL)(reproduce_command)


def demo(as_json: JsonOpt = False) -> None:
    """Thesis chapter 3: the three dampers at Yb = 0.05 m, ω = 7.6 rad/s, against the published table."""
    from ..studies.thesis import chapter3_damper_table

    rows = chapter3_damper_table()
    if as_json:
        typer.echo(_json.dumps(rows, indent=2))
    else:
        _print_demo(rows)
    raise typer.Exit(exit_code([r["status"] for r in rows] + [r["time_domain_status"] for r in rows]))


def _print_demo(rows: list[dict[str, Any]]) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console(width=max(Console().width, 110))
    table = Table(
        "damper", "thesis", "ours", "diff", "ours (ω0²)", "diff", "time domain", "status (HB / time)",
        title="Thesis table 3.1 — M2, Yb = 0.05 m, ω = 7.6 rad/s: transmitted-force amplitude (N)",
    )
    for r in rows:
        table.add_row(
            r["damper"], f"{r['thesis']:.1f}", f"{r['physical']:.2f}", f"{r['diff_physical_pct']:+.2f}%",
            f"{r['thesis_convention']:.2f}", f"{r['diff_thesis_convention_pct']:+.2f}%",
            f"{r['time_domain']:.2f}", f"{r['status']} / {r['time_domain_status']}",
        )
    con.print(table)
    for r in rows:
        con.print(f"  {r['damper']}: F_d = {r['law']} (N, v in m/s)")
    con.print(
        "ours: exact harmonic by harmonic balance with the physical forcing m·Yb·ω²; ours (ω0²): the thesis's "
        "printed forcing m·Yb·ω0²; time domain: independent check by RK4 integration with exact-period "
        "projection. diff = (thesis − ours)/ours. The thesis read its values with a leaky FFT window "
        "(see the verification section of the documentation)."
    )


def run_command(study: StudyArg, out: OutOpt, force: ForceOpt = False, no_report: NoReportOpt = False,
                quiet: QuietOpt = False, as_json: JsonOpt = False, scheduler: SchedulerOpt = None,
                workers: WorkersOpt = None) -> None:
    """Run a study's steps (steady state, sweep, GFRF, OFRF, design, transmissibility) into DIR.

    Finished steps are cached by content hash: a re-run (after an interruption
    or a change to the file) recomputes only the steps whose inputs changed.
    DIR holds manifest.json, report.html and steps/<name>/ with tables (CSV,
    Markdown), datasets (NetCDF) and figures (PNG, SVG). Exit code 1 when a
    step ends with any status other than converged. With --scheduler or
    --workers (or a [compute] table in the file) the steps run on a Dask
    cluster whose workers can reach DIR.
    """
    where = compute_option(scheduler, workers)
    statuses = run_study_file(study, out, force=force, no_report=no_report, quiet=quiet, as_json=as_json,
                              compute=where)
    raise typer.Exit(exit_code(statuses))


def reproduce_command(
    what: Annotated[str, typer.Argument(help="What to reproduce: thesis.", show_default=False)],
    out: Annotated[Path, typer.Option("--out", help="Output folder (created).")] = Path("ofrf-report"),
    as_json: JsonOpt = False,
) -> None:
    """Recompute the thesis's chapters 2, 3 and 4 and write report.html with every table and a verdict."""
    from ..errors import OfrfError
    from ..studies.reproduce import reproduce_thesis

    if what != "thesis":
        raise OfrfError(f"reproduce: unknown target {what!r} (known: thesis)")
    res = reproduce_thesis(out)
    if as_json:
        typer.echo(_json.dumps(res, indent=2))
    else:
        typer.echo(f"report: {res['report']} ({res['summary']}; {res['seconds']:.1f} s)")
    # the worst status of every step of the three chapters' studies
    raise typer.Exit(exit_code([res["status"]]))

