"""Commands ``ofrf gfrf``, ``ofrf ofrf`` (Volterra series), ``ofrf fit-ofrf`` (numerical OFRF) and ``ofrf design``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from .. import _json
from ..status import exit_code
from .app import (
    AmpOpt,
    ConvOpt,
    FreqOpt,
    JsonOpt,
    ModelArg,
    SetOpt,
    _check_choice,
    app,
    load_problem,
    number,
    parse_assignments,
    strict_float,
    strict_int,
)

__all__ = ["gfrf_command", "ofrf_command", "fit_ofrf_command", "design_command", "fit_damper_command",
           "check_damper_command", "reproduce_command"]


def _float_list(text: str, what: str) -> list[float]:
    from ..errors import OfrfError

    items = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in items):
        raise OfrfError(f"{what}: expected comma-separated numbers without empty items, got {text!r}")
    return [number(t, f"{what} {t[:40]!r}") for t in items]


def strict_int_option(text: str, what: str) -> int:
    """A whole number in ASCII digits from an option's list (``2.5`` or ``1_0`` is an error)."""
    from ..errors import OfrfError

    try:
        return strict_int(text)
    except typer.BadParameter:
        raise OfrfError(f"{what}: {text.strip()[:40]!r} is not a whole number") from None


def _name_list(text: str | None) -> list[str] | None:
    from ..errors import OfrfError

    if text is None:
        return None
    names = [t.strip() for t in text.split(",")]
    if any(not n for n in names):
        raise OfrfError(f"--params: expected comma-separated parameter names, got {text!r}")
    return names


def _complex_json(z: complex) -> dict[str, float]:
    z = complex(z)
    return {"re": z.real, "im": z.imag, "abs": abs(z), "phase_rad": math.atan2(z.imag, z.real)}


OutputOpt = Annotated[Optional[str], typer.Option("--output", help="Output (default: the model's first).")]
HarmonicOpt = Annotated[
    int, typer.Option("--harmonic", help="Harmonic of the fundamental (1 = fundamental, 0 = mean).")
]
ParamsOpt = Annotated[
    Optional[str], typer.Option("--params", help="Nonlinear parameters kept symbolic, comma-separated (e.g. a,b).")
]


