"""Model files (TOML, schema version 1).

A model file describes a :class:`~ofrf.model.system.PolynomialSystem` and,
optionally, a default excitation::

    version = 1
    name = "M2 quarter car"
    dofs = ["x"]

    [parameters]
    m = { value = 290.0, unit = "kg" }
    k = 16812.0
    c = 937.2
    a = 1882.0
    b = 1641.0

    [matrices]
    mass = [["m"]]
    damping = [["c"]]
    stiffness = [["k"]]

    [[inputs]]
    name = "xb"
    kind = "displacement"
    forcing_acceleration = { x = "-m" }

    [[terms]]
    name = "damper"
    coefficient = "a"
    velocity = { x = 2 }

    [outputs.transmitted_force]
    unit = "N"
    displacement = { x = "k" }
    velocity = { x = "c" }
    terms = { damper = 1 }

    [excitation]
    type = "base_sine"
    amplitude = 0.05
    frequency = 7.6

Expressions (``"-m"``, ``"3*a*b"``) go through the whitelisted parser of
:mod:`ofrf.model.expr`; nothing in a file is evaluated as code. Every error
is one line naming the file and the key: ``m2.toml: matrices.dampng: unknown
key``.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import BaseModel, BeforeValidator, ConfigDict, ValidationError

from ..errors import ModelError, OfrfError
from .expr import Expr, Number
from .system import Coordinate, Input, Output, Parameter, PolynomialSystem, Term

__all__ = ["load_model", "save_model", "model_from_dict", "model_to_dict", "format_validation_error"]

SCHEMA_VERSION = 1


def _number_or_expression(v: Any) -> Any:
    if isinstance(v, bool) or not isinstance(v, (int, float, str)):
        raise ValueError(f"expected a number or an expression string, got {v!r}")
    if isinstance(v, float) and not math.isfinite(v):
        raise ValueError(f"expected a finite number, got {v!r}")
    return v


def _parameter(v: Any) -> Any:
    if isinstance(v, bool):
        raise ValueError(f"expected a number or a table with 'value', got {v!r}")
    if isinstance(v, (int, float)):
        return {"value": v}
    return v


def _power(v: Any) -> Any:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ValueError(f"expected a non-negative integer power, got {v!r}")
    return v


NumExpr = Annotated[Any, BeforeValidator(_number_or_expression)]
Power = Annotated[int, BeforeValidator(_power)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ParameterSpec(_Strict):
    value: float
    unit: str = ""
    description: str = ""


class InputSpec(_Strict):
    name: str
    kind: Literal["force", "displacement"] = "force"
    unit: str = ""
    forcing: dict[str, NumExpr] = {}
    forcing_rate: dict[str, NumExpr] = {}
    forcing_acceleration: dict[str, NumExpr] = {}


class TermSpec(_Strict):
    coefficient: NumExpr
    name: str = "term"
    displacement: dict[str, Power] = {}
    velocity: dict[str, Power] = {}
    acts_on: str | dict[str, NumExpr] | None = None
    window: dict[str, Any] | None = None  # {coordinate, kind, lo, hi}; "-inf"/"inf" strings for open ends


class OutputSpec(_Strict):
    unit: str = ""
    description: str = ""
    displacement: dict[str, NumExpr] = {}
    velocity: dict[str, NumExpr] = {}
    acceleration: dict[str, NumExpr] = {}
    input: dict[str, NumExpr] = {}
    input_rate: dict[str, NumExpr] = {}
    input_acceleration: dict[str, NumExpr] = {}
    terms: dict[str, NumExpr] = {}


class MatricesSpec(_Strict):
    mass: NumExpr | list[list[NumExpr]]
    damping: NumExpr | list[list[NumExpr]]
    stiffness: NumExpr | list[list[NumExpr]]


class ExcitationSpec(_Strict):
    type: Literal["sine", "base_sine", "multitone"]
    amplitude: float | None = None
    frequency: float | None = None
    phase: float = 0.0
    convention: Literal["physical", "thesis"] = "physical"
    input: str | None = None
    amplitudes: list[float] | None = None
    frequencies: list[float] | None = None
    phases: list[float] | None = None


class ModelFile(_Strict):
    version: Literal[1]
    name: str = ""
    description: str = ""
    dofs: list[str]
    parameters: dict[str, Annotated[ParameterSpec, BeforeValidator(_parameter)]] = {}
    matrices: MatricesSpec
    coordinates: dict[str, dict[str, NumExpr]] = {}
    inputs: list[InputSpec]
    terms: list[TermSpec] = []
    outputs: dict[str, OutputSpec] = {}
    excitation: ExcitationSpec | None = None


def format_validation_error(exc: ValidationError, source: str) -> str:
    """One line for the first error of a pydantic validation: ``source: key.path: what``.

    Unknown keys are reported before missing ones (a misspelt key causes both).

    Parameters
    ----------
    exc
        The pydantic validation error.
    source
        Name of the file or data being read, put first in the line.
    """
    errors = exc.errors()
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = ""
    for part in err["loc"]:
        if isinstance(part, int):
            loc += f"[{part}]"
        else:
            loc += ("." if loc else "") + str(part)
    etype = err["type"]
    if etype == "extra_forbidden":
        what = "unknown key"
    elif etype == "missing":
        what = "required key is missing"
    else:
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        what = msg
        if "input" in err and etype not in ("value_error",):
            what += f", got {err['input']!r}"
    return f"{source}: {loc or '(top level)'}: {what}"


def model_from_dict(data: dict[str, Any], *, source: str = "model") -> tuple[PolynomialSystem, Any]:
    """Build a model (and its default excitation, or ``None``) from parsed TOML data.

    Parameters
    ----------
    data
        The parsed model file (version-1 schema).
    source
        Name used in error messages (e.g. the file name).

    Returns
    -------
    system : PolynomialSystem
    excitation : Excitation or None
        The ``[excitation]`` table, if any.

    Raises
    ------
    ModelError
        With ``source`` and the key path in the message.
    """
    if not isinstance(data, dict):
        raise ModelError(f"{source}: expected a table at the top level")
    if "version" not in data:
        raise ModelError(f"{source}: version: required key is missing (this reader knows version = {SCHEMA_VERSION})")
    if data.get("version") != SCHEMA_VERSION:
        raise ModelError(f"{source}: version: unsupported model file version {data.get('version')!r} "
                         f"(this reader knows {SCHEMA_VERSION})")
    try:
        spec = ModelFile.model_validate(data)
    except ValidationError as exc:
        raise ModelError(format_validation_error(exc, source)) from None
    try:
        system = PolynomialSystem(
            dofs=tuple(spec.dofs),
            mass=spec.matrices.mass,
            damping=spec.matrices.damping,
            stiffness=spec.matrices.stiffness,
            inputs=tuple(
                Input(u.name, kind=u.kind, forcing=u.forcing, forcing_rate=u.forcing_rate,
                      forcing_acceleration=u.forcing_acceleration, unit=u.unit)
                for u in spec.inputs
            ),
            terms=tuple(
                Term(t.coefficient, displacement=t.displacement, velocity=t.velocity, acts_on=t.acts_on, name=t.name,
                     window=_window_in(t.window))
                for t in spec.terms
            ),
            outputs=tuple(
                Output(name, displacement=o.displacement, velocity=o.velocity, acceleration=o.acceleration,
                       input=o.input, input_rate=o.input_rate, input_acceleration=o.input_acceleration,
                       terms=o.terms, unit=o.unit, description=o.description)
                for name, o in spec.outputs.items()
            ),
            parameters=tuple(
                Parameter(name, p.value, unit=p.unit, description=p.description) for name, p in spec.parameters.items()
            ),
            coordinates=tuple(Coordinate(name, w) for name, w in spec.coordinates.items()),
            name=spec.name,
            description=spec.description,
        )
    except OfrfError as exc:
        raise ModelError(f"{source}: {exc}") from None
    excitation = None
    if spec.excitation is not None:
        excitation = _excitation_from_spec(spec.excitation, source)
        try:
            excitation.check(system)
        except OfrfError as exc:
            raise ModelError(f"{source}: excitation: {exc}") from None
    return system, excitation


def _bound_out(v: float) -> Any:
    return v if math.isfinite(v) else ("inf" if v > 0 else "-inf")


def _window_in(w: dict[str, Any] | None) -> Any:
    """A term window table ``{coordinate, kind, lo, hi}`` (TOML has no infinity literal here: "inf"/"-inf")."""
    if w is None:
        return None
    unknown = set(w) - {"coordinate", "kind", "lo", "hi"}
    if unknown:
        raise ModelError(f"window: unknown key '{sorted(unknown)[0]}' (keys: coordinate, kind, lo, hi)")
    try:
        bounds = []
        for key in ("lo", "hi"):
            v = w[key]
            if isinstance(v, str):
                if v.strip() not in ("inf", "-inf", "+inf"):
                    raise ValueError(f"{key}: expected a number, 'inf' or '-inf', got {v!r}")
                v = float(v)
            elif isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"{key}: expected a number, got {v!r}")
            bounds.append(float(v))
        return (str(w["coordinate"]), str(w["kind"]), bounds[0], bounds[1])
    except KeyError as exc:
        raise ModelError(f"window: required key {exc} is missing") from None
    except ValueError as exc:
        raise ModelError(f"window: {exc}") from None


def _excitation_from_spec(e: ExcitationSpec, source: str) -> Any:
    from ..excitation import BaseSine, Multitone, Sine

    try:
        if e.type in ("sine", "base_sine"):
            for f in ("amplitude", "frequency"):
                if getattr(e, f) is None:
                    raise ModelError(f"{f}: required for type = '{e.type}'")
            if e.type == "sine":
                return Sine(e.amplitude, e.frequency, phase=e.phase, input=e.input)
            return BaseSine(e.amplitude, e.frequency, phase=e.phase, input=e.input, convention=e.convention)
        if e.amplitudes is None or e.frequencies is None:
            raise ModelError("amplitudes and frequencies are required for type = 'multitone'")
        return Multitone(e.amplitudes, e.frequencies, phases=e.phases, input=e.input)
    except OfrfError as exc:
        raise ModelError(f"{source}: excitation.{exc}") from None


def load_model(path: str | Path) -> tuple[PolynomialSystem, Any]:
    """Read a model file.

    Parameters
    ----------
    path
        TOML model file (version-1 schema).

    Returns
    -------
    system : PolynomialSystem
    excitation : Excitation or None
        The file's ``[excitation]`` table, if any.

    Raises
    ------
    ModelError
        Missing file, invalid TOML, schema or model errors (one line, with the
        file name and the key path).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ModelError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"{p}: cannot read: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{p.name}: invalid TOML: {exc}") from None
    return model_from_dict(data, source=p.name)


