"""Models of study files: builder tables, damper characteristics, the sine-road excitation.

``model = "file.toml"`` names a model file (relative to the study file);
``model = { builder = "…", … }`` builds one of the shipped models. A vehicle
builder takes a corner damper as a law string of ``v`` (m/s) and ``x`` (m),
or as a characteristic table (``polynomial``, ``asymmetric``,
``piecewise_linear``, ``table``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import Field, field_validator

from ..errors import ModelError, OfrfError
from ..files import ExcitationSpec, load_model
from .fields import Number
from .fields import SpecModel


__all__ = ["ModelSpec", "StudyExcitation", "SineRoadExcitationSpec", "build_model", "damper_from_spec",
           "road_excitation"]

class PolynomialDamperSpec(SpecModel):
    type: Literal["polynomial"]
    law: str


class AsymmetricDamperSpec(SpecModel):
    type: Literal["asymmetric"]
    rebound: str
    compression: str


class PiecewiseLinearDamperSpec(SpecModel):
    type: Literal["piecewise_linear"]
    knees: list[float]
    slopes: list[float]


class TableDamperSpec(SpecModel):
    type: Literal["table"]
    velocity: list[float] | None = None
    force: list[float] | None = None
    file: str | None = None  # CSV velocity_m_s, force_N (relative to the study file)


DamperSpec = Annotated[Union[PolynomialDamperSpec, AsymmetricDamperSpec, PiecewiseLinearDamperSpec, TableDamperSpec],
                       Field(discriminator="type")]


class SdofBuilderSpec(SpecModel):
    builder: Literal["sdof_nondimensional"]
    form: Literal["xi", "ab"] = "xi"
    xi: Number = 0.01
    xi1: Number = 0.0
    xi2: Number = 0.0
    xi3: Number = 0.0
    xi4: Number = 0.0
    a: Number = 0.0
    b: Number = 0.0


class QuarterCarBuilderSpec(SpecModel):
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


class GeometrySpec(SpecModel):
    wheelbase: Number = 2.85
    cg_to_front: Number = 1.40
    track_front: Number = 1.62
    track_rear: Number = 1.62
    cg_height: Number = 0.70


class _VehicleBuilder(SpecModel):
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


class SineRoadExcitationSpec(SpecModel):
    """A vehicle at constant speed on a sine road (frequency-domain steps: one delayed road input)."""

    type: Literal["sine_road"]
    speed: Number
    road: str = "thesis"          # "thesis" (the shipped .rdf) or an .rdf file relative to the study
    amplitude: Number | None = None   # override the file's, m
    wavelength: Number | None = None  # m


StudyExcitation = Annotated[Union[ExcitationSpec, SineRoadExcitationSpec], Field(discriminator="type")]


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


def build_model(spec: str | Any, base: Path, source: str) -> tuple[Any, Any, list[Path]]:
    """A study's model: the system, its default excitation (or ``None``) and the files it was read from.

    Parameters
    ----------
    spec
        A model file name (relative to ``base``) or a builder table.
    base
        Folder of the study file.
    source
        Prefix of error messages (the file and the key).

    Raises
    ------
    ModelError
        One line naming ``source`` and the key.
    """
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


def road_excitation(spec: Any, system: Any, base: Path, where: str) -> tuple[Any, Any]:
    """The one-input model and the sine of a ``sine_road`` excitation.

    Parameters
    ----------
    spec
        The ``sine_road`` table.
    system
        The vehicle model.
    base
        Folder of the study file (a road file is relative to it).
    where
        Prefix of error messages.
    """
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
