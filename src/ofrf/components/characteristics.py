"""Non-polynomial damper and spring characteristics of one variable.

* :class:`AsymmetricDamper` — separate polynomial laws in rebound (``v > 0``) and compression (``v < 0``);
* :class:`PiecewiseLinearDamper` — the classic digressive damper: slopes between knee velocities;
* :class:`TableDamper` — a lookup table from measured points, monotone cubic (PCHIP) interpolation, and an
  explicit extrapolation rule;
* :class:`ProgressiveSpring` — linear + cubic stiffness with bump stops beyond a free gap.

Each evaluates ``force(z)`` and ``dforce(z)`` (``z`` = velocity for dampers, displacement for springs),
takes the realisability checks of :mod:`ofrf.components.realisability` through :func:`check_curve`,
becomes exact piecewise-polynomial model terms (:meth:`terms`: windowed monomials, which the harmonic
balance and the time domain evaluate as they are), and converts to one polynomial (:meth:`to_polynomial`)
with the fit's error stated, for the Volterra engine.

Examples
--------
>>> d = PiecewiseLinearDamper(knees=(-0.1, 0.1), slopes=(800.0, 3000.0, 1000.0))
>>> [float(d.force(v)) for v in (-0.2, 0.05, 0.2)]
[-380.0, 150.0, 400.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..errors import OfrfError
from .damper import PolynomialDamper

__all__ = ["AsymmetricDamper", "PiecewiseLinearDamper", "TableDamper", "ProgressiveSpring", "check_curve",
           "piecewise_terms"]


def piecewise_terms(pieces: Sequence[tuple[float, float, np.polynomial.Polynomial]], coordinate: str, kind: str,
                    name: str) -> list[Any]:
    """Model terms (windowed monomials) of a piecewise polynomial ``F(z)``: one term per monomial and piece.

    Parameters
    ----------
    pieces
        ``(lo, hi, polynomial in z)`` with the polynomial in global powers of ``z``; the piece acts on
        ``lo ≤ z < hi``.
    coordinate, kind
        The coordinate and whether ``z`` is its ``"velocity"`` or ``"displacement"``.
    name
        Term name (outputs refer to the characteristic by it).
    """
    from ..model.system import Term

    terms = []
    for lo, hi, poly in pieces:
        for k, c in enumerate(poly.coef):
            if c == 0.0:
                continue
            powers = {coordinate: k} if k else None
            terms.append(Term(float(c), velocity=powers if kind == "velocity" else None,
                              displacement=powers if kind == "displacement" else None, acts_on=coordinate,
                              name=name, window=(coordinate, kind, lo, hi)))
    return terms


def _shifted(local: Sequence[float], origin: float) -> np.polynomial.Polynomial:
    """``Σ c_k (z - origin)^k`` in global powers of ``z``."""
    P = np.polynomial.Polynomial([0.0])
    shift = np.polynomial.Polynomial([-origin, 1.0])
    for k, c in enumerate(local):
        P = P + c * shift**k
    return P


class _Curve:
    """Shared behaviour: polynomial conversion with a fit report, pieces for the solvers."""

    kind = "velocity"

    def pieces(self) -> list[tuple[float, float, np.polynomial.Polynomial]]:  # pragma: no cover - overridden
        """The characteristic as ``(lo, hi, polynomial)`` pieces covering the real line."""
        raise NotImplementedError

    def terms(self, coordinate: str, *, name: str = "damper", subtract_linear: float = 0.0) -> list[Any]:
        """Windowed model terms for ``F(z) - subtract_linear · z`` (the linear part can go in C or K)."""
        pieces = [(lo, hi, P - np.polynomial.Polynomial([0.0, subtract_linear])) for lo, hi, P in self.pieces()]
        return piecewise_terms(pieces, coordinate, self.kind, name)

    def force(self, z: Any) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    def dforce(self, z: Any) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    def to_polynomial(self, order: int, window: Sequence[float], *, points: int = 201,
                      intercept: bool = False) -> Any:
        """Least-squares polynomial of ``order`` over ``window`` (a :class:`~ofrf.components.fitting.FitReport`:
        ``.damper`` is the law, ``.rms``/``.max_abs`` its error in N)."""
        from .fitting import fit_damper

        lo, hi = (float(w) for w in window)
        z = np.linspace(lo, hi, int(points))
        return fit_damper(z, self.force(z), order=order, window=(lo, hi), intercept=intercept)


@dataclass(frozen=True)
class AsymmetricDamper(_Curve):
    """``F = rebound(v)`` for ``v ≥ 0``, ``compression(v)`` for ``v < 0`` (polynomial laws in ``v``)."""

    rebound: PolynomialDamper
    compression: PolynomialDamper

    def force(self, v: Any) -> np.ndarray:
        """Force, N (same shape as ``v``).

        Parameters
        ----------
        v
            Velocity, m/s: a scalar or an array of any shape.
        """
        v = np.asarray(v, dtype=float)
        return np.where(v >= 0, self.rebound.force(v), self.compression.force(v))

    def dforce(self, v: Any) -> np.ndarray:
        """``dF/dv``, N·s/m (one-sided at 0: the rebound slope).

        Parameters
        ----------
        v
            Velocity, m/s: a scalar or an array of any shape.
        """
        v = np.asarray(v, dtype=float)
        return np.where(v >= 0, self.rebound.dforce_dv(v), self.compression.dforce_dv(v))

    def pieces(self) -> list[tuple[float, float, np.polynomial.Polynomial]]:
        """Compression on ``(-inf, 0)``, rebound on ``[0, inf)``."""
        return [(-np.inf, 0.0, self.compression.velocity_polynomial()),
                (0.0, np.inf, self.rebound.velocity_polynomial())]


@dataclass(frozen=True)
class PiecewiseLinearDamper(_Curve):
    """Continuous piecewise-linear ``F(v)`` through ``F(0) = 0``.

    Parameters
    ----------
    knees
        Knee velocities, m/s, ascending, with ``knees[i] < 0 < knees[i+1]`` for one pair around 0 allowed.
    slopes
        ``len(knees) + 1`` slopes, N·s/m, from the most negative interval to the most positive.
    """

    knees: Sequence[float]
    slopes: Sequence[float]
    _x: np.ndarray = field(default=None, init=False, repr=False, compare=False)  # type: ignore[assignment]
    _f: np.ndarray = field(default=None, init=False, repr=False, compare=False)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        k = np.asarray(self.knees, dtype=float).reshape(-1)
        s = np.asarray(self.slopes, dtype=float).reshape(-1)
        if s.size != k.size + 1:
            raise OfrfError(f"piecewise-linear damper: {k.size} knees need {k.size + 1} slopes, got {s.size}")
        if k.size and (np.any(np.diff(k) <= 0) or not np.all(np.isfinite(k))):
            raise OfrfError("piecewise-linear damper: knees must be finite and strictly ascending")
        # breakpoints including 0, forces by integrating the slopes from F(0) = 0
        x = np.unique(np.r_[k, 0.0])
        f = np.zeros_like(x)
        i0 = int(np.flatnonzero(x == 0.0)[0])
        for i in range(i0 + 1, x.size):
            f[i] = f[i - 1] + self._slope(s, k, 0.5 * (x[i - 1] + x[i])) * (x[i] - x[i - 1])
        for i in range(i0 - 1, -1, -1):
            f[i] = f[i + 1] - self._slope(s, k, 0.5 * (x[i] + x[i + 1])) * (x[i + 1] - x[i])
        object.__setattr__(self, "knees", tuple(k.tolist()))
        object.__setattr__(self, "slopes", tuple(s.tolist()))
        object.__setattr__(self, "_x", x)
        object.__setattr__(self, "_f", f)

    @staticmethod
    def _slope(s: np.ndarray, k: np.ndarray, v: Any) -> np.ndarray:
        return s[np.searchsorted(k, v, side="right")]

    def force(self, v: Any) -> np.ndarray:
        """Force, N (same shape as ``v``).

        Parameters
        ----------
        v
            Velocity, m/s: a scalar or an array of any shape.
        """
        v = np.asarray(v, dtype=float)
        s, k = np.asarray(self.slopes), np.asarray(self.knees)
        i = np.clip(np.searchsorted(self._x, v, side="right") - 1, 0, self._x.size - 1)
        return self._f[i] + self._slope(s, k, v) * (v - self._x[i])

    def dforce(self, v: Any) -> np.ndarray:
        """Slope ``dF/dv``, N·s/m (same shape as ``v``).

        Parameters
        ----------
        v
            Velocity, m/s: a scalar or an array of any shape.
        """
        return self._slope(np.asarray(self.slopes), np.asarray(self.knees), np.asarray(v, dtype=float))

    def pieces(self) -> list[tuple[float, float, np.polynomial.Polynomial]]:
        """One linear piece per interval between knees."""
        edges = [-np.inf, *self.knees, np.inf]
        out = []
        for i, s_i in enumerate(self.slopes):
            lo, hi = edges[i], edges[i + 1]
            z0 = lo if np.isfinite(lo) else (hi if np.isfinite(hi) else 0.0)
            out.append((lo, hi, _shifted([float(self.force(z0)), s_i], z0)))
        return out


@dataclass(frozen=True)
class TableDamper(_Curve):
    """``F(v)`` from measured points: monotone cubic (PCHIP) interpolation.

    Parameters
    ----------
    velocity, force
        Table, m/s and N (sorted by velocity; at least 2 distinct points).
    extrapolate
        Outside the table: ``"linear"`` (end slopes), ``"constant"`` (end forces) or ``"error"``.
    """

    velocity: Sequence[float]
    force_values: Sequence[float]
    extrapolate: Literal["linear", "constant", "error"] = "linear"
    _pchip: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from scipy.interpolate import PchipInterpolator

        v = np.asarray(self.velocity, dtype=float).reshape(-1)
        f = np.asarray(self.force_values, dtype=float).reshape(-1)
        if v.size != f.size or v.size < 2:
            raise OfrfError("table damper: velocity and force need the same length, at least 2")
        if np.any(np.diff(v) <= 0) or not (np.all(np.isfinite(v)) and np.all(np.isfinite(f))):
            raise OfrfError("table damper: velocities must be finite and strictly ascending; forces finite")
        if self.extrapolate not in ("linear", "constant", "error"):
            raise OfrfError(f"table damper: extrapolate must be linear, constant or error, got {self.extrapolate!r}")
        object.__setattr__(self, "velocity", tuple(v.tolist()))
        object.__setattr__(self, "force_values", tuple(f.tolist()))
        object.__setattr__(self, "_pchip", PchipInterpolator(v, f, extrapolate=False))

    def _ends(self) -> tuple[float, float]:
        return self.velocity[0], self.velocity[-1]

    def force(self, v: Any) -> np.ndarray:
        """Force, N (same shape as ``v``).

        Parameters
        ----------
        v
            Velocity, m/s: a scalar or an array of any shape.

        Raises
        ------
        OfrfError
            With ``extrapolate="error"``, for a velocity outside the table.
        """
        v = np.asarray(v, dtype=float)
        lo, hi = self._ends()
        out = np.asarray(self._pchip(np.clip(v, lo, hi)), dtype=float)
        outside = (v < lo) | (v > hi)
        if np.any(outside):
            if self.extrapolate == "error":
                bad = v[outside].flat[0]
                raise OfrfError(f"table damper: v = {bad:g} m/s outside the table [{lo:g}, {hi:g}]")
            if self.extrapolate == "linear":
                d = self._pchip.derivative()
                out = np.where(v < lo, self.force_values[0] + float(d(lo)) * (v - lo), out)
                out = np.where(v > hi, self.force_values[-1] + float(d(hi)) * (v - hi), out)
        return out

    def dforce(self, v: Any) -> np.ndarray:
        """Slope ``dF/dv``, N·s/m (same shape as ``v``; 0 outside the table with ``"constant"``).

        Parameters
        ----------
        v
            Velocity, m/s: a scalar or an array of any shape.
        """
        v = np.asarray(v, dtype=float)
        lo, hi = self._ends()
        d = self._pchip.derivative()
        out = np.asarray(d(np.clip(v, lo, hi)), dtype=float)
        if self.extrapolate == "constant":
            out = np.where((v < lo) | (v > hi), 0.0, out)
        return out

    def pieces(self) -> list[tuple[float, float, np.polynomial.Polynomial]]:
        """The PCHIP cubics between table points and the extrapolation beyond (``"error"`` → linear)."""
        x = np.asarray(self.velocity)
        c = self._pchip.c  # (4, n-1): powers 3, 2, 1, 0 of (v - x_i)
        out = []
        for i in range(x.size - 1):
            out.append((float(x[i]), float(x[i + 1]), _shifted(c[::-1, i], float(x[i]))))
        d = self._pchip.derivative()
        s0, s1 = (0.0, 0.0) if self.extrapolate == "constant" else (float(d(x[0])), float(d(x[-1])))
        out.insert(0, (-np.inf, float(x[0]), _shifted([self.force_values[0], s0], float(x[0]))))
        out.append((float(x[-1]), np.inf, _shifted([self.force_values[-1], s1], float(x[-1]))))
        return out


@dataclass(frozen=True)
class ProgressiveSpring(_Curve):
    """``F(x) = k x + k3 x³`` plus bump stops ``k_b (|x| - gap)^p`` beyond ``|x| > gap`` (N; x in m)."""

    stiffness: float
    cubic: float = 0.0
    gap: float | None = None
    bump_stiffness: float = 0.0
    bump_power: int = 1

    def __post_init__(self) -> None:
        if self.gap is not None and self.gap <= 0:
            raise OfrfError(f"spring: the bump-stop gap must be positive, got {self.gap}")
        if self.bump_power < 1:
            raise OfrfError(f"spring: bump_power must be ≥ 1, got {self.bump_power}")

    def force(self, x: Any) -> np.ndarray:
        """Force, N (same shape as ``x``).

        Parameters
        ----------
        x
            Displacement, m: a scalar or an array of any shape.
        """
        x = np.asarray(x, dtype=float)
        f = self.stiffness * x + self.cubic * x**3
        if self.gap is not None:
            over = np.maximum(np.abs(x) - self.gap, 0.0)
            f = f + np.sign(x) * self.bump_stiffness * over**self.bump_power
        return f

    kind = "displacement"

    def pieces(self) -> list[tuple[float, float, np.polynomial.Polynomial]]:
        """``k x + k3 x³`` everywhere, plus the bump stops beyond ``±gap``."""
        base = np.polynomial.Polynomial([0.0, self.stiffness, 0.0, self.cubic])
        if self.gap is None or self.bump_stiffness == 0.0:
            return [(-np.inf, np.inf, base)]
        g, kb, p = self.gap, self.bump_stiffness, self.bump_power
        up = base + kb * np.polynomial.Polynomial([-g, 1.0]) ** p
        down = base - kb * np.polynomial.Polynomial([-g, -1.0]) ** p  # -kb (-x - g)^p
        return [(-np.inf, -g, down), (-g, g, base), (g, np.inf, up)]

    def dforce(self, x: Any) -> np.ndarray:
        """Stiffness ``dF/dx``, N/m (same shape as ``x``).

        Parameters
        ----------
        x
            Displacement, m: a scalar or an array of any shape.
        """
        x = np.asarray(x, dtype=float)
        d = self.stiffness + 3 * self.cubic * x**2
        if self.gap is not None:
            over = np.maximum(np.abs(x) - self.gap, 0.0)
            p = self.bump_power
            d = d + np.where(over > 0, self.bump_stiffness * p * over ** (p - 1), 0.0)
        return d


def check_curve(curve: Any, z_range: Sequence[float], *, points: int = 4001) -> dict[str, Any]:
    """Dissipative (``F·z ≥ 0``) and monotone (``dF/dz ≥ 0``) checks of any characteristic on a grid.

    Parameters
    ----------
    curve
        Characteristic with ``force(z)`` and ``dforce(z)`` (a damper or a spring of this module).
    z_range
        ``(lo, hi)`` range of ``z``: velocity in m/s for dampers, displacement in m for springs.
    points
        Number of grid points over ``z_range`` (``z = 0`` is left out).

    Returns
    -------
    dict
        ``{"dissipative": {ok, margin, worst}, "monotone": {ok, margin, worst}}`` with margins ``min F/z``
        and ``min dF/dz`` and the worst ``z``.
    """
    lo, hi = (float(x) for x in z_range)
    if not lo < hi:
        raise OfrfError(f"range: expected lo < hi, got ({lo:g}, {hi:g})")
    z = np.linspace(lo, hi, int(points))
    z = z[z != 0.0]
    secant = curve.force(z) / z
    slope = curve.dforce(z)
    i, j = int(np.argmin(secant)), int(np.argmin(slope))
    return {"dissipative": {"ok": bool(secant[i] >= 0), "margin": float(secant[i]), "worst": float(z[i])},
            "monotone": {"ok": bool(slope[j] >= 0), "margin": float(slope[j]), "worst": float(z[j])}}
