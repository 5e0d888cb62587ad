"""Polynomial damper (and spring) characteristics ``F(v, x) = Σ c_{rp} v^r x^p``.

A characteristic is written as an expression of ``v`` (relative velocity,
m/s) and ``x`` (relative displacement, m) through the whitelisted parser —
``"937.2*v + 3800*v**2 + 4000*v**3"`` — or given as coefficients. It
evaluates the force and its derivatives, finds its zeros and turning points
exactly (polynomial roots), and turns into model terms for the solvers and
the Volterra engine.

Examples
--------
>>> d = PolynomialDamper.parse("937.2*v + 1882*v**2 + 1641*v**3")
>>> round(float(d.force(0.1)), 6)
114.181
>>> d.text()
'937.2*v + 1882*v^2 + 1641*v^3'
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ModelError
from ..model.expr import parse_expression, short_text

__all__ = ["PolynomialDamper", "quarter_car_with"]


@dataclass(frozen=True)
class PolynomialDamper:
    """``F(v, x) = Σ c[(r, p)] v^r x^p`` (N; v in m/s, x in m).

    Parameters
    ----------
    coefficients
        ``(velocity power r, displacement power p)`` → coefficient.
    """

    coefficients: Mapping[tuple[int, int], float]

    def __post_init__(self) -> None:
        clean: dict[tuple[int, int], float] = {}
        for key, c in dict(self.coefficients).items():
            try:
                r, p = (int(k) for k in key)
                val = float(c)
            except (TypeError, ValueError):
                raise ModelError(f"damper coefficient {key!r}: expected (velocity power, displacement power) → "
                                 "number") from None
            if r < 0 or p < 0 or not np.isfinite(val):
                raise ModelError(f"damper coefficient {key!r}: powers must be ≥ 0 and the value finite")
            if val != 0.0:
                clean[(r, p)] = clean.get((r, p), 0.0) + val
        object.__setattr__(self, "coefficients", dict(sorted(clean.items(), key=lambda kv: (kv[0][1], kv[0][0]))))

    @classmethod
    def parse(cls, text: str) -> PolynomialDamper:
        """From an expression of ``v`` and ``x`` (numbers, ``+ - * / **``, parentheses).

        Parameters
        ----------
        text
            The law, e.g. ``"937.2*v + 3800*v**2"``: ``v`` in m/s, ``x`` in m, force in N.

        Raises
        ------
        ExpressionError
            For invalid expression text, or text beyond the parser's budgets: a degree above
            :data:`~ofrf.model.expr.MAX_DEGREE` (``"v**1e300"``), nesting deeper than
            :data:`~ofrf.model.expr.MAX_DEPTH` or an expansion costlier than
            :data:`~ofrf.model.expr.MAX_EXPANSION_COST` (``"(v + x + 1)**60"``), refused before expanding.
        ModelError
            For a symbol other than ``v`` and ``x``, or an expression that is not a polynomial (a
            negative or non-integer power, ``v`` or ``x`` in a denominator), or coefficients that are not
            finite.
        """
        from ..volterra.polynomial import expr_polynomial

        expr = parse_expression(text)  # checked: degree, depth and expansion cost are bounded
        unknown = expr.symbols() - {"v", "x"}
        if unknown:
            raise ModelError(f"damper law '{short_text(text)}': unknown symbol '{sorted(unknown)[0]}' (use v and x)")
        try:
            with np.errstate(all="ignore"):  # an overflowing coefficient is refused below, without a warning
                poly = expr_polynomial(expr, ("v", "x"), {}, 1)
            return cls({(m[0], m[1]): float(c[0]) for m, c in poly.items()})
        except ModelError as exc:
            raise ModelError(f"damper law '{short_text(text)}': {exc}") from None

    @classmethod
    def cubic(cls, c: float, a: float = 0.0, b: float = 0.0) -> PolynomialDamper:
        """The thesis's ``c v + a v² + b v³``.

        Parameters
        ----------
        c
            Linear damping, N·s/m.
        a
            Coefficient of ``v²``, N·s²/m².
        b
            Coefficient of ``v³``, N·s³/m³.
        """
        return cls({(1, 0): c, (2, 0): a, (3, 0): b})

    # ------------------------------------------------------------------
    def derivative(self, v: Any, x: Any = 0.0, *, dv: int = 0, dx: int = 0) -> np.ndarray:
        """``∂^{dv+dx} F / ∂v^{dv} ∂x^{dx}`` (arrays broadcast); ``dv = dx = 0`` is the force, N.

        Parameters
        ----------
        v
            Relative velocity, m/s (scalar or array).
        x
            Relative displacement, m (scalar or array; broadcasts with ``v``).
        dv, dx
            Orders of the derivative in ``v`` and in ``x`` (≥ 0).
        """
        v, x = np.asarray(v, dtype=float), np.asarray(x, dtype=float)
        out = np.zeros(np.broadcast(v, x).shape)
        for (r, p), c in self.coefficients.items():
            if r < dv or p < dx:
                continue
            k = c * np.prod(np.arange(r - dv + 1, r + 1)) * np.prod(np.arange(p - dx + 1, p + 1))
            out = out + k * v ** (r - dv) * x ** (p - dx)
        return out

    def force(self, v: Any, x: Any = 0.0) -> np.ndarray:
        """Force, N (arrays broadcast).

        Parameters
        ----------
        v
            Relative velocity, m/s (scalar or array).
        x
            Relative displacement, m (scalar or array; broadcasts with ``v``).
        """
        return self.derivative(v, x)

    def dforce_dv(self, v: Any, x: Any = 0.0) -> np.ndarray:
        """``∂F/∂v``, N·s/m.

        Parameters
        ----------
        v
            Relative velocity, m/s (scalar or array).
        x
            Relative displacement, m (scalar or array; broadcasts with ``v``).
        """
        return self.derivative(v, x, dv=1)

    def dforce_dx(self, v: Any, x: Any = 0.0) -> np.ndarray:
        """``∂F/∂x``, N/m.

        Parameters
        ----------
        v
            Relative velocity, m/s (scalar or array).
        x
            Relative displacement, m (scalar or array; broadcasts with ``v``).
        """
        return self.derivative(v, x, dx=1)

    def velocity_polynomial(self, x: float = 0.0) -> np.polynomial.Polynomial:
        """``F(·, x)`` as a numpy polynomial in ``v``.

        Parameters
        ----------
        x
            Relative displacement at which the law is taken, m.
        """
        deg = max((r for r, _ in self.coefficients), default=0)
        c = np.zeros(deg + 1)
        for (r, p), val in self.coefficients.items():
            c[r] += val * x**p
        return np.polynomial.Polynomial(c)

    @property
    def degree(self) -> int:
        """Largest total degree."""
        return max((r + p for r, p in self.coefficients), default=0)

    def linear_damping(self) -> float:
        """Coefficient of ``v`` (N·s/m)."""
        return float(self.coefficients.get((1, 0), 0.0))

    def nonlinear_terms(self) -> dict[tuple[int, int], float]:
        """Coefficients of total degree ≥ 2 (what goes into model terms)."""
        return {k: c for k, c in self.coefficients.items() if sum(k) >= 2}

    def linear_stiffness(self) -> float:
        """Coefficient of ``x`` (N/m)."""
        return float(self.coefficients.get((0, 1), 0.0))

    def text(self) -> str:
        """The law as text, e.g. ``937.2*v + 1882*v^2``."""
        parts = []
        for (r, p), c in self.coefficients.items():
            mono = "*".join(s for s in ((f"v^{r}" if r > 1 else "v") if r else "",
                                        (f"x^{p}" if p > 1 else "x") if p else "") if s)
            num = f"{abs(c):.10g}"
            term = num if not mono else f"{num}*{mono}"
            parts.append(("- " if c < 0 else "+ ") + term)
        s = " ".join(parts) or "0"
        return s[2:] if s.startswith("+ ") else "-" + s[2:]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``{"law": text, "coefficients": [[r, p, c], …]}``."""
        return {"law": self.text(), "coefficients": [[r, p, c] for (r, p), c in self.coefficients.items()]}


