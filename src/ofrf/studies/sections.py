"""Further sections of design study files: realisability constraints and checks, damper fits, published
tables, amplitude/frequency comparison grids, amplitude sweeps and time histories.

Each ``*Spec`` validates one TOML table; each ``run_*`` computes it and returns rows (lists of dicts) for
CSV/Markdown. Damper laws are expressions of ``v`` (m/s), ``x`` (m) and the model's parameters, parsed by
the whitelisted parser.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, field_validator

from ..components.damper import PolynomialDamper
from ..components.realisability import dissipative, force_limit, monotone, power_limit
from ..errors import ModelError, OfrfError
from ..model.expr import parse_expression
from ..volterra.polynomial import expr_polynomial

__all__ = [
    "Range", "DesignOptions", "ConstraintSpec", "RealisabilitySpec",
    "DamperFitSpec", "PublishedSpec", "GridSpec", "SweepSpec",
    "HistorySpec", "MapSpec", "damper_law", "run_realisability_map", "constraint_functions", "run_realisability",
    "run_damper_fit", "run_published",
    "run_grid", "run_amplitude_sweep", "run_histories",
]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _range(r: list[float]) -> list[float]:
    if len(r) != 2 or not r[0] < r[1]:
        raise ValueError(f"expected [lo, hi] with lo < hi, got {r}")
    return r


Range = Annotated[list[float], AfterValidator(_range)]
"""``[lo, hi]`` with ``lo < hi`` (an error names the key holding it)."""


def check_box(v: dict[str, list[float]]) -> dict[str, list[float]]:
    """A parameter box: at least one ``name = [lo, hi]``."""
    if not v:
        raise ValueError("expected at least one parameter = [lo, hi]")
    return v


def check_band(v: list[float] | None) -> list[float] | None:
    """``[start, stop, count]`` of log-spaced frequencies, or ``None``."""
    if v is not None and (len(v) != 3 or not 0 < v[0] < v[1] or v[2] < 1 or v[2] != int(v[2])):
        raise ValueError(f"expected [start, stop, count] with 0 < start < stop and an integer count, got {v}")
    return v


class ConstraintSpec(_Strict):
    kind: Literal["dissipative", "monotone", "force_limit", "power_limit"]
    law: str
    range: list[float] = [-0.5, 0.5]
    limit: float | None = None


class DesignOptions(_Strict):
    """Options of a verified design (``[design]`` of a design study, a ``kind = "design"`` step of a study)."""

    space: dict[str, Range]
    output: str | None = None
    harmonic: int = 1
    tol: float = 1e-3
    fit_tol: float = 0.01
    stability_margin: float = 0.05
    method: Literal["lbfgs", "steepest"] = "lbfgs"
    starts: int = 32
    seed: int = 0
    band: list[float] | None = None
    constraint: list[ConstraintSpec] = []

    _box = field_validator("space")(check_box)
    _band = field_validator("band")(check_band)


class RealisabilitySpec(_Strict):
    law: str
    range: list[float] = [-0.5, 0.5]
    designs: list[str]


class DamperFitSpec(_Strict):
    data: str  # a CSV path relative to the study file, or "eberhard1999" for the shipped curve
    pixels: bool = False
    window: list[float] = [-0.51, 0.51]
    orders: list[int] = [2, 3, 4, 5]
    intercept: bool = False


class PublishedSpec(_Strict):
    table: str
    amplitude: float
    frequency: float
    values: dict[str, float]
    tolerance: float = 0.01
    convention: Literal["physical", "thesis"] | None = None


class GridSpec(_Strict):
    amplitudes: list[float]
    frequencies: list[float]
    designs: list[str]
    outputs: list[str] = []


class SweepSpec(_Strict):
    amplitudes: list[float]  # start, stop, count
    frequency: float
    designs: list[str]


class MapSpec(_Strict):
    law: str
    range: list[float] = [-0.5, 0.5]
    x: str
    y: str
    x_range: list[float]
    y_range: list[float]
    points: int = 81
    designs: list[str] = []


class HistorySpec(_Strict):
    designs: list[str]
    output: str | None = None
    periods: float = 2.0


def damper_law(law: str, values: Mapping[str, float], where: str) -> PolynomialDamper:
    """The law ``law`` (in v, x and parameters) at parameter ``values``.

    Parameters
    ----------
    law
        Expression of ``v`` (m/s), ``x`` (m) and model parameters; the force in N.
    values
        Parameter name → value substituted into the law.
    where
        Prefix of error messages (e.g. ``"study.toml: design"``).

    Raises
    ------
    ModelError
        For an invalid expression, an unknown symbol or a law that is not polynomial in ``v`` and ``x``.
    """
    try:
        expr = parse_expression(law)
        unknown = expr.symbols() - {"v", "x"} - set(values)
        if unknown:
            raise ModelError(f"unknown symbol '{sorted(unknown)[0]}'")
        poly = expr_polynomial(expr, ("v", "x"), values, 1)
    except OfrfError as exc:
        shown = " ".join(str(law).split())
        raise ModelError(f"{where}: law '{shown if len(shown) <= 60 else shown[:57] + '...'}': {exc}") from None
    return PolynomialDamper({(m[0], m[1]): float(c[0]) for m, c in poly.items()})


def _check(kind: str, d: PolynomialDamper, rng: tuple[float, float], limit: float | None) -> Any:
    if kind == "dissipative":
        return dissipative(d, rng)
    if kind == "monotone":
        return monotone(d, rng)
    if limit is None:
        raise ModelError(f"constraint {kind}: needs a limit")
    return force_limit(d, rng, limit) if kind == "force_limit" else power_limit(d, rng, limit)


def constraint_functions(specs: list[ConstraintSpec], system: Any, where: str) -> dict[str, Any]:
    """Design-layer constraints ``g(**params) ≥ 0`` from constraint tables.

    ``where`` prefixes error messages (e.g. ``"study.toml: design"``).

    Parameters
    ----------
    specs
        The ``constraint`` tables.
    system
        The model (:class:`~ofrf.model.system.PolynomialSystem`); its current values fill unset parameters.
    where
        Prefix of error messages.

    Returns
    -------
    dict
        Constraint label → ``g(**params)``, the check's margin (N·s/m, N or W; ≥ 0 when satisfied).

    Raises
    ------
    ModelError
        For an invalid range or law, or a force/power limit without ``limit``.
    """
    base = system.parameter_values
    out = {}
    for i, c in enumerate(specs):
        rng = (float(c.range[0]), float(c.range[1]))
        if not rng[0] < rng[1]:
            raise ModelError(f"{where}.constraint[{i}].range: expected [lo, hi] with lo < hi, got {list(rng)}")
        damper_law(c.law, base, f"{where}.constraint[{i}]")  # validate now
        if c.kind in ("force_limit", "power_limit") and c.limit is None:
            raise ModelError(f"{where}.constraint[{i}]: {c.kind} needs limit = …")

        def g(c: ConstraintSpec = c, rng: tuple[float, float] = rng, **params: float) -> float:
            return float(_check(c.kind, damper_law(c.law, {**base, **params}, "constraint"), rng, c.limit).margin)

        out[f"{c.kind} of {c.law} on [{rng[0]:g}, {rng[1]:g}]"] = g
    return out


def run_realisability(spec: RealisabilitySpec, system: Any, designs: Mapping[str, Mapping[str, float]]
                      ) -> list[dict[str, Any]]:
    """Dissipativity and monotonicity verdicts of each design's damper law, with worst points.

    Parameters
    ----------
    spec
        The ``realisability`` table (law, velocity range in m/s, designs).
    system
        The model (:class:`~ofrf.model.system.PolynomialSystem`); its current values fill unset parameters.
    designs
        Design name → parameter values.

    Returns
    -------
    list of dict
        One row per design.
    """
    rows = []
    rng = (float(spec.range[0]), float(spec.range[1]))
    for name in spec.designs:
        d = damper_law(spec.law, {**system.parameter_values, **designs[name]}, "realisability")
        dis, mon = dissipative(d, rng), monotone(d, rng)
        rows.append({"design": name, "law": d.text(), "dissipative": dis.ok, "dissipative_detail": dis.detail,
                     "min_F_over_v": dis.margin, "monotone": mon.ok, "monotone_detail": mon.detail,
                     "min_dF_dv": mon.margin, "worst_slope_at_v": mon.worst[0]})
    return rows


def run_damper_fit(spec: DamperFitSpec, base: Path) -> list[dict[str, Any]]:
    """Fits of the curve for several orders: coefficients, residual, inflections, shape verdict, sensitivity.

    Parameters
    ----------
    spec
        The ``damper_fit`` table (data file, pixel calibration, window in m/s, orders).
    base
        Folder that a relative ``spec.data`` path is resolved against (the study file's folder).

    Returns
    -------
    list of dict
        One row per order.
    """
    from ..components.fitting import EBERHARD_CURVE, THESIS_CALIBRATION, compare_orders, read_curve

    path = EBERHARD_CURVE if spec.data == "eberhard1999" else (base / spec.data).resolve()
    v, f = read_curve(path, calibration=THESIS_CALIBRATION if spec.pixels else None)
    rows = []
    for r in compare_orders(v, f, spec.orders, window=tuple(spec.window), intercept=spec.intercept):
        rows.append({"order": r.order, "law": r.damper.text(), "coefficients": r.coefficients, "rms_N": r.rms,
                     "points": r.points,
                     "inflections_m_s": "; ".join(f"{x:.3g}" for x in r.inflections),
                     "max_window_sensitivity": max(r.sensitivity) if r.sensitivity else 0.0,
                     "shape": "ok" if r.shape_ok else "; ".join(r.problems)})
    return rows


def _amplitudes(system: Any, exc: Any, designs: Mapping[str, Mapping[str, float]], names: list[str],
                amps: np.ndarray, freqs: np.ndarray, output: str, extra: list[str] = ()) -> dict[str, Any]:
    """HB at every (design, amplitude, frequency): amplitude of ``output`` and RMS/peak of ``extra``."""
    from ..solve import steady_state

    keys = sorted({k for n in names for k in designs[n]})
    pts = [(n, A, w) for n in names for A in amps for w in freqs]
    vals = {k: np.array([designs[n].get(k, system.parameter(k).value) for n, _, _ in pts]) for k in keys}
    e = exc.with_fields(amplitude=np.array([p[1] for p in pts]), frequency=np.array([p[2] for p in pts]))
    res = steady_state(system, e, values=vals or None, method="hb")
    out = {"points": pts, "amplitude": res.amplitude(output), "status": res.status, "result": res}
    for o in extra:
        out[f"{o} rms"] = res.rms(o)
        out[f"{o} peak"] = res.peak(o)
    return out


def run_published(specs: list[PublishedSpec], system: Any, exc: Any, designs: Mapping[str, Mapping[str, float]],
                  output: str) -> list[dict[str, Any]]:
    """Published table values next to ours (HB), the difference and a verdict.

    Parameters
    ----------
    specs
        The ``published`` tables (amplitude, frequency in rad/s, value per design, tolerance).
    system
        The model (:class:`~ofrf.model.system.PolynomialSystem`); its current values fill unset parameters.
    exc
        The excitation (:class:`~ofrf.excitation.Sine` or :class:`~ofrf.excitation.BaseSine`); its
        amplitude and frequency are replaced per point.
    designs
        Design name → parameter values.
    output
        Name of the output whose first-harmonic amplitude is compared.

    Returns
    -------
    list of dict
        One row per table and design.

    Raises
    ------
    ModelError
        For a design not in ``designs``.
    """
    import dataclasses

    rows = []
    for p in specs:
        names = list(p.values)
        for n in names:
            if n not in designs:
                raise ModelError(f"published table {p.table}: unknown design '{n}' (known: {', '.join(designs)})")
        e = exc if p.convention is None else dataclasses.replace(exc, convention=p.convention)
        r = _amplitudes(system, e, designs, names, np.array([p.amplitude]), np.array([p.frequency]), output)
        for i, n in enumerate(names):
            ours = float(r["amplitude"][i])
            diff = (p.values[n] - ours) / ours
            rows.append({"table": p.table, "design": n, "amplitude": p.amplitude, "frequency": p.frequency,
                         "published": p.values[n], "ours": ours, "diff": diff, "status": str(r["status"][i].value),
                         "verdict": "reproduced" if abs(diff) <= p.tolerance else "differs beyond tolerance"})
    return rows


def run_grid(spec: GridSpec, system: Any, exc: Any, designs: Mapping[str, Mapping[str, float]], output: str
             ) -> list[dict[str, Any]]:
    """Each design over an amplitude × frequency grid; the winner (smallest stable amplitude) per point.

    Parameters
    ----------
    spec
        The ``grid`` table (amplitudes, frequencies in rad/s, designs, further outputs).
    system
        The model (:class:`~ofrf.model.system.PolynomialSystem`); its current values fill unset parameters.
    exc
        The excitation (:class:`~ofrf.excitation.Sine` or :class:`~ofrf.excitation.BaseSine`); its
        amplitude and frequency are replaced per point.
    designs
        Design name → parameter values.
    output
        Name of the output whose first-harmonic amplitude is compared.

    Returns
    -------
    list of dict
        One row per (amplitude, frequency) point.
    """
    amps, freqs = np.array(spec.amplitudes), np.array(spec.frequencies)
    r = _amplitudes(system, exc, designs, spec.designs, amps, freqs, output, spec.outputs)
    rows = []
    n_pt = amps.size * freqs.size
    for j in range(n_pt):
        A, w = amps[j // freqs.size], freqs[j % freqs.size]
        row: dict[str, Any] = {"amplitude": float(A), "frequency": float(w)}
        best, best_v = None, np.inf
        for i, n in enumerate(spec.designs):
            k = i * n_pt + j
            st = r["status"][k]
            v = float(r["amplitude"][k])
            row[n] = v
            row[f"{n} status"] = str(st.value)
            for o in spec.outputs:
                row[f"{n} {o} rms"] = float(r[f"{o} rms"][k])
                row[f"{n} {o} peak"] = float(r[f"{o} peak"][k])
            if str(st.value) == "converged" and v < best_v:
                best, best_v = n, v
        row["winner"] = best or "none stable"
        rows.append(row)
    return rows


def run_amplitude_sweep(spec: SweepSpec, system: Any, exc: Any, designs: Mapping[str, Mapping[str, float]],
                        output: str) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Output amplitude over input amplitudes at one frequency, per design.

    Parameters
    ----------
    spec
        The ``sweep`` table (``[start, stop, count]`` amplitudes, frequency in rad/s, designs).
    system
        The model (:class:`~ofrf.model.system.PolynomialSystem`); its current values fill unset parameters.
    exc
        The excitation (:class:`~ofrf.excitation.Sine` or :class:`~ofrf.excitation.BaseSine`); its
        amplitude and frequency are replaced per point.
    designs
        Design name → parameter values.
    output
        Name of the output whose first-harmonic amplitude is compared.

    Returns
    -------
    amplitudes : numpy.ndarray
        Input amplitudes, shape ``(A,)``.
    curves, status : dict
        Design → output amplitudes and statuses, each of shape ``(A,)``.
    """
    amps = np.linspace(spec.amplitudes[0], spec.amplitudes[1], int(spec.amplitudes[2]))
    r = _amplitudes(system, exc, designs, spec.designs, amps, np.array([spec.frequency]), output)
    n = amps.size
    curves = {d: r["amplitude"][i * n:(i + 1) * n] for i, d in enumerate(spec.designs)}
    status = {d: r["status"][i * n:(i + 1) * n] for i, d in enumerate(spec.designs)}
    return amps, curves, status


def run_histories(spec: HistorySpec, system: Any, exc: Any, designs: Mapping[str, Mapping[str, float]],
                  output: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Steady-state time histories (HB) of one output per design: ``(t, y)``.

    Parameters
    ----------
    spec
        The ``history`` table (designs, output, number of periods).
    system
        The model (:class:`~ofrf.model.system.PolynomialSystem`); its current values fill unset parameters.
    exc
        The excitation (scalar).
    designs
        Design name → parameter values.
    output
        Output used when ``spec.output`` is not set.

    Returns
    -------
    dict
        Design → ``(t, y)``: times in s and output samples, each of shape ``(N,)``.
    """
    from ..solve import steady_state

    out = {}
    for n in spec.designs:
        res = steady_state(system.with_values(**designs[n]), exc, method="hb")
        t, y = res.time_history(spec.output or output, periods=spec.periods)
        out[n] = (t[0] if t.ndim > 1 else t, y[0])
    return out


def run_realisability_map(spec: MapSpec, system: Any, designs: Mapping[str, Mapping[str, float]], path: Path
                          ) -> dict[str, Any]:
    """Where in a plane of two parameters the law is dissipative / monotone on the range; figure + counts.

    Parameters
    ----------
    spec
        The ``realisability_map`` table (law, velocity range in m/s, the two parameters and their ranges,
        points per axis, designs to mark).
    system
        The model (:class:`~ofrf.model.system.PolynomialSystem`); its current values fill unset parameters.
    designs
        Design name → parameter values.
    path
        Output figure (PNG).

    Returns
    -------
    dict
        Point counts: ``points``, ``dissipative_and_monotone``, ``dissipative_only``, ``monotone_only``,
        ``neither``.
    """
    from ..report.figures import _plt, _save

    xs = np.linspace(*spec.x_range, spec.points)
    ys = np.linspace(*spec.y_range, spec.points)
    rng = (float(spec.range[0]), float(spec.range[1]))
    base = system.parameter_values
    code = np.zeros((ys.size, xs.size), dtype=int)  # 0 both, 1 dissipative only, 2 monotone only, 3 neither
    for i, yv in enumerate(ys):
        for j, xv in enumerate(xs):
            d = damper_law(spec.law, {**base, spec.x: xv, spec.y: yv}, "realisability_map")
            dis, mon = dissipative(d, rng).ok, monotone(d, rng).ok
            code[i, j] = 0 if dis and mon else 1 if dis else 2 if mon else 3
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.6, 4.4))
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap(["#8fd18f", "#f3d37a", "#9ecae1", "#e88080"])
    ax.pcolormesh(xs, ys, code, cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest")
    for k, name in enumerate(spec.designs):
        p = designs[name]
        pt = (p.get(spec.x, base.get(spec.x)), p.get(spec.y, base.get(spec.y)))
        ax.plot(*pt, "k^", ms=6)
        ax.annotate(name, pt, fontsize=7, xytext=(-60, -12 - 10 * k), textcoords="offset points",
                    arrowprops={"arrowstyle": "-", "lw": 0.5})
    ax.set_xlabel(spec.x)
    ax.set_ylabel(spec.y)
    ax.set_title(f"{spec.law} on v in [{rng[0]:g}, {rng[1]:g}] m/s: green both, yellow dissipative only, "
                 "red neither", fontsize=7)
    _save(fig, path, False)
    n = code.size
    return {"points": int(n), "dissipative_and_monotone": int((code == 0).sum()),
            "dissipative_only": int((code == 1).sum()), "monotone_only": int((code == 2).sum()),
            "neither": int((code == 3).sum())}
