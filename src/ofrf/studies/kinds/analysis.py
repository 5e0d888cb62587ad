"""Frequency-domain step kinds: ``steady_state``, ``sweep``, ``transmissibility``, ``continuation``, ``gfrf``,
``ofrf``.

Each kind is a spec class (one ``[[step]]`` table) with ``check`` and ``run``; the computation of each
lives in a private function below its class. Result files hold results only (no times or dates), so a step
recomputed from the same inputs writes the same bytes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, field_validator

from ..._limits import MAX_POINTS
from ...errors import ModelError
from ...status import Status, worst_status
from ..base import (
    CheckContext,
    Curve,
    Number,
    Range,
    RunContext,
    StepOutcome,
    StepSpec,
    Writer,
    check_box,
    check_frequencies,
    check_harmonic,
    register,
    unit_suffix,
)
from ..fields import SpecModel


__all__ = ["ContinuationStep", "GfrfStep", "OfrfStep", "SteadyStateStep", "SweepStep", "TransmissibilityStep",
           "axis_values"]

SolverOptions = dict[str, float | int | str | bool]


def _counts(statuses: Iterable[Any]) -> dict[str, int]:
    out: dict[str, int] = {}
    for s in statuses:
        v = Status(s).value
        out[v] = out.get(v, 0) + 1
    return out


# ---------------------------------------------------------------------------
# specs
# ---------------------------------------------------------------------------
@register
class SteadyStateStep(StepSpec):
    """Periodic steady state at one point: harmonics of every output, time histories."""

    kind: Literal["steady_state"]
    method: Literal["hb", "time"] = "hb"
    solver: SolverOptions = {}
    outputs: list[str] | None = None
    periods: Number = 2.0

    def check(self, ctx: CheckContext) -> None:
        for o in self.outputs or []:
            ctx.check_output(o, "outputs")
        if not 0 < self.periods <= 100:
            raise ModelError(f"periods: expected a number in (0, 100], got {self.periods}")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        return _steady_state(self, ctx.system, ctx.excitation, out, ctx.progress)


class GridAxis(SpecModel):
    """One axis of a sweep: ``[start, stop, count]`` (with ``spacing``) or ``{values = [...]}``."""

    start: Number | None = None
    stop: Number | None = None
    count: int | None = None
    spacing: Literal["linear", "log"] = "linear"
    values: list[Number] | None = None


def _axis(v: Any) -> Any:
    if isinstance(v, list):
        if len(v) != 3:
            raise ValueError(f"expected [start, stop, count] or {{values = [...]}}, got {v}")
        return {"start": v[0], "stop": v[1], "count": v[2]}
    return v


def axis_values(a: GridAxis) -> np.ndarray:
    """The values of one sweep axis, ``(n,)``.

    Parameters
    ----------
    a
        The axis.
    """
    if a.values is not None:
        return np.asarray(a.values, dtype=float)
    if a.spacing == "log":
        return np.geomspace(a.start, a.stop, a.count)
    return np.linspace(a.start, a.stop, a.count)


@register
class SweepStep(StepSpec):
    """Steady states over a grid of parameters and/or excitation fields (amplitude, frequency)."""

    kind: Literal["sweep"]
    grid: dict[str, Annotated[GridAxis, BeforeValidator(_axis)]]
    method: Literal["hb", "time"] = "hb"
    solver: SolverOptions = {}
    output: str | None = None
    harmonic: int = 1
    marks: list[Curve] = []

    @field_validator("grid")
    @classmethod
    def _grid(cls, v: dict[str, GridAxis]) -> dict[str, GridAxis]:
        if not v:
            raise ValueError("expected at least one axis")
        for k, a in v.items():
            if a.values is not None:
                if a.start is not None or a.stop is not None or a.count is not None:
                    raise ValueError(f"{k}: give either values or start/stop/count, not both")
                if not a.values:
                    raise ValueError(f"{k}: values is empty")
                continue
            if a.start is None or a.stop is None or a.count is None:
                raise ValueError(f"{k}: expected [start, stop, count] or {{values = [...]}}")
            if a.count < 1:
                raise ValueError(f"{k}: count must be ≥ 1, got {a.count}")
            if a.count > 1 and not a.start < a.stop:
                raise ValueError(f"{k}: expected start < stop, got [{a.start}, {a.stop}]")
            if a.spacing == "log" and a.start <= 0:
                raise ValueError(f"{k}: log spacing needs start > 0, got {a.start}")
        n = math.prod(len(a.values) if a.values is not None else int(a.count) for a in v.values())
        if n > MAX_POINTS:  # (sized from the counts: nothing is built before this check)
            raise ValueError(f"the grid has {n} points; at most {MAX_POINTS} per step")
        return v

    def check(self, ctx: CheckContext) -> None:
        check_harmonic(self.harmonic)
        fields_ = set(ctx.excitation.sweepable)
        ctx.check_names([n for n in self.grid if n not in fields_], "grid")
        ctx.check_output(self.output)
        if self.marks:
            if len(self.grid) != 2:
                raise ModelError(f"marks: designs are marked on a map of two grid axes; this grid has "
                                 f"{len(self.grid)}")
            ctx.check_curves(self.marks, "marks")

    def design_names(self) -> list[str]:
        return list(dict.fromkeys(super().design_names() + [c.use for c in self.marks if c.use]))

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        return _sweep(self, ctx.system, ctx.excitation, out, ctx.progress, _marks(self, ctx))


def _marks(s: SweepStep, ctx: RunContext) -> dict[str, tuple[float, float]]:
    """The marked designs' points on the map: their values of the two grid axes (the model's, or the
    excitation's, where a design does not set one)."""
    axes = list(s.grid)

    def value(values: dict[str, float], axis: str) -> float:
        if axis in values:
            return float(values[axis])
        if axis in ctx.system.parameter_names:
            return float(ctx.system.parameter(axis).value)
        return float(np.ravel(getattr(ctx.excitation, axis))[0])

    return {name: (value(v, axes[0]), value(v, axes[1])) for name, v in ctx.curves(s.marks)} if s.marks else {}


