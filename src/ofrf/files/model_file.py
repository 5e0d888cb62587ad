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

import numpy as np
import tomli_w
from pydantic import BeforeValidator, ConfigDict, ValidationError, model_validator

from ..errors import ModelError, OfrfError
from ..excitation import Excitation
from ..model.expr import MAX_DEGREE, MAX_LENGTH, Expr, Number, parse_expression, short_text
from ..model.system import Coordinate, Input, Output, Parameter, PolynomialSystem, Term
from .base import FieldError, StrictModel, brief, format_validation_error, one_line
from .excitation_file import ExcitationSpec, excitation_from_spec, excitation_to_dict
from .values import Float, finite_float

__all__ = ["load_model", "save_model", "model_from_dict", "model_to_dict", "ModelFile", "SCHEMA_VERSION",
           "MAX_FILE_BYTES"]

SCHEMA_VERSION = 1
"""The model-file schema version this reader knows (the file's ``version`` key)."""

MAX_FILE_BYTES = 16 * 2**20
"""Largest model file read, bytes (16 MiB).

A hand-written model is a few kilobytes and one saved with thousands of windowed terms (a measured damper
table) a few megabytes; the bound keeps a wrong path (a data file, ``/dev/zero``) from filling the memory.
"""


def _number_or_expression(v: Any) -> Expr:
    """A coefficient: a finite number, or an expression string parsed (and budget-checked) here."""
    if isinstance(v, str):
        return parse_expression(v)  # an ExpressionError is a ValueError: pydantic adds the key path
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"expected a number or an expression string, got {brief(v)}")
    return Number(finite_float(v))


