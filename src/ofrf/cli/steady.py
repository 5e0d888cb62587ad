"""Commands ``ofrf response`` (one model point) and ``ofrf sweep`` (a grid of points, written as NetCDF)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from .. import _json
from ..status import exit_code
from .options import (
    AmpOpt,
    ConvOpt,
    FreqOpt,
    JsonOpt,
    MethodOpt,
    ModelArg,
    SchedulerOpt,
    SetOpt,
    SolverOpt,
    WorkersOpt,
    check_choice,
    check_output_file,
    compute_option,
    load_problem,
    parse_solver_options,
    strict_int,
)

__all__ = ["PANEL", "register", "response", "sweep"]

PANEL = "Steady state"


def register(app: typer.Typer) -> None:
    """Add ``response`` and ``sweep`` to ``app``.

    Parameters
    ----------
    app
        The ``ofrf`` application.
    """
    app.command("response", rich_help_panel=PANEL)(response)
    app.command("sweep", rich_help_panel=PANEL)(sweep)


def response(
    model: ModelArg,
    set_: SetOpt = None,
    amplitude: AmpOpt = None,
    frequency: FreqOpt = None,
    convention: ConvOpt = None,
    method: MethodOpt = "hb",
    output: Annotated[Optional[str], typer.Option("--output", help="Output to report (default: the first).")] = None,
    harmonics: Annotated[int, typer.Option("--harmonics", parser=strict_int, help="Harmonics to list.")] = 5,
    solver: SolverOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Periodic steady state of one model point: harmonics, peak, RMS and status."""
    check_choice(method, ("hb", "time"), "--method")
    check_choice(convention, ("physical", "thesis"), "--convention")
    system, exc = load_problem(model, set_, amplitude, frequency, convention)
    if output is not None:
        system.output(output)
    from ..solve import steady_state

    res = steady_state(system, exc, method=method, **parse_solver_options(solver))
    summary = res.summary(0, output=output, harmonics=harmonics)
    summary["model"] = system.name or model.name
    if as_json:
        typer.echo(_json.dumps(summary, indent=2))
    else:
        _print_response(summary)
    raise typer.Exit(exit_code([summary["status"]]))


def _print_response(s: dict[str, Any]) -> None:
    import math

    from rich.console import Console
    from rich.table import Table

    con = Console()
    unit = f" {s['unit']}" if s["unit"] else ""
    colour = "green" if s["status"] == "converged" else "red"
    con.print(f"[bold]{s['model']}[/bold] — {s['output']} ({s['method']})")
    con.print(f"status: [{colour}]{s['status']}[/{colour}] — {s['message']}")
    table = Table("k", "frequency (rad/s)", f"amplitude{unit}", "phase (deg)")
    w = s["frequency_rad_s"]
    table.add_row("0", "0", f"{s['mean']:.6g} (mean)", "")
    for h in s["harmonics"]:
        table.add_row(str(h["k"]), f"{h['k'] * w:.6g}", f"{h['amplitude']:.6g}", f"{math.degrees(h['phase_rad']):.3f}")
    con.print(table)
    con.print(f"peak {s['peak']:.6g}{unit}   RMS {s['rms']:.6g}{unit}")