@register
class GfrfStep(StepSpec):
    """A GFRF H_n(jω1,…,jωn) of one output, with its exact polynomial in chosen parameters."""

    kind: Literal["gfrf"]
    at: list[Number]
    order: int | None = None
    output: str | None = None
    input: str | None = None
    params: list[str] = []

    needs_excitation = False

    @field_validator("at")
    @classmethod
    def _at(cls, v: list[float]) -> list[float]:
        if not v:
            raise ValueError("expected at least one frequency (rad/s)")
        return v

    def check(self, ctx: CheckContext) -> None:
        if self.order is not None and self.order != len(self.at):
            raise ModelError(f"order: {self.order} needs {self.order} frequencies in at, got {len(self.at)}")
        if len(self.at) > 12:
            raise ModelError(f"at: at most 12 frequencies (order 12), got {len(self.at)}")
        ctx.check_output(self.output)
        ctx.check_names(self.params, "params")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        return _gfrf(self, ctx.system, ctx.excitation, out, ctx.progress)


@register
class OfrfStep(StepSpec):
    """The OFRF: analytic (Volterra series) or fitted (least squares over harmonic balance)."""

    kind: Literal["ofrf"]
    method: Literal["analytic", "fit"] = "analytic"
    output: str | None = None
    harmonic: int = 1
    params: list[str] | None = None      # analytic
    order: int = 7                       # analytic
    tol: Number | None = None            # analytic: 1e-6 convergence; fit: 0.01 held-out error
    space: dict[str, Range] | None = None  # fit
    budget: int = 16384                  # fit
    seed: int = 0                        # fit

    @field_validator("space")
    @classmethod
    def _space(cls, v: dict[str, list[float]] | None) -> dict[str, list[float]] | None:
        return None if v is None else check_box(v)

    def check(self, ctx: CheckContext) -> None:
        check_harmonic(self.harmonic)
        ctx.check_output(self.output)
        if self.method == "analytic":
            if self.space is not None:
                raise ModelError("space: only for method = 'fit' (the analytic OFRF needs params)")
            if self.params is not None:
                ctx.check_names(self.params, "params")
            if not 1 <= self.order <= 31:
                raise ModelError(f"order: expected an integer in [1, 31], got {self.order}")
        else:
            if self.space is None:
                raise ModelError("space: required for method = 'fit' (parameter = [lo, hi])")
            if self.params is not None:
                raise ModelError("params: only for method = 'analytic' (the fit's parameters are the space's)")
            ctx.check_names(self.space, "space")
            if not 64 <= self.budget <= 1_000_000:
                raise ModelError(f"budget: expected an integer in [64, 1000000], got {self.budget}")
        if self.tol is not None and not 0 < self.tol < 1:
            raise ModelError(f"tol: expected a number in (0, 1), got {self.tol}")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        return _ofrf(self, ctx.system, ctx.excitation, out, ctx.progress)