def _parameter(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        raise ValueError("expected a number or a table with 'value', got a boolean")
    if isinstance(v, (int, float, np.integer, np.floating)):
        return {"value": v}
    return v


def _power(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v < 0:
        raise ValueError(f"expected a non-negative integer power, got {brief(v)}")
    if v > MAX_DEGREE:
        raise ValueError(f"power {brief(v)} is more than the maximum degree {MAX_DEGREE}")
    return int(v)


def _bound(v: Any) -> float:
    """A window bound: a number, or the text ``"inf"``, ``"+inf"`` or ``"-inf"`` (TOML's ``inf`` too)."""
    if isinstance(v, str):
        if v.strip() not in ("inf", "-inf", "+inf"):
            raise ValueError(f"expected a number, 'inf' or '-inf', got {brief(v)}")
        return float(v)
    if isinstance(v, float) and math.isinf(v):
        return v
    return finite_float(v)


def _matrix(v: Any) -> Any:
    """A matrix: one number or expression (a 1-dof model), or a list of rows of them."""
    if not isinstance(v, list):
        return _number_or_expression(v)
    out = []
    for i, row in enumerate(v):
        if not isinstance(row, list):
            raise FieldError(f"[{i}]", f"expected a row (a list) of numbers or expressions, got {brief(row)}")
        entries = []
        for j, x in enumerate(row):
            try:
                entries.append(_number_or_expression(x))
            except ValueError as exc:
                raise FieldError(f"[{i}][{j}]", str(exc)) from None
        out.append(entries)
    return out


def _acts_on(v: Any) -> Any:
    """Where a term acts: a dof or coordinate name, or a table dof → weight."""
    if v is None or isinstance(v, str):
        return v
    if not isinstance(v, dict):
        raise ValueError(f"expected a dof or coordinate name or a table of dof = weight, got {brief(v)}")
    out = {}
    for key, x in v.items():
        try:
            out[key] = _number_or_expression(x)
        except ValueError as exc:
            raise FieldError(f".{key}", str(exc)) from None
    return out


NumExpr = Annotated[Any, BeforeValidator(_number_or_expression)]
Power = Annotated[int, BeforeValidator(_power)]
Bound = Annotated[float, BeforeValidator(_bound)]


class _Spec(StrictModel):
    """A table of a model file: strict, frozen."""

    model_config = ConfigDict(frozen=True)


class ParameterSpec(_Spec):
    """A ``[parameters]`` entry: a number, or a table with its value (the unit is a label)."""

    value: Float
    unit: str = ""
    description: str = ""


class InputSpec(_Spec):
    """An ``[[inputs]]`` table: a force or a displacement input and where it acts."""

    name: str
    kind: Literal["force", "displacement"] = "force"
    unit: str = ""
    forcing: dict[str, NumExpr] = {}
    forcing_rate: dict[str, NumExpr] = {}
    forcing_acceleration: dict[str, NumExpr] = {}


class WindowSpec(_Spec):
    """A term's ``window``: the term acts where the coordinate (or its rate) is in ``[lo, hi]``."""

    coordinate: str
    kind: Literal["displacement", "velocity"]
    lo: Bound
    hi: Bound


class TermSpec(_Spec):
    """A ``[[terms]]`` table: a polynomial term ``coefficient · Π x^p · Π v^q`` and where it acts."""

    coefficient: NumExpr
    name: str = "term"
    displacement: dict[str, Power] = {}
    velocity: dict[str, Power] = {}
    acts_on: Annotated[Any, BeforeValidator(_acts_on)] = None
    window: WindowSpec | None = None  # "-inf"/"inf" strings for open ends

    @model_validator(mode="after")
    def _total_degree(self) -> TermSpec:
        degree = sum(self.displacement.values()) + sum(self.velocity.values())
        if degree > MAX_DEGREE:
            raise ValueError(f"total degree {degree} is more than the maximum degree {MAX_DEGREE}")
        return self


class OutputSpec(_Spec):
    """An ``[outputs.NAME]`` table: weights of displacements, velocities, accelerations, inputs and terms."""

    unit: str = ""
    description: str = ""
    displacement: dict[str, NumExpr] = {}
    velocity: dict[str, NumExpr] = {}
    acceleration: dict[str, NumExpr] = {}
    input: dict[str, NumExpr] = {}
    input_rate: dict[str, NumExpr] = {}
    input_acceleration: dict[str, NumExpr] = {}
    terms: dict[str, NumExpr] = {}


_OUTPUT_WEIGHTS = tuple(f for f in OutputSpec.model_fields if f not in ("unit", "description"))

Matrix = Annotated[Any, BeforeValidator(_matrix)]


class MatricesSpec(_Spec):
    """The ``[matrices]`` table: mass, damping and stiffness, ``(n_dofs, n_dofs)`` (a number for one dof)."""

    mass: Matrix
    damping: Matrix
    stiffness: Matrix


class ModelFile(_Spec):
    """A whole model file (schema version 1), validated; :func:`model_from_dict` builds the model."""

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


def model_from_dict(data: dict[str, Any], *, source: str = "model") -> tuple[PolynomialSystem, Excitation | None]:
    """Build a model (and its default excitation, or ``None``) from parsed TOML data.

    Parameters
    ----------
    data
        The parsed model file (version-1 schema). Numbers are numbers (not booleans; text only in ASCII
        decimal notation), finite, and within the parser's budgets (term degree at most
        :data:`~ofrf.model.expr.MAX_DEGREE`; see :func:`~ofrf.model.expr.check_expression`).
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
        With ``source`` and the key path in the message (one line).
    """
    try:
        return _model_from_dict(data, source)
    except ModelError as exc:
        raise ModelError(one_line(str(exc))) from None
    except RecursionError:
        raise ModelError(f"{source}: nested too deeply") from None


def _model_from_dict(data: Any, source: str) -> tuple[PolynomialSystem, Excitation | None]:
    if not isinstance(data, dict):
        raise ModelError(f"{source}: expected a table at the top level")
    if "version" not in data:
        raise ModelError(f"{source}: version: required key is missing (this reader knows version = {SCHEMA_VERSION})")
    version = data["version"]
    if isinstance(version, (bool, np.bool_)):
        raise ModelError(f"{source}: version: expected the integer {SCHEMA_VERSION}, got a boolean")
    if not isinstance(version, (int, np.integer)) or version != SCHEMA_VERSION:
        raise ModelError(f"{source}: version: unsupported model file version {brief(version)} "
                         f"(this reader knows {SCHEMA_VERSION})")
    data = {**data, "version": int(version)}
    try:
        spec = ModelFile.model_validate(data)
    except ValidationError as exc:
        raise ModelError(format_validation_error(exc, source, data)) from None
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
        excitation = excitation_from_spec(spec.excitation, source)
        try:
            excitation.check(system)
        except OfrfError as exc:
            raise ModelError(f"{source}: excitation: {exc}") from None
    return system, excitation


def _bound_out(v: float) -> Any:
    return v if math.isfinite(v) else ("inf" if v > 0 else "-inf")


def _window_in(w: WindowSpec | None) -> Any:
    """A term window ``(coordinate, kind, lo, hi)`` from its validated table (or ``None``)."""
    if w is None:
        return None
    return (w.coordinate, w.kind, w.lo, w.hi)


def load_model(path: str | Path) -> tuple[PolynomialSystem, Excitation | None]:
    """Read a model file.

    Parameters
    ----------
    path
        TOML model file (version-1 schema), at most :data:`MAX_FILE_BYTES` bytes of UTF-8.

    Returns
    -------
    system : PolynomialSystem
    excitation : Excitation or None
        The file's ``[excitation]`` table, if any.

    Raises
    ------
    ModelError
        Missing, unreadable or too large file, invalid TOML, schema or model errors (one line, with the
        file name and the key path).
    """
    try:
        p = Path(path)
    except TypeError:
        raise ModelError(f"expected a model file path, got {type(path).__name__}") from None
    name = short_text(p.name or str(p), 80)
    try:
        with p.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ModelError(f"{short_text(str(p), 200)}: no such file") from None
    except (OSError, ValueError) as exc:  # a folder, no permission, a NUL in the name
        raise ModelError(one_line(f"{short_text(str(p), 200)}: cannot read: {exc}")) from None
    if len(raw) > MAX_FILE_BYTES:
        raise ModelError(f"{name}: cannot read: larger than {MAX_FILE_BYTES // 2**20} MiB (not a model file?)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{name}: cannot read: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(one_line(f"{name}: invalid TOML: {exc}")) from None
    except RecursionError:
        raise ModelError(f"{name}: invalid TOML: nested too deeply") from None
    return model_from_dict(data, source=name)


def _expr_out(e: Expr) -> Any:
    if isinstance(e, Number):
        v = e.value
        return int(v) if v.is_integer() and abs(v) < 2**53 else v
    text = str(e)
    # printing puts spaces around + and -: drop them when the text would not be read back
    return text if len(text) <= MAX_LENGTH else text.replace(" ", "")


def _map_out(pairs: Any) -> dict[str, Any]:
    return {k: _expr_out(e) for k, e in pairs}


def model_to_dict(system: PolynomialSystem, excitation: Excitation | None = None) -> dict[str, Any]:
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
    out["parameters"] = _parameters_out(system)
    out["matrices"] = {
        m: [[_expr_out(e) for e in row] for row in getattr(system, m)] for m in ("mass", "damping", "stiffness")
    }
    if system.coordinates:
        out["coordinates"] = {c.name: _map_out(c.weights) for c in system.coordinates}
    out["inputs"] = [_input_out(u) for u in system.inputs]
    terms = [_term_out(t) for t in system.terms]
    if terms:
        out["terms"] = terms
    outputs = {o.name: _output_out(o) for o in system.outputs}
    if outputs:
        out["outputs"] = outputs
    if excitation is not None:
        out["excitation"] = excitation_to_dict(excitation)
    return out


def _parameters_out(system: PolynomialSystem) -> dict[str, Any]:
    """The ``parameters`` table: a bare value, or a table when a unit or a description is set."""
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
    return params


def _input_out(u: Input) -> dict[str, Any]:
    """One ``[[inputs]]`` table."""
    entry: dict[str, Any] = {"name": u.name, "kind": u.kind}
    if u.unit:
        entry["unit"] = u.unit
    for f in ("forcing", "forcing_rate", "forcing_acceleration"):
        if getattr(u, f):
            entry[f] = _map_out(getattr(u, f))
    return entry


def _term_out(t: Term) -> dict[str, Any]:
    """One ``[[terms]]`` table (open window ends as ``"-inf"``/``"inf"``)."""
    entry: dict[str, Any] = {"name": t.name, "coefficient": _expr_out(t.coefficient)}
    if t.displacement:
        entry["displacement"] = dict(t.displacement)
    if t.velocity:
        entry["velocity"] = dict(t.velocity)
    entry["acts_on"] = _map_out(t.acts_on)
    if t.window is not None:
        c, kind, lo, hi = t.window
        entry["window"] = {"coordinate": c, "kind": kind, "lo": _bound_out(lo), "hi": _bound_out(hi)}
    return entry


def _output_out(o: Output) -> dict[str, Any]:
    """One ``[outputs.NAME]`` table (only the weights that are set)."""
    entry: dict[str, Any] = {}
    if o.unit:
        entry["unit"] = o.unit
    if o.description:
        entry["description"] = o.description
    for f in _OUTPUT_WEIGHTS:
        if getattr(o, f):
            entry[f] = _map_out(getattr(o, f))
    return entry


def save_model(system: PolynomialSystem, path: str | Path, *, excitation: Excitation | None = None) -> Path:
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