def quarter_car_with(damper: Any, **options: Any) -> Any:
    """M2 (:func:`~ofrf.model.builders.quarter_car_1dof`) with this damper law.

    A non-polynomial characteristic (:mod:`ofrf.components.characteristics`) enters exactly, as windowed
    terms; its slope at ``v = 0`` becomes the linear damping ``c`` and the rest the terms.

    ``v`` is the relative velocity and ``x`` the relative displacement; the ``v``, ``v²``, ``v³``
    coefficients become ``c``, ``a``, ``b`` and every other term an extra damper term ``e_<r>_<p>``
    (``r`` velocity and ``p`` displacement power). A linear ``x`` term adds to the spring ``k``.

    Parameters
    ----------
    damper
        A :class:`PolynomialDamper`, or a characteristic of :mod:`ofrf.components.characteristics`
        (``force``/``dforce``/``terms``).
    **options
        Further keyword arguments of :func:`~ofrf.model.builders.quarter_car_1dof` (``mass`` in kg,
        ``stiffness`` in N/m, …).

    Returns
    -------
    PolynomialSystem
        The quarter-car model with this damper.

    Raises
    ------
    ModelError
        For a polynomial law with a constant force ``F(0, 0) ≠ 0``.
    """
    from ..model.builders import quarter_car_1dof

    if not isinstance(damper, PolynomialDamper):
        import dataclasses

        c0 = float(damper.dforce(0.0))
        base = quarter_car_1dof(damping=c0, **options)
        terms = tuple(damper.terms("x", name="damper", subtract_linear=c0))
        return dataclasses.replace(base, terms=terms, parameters=tuple(p for p in base.parameters
                                                                       if p.name not in ("a", "b")),
                                   description=f"M2 with a {type(damper).__name__} damper")
    coefs = dict(damper.coefficients)
    if (0, 0) in coefs:
        raise ModelError("quarter_car_with: the damper law has a constant force F(0, 0) ≠ 0")
    extra = {f"e_{r}_{p}": (r, p, c) for (r, p), c in coefs.items() if (r, p) not in ((1, 0), (2, 0), (3, 0), (0, 1))}
    kwargs = dict(options)
    kwargs.setdefault("stiffness", 16812.0)
    kwargs["stiffness"] += coefs.get((0, 1), 0.0)
    return quarter_car_1dof(damping=coefs.get((1, 0), 0.0), a=coefs.get((2, 0), 0.0), b=coefs.get((3, 0), 0.0),
                            extra_terms=extra or None, **kwargs)