@register
class TransmissibilityStep(StepSpec):
    """Output/input amplitude ratio over frequency by up/down continuation, one curve per design."""

    kind: Literal["transmissibility"]
    frequencies: list[float]
    solver: SolverOptions = {}
    spacing: Literal["log", "linear"] = "log"
    output: str | None = None
    harmonic: int = 1
    curve: list[Curve] = []

    _freqs = field_validator("frequencies")(check_frequencies)

    def check(self, ctx: CheckContext) -> None:
        check_harmonic(self.harmonic)
        ctx.check_output(self.output)
        ctx.check_curves(self.curve)
        if "frequency" not in ctx.excitation.sweepable:
            raise ModelError(f"excitation: {type(ctx.excitation).__name__} has no single frequency to sweep")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        return _transmissibility(self, ctx.system, ctx.excitation, out, ctx.progress, ctx)


@register
class ContinuationStep(StepSpec):
    """A branch of periodic orbits by arclength continuation in one parameter: stability, special points."""

    kind: Literal["continuation"]
    parameter: str
    span: list[Number]
    start: Number | None = None
    solver: SolverOptions = {}
    output: str | None = None
    switch: bool = False

    @field_validator("span")
    @classmethod
    def _span(cls, v: list[float]) -> list[float]:
        if len(v) != 2 or not v[0] < v[1]:
            raise ValueError(f"expected [lo, hi] with lo < hi, got {v}")
        return v

    def check(self, ctx: CheckContext) -> None:
        ctx.check_output(self.output)

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        return _continuation(self, ctx.system, ctx.excitation, out, ctx.progress)


# ---------------------------------------------------------------------------
# computations
# ---------------------------------------------------------------------------
def _complex(z: complex) -> dict[str, float]:
    z = complex(z)
    return {"re": z.real, "im": z.imag, "abs": abs(z), "phase_rad": math.atan2(z.imag, z.real)}


# ---------------------------------------------------------------------------
# steady state
# ---------------------------------------------------------------------------
def _steady_state(step: Any, system: Any, exc: Any, out: Writer, progress: Callable[[int, int], None]) -> StepOutcome:
    from ...report.figures import plot_lines
    from ...solve import steady_state

    s = step
    res = steady_state(system, exc, method=s.method, **s.solver)
    progress(1, 1)
    outputs = s.outputs or list(res.output_names)
    rows = []
    summaries = {}
    for o in outputs:
        sm = res.summary(0, output=o, harmonics=5)
        summaries[o] = sm
        rows.append({"output": o, "unit": sm["unit"], "mean": sm["mean"],
                     **{f"amplitude {h['k']}": h["amplitude"] for h in sm["harmonics"]},
                     "phase 1 (rad)": sm["harmonics"][0]["phase_rad"] if sm["harmonics"] else None,
                     "rms": sm["rms"], "peak": sm["peak"]})
    out.table("harmonics", rows)
    out.dataset("steady_state.nc", res.to_xarray())
    for o in outputs:
        t, y = res.time_history(o, periods=s.periods)
        out.figure(plot_lines({o: (t[0], y[0])}, out.folder / f"history_{o}.png", xlabel="time (s or τ)",
                              ylabel=f"{o}{unit_suffix(system, o)}", title=f"steady state ({res.method}), "
                              f"{s.periods:g} periods", svg=True))
    status = res.status[0]
    warnings = [] if status == Status.CONVERGED else [f"steady state: {status.value} — {res.message[0]}"]
    if any(o.startswith("tyre_force") for o in res.output_names) and "kt" in system.parameter_names:
        from ...vehicle.frequency import lift_off

        lifted = lift_off(res)
        if lifted:
            summary_lift = ", ".join(f"{k} (dynamic load down to {100 * v:.0f} % of the static)"
                                     for k, v in lifted.items())
            warnings.append(f"the tyres would have to pull: {summary_lift}; with real, unilateral contact the "
                            "wheels leave the ground and this frequency-domain result does not apply (run a ride)")
    summary = {"method": res.method, "outputs": summaries}
    if res.floquet_multipliers is not None:
        summary["max_floquet_multiplier"] = float(np.max(np.abs(res.floquet_multipliers[0])))
    first = summaries[outputs[0]]
    msg = (f"{outputs[0]}: amplitude {first['harmonics'][0]['amplitude']:.6g}{unit_suffix(system, outputs[0], brackets=False)}, "
           f"{status.value}" if first["harmonics"] else status.value)
    return out.outcome(status, msg, summary, warnings)