def sweep(
    model: ModelArg,
    grid: Annotated[list[str], typer.Option("--grid", help="Axis name=start:stop:count or name=v1,v2 (repeatable).")],
    out: Annotated[Path, typer.Option("--out", help="NetCDF file to write.")],
    set_: SetOpt = None,
    amplitude: AmpOpt = None,
    frequency: FreqOpt = None,
    convention: ConvOpt = None,
    method: MethodOpt = "hb",
    output: Annotated[Optional[str], typer.Option("--output", help="Output to summarise (default: the first).")] = None,
    max_points: Annotated[Optional[int], typer.Option(
        "--max-points", parser=strict_int, help="Largest grid accepted (default 1000000 points).")] = None,
    max_memory: Annotated[Optional[str], typer.Option(
        "--max-memory", help="Largest estimated memory accepted, e.g. 16GiB (default 4GiB).")] = None,
    solver: SolverOpt = None,
    store: Annotated[Optional[Path], typer.Option(
        "--store", help="Folder (Zarr) for the finished chunks; an interrupted sweep resumes from it.")] = None,
    scheduler: SchedulerOpt = None,
    workers: WorkersOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Steady states over a grid of parameters / amplitudes / frequencies, written as NetCDF.

    With --store DIR each finished chunk is written to DIR as it comes, and
    the same command run again after an interruption computes only the
    chunks that are missing. With --scheduler or --workers the chunks run on
    a Dask cluster; the result is the same.
    """
    check_choice(method, ("hb", "time"), "--method")
    check_choice(convention, ("physical", "thesis"), "--convention")
    from .._limits import MAX_POINTS, check_cost
    from ..errors import OfrfError, caused_by_interrupt
    from ..solve.sweep import grid_axis, write_netcdf

    check_output_file(out, "--out", (".nc",))
    where = compute_option(scheduler, workers)
    limit = MAX_POINTS if max_points is None else max_points
    check_cost("sweep", 1, 1, max_points=max_points, max_memory=max_memory)  # (the limits themselves)
    axes = dict(grid_axis(g, limit) for g in grid)
    if len(axes) != len(grid):
        raise OfrfError("--grid: an axis is given twice")
    exc_axes = {k for k in axes if k in ("amplitude", "frequency", "phase")}
    system, exc = load_problem(
        model, set_, amplitude if amplitude is not None else (1.0 if "amplitude" in exc_axes else None),
        frequency if frequency is not None else (1.0 if "frequency" in exc_axes else None), convention,
    )
    name = output or (system.output_names[0] if system.output_names else None)
    if name is not None:
        system.output(name)
    total = 1
    for v in axes.values():
        total *= v.size
    t0 = time.perf_counter()
    guard = {"max_points": max_points, "max_memory": max_memory, "store": store, "compute": where,
             **parse_solver_options(solver)}
    try:
        ds = _run_sweep(system, exc, axes, method, guard, total, progress=not as_json)
    except (KeyboardInterrupt, SystemError) as e:  # (Ctrl-C inside compiled code is a SystemError)
        if store is None or not caused_by_interrupt(e):
            raise
        typer.echo(f"interrupted: the finished chunks are kept in {store}; run the same command again to resume",
                   err=True)
        raise typer.Exit(130) from None
    elapsed = time.perf_counter() - t0
    write_netcdf(ds, out)
    summary = _sweep_summary(ds, system, axes, name, total, elapsed, out)
    if as_json:
        typer.echo(_json.dumps(summary, indent=2))
    else:
        counts = summary["statuses"]
        typer.echo(f"{total} points in {elapsed:.3g} s → {out}")
        typer.echo("statuses: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
        if "fundamental_amplitude" in summary:
            fa = summary["fundamental_amplitude"]
            typer.echo(f"{name} fundamental amplitude over converged points: {fa['min']:.6g} … {fa['max']:.6g} "
                       f"{fa['unit']}")
    raise typer.Exit(exit_code(summary["statuses"].keys()))


def _run_sweep(system: Any, exc: Any, axes: dict[str, Any], method: str, guard: dict[str, Any], total: int,
               progress: bool) -> Any:
    """The sweep's dataset, with a progress bar unless ``progress`` is false (``--json``)."""
    from ..solve.sweep import sweep as run_sweep

    if not progress:
        return run_sweep(system, exc, axes, method=method, **guard)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  transient=False) as bar:
        task = bar.add_task("sweep", total=total)
        return run_sweep(system, exc, axes, method=method,
                         progress=lambda done, _t: bar.update(task, completed=done), **guard)


def _sweep_summary(ds: Any, system: Any, axes: dict[str, Any], name: str | None, total: int, elapsed: float,
                   out: Path) -> dict[str, Any]:
    """Point count, status counts, timing, axes and the converged points' fundamental amplitude range."""
    import numpy as np

    status = ds["status"].values.reshape(-1)
    counts = {str(k): int(v) for k, v in zip(*np.unique(status, return_counts=True))}
    summary: dict[str, Any] = {"points": int(total), "statuses": counts, "seconds": round(elapsed, 4),
                               "out": str(out), "axes": {k: [float(v.min()), float(v.max()), int(v.size)]
                                                          for k, v in axes.items()},
                               "resumed_chunks": int(ds.attrs.get("resumed_chunks", 0))}
    if name is not None:
        amp = 2 * np.abs(ds[name].sel(harmonic=1).values.reshape(-1))
        ok = status == "converged"
        if ok.any():
            summary["fundamental_amplitude"] = {"output": name, "min": float(amp[ok].min()),
                                                "max": float(amp[ok].max()), "unit": system.output(name).unit}
    return summary