def _expr_out(e: Expr) -> Any:
    if isinstance(e, Number):
        v = e.value
        return int(v) if v.is_integer() and abs(v) < 2**53 else v
    return str(e)


def _map_out(pairs: Any) -> dict[str, Any]:
    return {k: _expr_out(e) for k, e in pairs}


def model_to_dict(system: PolynomialSystem, excitation: Any = None) -> dict[str, Any]:
    """The model as plain data in the version-1 file schema.

    Parameters
    ----------
    system
        The model.
    excitation
        Default excitation saved as the ``excitation`` table (scalar :class:`~ofrf.excitation.Sine`,
        :class:`~ofrf.excitation.BaseSine` or :class:`~ofrf.excitation.Multitone`); ``None`` for none.

    Returns
    -------
    dict
        TOML-ready data.

    Raises
    ------
    ModelError
        For an excitation that cannot be saved (a batch, or another type).
    """
    out: dict[str, Any] = {"version": SCHEMA_VERSION}
    if system.name:
        out["name"] = system.name
    if system.description:
        out["description"] = system.description
    out["dofs"] = list(system.dofs)
    params: dict[str, Any] = {}
    for p in system.parameters:
        if p.unit or p.description:
            entry: dict[str, Any] = {"value": p.value}
            if p.unit:
                entry["unit"] = p.unit
            if p.description:
                entry["description"] = p.description
            params[p.name] = entry
        else:
            params[p.name] = p.value
    out["parameters"] = params
    out["matrices"] = {
        m: [[_expr_out(e) for e in row] for row in getattr(system, m)] for m in ("mass", "damping", "stiffness")
    }
    if system.coordinates:
        out["coordinates"] = {c.name: _map_out(c.weights) for c in system.coordinates}
    inputs = []
    for u in system.inputs:
        entry = {"name": u.name, "kind": u.kind}
        if u.unit:
            entry["unit"] = u.unit
        for f in ("forcing", "forcing_rate", "forcing_acceleration"):
            if getattr(u, f):
                entry[f] = _map_out(getattr(u, f))
        inputs.append(entry)
    out["inputs"] = inputs
    terms = []
    for t in system.terms:
        entry = {"name": t.name, "coefficient": _expr_out(t.coefficient)}
        if t.displacement:
            entry["displacement"] = dict(t.displacement)
        if t.velocity:
            entry["velocity"] = dict(t.velocity)
        entry["acts_on"] = _map_out(t.acts_on)
        if t.window is not None:
            c, kind, lo, hi = t.window
            entry["window"] = {"coordinate": c, "kind": kind, "lo": _bound_out(lo), "hi": _bound_out(hi)}
        terms.append(entry)
    if terms:
        out["terms"] = terms
    outputs: dict[str, Any] = {}
    for o in system.outputs:
        entry = {}
        if o.unit:
            entry["unit"] = o.unit
        if o.description:
            entry["description"] = o.description
        for f in Output._FIELDS:
            if getattr(o, f):
                entry[f] = _map_out(getattr(o, f))
        outputs[o.name] = entry
    if outputs:
        out["outputs"] = outputs
    if excitation is not None:
        out["excitation"] = _excitation_to_dict(excitation)
    return out


