"""Command ``ofrf continue MODEL --param NAME=LO:HI``: a branch of periodic orbits by arclength continuation."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from .. import _json
from ..status import exit_code
from .options import (
    AmpOpt,
    ConvOpt,
    FreqOpt,
    JsonOpt,
    ModelArg,
    SetOpt,
    check_output_file,
    load_problem,
    strict_float,
    strict_int,
)

__all__ = ["PANEL", "continue_command", "register"]

PANEL = "Steady state"


def register(app: typer.Typer) -> None:
    """Add ``continue`` to ``app``.

    Parameters
    ----------
    app
        The ``ofrf`` application.
    """
    app.command("continue", rich_help_panel=PANEL)(continue_command)


def _parse_param(text: str) -> tuple[str, float, float, float | None]:
    """``name=lo:hi`` or ``name=lo:hi@start`` → (name, lo, hi, start)."""
    from ..errors import OfrfError

    name, sep, rng = text.partition("=")
    name = name.strip()
    rng, _, start = rng.partition("@")
    parts = rng.split(":")
    if not sep or not name or len(parts) != 2:
        raise OfrfError(f"--param {text!r}: expected name=lo:hi (or name=lo:hi@start)")
    try:
        lo, hi = (float(p) for p in parts)
        s = float(start) if start.strip() else None
    except ValueError:
        raise OfrfError(f"--param {text!r}: lo, hi and start must be numbers") from None
    return name, lo, hi, s


def continue_command(
    model: ModelArg,
    param: Annotated[str, typer.Option("--param", help="Continued parameter, name=lo:hi[@start] "
                                                        "(frequency, amplitude or a model parameter).")],
    out: Annotated[Optional[Path], typer.Option("--out", help="Write the branch (.nc NetCDF or .json).")] = None,
    sets: SetOpt = None,
    amplitude: AmpOpt = None,
    frequency: FreqOpt = None,
    convention: ConvOpt = None,
    harmonics: Annotated[int, typer.Option("--harmonics", parser=strict_int, help="Harmonics H along the branch.")] = 7,
    max_step: Annotated[float, typer.Option("--max-step", parser=strict_float, help="Largest arclength step (scaled).")] = 0.05,
    output: Annotated[Optional[str], typer.Option("--output", help="Output to report (default: the first).")] = None,
    as_json: JsonOpt = False,
) -> None:
    """Follow a branch of periodic orbits through folds: stability and special points along it."""
    from ..solve.continuation import continue_branch

    name, lo, hi, start = _parse_param(param)
    if out is not None:
        check_output_file(out, "--out", (".nc", ".json"))
    if name == "frequency" and frequency is None:
        frequency = lo if start is None else start
    system, exc = load_problem(model, sets, amplitude, frequency, convention)
    step = min(0.01, max_step) if max_step > 0 else 0.01
    branch = continue_branch(system, exc, name, (lo, hi), start=start, harmonics=harmonics, max_step=max_step,
                             step=step, outputs=None if output is None else [output])
    summary = branch.to_dict(output=output)
    if out is not None:
        branch.write(out)
    if as_json:
        typer.echo(_json.dumps(summary, indent=1))
    else:
        typer.echo(repr(branch))
        for p in branch.special_points:
            typer.echo(f"  {p.kind:16s} {name} = {p.parameter:.10g}")
        typer.echo("ends: " + "; ".join(branch.end_message))
        if out is not None:
            typer.echo(f"→ {out}")
    # the branch's unstable parts are part of the answer: the rule applies to its two ends
    raise typer.Exit(exit_code(branch.end_status))
