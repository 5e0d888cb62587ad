"""Commands ``ofrf design`` (the design steps of a study file), ``ofrf fit-damper`` (a damper law from a curve) and
``ofrf check-damper`` (realisability of a damper law)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Annotated, Optional

import typer

from .. import _json
from ..status import Status, exit_code
from .options import (
    JsonOpt,
    SchedulerOpt,
    WorkersOpt,
    compute_option,
    float_list,
    strict_float,
    strict_int,
    strict_int_option,
)

__all__ = ["PANEL", "check_damper_command", "design_command", "fit_damper_command", "register", "shape_statuses"]

PANEL = "Design and components"


def register(app: typer.Typer) -> None:
    """Add ``design``, ``fit-damper`` and ``check-damper`` to ``app``.

    Parameters
    ----------
    app
        The ``ofrf`` application.
    """
    app.command("design", rich_help_panel=PANEL)(design_command)
    app.command("fit-damper", rich_help_panel=PANEL)(fit_damper_command)
    app.command("check-damper", rich_help_panel=PANEL)(check_damper_command)


def shape_statuses(oks: Iterable[bool]) -> list[Status]:
    """The statuses behind the exit code of a damper fit or check: ``converged`` where a law passes its shape or
    realisability check, ``failed`` where it does not (the law is computed, but it is not an acceptable one).

    Parameters
    ----------
    oks
        One flag per fitted law (``FitReport.shape_ok``) or per check (``Check.ok``).

    Returns
    -------
    list of Status
        One status per flag.

    Examples
    --------
    >>> [s.value for s in shape_statuses([True, False])]
    ['converged', 'failed']
    """
    return [Status.CONVERGED if ok else Status.FAILED for ok in oks]


def design_command(
    study: Annotated[Path, typer.Argument(help="Study file (TOML, version 1) with design steps.",
                                          show_default=False)],
    out: Annotated[Path, typer.Option("--out", help="Output folder (created; re-runs resume in it).")],
    as_json: JsonOpt = False,
    scheduler: SchedulerOpt = None,
    workers: WorkersOpt = None,
) -> None:
    """Run a study's design steps only (``ofrf run`` runs them all): surrogate, search, verified optimum."""
    from .runs import run_study_file

    where = compute_option(scheduler, workers)
    raise typer.Exit(exit_code(run_study_file(study, out, as_json=as_json, kinds=("design",), compute=where)))


def _lo_hi(text: str, option: str) -> tuple[float, float]:
    """``lo:hi`` → (lo, hi), a one-line error naming ``option`` otherwise."""
    from ..errors import OfrfError

    parts = text.split(":")
    if len(parts) != 2:
        raise OfrfError(f"{option} {text!r}: expected lo:hi")
    lo, hi = float_list(",".join(parts), option)
    return lo, hi


def fit_damper_command(
    data: Annotated[Path, typer.Argument(help="Curve CSV (velocity_m_s, force_N; or x_px, y_px with --pixels).",
                                         show_default=False)],
    order: Annotated[int, typer.Option("--order", parser=strict_int, help="Polynomial order.")] = 3,
    window: Annotated[str, typer.Option("--window", help="Velocity window lo:hi, m/s.")] = "-0.51:0.51",
    no_intercept: Annotated[bool, typer.Option("--no-intercept", help="Fit without a constant term (F(0) = 0).")]
    = False,
    intercept: Annotated[bool, typer.Option("--intercept", help="Fit a constant term.")] = False,
    pixels: Annotated[bool, typer.Option("--pixels", help="Convert the pixel columns with the thesis's transforms.")]
    = False,
    compare: Annotated[Optional[str], typer.Option("--compare", help="Also fit these orders, e.g. 2,3,4,5.")] = None,
    as_json: JsonOpt = False,
) -> None:
    """Least-squares polynomial damper law from a measured or digitised curve, with shape checks."""
    from ..components import THESIS_CALIBRATION, compare_orders, read_curve
    from ..errors import OfrfError

    if intercept and no_intercept:
        raise OfrfError("give --intercept or --no-intercept, not both")
    lo, hi = _lo_hi(window, "--window")
    v, f = read_curve(data, calibration=THESIS_CALIBRATION if pixels else None)
    orders = [order] if compare is None else [strict_int_option(x, "--compare") for x in compare.split(",")]
    reports = compare_orders(v, f, orders, window=(lo, hi), intercept=intercept)
    out = [r.to_dict() for r in reports]
    if as_json:
        typer.echo(_json.dumps(out if compare else out[0], indent=2))
    else:
        for r in reports:
            verdict = "shape ok" if r.shape_ok else "REJECT: " + "; ".join(r.problems)
            sens = ", ".join(f"{s:.1%}" for s in r.sensitivity)
            infl = ", ".join(f"{x:.3g}" for x in r.inflections) or "none"
            typer.echo(f"order {r.order}: F = {r.damper.text()}  (rms {r.rms:.4g} N over {r.points} points; "
                       f"inflections at {infl} m/s; window-edge sensitivity {sens}) — {verdict}")
    # a law with a negative slope or energy injection in its window is rejected: exit 1
    raise typer.Exit(exit_code(shape_statuses(r.shape_ok for r in reports)))


def check_damper_command(
    law: Annotated[str, typer.Argument(help="Damper law in v (m/s) and x (m), e.g. \"937.2*v + 3800*v**2\".",
                                       show_default=False)],
    range_: Annotated[str, typer.Option("--range", help="Working velocity range lo:hi, m/s.")] = "-0.5:0.5",
    x: Annotated[float, typer.Option("--x", parser=strict_float, help="Displacement at which to check, m.")] = 0.0,
    force_max: Annotated[Optional[float], typer.Option("--force-max", parser=strict_float, help="Force limit, N.")] = None,
    power_max: Annotated[Optional[float], typer.Option("--power-max", parser=strict_float, help="Power limit, W.")] = None,
    as_json: JsonOpt = False,
) -> None:
    """Realisability of a damper law: dissipative, monotone, force and power limits, with the worst points."""
    from ..components import PolynomialDamper, check_all

    lo, hi = _lo_hi(range_, "--range")
    damper = PolynomialDamper.parse(law)
    checks = check_all(damper, (lo, hi), x=x, force_max=force_max, power_max=power_max)
    data = {"law": damper.text(), "range": [lo, hi], "x": x, "checks": [c.to_dict() for c in checks],
            "ok": all(c.ok for c in checks)}
    if as_json:
        typer.echo(_json.dumps(data, indent=2))
    else:
        typer.echo(f"F = {damper.text()} on v ∈ [{lo:g}, {hi:g}] m/s (x = {x:g} m)")
        for c in checks:
            typer.echo(f"  {c.name}: {'ok' if c.ok else 'FAILS'} — {c.detail}; margin {c.margin:.4g} at "
                       f"v = {c.worst[0]:.4g} m/s")
    raise typer.Exit(exit_code(shape_statuses(c.ok for c in checks)))
