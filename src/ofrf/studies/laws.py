"""Damper laws of study files and the realisability constraints built on them.

A law is an expression of ``v`` (m/s), ``x`` (m) and the model's parameters
giving the force in N, e.g. ``"c*v + a*v**2 + b*v**3"``; it is parsed by the
whitelisted expression parser (never evaluated as code).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from ..components import PolynomialDamper, dissipative, force_limit, monotone, power_limit
from ..errors import ModelError, OfrfError
from ..model.expr import parse_expression
from ..volterra.polynomial import expr_polynomial
from .fields import SpecModel


__all__ = ["ConstraintSpec", "constraint_functions", "damper_law"]


class ConstraintSpec(SpecModel):
    """A realisability constraint of a design: ``kind`` of ``law`` over the velocity ``range`` (m/s)."""

    kind: Literal["dissipative", "monotone", "force_limit", "power_limit"]
    law: str
    range: list[float] = [-0.5, 0.5]
    limit: float | None = None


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
