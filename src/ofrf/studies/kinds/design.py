"""Design step kinds: ``design`` (a verified optimum) and the comparisons of named designs: ``points``
(reference points by harmonic balance and the time domain), ``published`` (printed tables next to ours),
``grid`` (amplitude × frequency), ``amplitude_sweep``, ``histories`` and ``surfaces`` (force surfaces of
1-dof models).

Named designs are the study's ``[designs]`` table (name → parameter values) and the optima of earlier
``design`` steps (by step name).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
from pydantic import field_validator

from ...errors import ModelError, OfrfError
from ...status import Status, worst_status
from ..base import (
    CheckContext,
    Number,
    Range,
    RunContext,
    StepOutcome,
    StepSpec,
    Writer,
    check_band,
    check_box,
    check_harmonic,
    register,
    unit_suffix,
    verdict,
)
from ..laws import ConstraintSpec, constraint_functions, damper_law
from ..fields import SpecModel


__all__ = ["AmplitudeSweepStep", "DesignStep", "GridStep", "HistoriesStep", "PointsStep", "PublishedStep",
           "PublishedTable", "SurfacesStep"]


def _needs_amplitude_and_frequency(ctx: CheckContext) -> None:
    if not {"amplitude", "frequency"} <= set(ctx.excitation.sweepable):
        raise ModelError(f"excitation: {type(ctx.excitation).__name__} has no single amplitude and frequency to "
                         "vary")


def _values(system: Any, designs: Mapping[str, Mapping[str, float]], names: list[str]) -> dict[str, np.ndarray]:
    """Parameter arrays, one entry per design (the model's value where a design does not set one)."""
    keys = sorted({k for n in names for k in designs[n]})
    return {k: np.array([designs[n].get(k, system.parameter(k).value) for n in names]) for k in keys}


def _amplitudes(ctx: RunContext, names: list[str], amps: np.ndarray, freqs: np.ndarray, output: str,
                extra: list[str] = (), excitation: Any = None) -> dict[str, Any]:
    """HB at every (design, amplitude, frequency), in that order: amplitude of ``output``, RMS/peak of ``extra``."""
    from ...solve import steady_state

    system = ctx.system
    pts = [(n, A, w) for n in names for A in amps for w in freqs]
    per = _values(system, ctx.designs, names)
    reps = amps.size * freqs.size
    vals = {k: np.repeat(v, reps) for k, v in per.items()}
    exc = excitation if excitation is not None else ctx.excitation
    e = exc.with_fields(amplitude=np.array([p[1] for p in pts]), frequency=np.array([p[2] for p in pts]))
    res = steady_state(system, e, values=vals or None, method="hb")
    out = {"points": pts, "amplitude": res.amplitude(output), "status": res.status}
    for o in extra:
        out[f"{o} rms"] = res.rms(o)
        out[f"{o} peak"] = res.peak(o)
    return out


# ---------------------------------------------------------------------------
# design
# ---------------------------------------------------------------------------
@register
class DesignStep(StepSpec):
    """A verified optimum over a box: surrogate OFRF, search, HB/Floquet and time-domain checks.

    ``band = [start, stop, count]`` also requires a stable periodic response at ``count`` log-spaced
    frequencies; ``constraint`` tables make the damper law realisable (dissipative, monotone, force or power
    limit). The optimum is a named design (the step's name) for later steps.
    """

    kind: Literal["design"]
    space: dict[str, Range]
    output: str | None = None
    harmonic: int = 1
    tol: Number = 1e-3
    fit_tol: Number = 0.01
    stability_margin: Number = 0.05
    method: Literal["lbfgs", "steepest"] = "lbfgs"
    starts: int = 32
    seed: int = 0
    band: list[float] | None = None
    constraint: list[ConstraintSpec] = []

    _box = field_validator("space")(check_box)
    _band = field_validator("band")(check_band)

    def check(self, ctx: CheckContext) -> None:
        ctx.check_output(self.output)
        ctx.check_names(self.space, "space")
        check_harmonic(self.harmonic)
        if not 1 <= self.starts <= 4096:
            raise ModelError(f"starts: expected an integer in [1, 4096], got {self.starts}")
        for key in ("tol", "fit_tol"):
            if not 0 < getattr(self, key) < 1:
                raise ModelError(f"{key}: expected a number in (0, 1), got {getattr(self, key)}")
        if not 0 <= self.stability_margin < 1:
            raise ModelError(f"stability_margin: expected a number in [0, 1), got {self.stability_margin}")
        try:
            constraint_functions(list(self.constraint), ctx.system, "@")
        except OfrfError as e:
            raise ModelError(str(e).removeprefix("@.")) from None

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        return _design(self, ctx, out)


def _own_orbit(system: Any, exc: Any, x: Mapping[str, float], output: str) -> dict[str, Any]:
    """Harmonic balance's own orbit at the optimum (what a design on HB's orbit alone would see)."""
    from ...solve import steady_state

    own = steady_state(system, exc, values={p: np.array([v]) for p, v in x.items()}, method="hb", outputs=[output])
    return {"status": own.status[0].value, "amplitude": float(own.amplitude(output)[0])}


def _design(s: DesignStep, ctx: RunContext, out: Writer) -> StepOutcome:
    from ...design import optimize
    from ...ofrf_fit import fit_ofrf

    system, exc = ctx.system, ctx.excitation
    output = system.output(s.output).name
    box = {k: (v[0], v[1]) for k, v in s.space.items()}
    band = None if s.band is None else np.geomspace(s.band[0], s.band[1], int(s.band[2]))
    cons = constraint_functions(list(s.constraint), system, "design")
    surrogate = fit_ofrf(system, exc, box, output=output, harmonic=s.harmonic, tol=s.fit_tol, seed=s.seed)
    ctx.progress(1, 2)
    res = optimize(system, exc, box, surrogate=surrogate, output=output, harmonic=s.harmonic, method=s.method,
                   stability_margin=s.stability_margin, starts=s.starts, tol=s.tol, seed=s.seed,
                   constraints=cons or None, band=band)
    ctx.progress(2, 2)
    own = _own_orbit(system, exc, res.x, output)
    d = res.to_dict()
    d["surrogate"] = {"status": surrogate.status.value, "message": surrogate.message}
    d["hb_own_orbit"] = own
    out.json("design.json", d)
    u = unit_suffix(system, output)
    out.table("optimum", [{**{k: float(v) for k, v in res.x.items()},
                           f"HB amplitude{u}": res.hb_amplitude, f"time domain{u}": res.time_amplitude,
                           f"surrogate{u}": res.surrogate_amplitude, "max |Floquet μ|": res.max_multiplier,
                           "stability": res.stability.value, "status": res.status.value}])
    out.table("history", [{"step": i + 1, "what": h} for i, h in enumerate(res.history)])
    warnings = [] if res.status == Status.CONVERGED else [f"design {res.status.value}: {res.message}"]
    if own["status"] != Status.CONVERGED.value:
        warnings.append(f"harmonic balance's own orbit at the optimum is {own['status']} (amplitude "
                        f"{own['amplitude']:.6g}{u}): the design's orbit is another, stable one that a design on "
                        "HB's own orbit would not see")
    msg = (", ".join(f"{k} = {v:.6g}" for k, v in res.x.items()) + f": {output} {res.hb_amplitude:.6g}"
           f"{unit_suffix(system, output, brackets=False)} ({res.status.value})")
    summary = {"x": res.x, "output": output, "hb_amplitude": res.hb_amplitude, "time_amplitude": res.time_amplitude,
               "surrogate_amplitude": res.surrogate_amplitude, "stability": res.stability.value,
               "max_multiplier": res.max_multiplier, "solver_disagreement": res.solver_disagreement,
               "margins": res.margins, "best_sampled": res.best_sampled, "history": list(res.history),
               "band": s.band, "hb_own_orbit": own, "message": res.message}
    return out.outcome(res.status, msg, summary, warnings)


# ---------------------------------------------------------------------------
# reference points
# ---------------------------------------------------------------------------
@register
class PointsStep(StepSpec):
    """Named designs at the step's excitation, by harmonic balance and by the time domain (the independent
    check), next to published values where given: ``published = { "design name" = value }``, with a relative
    ``tolerance`` (one number, or one per design)."""

    kind: Literal["points"]
    designs: list[str]
    output: str | None = None
    harmonic: int = 1
    published: dict[str, Number] = {}
    tolerance: Number | dict[str, Number] = 0.01
    source: dict[str, str] = {}

    def check(self, ctx: CheckContext) -> None:
        ctx.check_output(self.output)
        ctx.check_designs(self.designs, "designs")
        for key, names in (("published", self.published), ("source", self.source),
                           ("tolerance", self.tolerance if isinstance(self.tolerance, dict) else {})):
            for n in names:
                if n not in self.designs:
                    raise ModelError(f"{key}: '{n}' is not one of this step's designs")

    def tol(self, name: str) -> float:
        """The relative tolerance of a published value.

        Parameters
        ----------
        name
            The design.
        """
        return float(self.tolerance.get(name, 0.01) if isinstance(self.tolerance, dict) else self.tolerance)

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        from ...solve import steady_state

        system, exc = ctx.system, ctx.excitation
        output = system.output(self.output).name
        vals = _values(system, ctx.designs, self.designs)
        hb = steady_state(system, exc, values=vals or None, method="hb")
        td = steady_state(system, exc, values=vals or None, method="time", tol=1e-10, steps_per_period=256)
        ctx.progress(1, 1)
        rows, statuses = [], []
        for i, n in enumerate(self.designs):
            amp = float(hb.amplitude(output, self.harmonic)[i])
            row = {"design": n, **{k: float(v) for k, v in ctx.designs[n].items()},
                   "published": self.published.get(n), "hb": amp,
                   "time_domain": float(td.amplitude(output, self.harmonic)[i]),
                   "status": hb.status[i].value, "time_status": td.status[i].value}
            statuses += [hb.status[i], td.status[i]]
            if n in self.published:
                diff, said = verdict(self.published[n], amp, self.tol(n))
                row.update({"diff": diff, "tolerance": self.tol(n), "verdict": said})
            if n in self.source:
                row["source"] = self.source[n]
            rows.append(row)
        out.table("points", rows)
        warnings = [f"{r['design']}: harmonic balance {r['status']}, time domain {r['time_status']}" for r in rows
                    if r["status"] != "converged" or r["time_status"] != "converged"]
        warnings += [f"{r['design']}: published {r['published']:.6g}, ours {r['hb']:.6g} ({100 * r['diff']:+.3g} %)"
                     for r in rows if r.get("verdict") == "differs beyond tolerance"]
        done = sum(1 for r in rows if r.get("verdict") == "reproduced")
        msg = f"{len(rows)} designs; {done} of {len(self.published)} published values reproduced"
        return out.outcome(worst_status(statuses), msg, {"output": output, "rows": rows}, warnings)


# ---------------------------------------------------------------------------
# published tables
# ---------------------------------------------------------------------------
class PublishedTable(SpecModel):
    """One printed table: the excitation it was computed at and the printed value per design."""

    table: str
    amplitude: Number
    frequency: Number
    values: dict[str, Number]
    tolerance: Number = 0.01
    convention: Literal["physical", "thesis"] | None = None


@register
class PublishedStep(StepSpec):
    """Printed tables next to ours (harmonic balance): the difference and a verdict per value."""

    kind: Literal["published"]
    table: list[PublishedTable]
    output: str | None = None

    def design_names(self) -> list[str]:
        names = super().design_names()
        return list(dict.fromkeys(names + [n for t in self.table for n in t.values]))

    def check(self, ctx: CheckContext) -> None:
        ctx.check_output(self.output)
        _needs_amplitude_and_frequency(ctx)
        for j, t in enumerate(self.table):
            ctx.check_designs(t.values, f"table[{j}].values")
            if t.convention is not None and not hasattr(ctx.excitation, "convention"):
                raise ModelError(f"table[{j}].convention: {type(ctx.excitation).__name__} has no convention")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        output = ctx.system.output(self.output).name
        rows, statuses = [], []
        for t in self.table:
            names = list(t.values)
            e = ctx.excitation if t.convention is None else dataclasses.replace(ctx.excitation,
                                                                                convention=t.convention)
            r = _amplitudes(ctx, names, np.array([t.amplitude]), np.array([t.frequency]), output, excitation=e)
            for i, n in enumerate(names):
                ours = float(r["amplitude"][i])
                diff, said = verdict(t.values[n], ours, t.tolerance)
                statuses.append(r["status"][i])
                rows.append({"table": t.table, "design": n, "amplitude": t.amplitude, "frequency": t.frequency,
                             "published": t.values[n], "ours": ours, "diff": diff, "tolerance": t.tolerance,
                             "status": r["status"][i].value, "verdict": said})
        ctx.progress(1, 1)
        out.table("published", rows)
        bad = [r for r in rows if r["verdict"] != "reproduced"]
        warnings = [f"table {r['table']}, {r['design']}: published {r['published']:.6g}, ours {r['ours']:.6g} "
                    f"({100 * r['diff']:+.3g} %)" for r in bad]
        msg = f"{len(rows) - len(bad)} of {len(rows)} printed values reproduced"
        return out.outcome(worst_status(statuses), msg, {"output": output, "rows": rows}, warnings)


# ---------------------------------------------------------------------------
# amplitude × frequency grid, amplitude sweep, time histories
# ---------------------------------------------------------------------------
class RealisableSpec(SpecModel):
    """The damper law whose realisability (dissipative and monotone on ``range``) ranks the grid's winners."""

    law: str
    range: Range = [-0.5, 0.5]


@register
class GridStep(StepSpec):
    """Each design over an amplitude × frequency grid; the winner (smallest converged amplitude) per point,
    and, with ``realisable``, the winner among the designs whose damper law is realisable."""

    kind: Literal["grid"]
    amplitudes: list[Number]
    frequencies: list[Number]
    designs: list[str]
    outputs: list[str] = []
    output: str | None = None
    realisable: RealisableSpec | None = None

    def check(self, ctx: CheckContext) -> None:
        ctx.check_output(self.output)
        for o in self.outputs:
            ctx.check_output(o, "outputs")
        ctx.check_designs(self.designs, "designs")
        _needs_amplitude_and_frequency(ctx)
        if not self.amplitudes or not self.frequencies:
            raise ModelError("amplitudes, frequencies: expected at least one value each")
        if self.realisable is not None:
            damper_law(self.realisable.law, ctx.system.parameter_values, "realisable")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        from ...components import dissipative, monotone

        output = ctx.system.output(self.output).name
        amps, freqs = np.array(self.amplitudes), np.array(self.frequencies)
        r = _amplitudes(ctx, self.designs, amps, freqs, output, self.outputs)
        ok: set[str] | None = None
        if self.realisable is not None:
            rng = (float(self.realisable.range[0]), float(self.realisable.range[1]))
            laws = {n: damper_law(self.realisable.law, {**ctx.system.parameter_values, **ctx.designs[n]}, "realisable")
                    for n in self.designs}
            ok = {n for n, d in laws.items() if dissipative(d, rng).ok and monotone(d, rng).ok}
        n_pt = amps.size * freqs.size
        rows = []
        for j in range(n_pt):
            row: dict[str, Any] = {"amplitude": float(amps[j // freqs.size]), "frequency": float(freqs[j % freqs.size])}
            for i, n in enumerate(self.designs):
                k = i * n_pt + j
                row[n] = float(r["amplitude"][k])
                row[f"{n} status"] = r["status"][k].value
                for o in self.outputs:
                    row[f"{n} {o} rms"] = float(r[f"{o} rms"][k])
                    row[f"{n} {o} peak"] = float(r[f"{o} peak"][k])
            cand = [(row[n], n) for n in self.designs if row[f"{n} status"] == "converged"]
            row["winner"] = min(cand)[1] if cand else "none stable"
            if ok is not None:
                real = [c for c in cand if c[1] in ok]
                row["winner among realisable"] = min(real)[1] if real else "none"
            rows.append(row)
        ctx.progress(1, 1)
        out.table("grid", rows)
        wins: dict[str, int] = {}
        for row in rows:
            wins[row["winner"]] = wins.get(row["winner"], 0) + 1
        msg = f"{n_pt} points × {len(self.designs)} designs; winners: " + ", ".join(f"{k} {v}" for k, v in wins.items())
        return out.outcome(worst_status(r["status"]), msg, {"output": output, "rows": rows}, [])


@register
class AmplitudeSweepStep(StepSpec):
    """The output amplitude over input amplitudes ``[start, stop, count]`` at one frequency, per design."""

    kind: Literal["amplitude_sweep"]
    amplitudes: list[Number]
    frequency: Number
    designs: list[str]
    output: str | None = None

    @field_validator("amplitudes")
    @classmethod
    def _amps(cls, v: list[float]) -> list[float]:
        if len(v) != 3 or not v[0] < v[1] or v[2] < 2 or v[2] != int(v[2]) or v[2] > 100_000:
            raise ValueError(f"expected [start, stop, count] with start < stop and an integer count in [2, 1e5], "
                             f"got {v}")
        return v

    def check(self, ctx: CheckContext) -> None:
        ctx.check_output(self.output)
        ctx.check_designs(self.designs, "designs")
        _needs_amplitude_and_frequency(ctx)

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        from ...report.figures import plot_lines

        system = ctx.system
        output = system.output(self.output).name
        amps = np.linspace(self.amplitudes[0], self.amplitudes[1], int(self.amplitudes[2]))
        r = _amplitudes(ctx, self.designs, amps, np.array([self.frequency]), output)
        n = amps.size
        curves = {d: r["amplitude"][i * n:(i + 1) * n] for i, d in enumerate(self.designs)}
        status = {d: r["status"][i * n:(i + 1) * n] for i, d in enumerate(self.designs)}
        ctx.progress(1, 1)
        out.table("amplitude_sweep", [{"amplitude": float(A), **{d: float(c[i]) for d, c in curves.items()},
                                       **{f"{d} status": status[d][i].value for d in curves}}
                                      for i, A in enumerate(amps)])
        inp = system.input(getattr(ctx.excitation, "input", None))
        unit_in = f" ({inp.unit})" if inp.unit else ""
        out.figure(plot_lines({d: (amps, np.where(status[d] == Status.CONVERGED, c, np.nan))
                               for d, c in curves.items()}, out.folder / "amplitude_sweep.png",
                              xlabel=f"input amplitude{unit_in}", ylabel=f"{output} amplitude{unit_suffix(system, output)}",
                              title=f"ω = {self.frequency:g} rad/s"))
        msg = f"{len(self.designs)} designs over {n} amplitudes at ω = {self.frequency:g} rad/s"
        return out.outcome(worst_status(r["status"]), msg, {"output": output}, [])


@register
class HistoriesStep(StepSpec):
    """Steady-state time histories (harmonic balance) of one output, per design."""

    kind: Literal["histories"]
    designs: list[str]
    output: str | None = None
    periods: Number = 2.0

    def check(self, ctx: CheckContext) -> None:
        ctx.check_output(self.output)
        ctx.check_designs(self.designs, "designs")
        if not 0 < self.periods <= 100:
            raise ModelError(f"periods: expected a number in (0, 100], got {self.periods}")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        from ...report.figures import plot_lines
        from ...solve import steady_state

        system = ctx.system
        output = system.output(self.output).name
        lines, rows, statuses = {}, [], []
        for i, n in enumerate(self.designs):
            res = steady_state(system.with_values(**ctx.designs[n]), ctx.excitation, method="hb")
            t, y = res.time_history(output, periods=self.periods)
            lines[n] = (t[0] if t.ndim > 1 else t, y[0])
            statuses.append(res.status[0])
            rows.append({"design": n, "rms": float(res.rms(output)[0]), "peak": float(res.peak(output)[0]),
                         "status": res.status[0].value})
            ctx.progress(i + 1, len(self.designs))
        out.table("histories", rows)
        out.figure(plot_lines(lines, out.folder / "time_histories.png", xlabel="time (s)",
                              ylabel=f"{output}{unit_suffix(system, output)}",
                              title=f"steady state ({self.periods:g} periods)"))
        msg = "; ".join(f"{r['design']}: peak {r['peak']:.4g}" for r in rows)
        return out.outcome(worst_status(statuses), msg, {"output": output, "rows": rows}, [])


# ---------------------------------------------------------------------------
# force surfaces
# ---------------------------------------------------------------------------
@register
class SurfacesStep(StepSpec):
    """Damping and spring force surfaces F_d(y, y') and F_s(y, y') of 1-dof models, per design: the linear
    parts plus the named nonlinear terms."""

    kind: Literal["surfaces"]
    designs: list[str]
    damping: list[str]
    spring: list[str]
    velocity: Range = [-1.5, 1.5]
    displacement: Range = [-0.04, 0.04]
    points: int = 41

    needs_excitation = False

    def check(self, ctx: CheckContext) -> None:
        if ctx.system.n_dofs != 1:
            raise ModelError("surfaces: only for 1-dof models")
        names = {t.name for t in ctx.system.terms}
        for key, terms in (("damping", self.damping), ("spring", self.spring)):
            for n in terms:
                if n not in names:
                    raise ModelError(f"{key}: unknown term '{n}' (terms: {', '.join(sorted(names))})")
        ctx.check_designs(self.designs, "designs")
        if not 2 <= self.points <= 1001:
            raise ModelError(f"points: expected an integer in [2, 1001], got {self.points}")

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        from ...report.figures import plot_surfaces

        surfaces = {n: _surface(ctx.system, ctx.designs[n], self) for n in self.designs}
        out.figure(plot_surfaces(surfaces, out.folder / "surfaces.png", velocity_label="velocity y'",
                                 displacement_label="y"))
        rows = [{"design": n, "damping min": float(s["damping"].min()), "damping max": float(s["damping"].max()),
                 "spring min": float(s["spring"].min()), "spring max": float(s["spring"].max())}
                for n, s in surfaces.items()]
        out.table("surfaces", rows)
        ctx.progress(1, 1)
        return out.outcome(Status.CONVERGED, f"force surfaces of {len(rows)} designs", {"rows": rows}, [])


def _surface(system: Any, values: Mapping[str, float], spec: SurfacesStep) -> dict[str, np.ndarray]:
    sysv = system.with_values(**values)
    num = sysv.numeric()
    v = np.linspace(*spec.velocity, spec.points)
    x = np.linspace(*spec.displacement, spec.points)
    V, X = np.meshgrid(v, x)
    damping = num.C[0, 0, 0] * V
    spring = num.K[0, 0, 0] * X
    for i, t in enumerate(sysv.terms):
        px = sum(p for _, p in t.displacement)
        pv = sum(p for _, p in t.velocity)
        f = num.coef[0, i] * X**px * V**pv
        if t.name in spec.damping:
            damping = damping + f
        if t.name in spec.spring:
            spring = spring + f
    return {"v": v, "x": x, "damping": damping, "spring": spring}
