"""Commands ``ofrf gfrf``, ``ofrf ofrf`` (Volterra series) and ``ofrf fit-ofrf`` (numerical OFRF)."""

from __future__ import annotations

import math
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
    ModelArg,
    SetOpt,
    check_choice,
    float_list,
    load_problem,
    parse_assignments,
    strict_float,
    strict_int,
)

__all__ = ["PANEL", "fit_ofrf_command", "gfrf_command", "ofrf_command", "register"]

PANEL = "Volterra series and OFRF"


def register(app: typer.Typer) -> None:
    """Add ``gfrf``, ``ofrf`` and ``fit-ofrf`` to ``app``.

    Parameters
    ----------
    app
        The ``ofrf`` application.
    """
    app.command("gfrf", rich_help_panel=PANEL)(gfrf_command)
    app.command("ofrf", rich_help_panel=PANEL)(ofrf_command)
    app.command("fit-ofrf", rich_help_panel=PANEL)(fit_ofrf_command)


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
    from ..files import load_model
    from ..volterra import gfrf

    freqs = float_list(at, "--at")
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
    from ..volterra import analytic_ofrf

    check_choice(convention, ("physical", "thesis"), "--convention")
    if not analytic:
        raise OfrfError("give --analytic (the OFRF from the Volterra series); the fitted OFRF is 'ofrf fit-ofrf'")
    system, exc = load_problem(model, set_, amplitude, frequency, convention)
    o = analytic_ofrf(system, exc, params=_name_list(params), order=order, output=output, harmonic=harmonic,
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

    check_choice(convention, ("physical", "thesis"), "--convention")
    box: dict[str, tuple[float, float]] = {}
    for item in space:
        name, sep, rng = item.partition("=")
        parts = rng.split(":")
        if not sep or len(parts) != 2:
            raise OfrfError(f"--space {item!r}: expected name=lo:hi")
        lo, hi = float_list(",".join(parts), f"--space {name.strip()}")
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