@app.command("gfrf", rich_help_panel="Volterra series and OFRF")
def gfrf_command(
    model: ModelArg,
    at: Annotated[str, typer.Option("--at", help="Frequencies ω1,…,ωn in rad/s (signed); n is the order.")],
    order: Annotated[
        Optional[int], typer.Option("--order", parser=strict_int, help="Order n (must equal the number of --at values).")
    ] = None,
    output: OutputOpt = None,
    params: ParamsOpt = None,
    input_: Annotated[Optional[str], typer.Option("--input", help="Input (default: the model's only one).")] = None,
    set_: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Symmetrised GFRF H_n(jω1,…,jωn) of one output, with its polynomial in --params."""
    from ..errors import OfrfError
    from ..model.io import load_model
    from ..volterra import gfrf

    freqs = _float_list(at, "--at")
    if order is not None and order != len(freqs):
        raise OfrfError(f"--order {order} needs {order} frequencies in --at, got {len(freqs)} ({at})")
    system, _ = load_model(model)
    values = parse_assignments(set_)
    if values:
        system = system.with_values(**values)
    res = gfrf(system, freqs, output=output, params=_name_list(params) or (), input=input_)
    value = complex(res.value[0])
    terms = [{"monomial": m, "coefficient": _complex_json(c[0])}
             for m, c in zip(res.monomials(), res.polynomial.values())]
    data: dict[str, Any] = {
        "model": system.name or model.name,
        "output": res.output,
        "input": res.input,
        "order": res.order,
        "frequencies_rad_s": freqs,
        "value": _complex_json(value),
        "params": list(res.params),
        "terms": terms if res.params else [],
        "status": str(res.status[0].value),
        "message": res.message[0],
    }
    if as_json:
        typer.echo(_json.dumps(data, indent=2))
    else:
        from rich.console import Console
        from rich.table import Table

        con = Console()
        args = ", ".join(f"j{w:g}" for w in freqs)
        con.print(f"[bold]{data['model']}[/bold] — H{res.order}({args}) of {res.output} (input {res.input})")
        con.print(f"value {value.real:.10g} {value.imag:+.10g}j   |H| = {abs(value):.10g}   "
                  f"phase {math.degrees(math.atan2(value.imag, value.real)):.4f}°")
        con.print(f"status: {data['status']} — {data['message']}")
        if res.params:
            title = f"H{res.order} as a polynomial of {', '.join(res.params)}"
            table = Table("monomial", "Re", "Im", "abs", title=title)
            for t in terms:
                c = t["coefficient"]
                table.add_row(t["monomial"], f"{c['re']:.10g}", f"{c['im']:.10g}", f"{c['abs']:.10g}")
            con.print(table)
    raise typer.Exit(exit_code([data["status"]]))


@app.command("ofrf", rich_help_panel="Volterra series and OFRF")
def ofrf_command(
    model: ModelArg,
    analytic: Annotated[
        bool, typer.Option("--analytic", help="Build the OFRF from the GFRFs (Volterra series).")
    ] = False,
    order: Annotated[int, typer.Option("--order", parser=strict_int, help="Truncation order of the Volterra series.")] = 7,
    params: ParamsOpt = None,
    output: OutputOpt = None,
    harmonic: HarmonicOpt = 1,
    tol: Annotated[float, typer.Option("--tol", parser=strict_float, help="Relative tolerance of the convergence check.")] = 1e-6,
    set_: SetOpt = None,
    amplitude: AmpOpt = None,
    frequency: FreqOpt = None,
    convention: ConvOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Output spectrum as an explicit polynomial of the nonlinear parameters, with a convergence report."""
    from ..errors import OfrfError
    from ..volterra import OFRF

    _check_choice(convention, ("physical", "thesis"), "--convention")
    if not analytic:
        raise OfrfError("give --analytic (the OFRF from the Volterra series); the fitted OFRF is 'ofrf fit-ofrf'")
    system, exc = load_problem(model, set_, amplitude, frequency, convention)
    o = OFRF.analytic(system, exc, params=_name_list(params), order=order, output=output, harmonic=harmonic,
                      tol=tol)
    value = complex(o())
    conv = o.convergence.summary(0) if o.convergence is not None else {}
    data = o.to_dict()
    data.update({"model": system.name or Path(model).name, "value": _complex_json(value),
                 "amplitude": float(o.amplitude()), "unit": system.output(o.output).unit,
                 "convergence": conv})
    if as_json:
        typer.echo(_json.dumps(data, indent=2))
    else:
        _print_ofrf(o, data)
    raise typer.Exit(exit_code([data["status"]]))


def _print_ofrf(o: Any, data: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console()
    unit = f" {data['unit']}" if data["unit"] else ""
    colour = "green" if data["status"] == "converged" else "red"
    con.print(f"[bold]{data['model']}[/bold] — analytic OFRF of {o.output}, harmonic {o.harmonic} at "
              f"ω = {o.frequency:g} rad/s, order {o.info['order']}, params {', '.join(o.params) or 'none'}")
    con.print(f"status: [{colour}]{data['status']}[/{colour}] — {data['message']}")
    v = data["value"]
    con.print(f"at the model's values: F = {v['re']:.10g} {v['im']:+.10g}j, amplitude {data['amplitude']:.10g}{unit}")
    conv = data["convergence"]
    if conv:
        mags = ", ".join(f"{i + 1}: {m:.3g}" for i, m in enumerate(conv["order_magnitudes"]) if m > 0)
        con.print(f"per-order |contribution|: {mags}")
        con.print(f"rate per order {conv['rate_per_order']:.3g}; converges up to about ×"
                  f"{conv['amplitude_limit_factor']:.3g} the input amplitude; truncation error "
                  f"{conv['truncation_error']:.3g}")
    table = Table("order", "monomial", "Re φ", "Im φ", "|φ|", title="terms")
    for t in o.terms:
        c = complex(t.coefficient)
        table.add_row(str(t.order), t.text(o.params), f"{c.real:.8g}", f"{c.imag:.8g}", f"{abs(c):.8g}")
    con.print(table)


@app.command("fit-ofrf", rich_help_panel="Volterra series and OFRF")
def fit_ofrf_command(
    model: ModelArg,
    space: Annotated[list[str], typer.Option("--space", help="Parameter range name=lo:hi (repeatable).")],
    out: Annotated[Path, typer.Option("--out", help="JSON file for the fitted OFRF.")],
    tol: Annotated[float, typer.Option("--tol", parser=strict_float, help="Requested held-out relative error.")] = 0.01,
    output: OutputOpt = None,
    harmonic: HarmonicOpt = 1,
    budget: Annotated[int, typer.Option("--budget", parser=strict_int, help="Most solver points.")] = 16384,
    seed: Annotated[int, typer.Option("--seed", parser=strict_int, help="Seed of the designs of experiments.")] = 0,
    set_: SetOpt = None,
    amplitude: AmpOpt = None,
    frequency: FreqOpt = None,
    convention: ConvOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Numerical OFRF over a box of parameters (least squares of harmonic-balance results), written as JSON."""
    from ..errors import OfrfError
    from ..ofrf_fit import fit_ofrf

    _check_choice(convention, ("physical", "thesis"), "--convention")
    box: dict[str, tuple[float, float]] = {}
    for item in space:
        name, sep, rng = item.partition("=")
        parts = rng.split(":")
        if not sep or len(parts) != 2:
            raise OfrfError(f"--space {item!r}: expected name=lo:hi")
        lo, hi = _float_list(",".join(parts), f"--space {name.strip()}")
        box[name.strip()] = (lo, hi)
    if not out.parent.exists():
        raise OfrfError(f"--out {out}: folder {out.parent} does not exist")
    system, exc = load_problem(model, set_, amplitude, frequency, convention)
    fit = fit_ofrf(system, exc, box, output=output, harmonic=harmonic, tol=tol, budget=budget, seed=seed)
    out.write_text(fit.to_json(), encoding="utf-8")
    v = fit.validation
    data = {"out": str(out), "status": str(fit.status.value), "message": fit.message,
            "pieces": len(getattr(fit, "pieces", [fit])), "validation": v.to_dict()}
    if as_json:
        typer.echo(_json.dumps(data, indent=2))
    else:
        typer.echo(f"{fit!r} → {out}")
        typer.echo(f"status: {data['status']} — {fit.message}")
        typer.echo(f"held-out max relative error {v.max_rel_error:.3g} (rms {v.rms_rel_error:.3g}) on "
                   f"{v.points_holdout} points; fitted on {v.points_fit}; solver points {v.points_solved}; "
                   f"excluded {v.excluded or 'none'}")
        typer.echo(f"regression matrix condition number: {v.cond_unscaled:.3g} unscaled → {v.cond_scaled:.3g} "
                   "with α-scaling (worst piece)")
    raise typer.Exit(exit_code([data["status"]]))


@app.command("design", rich_help_panel="Design and components")
def design_command(
    study: Annotated[Path, typer.Argument(help="Design study file (TOML, version 1).", show_default=False)],
    out: Annotated[Path, typer.Option("--out", help="Output folder (created).")],
    as_json: JsonOpt = False,
) -> None:
    """Run a design study: OFRF fits, the verified optimum, reference points, transmissibility, surfaces."""
    from ..studies.design_study import run_design_study

    summary = run_design_study(study, out)
    if as_json:
        typer.echo(_json.dumps(summary, indent=2))
    else:
        d = summary["design"]
        typer.echo(f"{summary['study']} → {out}/summary.md")
        typer.echo(f"optimum {d['x']}: HB {d['hb_amplitude']:.6g}, time domain {d['time_amplitude']:.6g}; "
                   f"{d['status']} — {d['message']}")
        for r in summary.get("references", []):
            pub = "" if r.get("published") is None else f" (published {r['published']:g}, {r.get('verdict', '')})"
            typer.echo(f"  {r['name']}: {r['hb']:.6g}{pub}")
    raise typer.Exit(exit_code([summary["design"]["status"]]))


@app.command("fit-damper", rich_help_panel="Design and components")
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
    lo_hi = window.split(":")
    if len(lo_hi) != 2:
        raise OfrfError(f"--window {window!r}: expected lo:hi")
    lo, hi = _float_list(",".join(lo_hi), "--window")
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
    raise typer.Exit(0)


@app.command("check-damper", rich_help_panel="Design and components")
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
    from ..errors import OfrfError

    parts = range_.split(":")
    if len(parts) != 2:
        raise OfrfError(f"--range {range_!r}: expected lo:hi")
    lo, hi = _float_list(",".join(parts), "--range")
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
    raise typer.Exit(0 if data["ok"] else 1)


@app.command("reproduce", rich_help_panel="Studies and reports")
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
        counts = ", ".join(f"{k} {v}" for k, v in res["verdicts"].items())
        typer.echo(f"report: {res['report']} ({res['rows']} thesis values: {counts}; {res['seconds']:.1f} s)")
    raise typer.Exit(0)
