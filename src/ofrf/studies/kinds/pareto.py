"""The ``pareto`` step kind: a verified Pareto front of ride metrics over a box of design variables
(:func:`ofrf.design.pareto`), on a set of road cases (roads × speeds).

Example (TOML)::

    [[step]]
    name = "front"
    kind = "pareto"
    space = { cs_f = [800.0, 6000.0], b_f = [0.0, 4000.0] }
    objectives = ["body_acceleration_Wk_rms", { metric = "dynamic_tyre_load_ratio_front", over = "mean" }]
    roads = [{ road = { type = "iso8608", road_class = "C", period = 200.0 }, speeds = [10.0, 20.0] },
             { road = { type = "bump", height = 0.05, length = 0.5 }, speeds = [8.0] }]
    limits = { stroke_front_working_space_ratio = 1.0 }
    constraint = [{ kind = "dissipative", law = "cs_f*v + b_f*v**3", range = [-1.0, 1.0] }]
    references = [{ name = "linear", set = { b_f = 0.0 } }]
    laws = [{ name = "front damper", law = "cs_f*v + b_f*v**3" }]
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal, Union

import numpy as np
from pydantic import field_validator

from ...errors import ModelError, OfrfError
from ...status import Status
from ..base import CheckContext, Number, Range, RunContext, StepOutcome, StepSpec, Writer, check_box, register
from ..fields import SpecModel
from ..laws import ConstraintSpec, constraint_functions, damper_law
from .vehicle import RoadSpec, make_road

__all__ = ["ParetoStep"]


class RoadCaseSpec(SpecModel):
    """A road driven at some speeds (constant, after a ramp), for the step's duration or its own (a bump for
    a fixed time, so that its metrics cover the same window for every design)."""

    road: RoadSpec
    speeds: list[Number]
    ramp: Number = 0.0
    start_speed: Number = 0.0  # m/s at t = 0 (braking or accelerating during the ramp)
    duration: Union[Number, Literal["auto"], None] = None


class ObjectiveSpec(SpecModel):
    """A metric and how it combines over the road cases."""

    metric: str
    over: Literal["max", "mean"] = "max"


class ReferenceSpec(SpecModel):
    """A named design placed beside the front: values of the design variables (the model's elsewhere)."""

    name: str
    set: dict[str, Number] = {}


class LawSpec(SpecModel):
    """A damper law (in ``v``, ``x`` and the design variables) drawn for the front's designs."""

    name: str
    law: str
    range: list[Number] = [-1.0, 1.0]


@register
class ParetoStep(StepSpec):
    """Multi-objective design over ride metrics: surrogates from batched rides, NSGA-II, verified front."""

    kind: Literal["pareto"]
    space: dict[str, Range]
    objectives: list[Union[str, ObjectiveSpec]]
    roads: list[RoadCaseSpec]
    limits: dict[str, Number] = {}
    constraint: list[ConstraintSpec] = []
    references: list[ReferenceSpec] = []
    laws: list[LawSpec] = []
    samples: int = 48
    verify: int = 12
    dop853: int = 1  # front points checked against scipy's DOP853 rides
    duration: Union[Number, Literal["auto"]] = "auto"
    fs: Number = 200.0
    contact: Literal["unilateral", "bilateral"] = "unilateral"
    weighting: Literal["Wk", "Wd", "Wb"] = "Wk"
    bump_stop: Number = 0.08
    population: int = 60
    generations: int = 60
    seed: int = 0

    needs_excitation = False
    vehicle = True

    _box = field_validator("space")(check_box)

    def check(self, ctx: CheckContext) -> None:
        _check_pareto(self, ctx)

    def data_files(self, base: Path) -> list[Path]:
        files = [getattr(r.road, "file", "thesis") for r in self.roads]
        return [(base / f).resolve() for f in files if f != "thesis"]

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        return _run_pareto(self, ctx, out)


def _objectives(s: ParetoStep) -> list[Any]:
    from ...design.pareto import Objective

    return [Objective(o) if isinstance(o, str) else Objective(o.metric, o.over) for o in s.objectives]


def _cases(s: ParetoStep, base: Path) -> list[Any]:
    from ...vehicle import RideCase, SpeedProfile

    out = []
    for i, rc in enumerate(s.roads):
        try:
            road = make_road(rc.road, base)
        except OfrfError as e:
            raise ModelError(f"roads[{i}].road: {e}") from None
        for v in rc.speeds:
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ModelError(f"roads[{i}].speeds: expected positive speeds in m/s, got {list(rc.speeds)}")
            if not 0 <= rc.ramp < 60:
                raise ModelError(f"roads[{i}].ramp: expected a time in [0, 60) s, got {rc.ramp}")
            if rc.duration is not None and rc.duration != "auto" and not 0 < rc.duration <= 300:
                raise ModelError(f"roads[{i}].duration: expected 'auto' or a time in (0, 300] s, got {rc.duration}")
            if not (math.isfinite(rc.start_speed) and rc.start_speed >= 0):
                raise ModelError(f"roads[{i}].start_speed: expected a speed ≥ 0 m/s, got {rc.start_speed}")
            out.append(RideCase(road, SpeedProfile(float(v), ramp=float(rc.ramp), start=float(rc.start_speed)), None,
                                None if rc.duration is None else rc.duration))
    return out


def _check_pareto(s: ParetoStep, ctx: CheckContext) -> None:
    from ...design.pareto import ride_metric_names

    ctx.check_names(s.space, "space")
    if not s.roads:
        raise ModelError("roads: expected at least one road with its speeds")
    cases = _cases(s, ctx.base)
    objectives = _objectives(s)
    if len(objectives) < 2:
        raise ModelError(f"objectives: expected at least 2 (a front needs two), got {len(objectives)}")
    for key, lo, hi in (("samples", 4, 4096), ("verify", 1, 256), ("dop853", 0, 16), ("population", 8, 1000),
                        ("generations", 1, 1000)):
        if not lo <= getattr(s, key) <= hi:
            raise ModelError(f"{key}: expected a whole number in [{lo}, {hi}], got {getattr(s, key)}")
    if not s.bump_stop > 0:
        raise ModelError(f"bump_stop: expected the free stroke to the stops, a length > 0 m, got {s.bump_stop}")
    if not (s.duration == "auto" or 0 < s.duration <= 300) or not 50 <= s.fs <= 5000:
        raise ModelError(f"duration, fs: expected 'auto' or (0, 300] s and 50 … 5000 Hz, got {s.duration}, {s.fs}")
    known = ride_metric_names(ctx.system, cases[0], fs=float(s.fs), contact=s.contact, weighting=s.weighting,
                              bump_stop=float(s.bump_stop))
    for key, names in (("objectives", [o.metric for o in objectives]), ("limits", list(s.limits))):
        for n in names:
            if n not in known:
                raise ModelError(f"{key}: {n!r} is not a ride metric of this model (for example "
                                 f"{', '.join(known[:4])}; see RideResult.metrics)")
    for j, r in enumerate(s.references):
        ctx.check_names(r.set, f"references[{j}].set")
    values = ctx.system.parameter_values
    for j, law in enumerate(s.laws):
        damper_law(law.law, values, f"laws[{j}]")
    try:
        constraint_functions(list(s.constraint), ctx.system, "@")
    except OfrfError as e:
        raise ModelError(str(e).removeprefix("@.")) from None


def _run_pareto(s: ParetoStep, ctx: RunContext, out: Writer) -> StepOutcome:
    from ...design.pareto import pareto

    system = ctx.system
    box = {k: (float(v[0]), float(v[1])) for k, v in s.space.items()}
    refs = {r.name: {k: float(v) for k, v in r.set.items()} for r in s.references}
    res = pareto(system, box, _objectives(s), _cases(s, ctx.base), limits={k: float(v) for k, v in s.limits.items()},
                 constraints=constraint_functions(list(s.constraint), system, "pareto") or None, references=refs,
                 samples=s.samples, verify=s.verify, check=s.dop853, duration=s.duration, fs=float(s.fs),
                 contact=s.contact, weighting=s.weighting, bump_stop=float(s.bump_stop), population=s.population,
                 generations=s.generations, seed=s.seed)
    ctx.progress(1, 1)
    out.table("front", res.rows())
    refs_rows = {n: {**p.row(), "against the front": p.message.rsplit("; ", 1)[-1]} for n, p in res.references.items()}
    out.table("references", [{"design": n, **r} for n, r in refs_rows.items()])
    out.table("surrogates", [{"metric": k, "degree": f.degree, "held-out error": f.validation_error}
                             for k, f in res.fits.items()])
    out.table("verified", [p.row() for p in res.verified])
    if res.front:
        pairs = [(i, j) for i in range(len(res.objectives)) for j in range(i + 1, len(res.objectives))][:3]
        for i, j in pairs:
            out.figure(res.plot(out.folder / ("front.png" if (i, j) == (0, 1) else f"front_{i}_{j}.png"), x=i, y=j))
        _law_figures(s, system, res, out)
    warnings = [f"{n}: {p.message}" for n, p in res.references.items() if "not dominated" in p.message]
    warnings += [f"surrogate of {k}: held-out error {f.validation_error:.2g} (the search may miss the front; the "
                 "front itself is verified)" for k, f in res.fits.items() if f.validation_error > 0.05]
    if res.status is not Status.CONVERGED:
        warnings.append(res.message)
    summary = {"objectives": list(res.objectives), "params": list(res.params), "front": res.rows(),
               "references": refs_rows, "history": list(res.history),
               "fits": {k: {"degree": f.degree, "held_out_error": f.validation_error} for k, f in res.fits.items()}}
    return out.outcome(res.status, res.message, summary, warnings)


def _law_figures(s: ParetoStep, system: Any, res: Any, out: Writer) -> None:
    """Force–velocity curves of some front designs (its ends and middle) and of the references."""
    from ...report.figures import plot_lines

    base = system.parameter_values
    idx = sorted({0, len(res.front) // 2, len(res.front) - 1})
    chosen = {f"front {i + 1}": res.front[i].values for i in idx}
    chosen.update({n: p.values for n, p in res.references.items()})
    for j, law in enumerate(s.laws):
        v = np.linspace(float(law.range[0]), float(law.range[1]), 201)
        lines = {name: (v, damper_law(law.law, {**base, **vals}, f"laws[{j}]").force(v))
                 for name, vals in chosen.items()}
        out.figure(plot_lines(lines, out.folder / f"law_{j}.png", xlabel="stroke velocity v (m/s)",
                              ylabel="force (N)", title=law.name, svg=True))
