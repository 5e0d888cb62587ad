"""Polynomial multi-degree-of-freedom systems.

A :class:`PolynomialSystem` is

.. math::

    M \\ddot q + C \\dot q + K q + \\sum_t \\ell_t \\, c_t \\prod_j z_j^{p_{tj}} \\dot z_j^{r_{tj}}
    = \\sum_i (b^{(0)}_i u_i + b^{(1)}_i \\dot u_i + b^{(2)}_i \\ddot u_i)

with ``n`` generalised coordinates ``q`` (the *dofs*), coordinates
``z = W q`` (every dof is a coordinate; further coordinates such as the
relative displacement ``q_1 - q_0`` may be named), nonlinear terms with a
coefficient ``c_t`` (an expression of named parameters), integer powers of
coordinate displacements and velocities, and a generalised-force direction
``ℓ_t`` (for a force acting along coordinate ``z`` this is the row of ``W``
that defines ``z``: virtual work). Inputs enter through their value, rate and
acceleration, so base and road excitation (``-m ẍ_b``, ``k_t x_r + c_t ẋ_r``)
are expressed exactly.

Named :class:`Output` s are linear combinations of ``q, q̇, q̈``, the inputs
and their derivatives, plus weighted nonlinear terms (transmitted force,
absolute acceleration, relative displacement, ...).

Every numeric entry may be an expression of the named parameters. Systems are
frozen: :meth:`PolynomialSystem.with_values` returns a new one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..errors import ExpressionError, ModelError
from .expr import MAX_DEGREE, Expr, ExprLike, Number, as_expr, check_expression, short_text
from .numeric import NumericSystem, check_mass_matrix

__all__ = [
    "Parameter",
    "Input",
    "Coordinate",
    "Term",
    "Output",
    "PolynomialSystem",
]

InputKind = Literal["force", "displacement"]
_INPUT_KINDS = ("force", "displacement")


def _check_name(name: Any, what: str) -> str:
    from .expr import _NAME_RE

    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):
        raise ModelError(f"{what}: invalid name {name!r} (letters, digits and _; not starting with a digit)")
    return name


def _expr_map(mapping: Mapping[str, ExprLike] | None, what: str) -> tuple[tuple[str, Expr], ...]:
    """Freeze a name → expression mapping (declaration order kept)."""
    if mapping is None:
        return ()
    if isinstance(mapping, tuple):
        mapping = dict(mapping)
    if not isinstance(mapping, Mapping):
        raise ModelError(f"{what}: expected a table of name = value, got {type(mapping).__name__}")
    out = []
    for key, value in mapping.items():
        try:
            out.append((str(key), as_expr(value)))
        except ExpressionError as exc:
            raise ModelError(f"{what}.{key}: {exc}") from None
    return tuple(out)


def _power_map(mapping: Mapping[str, int] | None, what: str) -> tuple[tuple[str, int], ...]:
    if mapping is None:
        return ()
    if isinstance(mapping, tuple):
        mapping = dict(mapping)
    if not isinstance(mapping, Mapping):
        raise ModelError(f"{what}: expected a table of coordinate = power, got {type(mapping).__name__}")
    out = []
    for key, p in mapping.items():
        if (isinstance(p, bool) or not isinstance(p, (int, np.integer, float, np.floating))
                or (isinstance(p, (float, np.floating)) and not (np.isfinite(p) and float(p).is_integer()))
                or p < 0):
            raise ModelError(f"{what}.{key}: power must be a non-negative integer, got {_short(p)}")
        if p > MAX_DEGREE:
            raise ModelError(f"{what}.{key}: power {_short(p)} is more than the maximum degree {MAX_DEGREE}")
        if int(p) > 0:
            out.append((str(key), int(p)))
    return tuple(out)


def _short(value: Any) -> str:
    """``repr(value)`` cut to one short line (a power of 10**400 has 401 digits)."""
    return short_text(repr(value))


@dataclass(frozen=True)
class Parameter:
    """A named model parameter.

    Parameters
    ----------
    name
        Identifier used in expressions.
    value
        Current value (SI units).
    unit
        Unit, for display only (e.g. ``"N*s/m"``).
    description
        Free text.
    """

    name: str
    value: float
    unit: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        _check_name(self.name, "parameter")
        if isinstance(self.value, bool):
            raise ModelError(f"parameter {self.name}: value must be a number, got {self.value!r}")
        if isinstance(self.value, str):  # (float() would read "1_0" as 10)
            raise ModelError(f"parameter {self.name}: value must be a number, got a string")
        try:
            v = float(self.value)
        except (TypeError, ValueError):
            raise ModelError(f"parameter {self.name}: value must be a number, got {str(self.value)[:40]!r}") from None
        except OverflowError:
            raise ModelError(f"parameter {self.name}: value must be finite (it overflows)") from None
        if not np.isfinite(v):
            raise ModelError(f"parameter {self.name}: value must be finite, got {v!r}")
        object.__setattr__(self, "value", v)


@dataclass(frozen=True)
class Input:
    """An input signal ``u`` and how it forces the dofs.

    Parameters
    ----------
    name
        Identifier.
    kind
        ``"force"`` (u is a force or a non-dimensional forcing) or
        ``"displacement"`` (u is a prescribed displacement: base or road, m).
    forcing, forcing_rate, forcing_acceleration
        dof name → generalised force per unit ``u``, ``u̇`` and ``ü``
        (columns of the input matrices B0, B1, B2).
    unit
        Unit of ``u``, for display.
    """

    name: str
    kind: InputKind = "force"
    forcing: Any = None
    forcing_rate: Any = None
    forcing_acceleration: Any = None
    unit: str = ""

    def __post_init__(self) -> None:
        _check_name(self.name, "input")
        if self.kind not in _INPUT_KINDS:
            raise ModelError(f"input {self.name}: kind must be one of {', '.join(_INPUT_KINDS)}, got {self.kind!r}")
        for f in ("forcing", "forcing_rate", "forcing_acceleration"):
            object.__setattr__(self, f, _expr_map(getattr(self, f), f"input {self.name}.{f}"))


@dataclass(frozen=True)
class Coordinate:
    """A named linear combination of dofs, ``z = Σ w_i q_i``.

    Parameters
    ----------
    name
        Identifier (must differ from the dof names).
    weights
        dof name → weight (number or expression).
    """

    name: str
    weights: Any

    def __post_init__(self) -> None:
        _check_name(self.name, "coordinate")
        object.__setattr__(self, "weights", _expr_map(self.weights, f"coordinate {self.name}"))
        if not self.weights:
            raise ModelError(f"coordinate {self.name}: needs at least one dof weight")


@dataclass(frozen=True)
class Term:
    """A nonlinear term ``c · Π z_j^{p_j} ż_j^{r_j}`` and where it acts.

    Parameters
    ----------
    coefficient
        Number or expression of parameters (``"a"``, ``"3*a*b"``), within the budgets of
        :func:`~ofrf.model.expr.check_expression`.
    displacement
        coordinate name → power of its displacement.
    velocity
        coordinate name → power of its velocity. The powers of a term sum to at most
        :data:`~ofrf.model.expr.MAX_DEGREE`.
    acts_on
        Where the term enters the equations of motion: a dof or coordinate
        name (the force acts along that coordinate), or a table dof name →
        weight. Default: the only dof of a 1-dof system, else the only
        coordinate the term involves.
    name
        Label; several terms may share one (a damper with a v² and a v³
        term), outputs refer to terms by it.
    window
        ``(coordinate, "displacement" | "velocity", lo, hi)``: the term acts
        only where ``lo ≤ z < hi`` for that coordinate's displacement or
        velocity ``z`` (bounds may be ``±inf``). Sums of windowed terms make
        piecewise-polynomial characteristics (knee dampers, lookup tables,
        bump stops); windowed terms may have any degree. The Volterra engine
        does not take them (the series needs analytic terms).
    """

    coefficient: Any
    displacement: Any = None
    velocity: Any = None
    acts_on: Any = None
    name: str = "term"
    window: Any = None

    def __post_init__(self) -> None:
        _check_name(self.name, "term")
        try:
            # parsed text is already checked; an Expr built by arithmetic is checked here (degree, depth,
            # expansion cost: the Volterra engine expands coefficients as polynomials of parameters)
            object.__setattr__(self, "coefficient", check_expression(as_expr(self.coefficient)))
        except ExpressionError as exc:
            raise ModelError(f"term {self.name}: coefficient: {exc}") from None
        object.__setattr__(self, "displacement", _power_map(self.displacement, f"term {self.name}.displacement"))
        object.__setattr__(self, "velocity", _power_map(self.velocity, f"term {self.name}.velocity"))
        if self.degree > MAX_DEGREE:
            raise ModelError(f"term {self.name}: total degree {self.degree} is more than the maximum degree "
                             f"{MAX_DEGREE}")
        if self.window is not None:
            try:
                coord, kind, lo, hi = self.window
                lo, hi = float(lo), float(hi)
            except (TypeError, ValueError):
                raise ModelError(f"term {self.name}.window: expected (coordinate, kind, lo, hi), got "
                                 f"{self.window!r}") from None
            if kind not in ("displacement", "velocity"):
                raise ModelError(f"term {self.name}.window: kind must be displacement or velocity, got {kind!r}")
            if not lo < hi or np.isnan(lo) or np.isnan(hi):
                raise ModelError(f"term {self.name}.window: expected lo < hi, got [{lo:g}, {hi:g})")
            object.__setattr__(self, "window", (str(coord), kind, lo, hi))
        if self.acts_on is not None and not isinstance(self.acts_on, str):
            object.__setattr__(self, "acts_on", _expr_map(self.acts_on, f"term {self.name}.acts_on"))

    @property
    def degree(self) -> int:
        """Total polynomial degree in displacements and velocities."""
        return sum(p for _, p in self.displacement) + sum(p for _, p in self.velocity)

    def monomial_str(self) -> str:
        """The state monomial as text, e.g. ``"x'^2*x"`` (``'`` marks a velocity)."""
        parts = [f"{c}'" + (f"^{p}" if p > 1 else "") for c, p in self.velocity]
        parts += [c + (f"^{p}" if p > 1 else "") for c, p in self.displacement]
        return "*".join(parts)


@dataclass(frozen=True)
class Output:
    """A named output signal.

    ``y = Σ d_i q_i + v_i q̇_i + a_i q̈_i + Σ (e_k u_k + f_k u̇_k + g_k ü_k) + Σ w_t term_t``.

    Parameters
    ----------
    name
        Identifier.
    displacement, velocity, acceleration
        dof name → weight.
    input, input_rate, input_acceleration
        input name → weight.
    terms
        term name → weight; the key ``"*"`` means every term.
    unit
        Unit, for display.
    description
        Free text.
    """

    name: str
    displacement: Any = None
    velocity: Any = None
    acceleration: Any = None
    input: Any = None
    input_rate: Any = None
    input_acceleration: Any = None
    terms: Any = None
    unit: str = ""
    description: str = ""

    _FIELDS = ("displacement", "velocity", "acceleration", "input", "input_rate", "input_acceleration", "terms")

    def __post_init__(self) -> None:
        _check_name(self.name, "output")
        for f in self._FIELDS:
            object.__setattr__(self, f, _expr_map(getattr(self, f), f"output {self.name}.{f}"))


def _matrix(value: Any, n: int, what: str) -> tuple[tuple[Expr, ...], ...]:
    if n == 1 and not isinstance(value, (list, tuple, np.ndarray)):
        value = [[value]]
    try:
        rows = [list(r) for r in value]
    except TypeError:
        raise ModelError(f"{what}: expected an {n}x{n} matrix") from None
    if len(rows) != n or any(len(r) != n for r in rows):
        shape = f"{len(rows)}x{len(rows[0]) if rows else 0}"
        raise ModelError(f"{what}: expected an {n}x{n} matrix (one row per dof), got {shape}")
    out = []
    for i, r in enumerate(rows):
        row = []
        for j, v in enumerate(r):
            try:
                row.append(as_expr(v))
            except ExpressionError as exc:
                raise ModelError(f"{what}[{i}][{j}]: {exc}") from None
        out.append(tuple(row))
    return tuple(out)


@dataclass(frozen=True)
class PolynomialSystem:
    """A frozen polynomial system ``M q̈ + C q̇ + K q + Σ terms = B u``.

    Parameters
    ----------
    dofs
        Names of the generalised coordinates, length ``n``.
    mass, damping, stiffness
        ``n × n`` matrices of numbers or expressions (a scalar is accepted
        when ``n = 1``).
    inputs
        The input signals (at least one).
    terms
        Nonlinear terms (total degree ≥ 2).
    outputs
        Named outputs.
    parameters
        Named parameters with their current values.
    coordinates
        Extra named coordinates (linear combinations of dofs).
    name, description
        Labels.

    Raises
    ------
    ModelError
        On any inconsistency; the message names the offending entry.

    Examples
    --------
    A Duffing oscillator ``y'' + 0.1 y' + y + k3 y^3 = u``:

    >>> sys = PolynomialSystem(
    ...     dofs=("y",), mass=1, damping=0.1, stiffness=1,
    ...     inputs=(Input("u", forcing={"y": 1}),),
    ...     terms=(Term("k3", displacement={"y": 3}),),
    ...     outputs=(Output("y", displacement={"y": 1}),),
    ...     parameters=(Parameter("k3", 0.5),),
    ... )
    >>> sys.with_values(k3=2.0).parameter_values
    {'k3': 2.0}
    """

    dofs: Any
    mass: Any
    damping: Any
    stiffness: Any
    inputs: Any
    terms: Any = ()
    outputs: Any = ()
    parameters: Any = ()
    coordinates: Any = ()
    name: str = ""
    description: str = ""
    _param_index: dict = field(default=None, init=False, repr=False, compare=False)  # type: ignore[assignment]

    # ------------------------------------------------------------------
    def __post_init__(self) -> None:
        dofs = tuple(self.dofs) if not isinstance(self.dofs, str) else (self.dofs,)
        if not dofs:
            raise ModelError("dofs: at least one degree of freedom is needed")
        for d in dofs:
            _check_name(d, "dof")
        _unique(dofs, "dofs")
        n = len(dofs)
        set_ = object.__setattr__
        set_(self, "dofs", dofs)
        set_(self, "mass", _matrix(self.mass, n, "mass"))
        set_(self, "damping", _matrix(self.damping, n, "damping"))
        set_(self, "stiffness", _matrix(self.stiffness, n, "stiffness"))

        params = tuple(self.parameters)
        for p in params:
            if not isinstance(p, Parameter):
                raise ModelError(f"parameters: expected Parameter objects, got {type(p).__name__}")
        _unique([p.name for p in params], "parameters")
        set_(self, "parameters", params)
        set_(self, "_param_index", {p.name: i for i, p in enumerate(params)})

        coords = tuple(self.coordinates)
        _unique([c.name for c in coords], "coordinates")
        for c in coords:
            if c.name in dofs:
                raise ModelError(f"coordinate {c.name}: name is already a dof")
            for d, _ in c.weights:
                if d not in dofs:
                    raise ModelError(f"coordinate {c.name}: unknown dof '{d}' (dofs: {', '.join(dofs)})")
        set_(self, "coordinates", coords)
        coord_names = dofs + tuple(c.name for c in coords)

        inputs = tuple(self.inputs)
        if not inputs:
            raise ModelError("inputs: at least one input is needed")
        _unique([u.name for u in inputs], "inputs")
        for u in inputs:
            for f in ("forcing", "forcing_rate", "forcing_acceleration"):
                for d, _ in getattr(u, f):
                    if d not in dofs:
                        raise ModelError(f"input {u.name}.{f}: unknown dof '{d}' (dofs: {', '.join(dofs)})")
            if not (u.forcing or u.forcing_rate or u.forcing_acceleration):
                raise ModelError(f"input {u.name}: forces no dof (give forcing, forcing_rate or forcing_acceleration)")
        set_(self, "inputs", inputs)

        terms = []
        for i, t in enumerate(self.terms):
            if not isinstance(t, Term):
                raise ModelError(f"terms[{i}]: expected a Term, got {type(t).__name__}")
            terms.append(self._resolve_term(i, t, coord_names))
        set_(self, "terms", tuple(terms))
        term_names = {t.name for t in terms}

        outputs = tuple(self.outputs)
        _unique([o.name for o in outputs], "outputs")
        input_names = {u.name for u in inputs}
        for o in outputs:
            for f, allowed, what in (
                ("displacement", dofs, "dof"),
                ("velocity", dofs, "dof"),
                ("acceleration", dofs, "dof"),
                ("input", input_names, "input"),
                ("input_rate", input_names, "input"),
                ("input_acceleration", input_names, "input"),
                ("terms", term_names | {"*"}, "term"),
            ):
                for key, _ in getattr(o, f):
                    if key not in allowed:
                        known = ", ".join(sorted(allowed)) or "none"
                        raise ModelError(f"output {o.name}.{f}: unknown {what} '{key}' (known: {known})")
        set_(self, "outputs", outputs)

        self._check_symbols()
        self._check_mass()

    def _resolve_term(self, i: int, t: Term, coord_names: tuple[str, ...]) -> Term:
        where = f"terms[{i}] ({t.name})"
        for c, _ in t.displacement + t.velocity:
            if c not in coord_names:
                raise ModelError(f"{where}: unknown coordinate '{c}' (coordinates: {', '.join(coord_names)})")
        if t.window is not None and t.window[0] not in coord_names:
            raise ModelError(f"{where}: window: unknown coordinate '{t.window[0]}' "
                             f"(coordinates: {', '.join(coord_names)})")
        if t.degree < 2 and t.window is None:
            raise ModelError(
                f"{where}: total degree {t.degree} is not nonlinear; "
                "put linear parts in the damping or stiffness matrix"
            )
        acts = t.acts_on
        if acts is None:
            used = {c for c, _ in t.displacement + t.velocity}
            if len(self.dofs) == 1:
                acts = self.dofs[0]
            elif len(used) == 1:
                acts = next(iter(used))
            else:
                raise ModelError(f"{where}: acts_on is required when a term involves several coordinates")
        if isinstance(acts, str):
            if acts in self.dofs:
                acts = ((acts, Number(1.0)),)
            else:
                match = [c for c in self.coordinates if c.name == acts]
                if not match:
                    raise ModelError(f"{where}: acts_on '{acts}' is neither a dof nor a coordinate")
                acts = match[0].weights
        for d, _ in acts:
            if d not in self.dofs:
                raise ModelError(f"{where}: acts_on: unknown dof '{d}' (dofs: {', '.join(self.dofs)})")
        return dataclasses.replace(t, acts_on=acts)

    def _expressions(self) -> Iterable[tuple[str, Expr]]:
        for mname in ("mass", "damping", "stiffness"):
            for i, row in enumerate(getattr(self, mname)):
                for j, e in enumerate(row):
                    yield f"{mname}[{i}][{j}]", e
        for c in self.coordinates:
            for d, e in c.weights:
                yield f"coordinate {c.name}.{d}", e
        for u in self.inputs:
            for f in ("forcing", "forcing_rate", "forcing_acceleration"):
                for d, e in getattr(u, f):
                    yield f"input {u.name}.{f}.{d}", e
        for i, t in enumerate(self.terms):
            yield f"terms[{i}] ({t.name}).coefficient", t.coefficient
            for d, e in t.acts_on:
                yield f"terms[{i}] ({t.name}).acts_on.{d}", e
        for o in self.outputs:
            for f in Output._FIELDS:
                for k, e in getattr(o, f):
                    yield f"output {o.name}.{f}.{k}", e

    def _check_symbols(self) -> None:
        known = set(self._param_index)
        for where, e in self._expressions():
            missing = e.symbols() - known
            if missing:
                kn = ", ".join(sorted(known)) or "none"
                shown = str(e) if len(str(e)) <= 60 else str(e)[:57] + "..."
                raise ModelError(f"{where}: unknown parameter '{sorted(missing)[0]}' in '{shown}' (parameters: {kn})")

    def _check_mass(self) -> None:
        values = self.parameter_values
        try:
            m = np.array([[e.evaluate(values) for e in row] for row in self.mass], dtype=float)
        except ExpressionError as exc:
            raise ModelError(f"mass: {exc}") from None
        check_mass_matrix(m[None], self.dofs)

    # ------------------------------------------------------------------
    @property
    def n_dofs(self) -> int:
        """Number of degrees of freedom ``n``."""
        return len(self.dofs)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """All coordinates: the dofs, then the named coordinates."""
        return self.dofs + tuple(c.name for c in self.coordinates)

    @property
    def parameter_values(self) -> dict[str, float]:
        """Parameter name → current value."""
        return {p.name: p.value for p in self.parameters}

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of all parameters, in declaration order."""
        return tuple(p.name for p in self.parameters)

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the outputs, in declaration order."""
        return tuple(o.name for o in self.outputs)

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the inputs, in declaration order."""
        return tuple(u.name for u in self.inputs)

    @property
    def max_degree(self) -> int:
        """Largest total degree of the nonlinear terms (1 for a linear system)."""
        return max((t.degree for t in self.terms), default=1)

    def _parameters_in(self, exprs: Iterable[Expr]) -> tuple[str, ...]:
        """The parameters that appear in ``exprs``, in declaration order."""
        used: set[str] = set()
        for e in exprs:
            used |= e.symbols()
        return tuple(p for p in self.parameter_names if p in used)

    @property
    def nonlinear_parameters(self) -> tuple[str, ...]:
        """Parameters that appear in nonlinear term coefficients."""
        return self._parameters_in(t.coefficient for t in self.terms)

    @property
    def output_parameters(self) -> tuple[str, ...]:
        """Parameters that appear in output weights."""
        return self._parameters_in(e for o in self.outputs for f in Output._FIELDS for _, e in getattr(o, f))

    def parameter(self, name: str) -> Parameter:
        """The parameter called ``name``.

        Parameters
        ----------
        name
            Parameter name.

        Raises
        ------
        ModelError
            For an unknown name.
        """
        self.check_parameter_names([name])
        return self.parameters[self._param_index[name]]

    def output(self, name: str | None = None) -> Output:
        """The output called ``name`` (default: the first output).

        Parameters
        ----------
        name
            Output name; ``None`` for the first output.

        Raises
        ------
        ModelError
            For an unknown name, or ``None`` when the model has no outputs.
        """
        if name is None:
            if not self.outputs:
                raise ModelError("the model has no outputs")
            return self.outputs[0]
        for o in self.outputs:
            if o.name == name:
                return o
        known = ", ".join(self.output_names) or "none"
        raise ModelError(f"unknown output '{name}' (outputs: {known})")

    def input(self, name: str | None = None) -> Input:
        """The input called ``name`` (default: the only input).

        Parameters
        ----------
        name
            Input name; ``None`` for the model's only input.

        Raises
        ------
        ModelError
            For an unknown name, or ``None`` when the model has more than one input.
        """
        if name is None:
            if len(self.inputs) != 1:
                raise ModelError(f"the model has {len(self.inputs)} inputs; name one ({', '.join(self.input_names)})")
            return self.inputs[0]
        for u in self.inputs:
            if u.name == name:
                return u
        raise ModelError(f"unknown input '{name}' (inputs: {', '.join(self.input_names)})")

    def check_parameter_names(self, names: Iterable[str]) -> None:
        """Raise :class:`ModelError` if a name is not a parameter of the model.

        Parameters
        ----------
        names
            Parameter names to check.
        """
        for name in names:
            if name not in self._param_index:
                known = ", ".join(self.parameter_names) or "none"
                raise ModelError(f"unknown parameter '{name}' (parameters: {known})")

    def with_values(self, **values: float) -> PolynomialSystem:
        """A copy with new parameter values.

        Parameters
        ----------
        **values
            Parameter name → new value (in the parameter's unit).

        Raises
        ------
        ModelError
            For an unknown parameter name or a non-numeric value.
        """
        self.check_parameter_names(values)
        params = list(self.parameters)
        for name, v in values.items():
            i = self._param_index[name]
            params[i] = dataclasses.replace(params[i], value=v)
        return dataclasses.replace(self, parameters=tuple(params))

    def linear(self) -> PolynomialSystem:
        """The linear part: the same system without nonlinear terms."""
        outputs = tuple(dataclasses.replace(o, terms=()) for o in self.outputs)
        return dataclasses.replace(self, terms=(), outputs=outputs)

    def numeric(self, values: Mapping[str, Any] | None = None) -> NumericSystem:
        """Evaluate every entry for a batch of parameter points.

        Parameters
        ----------
        values
            Parameter name → scalar or 1-D array; arrays must share one length
            ``B``. Parameters not given keep their current values.

        Returns
        -------
        NumericSystem
        """
        return NumericSystem.build(self, values)

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies of the linear part (rad/s), ascending, shape ``(n,)``."""
        return self.numeric().natural_frequencies()[0]


def _unique(names: Sequence[str], what: str) -> None:
    seen = set()
    for nm in names:
        if nm in seen:
            raise ModelError(f"{what}: duplicate name '{nm}'")
        seen.add(nm)