# ---------------------------------------------------------------------------
# sweep
# ---------------------------------------------------------------------------
def _sweep(step: Any, system: Any, exc: Any, out: Writer, progress: Callable[[int, int], None],
           marks: dict[str, tuple[float, float]] | None = None) -> StepOutcome:
    from ...report.figures import plot_lines, plot_map
    from ...solve.sweep import sweep
    
    s = step
    grid = {k: axis_values(a) for k, a in s.grid.items()}
    ds = sweep(system, exc, grid, method=s.method, progress=progress, **s.solver)
    out.dataset("sweep.nc", ds)
    output = system.output(s.output).name
    status = np.asarray(ds["status"].values).reshape(-1)
    counts = _counts(status)
    amp = 2 * np.abs(np.asarray(ds[output].isel(harmonic=s.harmonic).values)) if s.harmonic else \
        np.asarray(ds[output].isel(harmonic=0).values.real)
    ok = np.asarray(ds["status"].values) == Status.CONVERGED.value
    label = f"{output} {'amplitude' if s.harmonic else 'mean'}{unit_suffix(system, output)}"
    names = list(grid)
    if len(names) == 1:
        out.figure(plot_lines({f"harmonic {s.harmonic}": (grid[names[0]], np.where(ok, amp, np.nan))},
                              out.folder / "sweep.png", xlabel=names[0], ylabel=label, svg=True))
        rows = [{names[0]: float(x), output: float(amp[i]), "status": str(status[i])}
                for i, x in enumerate(grid[names[0]])]
        out.table("sweep", rows)
    elif len(names) == 2:
        unstable = np.asarray(ds["status"].values) == Status.UNSTABLE.value
        out.figure(plot_map(grid[names[0]], grid[names[1]], np.where(ok, amp, np.nan), out.folder / "sweep.png",
                            xlabel=names[0], ylabel=names[1], zlabel=label, marks=~ok & ~unstable, shade=unstable,
                            points=marks, svg=True))
    out.table("status", [{"status": k, "points": v} for k, v in counts.items()])
    worst = worst_status(status)
    finite = amp[ok]
    summary = {"points": int(status.size), "status_counts": counts, "output": output, "harmonic": s.harmonic,
               "axes": {k: v.tolist() for k, v in grid.items()}}
    if finite.size:
        i = int(np.argmin(np.where(ok, amp, np.inf).reshape(-1)))
        summary["min"] = {"value": float(finite.min()), **{k: float(np.asarray(ds[k].values)[
            np.unravel_index(i, amp.shape)[names.index(k)]]) for k in names}}
        summary["max"] = float(finite.max())
    warnings = []
    bad = status.size - counts.get("converged", 0)
    if bad:
        warnings.append(f"{bad} of {status.size} points not converged: "
                        + ", ".join(f"{v} {k}" for k, v in counts.items() if k != "converged")
                        + " (left out of the figure's colours, unstable orbits shaded; statuses in sweep.nc)")
    msg = f"{status.size} points: " + ", ".join(f"{v} {k}" for k, v in counts.items())
    return out.outcome(worst, msg, summary, warnings)


# ---------------------------------------------------------------------------
# GFRF
# ---------------------------------------------------------------------------
def _gfrf(step: Any, system: Any, exc: Any, out: Writer, progress: Callable[[int, int], None]) -> StepOutcome:
    from ...volterra import gfrf

    s = step
    res = gfrf(system, list(s.at), output=s.output, params=list(s.params), input=s.input)
    progress(1, 1)
    value = complex(res.value[0])
    terms = [{"monomial": m, **{k: v for k, v in _complex(c[0]).items() if k != "phase_rad"}}
             for m, c in zip(res.monomials(), res.polynomial.values())] if s.params else []
    out.table("value", [{"order": res.order, "frequencies (rad/s)": ", ".join(f"{w:g}" for w in s.at),
                         "re": value.real, "im": value.imag, "abs": abs(value),
                         "phase (deg)": math.degrees(math.atan2(value.imag, value.real))}])
    if terms:
        out.table("terms", terms)
    status = res.status[0]
    summary = {"output": res.output, "input": res.input, "order": res.order, "frequencies_rad_s": list(s.at),
               "value": _complex(value), "params": list(res.params), "terms": terms}
    msg = f"H{res.order} of {res.output}: |H| = {abs(value):.6g}" + (
        f", a polynomial of {', '.join(res.params)} with {len(terms)} terms" if terms else "")
    warnings = [] if status == Status.CONVERGED else [f"{status.value}: {res.message[0]}"]
    return out.outcome(status, msg, summary, warnings)


