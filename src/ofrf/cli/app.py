"""The typer application and the commands ``response``, ``sweep`` and ``demo`` (others register from their modules)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated, Any, Optional

import typer
import typer.core

from .. import __version__, _json
from ..status import exit_code

# command groups of ``ofrf --help``, in this order
PANELS = ("Steady state", "Volterra series and OFRF", "Design and components", "Vehicles", "Studies and reports")


class _GroupedHelp(typer.core.TyperGroup):
    """Plain-text help with the commands listed by task (no rich rendering: ``--help`` stays fast)."""

    def format_commands(self, ctx: Any, formatter: Any) -> None:
        groups: dict[str, list[tuple[str, str]]] = {}
        for name in self.list_commands(ctx):
            cmd = self.get_command(ctx, name)
            if cmd is None or cmd.hidden:
                continue
            panel = getattr(cmd, "rich_help_panel", None) or "Other"
            groups.setdefault(panel, []).append((name, cmd.get_short_help_str(limit=formatter.width - 20)))
        for panel in [p for p in PANELS if p in groups] + [p for p in groups if p not in PANELS]:
            with formatter.section(panel):
                formatter.write_dl(groups[panel])


app = typer.Typer(
    cls=_GroupedHelp,
    name="ofrf",
    help=(
        "Nonlinear frequency-domain analysis and design of vehicle suspensions.\n\n"
        "Exit codes: 0 every point converged; 1 some point did not (unstable, unchecked, diverging, "
        "not-periodic, ill-conditioned or failed; results are still written); 2 bad input."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)



def _version(value: bool) -> None:
    if value:
        typer.echo(f"ofrf {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
) -> None:
    """Nonlinear frequency-domain analysis and design of vehicle suspensions."""


# ---------------------------------------------------------------------------
# shared option parsing
# ---------------------------------------------------------------------------
def number(text: str, what: str) -> float:
    """A plain, finite ASCII decimal number (Python's ``float`` would also take ``1_0`` = 10, ``nan`` or
    fullwidth digits); a one-line error naming ``what`` otherwise."""
    from .._input import NumberSyntaxError, number_or_reason
    from ..errors import OfrfError

    try:
        return number_or_reason(text)
    except NumberSyntaxError as exc:
        raise OfrfError(f"{what}: {exc}") from None


def strict_float(text: str) -> float:
    """Option parser: :func:`number` (a usage error, exit 2, otherwise)."""
    from ..errors import OfrfError

    if isinstance(text, (int, float)) and not isinstance(text, bool):  # (a default value)
        return float(text)
    try:
        return number(text, repr(text[:40]))
    except OfrfError as exc:
        raise typer.BadParameter(str(exc)) from None


def strict_int(text: str) -> int:
    """Option parser: a whole number in ASCII digits (``int`` would also take ``1_0`` and fullwidth digits)."""
    if isinstance(text, int) and not isinstance(text, bool):  # (a default value)
        return text
    t = text.strip()
    if not t.isascii() or not t.lstrip("+-").isdigit() or len(t) > 18:
        raise typer.BadParameter(f"{text[:40]!r} is not a whole number")
    return int(t)


def parse_assignments(items: list[str] | None, what: str = "--set") -> dict[str, float]:
    """Parse ``name=value`` pairs with numeric values."""
    from ..errors import OfrfError

    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise OfrfError(f"{what} {item[:60]!r}: expected name=value")
        out[name] = number(value, f"{what} {item[:60]}")
    return out


def parse_solver_options(items: list[str] | None) -> dict[str, Any]:
    """``--solver key=value`` pairs: ``true``/``false``, a whole number, a plain decimal number or a word
    (e.g. ``harmonics=auto``); the method checks the keys and the values."""
    from ..errors import OfrfError

    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise OfrfError(f"--solver {item[:60]!r}: expected key=value")
        if value in ("true", "false"):
            out[key] = value == "true"
        elif value.isascii() and value.lstrip("+-").isdigit() and len(value) <= 18:
            out[key] = int(value)
        elif value.isascii() and value[0].isalpha() and value.replace("_", "").replace("-", "").isalpha():
            out[key] = value
        else:
            out[key] = number(value, f"--solver {item[:60]}")
    return out


def check_output_file(path: Path, option: str, suffixes: tuple[str, ...]) -> None:
    """Refuse an output file name before anything is computed: an existing folder, a missing or read-only
    parent folder, or a suffix other than ``suffixes``."""
    import os

    from ..errors import OfrfError

    if path.suffix not in suffixes:
        raise OfrfError(f"{option} {path}: expected a file name ending in {' or '.join(suffixes)}")
    if path.is_dir():
        raise OfrfError(f"{option} {path}: is a folder; give a file name")
    if path.exists() and not path.is_file():
        raise OfrfError(f"{option} {path}: exists and is not a regular file")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OfrfError(f"{option} {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OfrfError(f"{option} {path}: folder {parent} is not writable")


def load_problem(model: Path, sets: list[str] | None, amplitude: float | None, frequency: float | None,
                 convention: str | None) -> tuple[Any, Any]:
    """Model with ``--set`` values applied, and the excitation from flags or the model file."""
    from ..errors import OfrfError
    from ..excitation import BaseSine, Sine
    from ..model.io import load_model

    system, exc = load_model(model)
    values = parse_assignments(sets)
    if values:
        system = system.with_values(**values)
    if exc is None:
        if amplitude is None or frequency is None:
            raise OfrfError(
                f"{model.name}: no [excitation] table; give --amplitude and --frequency"
            )
        if len(system.inputs) != 1:
            raise OfrfError(f"{model.name}: the model has several inputs; define [excitation] with input = ...")
        if system.inputs[0].kind == "displacement":
            exc = BaseSine(amplitude, frequency, convention=convention or "physical")
        else:
            if convention not in (None, "physical"):
                raise OfrfError("--convention applies to base-displacement inputs only")
            exc = Sine(amplitude, frequency)
    else:
        changes: dict[str, Any] = {}
        if amplitude is not None:
            changes["amplitude"] = amplitude
        if frequency is not None:
            changes["frequency"] = frequency
        if changes:
            exc = exc.with_fields(**changes)
        if convention is not None:
            if isinstance(exc, BaseSine):
                import dataclasses

                exc = dataclasses.replace(exc, convention=convention)
            elif convention != "physical":
                raise OfrfError("--convention applies to base-displacement inputs only")
    exc.check(system)
    return system, exc


ModelArg = Annotated[Path, typer.Argument(help="Model file (TOML, version 1).", show_default=False)]
SetOpt = Annotated[Optional[list[str]], typer.Option("--set", help="Parameter value, name=value (repeatable).")]
SolverOpt = Annotated[Optional[list[str]], typer.Option(
    "--solver", help="Solver option key=value, e.g. harmonics=7 or stability=false (repeatable).")]
AmpOpt = Annotated[Optional[float], typer.Option("--amplitude", parser=strict_float,
                                                 help="Input amplitude (m for base input).")]
FreqOpt = Annotated[Optional[float], typer.Option("--frequency", parser=strict_float,
                                                  help="Excitation frequency, rad/s.")]
ConvOpt = Annotated[
    Optional[str],
    typer.Option("--convention", help="Base forcing convention: physical (m·Yb·ω²) or thesis (m·Yb·ω0²)."),
]
MethodOpt = Annotated[str, typer.Option("--method", help="hb (harmonic balance) or time (time domain).")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")]


def _check_choice(value: str | None, allowed: tuple[str, ...], what: str) -> None:
    from ..errors import OfrfError

    if value is not None and value not in allowed:
        raise OfrfError(f"{what} must be one of {', '.join(allowed)}, got {value!r}")


# ---------------------------------------------------------------------------
@app.command(rich_help_panel="Steady state")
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
    _check_choice(method, ("hb", "time"), "--method")
    _check_choice(convention, ("physical", "thesis"), "--convention")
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


# ---------------------------------------------------------------------------
@app.command(rich_help_panel="Steady state")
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
    as_json: JsonOpt = False,
) -> None:
    """Steady states over a grid of parameters / amplitudes / frequencies, written as NetCDF."""
    import time

    _check_choice(method, ("hb", "time"), "--method")
    _check_choice(convention, ("physical", "thesis"), "--convention")
    from ..errors import OfrfError
    from ..solve.sweep import grid_axis, write_netcdf
    from ..solve.sweep import sweep as run_sweep

    from .._limits import MAX_POINTS, check_cost

    check_output_file(out, "--out", (".nc",))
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
    guard = {"max_points": max_points, "max_memory": max_memory, **parse_solver_options(solver)}
    if as_json:
        ds = run_sweep(system, exc, axes, method=method, **guard)
    else:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        with Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      transient=False) as bar:
            task = bar.add_task("sweep", total=total)
            ds = run_sweep(system, exc, axes, method=method, chunk_size=max(256, total // 20),
                           progress=lambda done, _t: bar.update(task, completed=done), **guard)
    elapsed = time.perf_counter() - t0
    write_netcdf(ds, out)
    status = ds["status"].values.reshape(-1)
    counts = {str(k): int(v) for k, v in zip(*__import__("numpy").unique(status, return_counts=True))}
    summary: dict[str, Any] = {"points": int(total), "statuses": counts, "seconds": round(elapsed, 4),
                               "out": str(out), "axes": {k: [float(v.min()), float(v.max()), int(v.size)]
                                                          for k, v in axes.items()}}
    if name is not None:
        import numpy as np

        amp = 2 * np.abs(ds[name].sel(harmonic=1).values.reshape(-1))
        ok = status == "converged"
        if ok.any():
            summary["fundamental_amplitude"] = {"output": name, "min": float(amp[ok].min()),
                                                "max": float(amp[ok].max()), "unit": system.output(name).unit}
    if as_json:
        typer.echo(_json.dumps(summary, indent=2))
    else:
        typer.echo(f"{total} points in {elapsed:.3g} s → {out}")
        typer.echo("statuses: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
        if "fundamental_amplitude" in summary:
            fa = summary["fundamental_amplitude"]
            typer.echo(f"{name} fundamental amplitude over converged points: {fa['min']:.6g} … {fa['max']:.6g} "
                       f"{fa['unit']}")
    raise typer.Exit(exit_code(counts))


# ---------------------------------------------------------------------------
@app.command(rich_help_panel="Studies and reports")
def demo(as_json: JsonOpt = False) -> None:
    """Thesis chapter 3: the three dampers at Yb = 0.05 m, ω = 7.6 rad/s, against the published table."""
    from ..studies.thesis import chapter3_damper_table

    rows = chapter3_damper_table()
    if as_json:
        typer.echo(_json.dumps(rows, indent=2))
    else:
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
            "(../shared/spec/reference-results.md)."
        )
    raise typer.Exit(exit_code([r["status"] for r in rows] + [r["time_domain_status"] for r in rows]))


@app.command(name="compile", rich_help_panel="Set-up")
def compile_kernels(
    processes: Annotated[Optional[int], typer.Option("--processes", min=1,
                                                     help="Worker processes (default: the CPU count).")] = None,
) -> None:
    """Compile the solvers' kernels ahead of their first use, the independent groups in parallel processes.

    The compiled code is cached on disk; later runs load it. Without this, the first solve in a fresh
    installation compiles its kernels on the spot (one to three minutes).
    """
    from ..solve.precompile import precompile

    t0 = time.perf_counter()
    seconds = precompile(processes=processes)
    for group, t in seconds.items():
        typer.echo(f"{group}: {t:.1f} s")
    typer.echo(f"kernels ready in {time.perf_counter() - t0:.1f} s")


def run() -> None:  # pragma: no cover - convenience for python -m
    from . import main

    main()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run())
