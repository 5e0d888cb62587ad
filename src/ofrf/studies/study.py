"""Study files for ``ofrf run``: a model, an excitation, named designs and a list of steps (schema version 1).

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

    [designs]                                     # named parameter sets that steps compare
    linear = { a = 0.0, b = 0.0 }
    fitted = { a = 1882.0, b = 1641.0 }

    [[step]]
    name = "optimum"
    kind = "design"                               # see ofrf.studies.step_kinds()
    space = { a = [0, 4000], b = [0, 4000] }

    [[step]]
    name = "points"
    kind = "points"
    designs = ["linear", "fitted", "optimum"]     # an earlier design step is a design too

Every step may override ``model``, ``set`` and ``excitation``, and may take
the parameter values of a named design with ``use = "<name>"``.
:func:`load_study` validates the whole file before anything is computed; an
error is one line naming the file, the key path and what was expected, e.g.
``study.toml: step[2] (design).space.a: expected [lo, hi] with lo < hi, got
[10.0, 0.0]``.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import Field, ValidationError, field_validator

from ..compute import Compute
from ..errors import ModelError, OfrfError
from ..files import excitation_from_spec, format_validation_error
from . import kinds  # noqa: F401  (importing the package registers the built-in kinds)
from .base import CheckContext, StepSpec, registered
from .fields import Number
from .models import ModelSpec, SineRoadExcitationSpec, StudyExcitation, build_model, road_excitation
from .fields import SpecModel


__all__ = ["Study", "ComputeSpec", "LoadedStudy", "LoadedStep", "load_study", "step_kinds", "SCHEMA_VERSION"]

SCHEMA_VERSION = 1


def step_kinds() -> dict[str, type[StepSpec]]:
    """The step kinds a study file may use, kind → spec class.

    Examples
    --------
    >>> kinds = step_kinds()
    >>> {"steady_state", "design", "points", "published", "ride"} <= set(kinds)
    True
    >>> kinds["design"].__name__
    'DesignStep'
    """
    return registered()


StepUnion = Annotated[Union[tuple(step_kinds().values())], Field(discriminator="kind")]  # noqa: UP007


class ComputeSpec(SpecModel):
    """``[compute]``: where the steps run (``scheduler = "tcp://host:port"`` or ``workers = N``; see
    :class:`ofrf.compute.Compute`). The command line's ``--scheduler``/``--workers`` take precedence. It is not
    part of any step's key: a step's result is the same wherever it runs."""

    scheduler: str | None = None
    workers: int | None = None

    @field_validator("workers")
    @classmethod
    def _workers(cls, v: int | None) -> int | None:
        if v is not None and v < 1:
            raise ValueError(f"expected an integer ≥ 1, got {v}")
        return v

    def to_compute(self) -> Compute:
        """The :class:`~ofrf.compute.Compute` it names."""
        return Compute(scheduler=self.scheduler, workers=self.workers)


class Study(SpecModel):
    """A validated study file (see the module docstring)."""

    version: Literal[1]
    name: str = ""
    description: str = ""
    model: str | ModelSpec
    set: dict[str, Number] = {}
    excitation: StudyExcitation | None = None
    designs: dict[str, dict[str, Number]] = {}
    compute: ComputeSpec | None = None
    step: list[StepUnion]

    @field_validator("step")
    @classmethod
    def _steps(cls, v: list[Any]) -> list[Any]:
        if not v:
            raise ValueError("expected at least one [[step]]")
        return v


# ---------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class LoadedStep:
    """One step ready to run.

    Attributes
    ----------
    spec
        The validated step (a registered :class:`~ofrf.studies.base.StepSpec`).
    system, excitation
        Its model (``set`` applied) and excitation (``None`` where the step needs none).
    uses
        The earlier design steps whose optima it uses.
    named
        The values of the study's named designs it uses (part of its cache key).
    base
        Folder of the study file.
    """

    spec: Any
    system: Any
    excitation: Any
    uses: tuple[str, ...] = ()
    named: dict[str, dict[str, float]] = field(default_factory=dict)
    base: Path = Path(".")


@dataclass(frozen=True, kw_only=True)
class LoadedStudy:
    """A validated study: the spec, its source text and digest, the steps and the input files."""

    path: Path
    spec: Study
    text: str
    sha256: str
    system: Any
    excitation: Any
    steps: tuple[LoadedStep, ...]
    inputs: tuple[Path, ...] = ()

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


def _read(p: Path) -> tuple[bytes, str, dict[str, Any]]:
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
    if "design" in data and "step" not in data:
        raise ModelError(f"{p.name}: design: a top-level [design] table is not a study key; write the design as a "
                         "[[step]] with kind = \"design\" (see the study-file documentation)")
    return raw, text, data


def load_study(path: str | Path) -> LoadedStudy:
    """Read and validate a study file; every model, parameter, output, design and excitation it names is checked.

    Parameters
    ----------
    path
        The study file (TOML); model and data files it names are relative to its folder.

    Returns
    -------
    LoadedStudy

    Raises
    ------
    ModelError
        One line: ``<file>: <key path>: <what was expected>``.
    """
    p = Path(path)
    raw, text, data = _read(p)
    try:
        study = Study.model_validate(data)
    except ValidationError as exc:
        raise ModelError(format_validation_error(exc, p.name, data)) from None
    src = p.name
    if study.compute is not None:
        try:
            study.compute.to_compute()
        except OfrfError as e:
            raise ModelError(f"{src}: compute: {e}") from None
    system, exc, inputs = build_model(study.model, p.parent, src)
    try:
        system = system.with_values(**study.set) if study.set else system
    except OfrfError as e:
        raise ModelError(f"{src}: set: {e}") from None
    for name, values in study.designs.items():
        try:
            system.check_parameter_names(list(values))
        except OfrfError as e:
            raise ModelError(f"{src}: designs.{name}: {e}") from None
    road = study.excitation if isinstance(study.excitation, SineRoadExcitationSpec) else None
    if study.excitation is not None and road is None:
        exc = excitation_from_spec(study.excitation, src)
    earlier: dict[str, str] = {}
    steps: list[LoadedStep] = []
    for i, s in enumerate(study.step):
        where = f"{src}: step[{i}] ({s.kind}, '{s.name}')"
        if s.name in earlier:
            raise ModelError(f"{where}.name: another step is already called '{s.name}'")
        step, more = _load_step(s, where, study, system, exc, road, earlier, p.parent)
        inputs += more + [f for f in s.data_files(p.parent) if f.is_file()]
        earlier[s.name] = s.kind
        steps.append(step)
    return LoadedStudy(path=p.resolve(), spec=study, text=text, sha256=hashlib.sha256(raw).hexdigest(),
                       system=system, excitation=exc, steps=tuple(steps), inputs=tuple(inputs))


def _load_step(s: StepSpec, where: str, study: Study, system: Any, exc: Any, road: Any, earlier: dict[str, str],
               folder: Path) -> tuple[LoadedStep, list[Path]]:
    """One step: its model and excitation, the designs it names, and its own checks."""
    design_steps = {n for n, k in earlier.items() if k == "design"}
    known = frozenset(study.designs) | design_steps
    refs = [("use", s.use)] + [(f"curve[{j}].use", c.use) for j, c in enumerate(getattr(s, "curve", []))]
    for key, n in refs:
        if n is not None and n not in known:
            raise ModelError(f"{where}.{key}: '{n}' is neither one of the study's designs nor an earlier design step "
                             f"(known: {', '.join(sorted(known)) or 'none'})")
    uses = tuple(n for n in s.design_names() if n in design_steps and n not in study.designs)
    named = {n: dict(study.designs[n]) for n in s.design_names() if n in study.designs}
    ssys, sexc, inputs = system, exc, []
    if s.model is not None:
        ssys, own, inputs = build_model(s.model, folder, where)
        sexc = own if own is not None and study.excitation is None else sexc
        ssys = ssys.with_values(**{k: v for k, v in study.set.items() if k in ssys.parameter_names})
    try:
        if s.set:
            ssys = ssys.with_values(**s.set)
        if s.use in named:
            ssys.check_parameter_names(list(named[s.use]))
    except OfrfError as e:
        raise ModelError(f"{where}.set: {e}") from None
    step_road = s.excitation if isinstance(s.excitation, SineRoadExcitationSpec) else (
        road if s.excitation is None else None)
    if s.vehicle:
        if not hasattr(ssys, "inputs") or not all(i.name.startswith("zr") for i in ssys.inputs):
            raise ModelError(f"{where}: a {s.kind} step needs a vehicle model (builder quarter_car_2dof, "
                             "half_car or full_car)")
        sexc = None
    elif step_road is not None:
        ssys, sexc = road_excitation(step_road, ssys, folder, where)
    elif s.excitation is not None:
        sexc = excitation_from_spec(s.excitation, where)
    if sexc is None and s.needs_excitation:
        raise ModelError(f"{where}: no excitation: the model has none; add an [excitation] table")
    ctx = CheckContext(system=ssys, excitation=sexc, base=folder.resolve(), designs=known)
    try:
        _check_common(s, ctx)
        s.check(ctx)
    except OfrfError as e:
        raise ModelError(f"{where}.{e}") from None
    return LoadedStep(spec=s, system=ssys, excitation=sexc, uses=uses, named=named, base=folder.resolve()), inputs


def _check_common(s: StepSpec, ctx: CheckContext) -> None:
    """What every step kind shares: its excitation fits its model; its solver options are known."""
    if ctx.excitation is not None:
        try:
            ctx.excitation.check(ctx.system)
        except OfrfError as e:
            raise ModelError(f"excitation: {e}") from None
    if hasattr(s, "solver"):
        from ..solve.api import make_method

        try:
            make_method(getattr(s, "method", "hb"), s.solver)
        except OfrfError as e:
            raise ModelError(f"solver: {e}") from None