def _excitation_to_dict(exc: Any) -> dict[str, Any]:
    from ..excitation import BaseSine, Multitone, Sine

    if isinstance(exc, Multitone):
        d: dict[str, Any] = {"type": "multitone", "amplitudes": list(exc.amplitudes),
                             "frequencies": list(exc.frequencies), "phases": list(exc.phases)}
    elif isinstance(exc, Sine):
        if exc.size != 1:
            raise ModelError("only a scalar excitation can be saved in a model file")
        d = {"type": "base_sine" if isinstance(exc, BaseSine) else "sine",
             "amplitude": float(exc.amplitude), "frequency": float(exc.frequency), "phase": float(exc.phase)}
        if isinstance(exc, BaseSine):
            d["convention"] = exc.convention
    else:
        raise ModelError(f"cannot save an excitation of type {type(exc).__name__}")
    if exc.input is not None:
        d["input"] = exc.input
    return d


def save_model(system: PolynomialSystem, path: str | Path, *, excitation: Any = None) -> Path:
    """Write ``system`` (and an optional default excitation) as a version-1 TOML model file.

    Parameters
    ----------
    system
        The model.
    path
        Output file (written through a temporary file, then replaced).
    excitation
        Default excitation to save with the model (see :func:`model_to_dict`); ``None`` for none.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    p = Path(path)
    text = tomli_w.dumps(model_to_dict(system, excitation))
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(p)
    return p