# ---------------------------------------------------------------------------
# OFRF
# ---------------------------------------------------------------------------
def _ofrf_rows(o: Any) -> list[dict[str, Any]]:
    return [{"order": t.order, "monomial": t.text(o.params), "re": complex(t.coefficient).real,
             "im": complex(t.coefficient).imag, "abs": abs(complex(t.coefficient))} for t in o.terms]


def _ofrf(step: Any, system: Any, exc: Any, out: Writer, progress: Callable[[int, int], None]) -> StepOutcome:
    from ...volterra import analytic_ofrf

    s = step
    warnings: list[str] = []
    if s.method == "analytic":
        o = analytic_ofrf(system, exc, params=s.params, order=s.order, output=s.output, harmonic=s.harmonic,
                          tol=1e-6 if s.tol is None else s.tol)
        progress(1, 1)
        data = o.to_dict()
        data["amplitude_at_model_values"] = float(o.amplitude())
        if o.convergence is not None:
            data["convergence"] = o.convergence.summary(0)
        out.json("ofrf.json", data)
        out.table("terms", _ofrf_rows(o))
        status, message = o.status, o.message
        summary = {"source": "analytic", "terms": len(o.terms), "params": list(o.params),
                   "amplitude_at_model_values": data["amplitude_at_model_values"],
                   "convergence": data.get("convergence", {})}
    else:
        from ...ofrf_fit import fit_ofrf

        fit = fit_ofrf(system, exc, {k: (v[0], v[1]) for k, v in s.space.items()}, output=s.output,
                       harmonic=s.harmonic, tol=0.01 if s.tol is None else s.tol, budget=s.budget, seed=s.seed)
        progress(1, 1)
        (out.folder / "ofrf.json").write_text(fit.to_json() + "\n", encoding="utf-8")
        out.files.append("ofrf.json")
        v = fit.validation
        pieces = getattr(fit, "pieces", None)
        out.table("validation", [{k: val for k, val in v.to_dict().items() if not isinstance(val, list | dict)}])
        if pieces is None:
            out.table("terms", _ofrf_rows(fit))
        status, message = fit.status, fit.message
        summary = {"source": "fit", "pieces": len(pieces) if pieces is not None else 1,
                   "validation": v.to_dict(), "space": s.space}
    if status != Status.CONVERGED:
        warnings.append(f"OFRF {status.value}: {message}")
    return out.outcome(Status(status), message, summary, warnings)


