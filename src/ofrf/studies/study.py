"""Study files for ``ofrf run``: a model, an excitation and a list of analysis steps (schema version 1).

A study file is TOML::

    version = 1
    name = "Quarter car with the thesis damper"
    model = "m2_quarter_car.toml"                 # a model file (relative to this file), or a builder:
    # model = { builder = "quarter_car_1dof", mass = 290, damper = "937.2*v + 1882*v**2 + 1641*v**3" }
    set = { a = 1882.0, b = "1641" }              # parameter values (numbers or constant expressions)

    [excitation]                                  # optional when the model file has one
    type = "base_sine"
    amplitude = 0.05                              # m
    frequency = 7.6                               # rad/s

    [[step]]
    name = "response"
    kind = "steady_state"                         # steady_state | sweep | gfrf | ofrf | design | transmissibility
    solver = { harmonic_tol = 1e-6 }              # options of the solver (HarmonicBalance / TimeDomain)

    [[step]]
    name = "ab-grid"
    kind = "sweep"
    grid = { a = [0, 4000, 41], b = { values = [0, 1641, 4000] } }

Every step may override ``set`` and ``excitation``, and may take the
parameter values of an earlier design step's optimum with ``use = "<step
name>"``. :func:`load_study` validates the whole file before anything is
computed; an error is one line naming the file, the key path and what was
expected, e.g. ``study.toml: step[2] (design).space.a: expected [lo, hi] with
lo < hi, got [10.0, 0.0]``.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, field_validator

from .._limits import MAX_POINTS
from ..errors import ModelError, OfrfError
from ..model.io import ExcitationSpec, _excitation_from_spec, load_model
from .sections import DesignOptions, Range, check_box

__all__ = ["Study", "LoadedStudy", "LoadedStep", "load_study", "STEP_KINDS", "damper_from_spec"]

SCHEMA_VERSION = 1


def _constant(v: Any) -> Any:
    """A number, or a constant expression string read by the whitelisted parser (never evaluated as code)."""
    if isinstance(v, bool):
        raise ValueError(f"expected a number, got {v!r}")
    if isinstance(v, int | float):
        if not math.isfinite(float(v)):
            raise ValueError(f"expected a finite number, got {v!r}")
        return float(v)
    if isinstance(v, str):
        from ..model.expr import parse_expression

        try:
            e = parse_expression(v)
        except OfrfError as exc:
            raise ValueError(str(exc)) from None
        if not e.is_constant:
            raise ValueError(f"expected a number or a constant expression, got {v!r} (it names "
                             f"{', '.join(sorted(e.symbols()))})")
        out = float(np.asarray(e.evaluate({})).reshape(-1)[0])
        if not math.isfinite(out):
            raise ValueError(f"expression {v!r} is not finite")
        return out
    raise ValueError(f"expected a number, got {v!r}")


Number = Annotated[float, BeforeValidator(_constant)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _frequencies(v: list[float]) -> list[float]:
    if len(v) != 3 or not 0 < v[0] < v[1] or v[2] < 2 or v[2] != int(v[2]):
        raise ValueError(f"expected [start, stop, count] with 0 < start < stop and an integer count ≥ 2, got {v}")
    if v[2] > MAX_POINTS:
        raise ValueError(f"{int(v[2])} frequencies; at most {MAX_POINTS} per step")
    return v


# ---------------------------------------------------------------------------
# model and components
# ---------------------------------------------------------------------------
class PolynomialDamperSpec(_Strict):
    type: Literal["polynomial"]
    law: str


class AsymmetricDamperSpec(_Strict):
    type: Literal["asymmetric"]
    rebound: str
    compression: str


class PiecewiseLinearDamperSpec(_Strict):
    type: Literal["piecewise_linear"]
    knees: list[float]
    slopes: list[float]


class TableDamperSpec(_Strict):
    type: Literal["table"]
    velocity: list[float] | None = None
    force: list[float] | None = None
    file: str | None = None  # CSV velocity_m_s, force_N (relative to the study file)


DamperSpec = Annotated[Union[PolynomialDamperSpec, AsymmetricDamperSpec, PiecewiseLinearDamperSpec, TableDamperSpec],
                       Field(discriminator="type")]


class SdofBuilderSpec(_Strict):
    builder: Literal["sdof_nondimensional"]
    form: Literal["xi", "ab"] = "xi"
    xi: Number = 0.01
    xi1: Number = 0.0
    xi2: Number = 0.0
    xi3: Number = 0.0
    xi4: Number = 0.0
    a: Number = 0.0
    b: Number = 0.0


class QuarterCarBuilderSpec(_Strict):
    builder: Literal["quarter_car_1dof"]
    mass: Number = 290.0
    stiffness: Number = 16812.0
    damping: Number | None = None
    a: Number | None = None
    b: Number | None = None
    damper: str | DamperSpec | None = None  # a law in v and x, or a characteristic table

    @field_validator("mass", "stiffness")
    @classmethod
    def _positive(cls, v: float) -> float:
        if not v > 0:
            raise ValueError(f"expected a positive number, got {v}")
        return v


class GeometrySpec(_Strict):
    wheelbase: Number = 2.85
    cg_to_front: Number = 1.40
    track_front: Number = 1.62
    track_rear: Number = 1.62
    cg_height: Number = 0.70


class _VehicleBuilder(_Strict):
    unsprung_mass: Number = 29.2
    stiffness: Number | list[Number] = 129.8e3
    damping: Number | list[Number] = 1000.0
    tyre_stiffness: Number = 310e3
    tyre_damping: Number = 0.0
    damper: str | DamperSpec | None = None


class QuarterCar2BuilderSpec(_VehicleBuilder):
    builder: Literal["quarter_car_2dof"]
    sprung_mass: Number = 502.5


class HalfCarBuilderSpec(_VehicleBuilder):
    builder: Literal["half_car"]
    geometry: GeometrySpec = GeometrySpec()
    body_mass: Number = 1005.0
    pitch_inertia: Number = 1140.0
    damper_rear: str | DamperSpec | None = None


class FullCarBuilderSpec(_VehicleBuilder):
    builder: Literal["full_car"]
    geometry: GeometrySpec = GeometrySpec()
    body_mass: Number = 2010.0
    pitch_inertia: Number = 2280.0
    roll_inertia: Number = 1060.0
    anti_roll: list[Number] = [0.0, 0.0]
    damper_rear: str | DamperSpec | None = None


VEHICLE_BUILDERS = (QuarterCar2BuilderSpec, HalfCarBuilderSpec, FullCarBuilderSpec)

ModelSpec = Annotated[Union[SdofBuilderSpec, QuarterCarBuilderSpec, QuarterCar2BuilderSpec, HalfCarBuilderSpec,
                            FullCarBuilderSpec], Field(discriminator="builder")]


class SineRoadExcitationSpec(_Strict):
    """A vehicle at constant speed on a sine road (frequency-domain steps: one delayed road input)."""

    type: Literal["sine_road"]
    speed: Number
    road: str = "thesis"          # "thesis" (the shipped .rdf) or an .rdf file relative to the study
    amplitude: Number | None = None   # override the file's, m
    wavelength: Number | None = None  # m


StudyExcitation = Annotated[Union[ExcitationSpec, SineRoadExcitationSpec], Field(discriminator="type")]


# ---------------------------------------------------------------------------
# steps
# ---------------------------------------------------------------------------
class _Step(_Strict):
    name: str
    model: str | ModelSpec | None = None
    set: dict[str, Number] = {}
    excitation: StudyExcitation | None = None
    use: str | None = None

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not v or not all(c.isascii() and (c.isalnum() or c in "-_.") for c in v) or v.startswith("."):
            raise ValueError("expected a name of ASCII letters, digits, '-', '_' or '.' (used as a folder name), "
                             f"got {v[:40]!r}")
        if len(v) > 64:
            raise ValueError(f"a step name is at most 64 characters (it names a folder), got {len(v)}")
        return v


class SteadyStateStep(_Step):
    """Periodic steady state at one point: harmonics of every output, time histories."""

    kind: Literal["steady_state"]
    method: Literal["hb", "time"] = "hb"
    solver: dict[str, float | int | str | bool] = {}
    outputs: list[str] | None = None
    periods: Number = 2.0


class GridAxis(_Strict):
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


class SweepStep(_Step):
    """Steady states over a grid of parameters and/or excitation fields (amplitude, frequency)."""

    kind: Literal["sweep"]
    grid: dict[str, Annotated[GridAxis, BeforeValidator(_axis)]]
    method: Literal["hb", "time"] = "hb"
    solver: dict[str, float | int | str | bool] = {}
    output: str | None = None
    harmonic: int = 1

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


class GfrfStep(_Step):
    """A GFRF H_n(jω1,…,jωn) of one output, with its exact polynomial in chosen parameters."""

    kind: Literal["gfrf"]
    at: list[Number]
    order: int | None = None
    output: str | None = None
    input: str | None = None
    params: list[str] = []

    @field_validator("at")
    @classmethod
    def _at(cls, v: list[float]) -> list[float]:
        if not v:
            raise ValueError("expected at least one frequency (rad/s)")
        return v


class OfrfStep(_Step):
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


class DesignStep(_Step, DesignOptions):
    """A verified optimum over a box: surrogate OFRF, search, HB/Floquet and time-domain checks."""

    kind: Literal["design"]
    tol: Number = 1e-3
    fit_tol: Number = 0.01
    stability_margin: Number = 0.05


class CurveSpec(_Strict):
    name: str
    set: dict[str, Number] = {}
    use: str | None = None


class TransmissibilityStep(_Step):
    """Output/input amplitude ratio over frequency by up/down continuation, one curve per design."""

    kind: Literal["transmissibility"]
    frequencies: list[float]
    solver: dict[str, float | int | str | bool] = {}
    spacing: Literal["log", "linear"] = "log"
    output: str | None = None
    harmonic: int = 1
    curve: list[CurveSpec] = []

    _freqs = field_validator("frequencies")(_frequencies)


class ContinuationStep(_Step):
    """A branch of periodic orbits by arclength continuation in one parameter: stability, special points."""

    kind: Literal["continuation"]
    parameter: str
    span: list[Number]
    start: Number | None = None
    solver: dict[str, float | int | str | bool] = {}
    output: str | None = None
    switch: bool = False

    @field_validator("span")
    @classmethod
    def _span(cls, v: list[float]) -> list[float]:
        if len(v) != 2 or not v[0] < v[1]:
            raise ValueError(f"expected [lo, hi] with lo < hi, got {v}")
        return v


class RoadFileSpec(_Strict):
    type: Literal["rdf"]
    file: str = "thesis"  # "thesis" or a path relative to the study file


class RoadSineSpec(_Strict):
    type: Literal["sine"]
    amplitude: Number
    wavelength: Number
    start: Number = 0.0


class RoadIsoSpec(_Strict):
    type: Literal["iso8608"]
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"]
    length: Number = 300.0
    dx: Number = 0.05
    seed: int = 0
    coherence: Number = 0.0
    components: int = 400


class RoadBumpSpec(_Strict):
    type: Literal["bump"]
    height: Number
    length: Number
    start: Number = 2.0
    tracks: Literal["both", "left", "right"] = "both"


RoadSpec = Annotated[Union[RoadFileSpec, RoadSineSpec, RoadIsoSpec, RoadBumpSpec], Field(discriminator="type")]


class RideStep(_Step):
    """Drive the vehicle over a road at several speeds (time domain, unilateral tyre contact)."""

    kind: Literal["ride"]
    road: RoadSpec
    speeds: list[Number]
    duration: Number = 6.0
    window: list[Number] | None = None
    ramp: Number = 0.1
    contact: Literal["unilateral", "bilateral"] = "unilateral"
    fs: Number = 200.0
    rtol: Number = 1e-6          # integration tolerance (atol = rtol/100)
    bump_stop: Number = 0.08     # free stroke to the stops, m (metric: fraction of time beyond it)
    weighting: Literal["Wk", "Wd", "Wb"] = "Wk"
    curve: list[CurveSpec] = []

    @field_validator("speeds")
    @classmethod
    def _speeds(cls, v: list[float]) -> list[float]:
        if not v or any(not x > 0 for x in v):
            raise ValueError(f"expected positive speeds in m/s, got {v}")
        return v


class HandlingStep(_Step):
    """Handling of the car on Fiala tyres: steady circular test or step steer, one row per damper design."""

    kind: Literal["handling"]
    test: Literal["steady_circle", "step_steer"]
    damper_law: str = "1000*v"      # corner damper law in v and the model's parameters
    radius0: Number = 15.0          # steady_circle, m
    speeds: list[Number] | None = None  # steady_circle, m/s
    speed: Number = 22.2            # step_steer, m/s
    steer_deg: Number = 2.0         # step_steer, front wheel angle
    duration: Number = 6.0          # step_steer, s
    roll_axis_height: Number = 0.1
    tyre: str = "thesis"            # "thesis" or a .tir file relative to the study
    curve: list[CurveSpec] = []


StepSpec = Annotated[Union[SteadyStateStep, SweepStep, GfrfStep, OfrfStep, DesignStep, TransmissibilityStep,
                           ContinuationStep, RideStep, HandlingStep], Field(discriminator="kind")]
STEP_KINDS = ("steady_state", "sweep", "gfrf", "ofrf", "design", "transmissibility", "continuation", "ride",
              "handling")


class Study(_Strict):
    """A validated study file (see the module docstring)."""

    version: Literal[1]
    name: str = ""
    description: str = ""
    model: str | ModelSpec
    set: dict[str, Number] = {}
    excitation: StudyExcitation | None = None
    step: list[StepSpec]

    @field_validator("step")
    @classmethod
    def _steps(cls, v: list[Any]) -> list[Any]:
        if not v:
            raise ValueError("expected at least one [[step]]")
        return v


def axis_values(a: GridAxis) -> np.ndarray:
    """The values of one sweep axis, ``(n,)``."""
    if a.values is not None:
        return np.asarray(a.values, dtype=float)
    if a.spacing == "log":
        return np.geomspace(a.start, a.stop, a.count)
    return np.linspace(a.start, a.stop, a.count)


# ---------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------
def _loc(loc: tuple[Any, ...], data: dict[str, Any]) -> str:
    out = ""
    parts = list(loc)
    i = 0
    while i < len(parts):
        p = parts[i]
        if isinstance(p, int):
            out += f"[{p}]"
            if out.startswith("step[") and out.count("[") == 1:
                steps = data.get("step")
                kind = steps[p].get("kind") if isinstance(steps, list) and isinstance(steps[p], dict) else None
                if i + 1 < len(parts) and parts[i + 1] == kind:
                    i += 1  # the discriminator's tag
                if kind in STEP_KINDS:
                    out += f" ({kind})"
        elif p in ("polynomial", "asymmetric", "piecewise_linear", "table", "sdof_nondimensional",
                   "quarter_car_1dof", "quarter_car_2dof", "half_car", "full_car", "sine_road", "rdf", "sine",
                   "iso8608", "bump", "base_sine", "multitone") and i > 0:
            pass  # other discriminator tags
        elif p.startswith(("function-", "tagged-union[")) or p in ("str", "float", "int", "list[float]"):
            pass  # union member names (never shown: they are the parser's, not the file's)
        else:
            out += ("." if out else "") + str(p)
        i += 1
    return out or "(top level)"


def _rank(err: Any) -> int:
    """Which of several errors to report: a wrong value inside a table before a discriminator that does
    not match, and both before "should be a string" from the other member of a union (``model`` is a file
    name or a builder table)."""
    t = err["type"]
    if t.endswith("_type"):
        return 2
    return 1 if t.startswith("union_tag") else 0


def _format(exc: ValidationError, source: str, data: dict[str, Any]) -> str:
    errors = exc.errors()
    # unknown keys first (a misspelt key also makes a required one missing); then the least nested
    err = next((e for e in errors if e["type"] == "extra_forbidden"), None)
    if err is None:
        err = min(errors, key=_rank)
    etype = err["type"]
    if etype == "extra_forbidden":
        what = "unknown key"
    elif etype == "missing":
        what = "required key is missing"
    elif etype in ("union_tag_invalid", "union_tag_not_found"):
        ctx = err.get("ctx", {})
        key = str(ctx.get("discriminator", "kind")).strip("'")
        what = (f"expected one of {ctx.get('expected_tags', '')}, got {ctx.get('tag', '')!r}"
                if etype == "union_tag_invalid" else "required key is missing")
        return f"{source}: {_loc(tuple(err['loc']), data)}.{key}: {what}"
    else:
        msg = err["msg"]
        for prefix in ("Value error, ", "Assertion failed, "):
            if msg.startswith(prefix):
                msg = msg[len(prefix):]
        what = msg
        if "input" in err and etype != "value_error":
            got = repr(err["input"])
            what += f", got {got if len(got) <= 60 else got[:57] + '...'}"
    return f"{source}: {_loc(tuple(err['loc']), data)}: {what}"


def damper_from_spec(spec: str | Any, base: Path, where: str) -> Any:
    """A damper characteristic from a study-file entry (a law string or a ``type = …`` table).

    Parameters
    ----------
    spec
        A polynomial law string of ``v`` (m/s) and ``x`` (m) giving the force in N, e.g.
        ``"937.2*v + 1641*v**3"``, or a validated damper table (``polynomial``, ``asymmetric``,
        ``piecewise_linear`` or ``table``).
    base
        Folder that a table's ``file`` (CSV of velocity m/s, force N) is relative to: the study file's.
    where
        Key path put in front of error messages (e.g. ``"damper"``).

    Returns
    -------
    Any
        The damper characteristic (:class:`~ofrf.components.PolynomialDamper`, ...).

    Raises
    ------
    ModelError
        When the entry does not describe a valid damper.
    """
    from ..components import (
        AsymmetricDamper,
        PiecewiseLinearDamper,
        PolynomialDamper,
        TableDamper,
    )

    try:
        if isinstance(spec, str):
            return PolynomialDamper.parse(spec)
        if isinstance(spec, PolynomialDamperSpec):
            return PolynomialDamper.parse(spec.law)
        if isinstance(spec, AsymmetricDamperSpec):
            return AsymmetricDamper(PolynomialDamper.parse(spec.rebound), PolynomialDamper.parse(spec.compression))
        if isinstance(spec, PiecewiseLinearDamperSpec):
            return PiecewiseLinearDamper(spec.knees, spec.slopes)
        if spec.file is not None:
            if spec.velocity is not None or spec.force is not None:
                raise ModelError("give either file or velocity/force, not both")
            from ..components.io import read_csv

            v, f = read_csv((base / spec.file).resolve())
            return TableDamper(v, f)
        if spec.velocity is None or spec.force is None:
            raise ModelError("a table damper needs velocity and force (or file)")
        return TableDamper(spec.velocity, spec.force)
    except OfrfError as exc:
        raise ModelError(f"{where}: {exc}") from None


def _build(spec: str | Any, base: Path, source: str) -> tuple[Any, Any, list[Path]]:
    """System, its default excitation (or None) and the files it was read from."""
    if isinstance(spec, str):
        path = (base / spec).resolve()
        try:
            system, exc = load_model(path)
        except OfrfError as e:
            raise ModelError(f"{source}: model: {e}") from None
        return system, exc, [path]
    from ..model import builders

    try:
        if isinstance(spec, SdofBuilderSpec):
            return builders.sdof_nondimensional(**spec.model_dump(exclude={"builder"})), None, []
        if isinstance(spec, VEHICLE_BUILDERS):
            return _vehicle(spec, base)
        opts = {k: v for k, v in spec.model_dump(exclude={"builder", "damper"}).items() if v is not None}
        files: list[Path] = []
        if spec.damper is None:
            return builders.quarter_car_1dof(**opts), None, []
        for k in ("damping", "a", "b"):
            if k in opts:
                raise ModelError(f"{k}: give either damper or {k}, not both")
        if isinstance(spec.damper, TableDamperSpec) and spec.damper.file is not None:
            files.append((base / spec.damper.file).resolve())
        from ..components import quarter_car_with

        damper = damper_from_spec(spec.damper, base, "damper")
        return quarter_car_with(damper, **opts), None, files
    except OfrfError as e:
        raise ModelError(f"{source}: model.{e}" if not str(e).startswith("model") else f"{source}: {e}") from None


def _vehicle(spec: Any, base: Path) -> tuple[Any, Any, list[Path]]:
    from .. import vehicle

    opts = spec.model_dump(exclude={"builder", "damper", "damper_rear", "geometry"})
    for k in ("stiffness", "damping", "anti_roll"):
        if isinstance(opts.get(k), list):
            if len(opts[k]) != 2:
                raise ModelError(f"{k}: expected a number or [front, rear], got {opts[k]}")
            opts[k] = tuple(opts[k])
    if isinstance(spec, QuarterCar2BuilderSpec):
        if isinstance(opts["stiffness"], tuple) or isinstance(opts["damping"], tuple):
            raise ModelError("stiffness, damping: a quarter car takes one number each")
    files: list[Path] = []
    for key in ("damper", "damper_rear"):
        d = getattr(spec, key, None)
        if d is not None:
            if isinstance(d, TableDamperSpec) and d.file is not None:
                files.append((base / d.file).resolve())
            opts[key] = damper_from_spec(d, base, key)
    if hasattr(spec, "geometry"):
        opts["geometry"] = vehicle.VehicleGeometry(**spec.geometry.model_dump())
    build = {"quarter_car_2dof": vehicle.quarter_car_2dof, "half_car": vehicle.half_car,
             "full_car": vehicle.full_car}[spec.builder]
    return build(**opts), None, files


def _road_excitation(spec: Any, system: Any, base: Path, where: str) -> tuple[Any, Any]:
    """The one-input model and the sine of a ``sine_road`` excitation."""
    from ..vehicle.frequency import sine_road_excitation
    from ..vehicle.roads import THESIS_ROAD, SineRoad, read_rdf

    try:
        road = read_rdf(THESIS_ROAD if spec.road == "thesis" else (base / spec.road).resolve())
        if spec.amplitude is not None or spec.wavelength is not None:
            road = SineRoad(spec.amplitude if spec.amplitude is not None else road.amplitude,
                            spec.wavelength if spec.wavelength is not None else road.wavelength, start=road.start)
        return sine_road_excitation(system, road, spec.speed)
    except OfrfError as e:
        raise ModelError(f"{where}.excitation: {e}") from None


@dataclass(frozen=True)
class LoadedStep:
    """One step ready to run: its spec, the system (with ``set`` applied) and the excitation."""

    spec: Any
    system: Any
    excitation: Any
    uses: tuple[str, ...] = ()
    base: Path = Path(".")


@dataclass(frozen=True)
class LoadedStudy:
    """A validated study: the spec, its source text and digest, the steps and the input files."""

    path: Path
    spec: Study
    text: str
    sha256: str
    system: Any
    excitation: Any
    steps: tuple[LoadedStep, ...]
    inputs: tuple[Path, ...] = field(default=())

    def step(self, name: str) -> LoadedStep:
        """The step called ``name``.

        Parameters
        ----------
        name
            The step's ``name`` in the study file.

        Raises
        ------
        KeyError
            When no step has that name.
        """
        for s in self.steps:
            if s.spec.name == name:
                return s
        raise KeyError(name)


def load_study(path: str | Path) -> LoadedStudy:
    """Read and validate a study file; every model, parameter, output and excitation it names is checked.

    Parameters
    ----------
    path
        The study file (TOML); model and data files it names are relative to its folder.

    Raises
    ------
    ModelError
        One line: ``<file>: <key path>: <what was expected>``.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ModelError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise ModelError(f"{p}: is a folder, not a study file") from None
    try:
        text = raw.decode("utf-8")
        data = tomllib.loads(text)
    except UnicodeDecodeError:
        raise ModelError(f"{p.name}: not a UTF-8 text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{p.name}: invalid TOML: {exc}") from None
    if "version" not in data:
        raise ModelError(f"{p.name}: version: required key is missing (version = {SCHEMA_VERSION})")
    if data.get("version") != SCHEMA_VERSION:
        raise ModelError(f"{p.name}: version: expected {SCHEMA_VERSION}, got {data.get('version')!r}")
    if "model" not in data:
        raise ModelError(f"{p.name}: model: required key is missing (a model file or {{builder = …}})")
    try:
        study = Study.model_validate(data)
    except ValidationError as exc:
        raise ModelError(_format(exc, p.name, data)) from None
    src = p.name
    system, exc, inputs = _build(study.model, p.parent, src)
    try:
        system = system.with_values(**study.set) if study.set else system
    except OfrfError as e:
        raise ModelError(f"{src}: set: {e}") from None
    road_exc = None
    if isinstance(study.excitation, SineRoadExcitationSpec):
        road_exc = study.excitation
    elif study.excitation is not None:
        exc = _excitation_from_spec(study.excitation, src)
    names: dict[str, str] = {}
    steps: list[LoadedStep] = []
    for i, s in enumerate(study.step):
        where = f"{src}: step[{i}] ({s.kind}, '{s.name}')"
        if s.name in names:
            raise ModelError(f"{where}.name: another step is already called '{s.name}'")
        uses = []
        for use_where, use in ([("use", s.use)] + [(f"curve[{j}].use", c.use)
                                                   for j, c in enumerate(getattr(s, "curve", []))]):
            if use is None:
                continue
            if names.get(use) != "design":
                known = [n for n, k in names.items() if k == "design"]
                raise ModelError(f"{where}.{use_where}: '{use}' is not an earlier design step "
                                 f"(earlier design steps: {', '.join(known) or 'none'})")
            uses.append(use)
        names[s.name] = s.kind
        ssys, sexc = system, exc
        if s.model is not None:
            ssys, own, more = _build(s.model, p.parent, f"{where}")
            inputs += more
            sexc = own if own is not None and study.excitation is None else sexc
            try:
                ssys = ssys.with_values(**{k: v for k, v in study.set.items() if k in ssys.parameter_names})
            except OfrfError as e:  # pragma: no cover - filtered to known names
                raise ModelError(f"{where}.set: {e}") from None
        try:
            if s.set:
                ssys = ssys.with_values(**s.set)
        except OfrfError as e:
            raise ModelError(f"{where}.set: {e}") from None
        step_road = s.excitation if isinstance(s.excitation, SineRoadExcitationSpec) else (
            road_exc if s.excitation is None else None)
        if s.kind in ("ride", "handling"):
            if not hasattr(ssys, "inputs") or not all(i.name.startswith("zr") for i in ssys.inputs):
                raise ModelError(f"{where}: a {s.kind} step needs a vehicle model (builder quarter_car_2dof, "
                                 "half_car or full_car)")
            sexc = None
        elif step_road is not None:
            ssys, sexc = _road_excitation(step_road, ssys, p.parent, where)
        elif s.excitation is not None:
            sexc = _excitation_from_spec(s.excitation, f"{where}")
        if sexc is None and s.kind not in ("gfrf", "ride", "handling"):
            raise ModelError(f"{where}: no excitation: the model has none; add an [excitation] table")
        try:
            _check_step(s, ssys, sexc, p.parent.resolve())
        except OfrfError as e:
            raise ModelError(f"{where}.{e}") from None
        steps.append(LoadedStep(s, ssys, sexc, tuple(uses), base=p.parent.resolve()))
    return LoadedStudy(path=p.resolve(), spec=study, text=text, sha256=hashlib.sha256(raw).hexdigest(),
                       system=system, excitation=exc, steps=tuple(steps), inputs=tuple(inputs))