# ---------------------------------------------------------------------------
# transmissibility
# ---------------------------------------------------------------------------
def _transmissibility(step: Any, system: Any, exc: Any, out: Writer, progress: Callable[[int, int], None],
                      ctx: RunContext) -> StepOutcome:
    import xarray as xr

    from ...report.figures import plot_transmissibility
    from ...solve.transmissibility import transmissibility

    s = step
    lo, hi, n = s.frequencies[0], s.frequencies[1], int(s.frequencies[2])
    w = np.geomspace(lo, hi, n) if s.spacing == "log" else np.linspace(lo, hi, n)
    specs = ctx.curves(s.curve)
    curves = {}
    for i, (name, values) in enumerate(specs):
        curves[name] = transmissibility(system.with_values(**values) if values else system, exc, w, output=s.output,
                                        harmonic=s.harmonic, **s.solver)
        progress(i + 1, len(specs))
    output = next(iter(curves.values())).output
    names = list(curves)
    ds = xr.concat([c.to_xarray() for c in curves.values()], dim=xr.DataArray(names, dims="curve", name="curve"))
    ds["multiple"] = ds["multiple"].astype(np.int8)  # NetCDF has no bool
    out.dataset("transmissibility.nc", ds)
    out.table("transmissibility", [{"frequency": float(x), **{n_: float(curves[n_].ratio[i]) for n_ in names},
                                    **{f"{n_} status": curves[n_].status[i].value for n_ in names}}
                                   for i, x in enumerate(w)])
    inp = system.input(getattr(exc, "input", None))
    uo = system.output(output).unit
    units = f" ({uo}/{inp.unit})" if uo and inp.unit else ""
    out.figure(plot_transmissibility(curves, out.folder / "transmissibility.png",
                                     xlabel="frequency (rad/s; Ω for non-dimensional models)",
                                     ylabel=f"{output} amplitude / input amplitude{units}", svg=True))
    rows, warnings, statuses = [], [], []
    for n_, c in curves.items():
        _, solved = c.solved()
        rows.append({"curve": n_, "peaks (frequency: ratio)": "; ".join(f"{f:.4g}: {r:.4g}" for f, r in c.peaks()),
                     "area (log axis)": c.area(axis="log") if solved.all() else None,
                     "area (linear axis)": c.area(axis="linear") if solved.all() else None,
                     "unstable points": int(c.unstable.sum()), "multiple-solution points": int(c.multiple.sum()),
                     "unsolved points": int((~solved).sum()),
                     "unsolved points (up sweep)": int(np.sum((c.status != Status.CONVERGED) & ~c.unstable))})
        statuses += [Status.FAILED if not ok else Status.CONVERGED for ok in solved]
        statuses += [Status.UNSTABLE] if c.unstable.any() and solved.all() else []
        if c.unstable.any():
            warnings.append(f"{n_}: unstable periodic orbit at {int(c.unstable.sum())} frequencies")
        if c.multiple.any():
            warnings.append(f"{n_}: coexisting periodic solutions at {int(c.multiple.sum())} frequencies "
                            f"(up and down sweeps differ)")
        if not solved.all():
            warnings.append(f"{n_}: no periodic solution at {int((~solved).sum())} of {solved.size} frequencies")
    out.table("curves", rows)
    worst = worst_status(statuses)
    msg = "; ".join(f"{r['curve']}: peak {r['peaks (frequency: ratio)'] or 'none'}" for r in rows)
    return out.outcome(worst, msg, {"output": output, "curves": rows}, warnings)


# ---------------------------------------------------------------------------
# continuation
# ---------------------------------------------------------------------------
def _continuation(step: Any, system: Any, exc: Any, out: Writer,
                  progress: Callable[[int, int], None]) -> StepOutcome:
    from ...report.figures import plot_branches
    from ...solve.continuation import continue_branch, switch_branch

    s = step
    outputs = None if s.output is None else [system.output(s.output).name]
    start = None if s.start is None else float(s.start)
    main = continue_branch(system, exc, s.parameter, (float(s.span[0]), float(s.span[1])), start=start,
                           outputs=outputs, **s.solver)
    branches = {"branch": main}
    if s.switch:
        for i, point in enumerate(main.special("branch-point")):
            for j, half in enumerate(switch_branch(main, point)):
                branches[f"bifurcated-{i + 1}{'ab'[j]}"] = half
    progress(1, 1)
    for name, br in branches.items():
        out.dataset(f"{name}.nc", br.to_xarray())
    output = main.output_names[0]
    out.figure(plot_branches(branches, out.folder / "branches.png", output=output, svg=True,
                             title=f"{system.name}: {output} over {s.parameter}"))
    rows = [{"branch": name, "kind": p.kind, s.parameter: p.parameter, "message": p.message}
            for name, br in branches.items() for p in br.special_points]
    out.table("special_points", rows)
    out.table("branches", [{"branch": name, "points": len(br), "stable points": int(br.stable.sum()),
                            f"{s.parameter} from": float(br.values[0]), f"{s.parameter} to": float(br.values[-1]),
                            "ends": "; ".join(br.end_message)} for name, br in branches.items()])
    ends = [st for br in branches.values() for st in br.end_status]
    status = worst_status(np.array([e.value for e in ends]))
    warnings = [f"{name}: {m}" for name, br in branches.items() for st, m in zip(br.end_status, br.end_message)
                if st is not Status.CONVERGED]
    kinds = ", ".join(f"{r['kind']} at {r[s.parameter]:.6g}" for r in rows) or "no special points"
    msg = f"{len(branches)} branch(es), {sum(len(b) for b in branches.values())} points; {kinds}"
    summary = {"parameter": s.parameter, "branches": {n: b.to_dict(output=output) for n, b in branches.items()}}
    return out.outcome(status, msg, summary, warnings)