def _check_names(system: Any, names: Any, key: str) -> None:
    try:
        system.check_parameter_names(list(names))
    except OfrfError as e:
        raise ModelError(f"{key}: {e}") from None


def _check_output(system: Any, name: str | None, key: str = "output") -> None:
    try:
        system.output(name)
    except OfrfError as e:
        raise ModelError(f"{key}: {e}") from None


def _check_step(s: Any, system: Any, exc: Any, base: Path = Path(".")) -> None:
    """Names and options a step uses, checked against its system before anything runs."""
    if exc is not None:
        try:
            exc.check(system)
        except OfrfError as e:
            raise ModelError(f"excitation: {e}") from None
    if hasattr(s, "solver"):
        from ..solve.api import make_method

        try:
            make_method(getattr(s, "method", "hb"), s.solver)
        except OfrfError as e:
            raise ModelError(f"solver: {e}") from None
    for key in ("harmonic",):
        if hasattr(s, key) and not 0 <= getattr(s, key) <= 64:
            raise ModelError(f"{key}: expected an integer in [0, 64], got {getattr(s, key)}")
    if s.kind == "steady_state":
        for o in s.outputs or []:
            _check_output(system, o, "outputs")
        if not 0 < s.periods <= 100:
            raise ModelError(f"periods: expected a number in (0, 100], got {s.periods}")
    elif s.kind == "sweep":
        fields_ = set(exc.sweepable)
        _check_names(system, [n for n in s.grid if n not in fields_], "grid")
        _check_output(system, s.output)
    elif s.kind == "gfrf":
        if s.order is not None and s.order != len(s.at):
            raise ModelError(f"order: {s.order} needs {s.order} frequencies in at, got {len(s.at)}")
        if len(s.at) > 12:
            raise ModelError(f"at: at most 12 frequencies (order 12), got {len(s.at)}")
        _check_output(system, s.output)
        _check_names(system, s.params, "params")
    elif s.kind == "ofrf":
        _check_output(system, s.output)
        if s.method == "analytic":
            if s.space is not None:
                raise ModelError("space: only for method = 'fit' (the analytic OFRF needs params)")
            if s.params is not None:
                _check_names(system, s.params, "params")
            if not 1 <= s.order <= 31:
                raise ModelError(f"order: expected an integer in [1, 31], got {s.order}")
        else:
            if s.space is None:
                raise ModelError("space: required for method = 'fit' (parameter = [lo, hi])")
            if s.params is not None:
                raise ModelError("params: only for method = 'analytic' (the fit's parameters are the space's)")
            _check_names(system, s.space, "space")
            if not 64 <= s.budget <= 1_000_000:
                raise ModelError(f"budget: expected an integer in [64, 1000000], got {s.budget}")
        if s.tol is not None and not 0 < s.tol < 1:
            raise ModelError(f"tol: expected a number in (0, 1), got {s.tol}")
    elif s.kind == "design":
        _check_output(system, s.output)
        _check_names(system, s.space, "space")
        if not 1 <= s.starts <= 4096:
            raise ModelError(f"starts: expected an integer in [1, 4096], got {s.starts}")
        for key in ("tol", "fit_tol"):
            if not 0 < getattr(s, key) < 1:
                raise ModelError(f"{key}: expected a number in (0, 1), got {getattr(s, key)}")
        if not 0 <= s.stability_margin < 1:
            raise ModelError(f"stability_margin: expected a number in [0, 1), got {s.stability_margin}")
        from .sections import constraint_functions

        try:
            constraint_functions(list(s.constraint), system, "@")
        except OfrfError as e:
            raise ModelError(str(e).removeprefix("@.")) from None
    elif s.kind in ("ride", "handling"):
        from .vehicle_steps import check_vehicle_step

        check_vehicle_step(s, system, base)
    elif s.kind == "transmissibility":
        _check_output(system, s.output)
        seen = set()
        for j, c in enumerate(s.curve):
            if c.name in seen:
                raise ModelError(f"curve[{j}].name: another curve is already called '{c.name}'")
            seen.add(c.name)
            _check_names(system, c.set, f"curve[{j}].set")
        if "frequency" not in exc.sweepable:
            raise ModelError(f"excitation: {type(exc).__name__} has no single frequency to sweep")
