"""Realisability checks of damper characteristics: dissipative, monotone, force and power limits.

Each check returns a :class:`Check` with a verdict, a margin (≥ 0 when
satisfied; the design layer uses it as a constraint ``g ≥ 0``), the worst
point and, for polynomial laws at fixed displacement, the exact violation
intervals from the polynomial's real roots.

Examples
--------
>>> from ofrf.components.damper import PolynomialDamper
>>> c = dissipative(PolynomialDamper.cubic(937.2, 4000.0, 4000.0), (-0.5, 0.5))
>>> c.ok, [tuple(round(x, 4) for x in i) for i in c.violations]
(False, [(-0.5, -0.3747)])
>>> monotone(PolynomialDamper.cubic(937.2, 3800.0, 4000.0), (-0.5, 0.5)).ok
False
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import OfrfError
from .damper import PolynomialDamper

__all__ = ["Check", "dissipative", "monotone", "force_limit", "power_limit", "check_all"]


@dataclass(frozen=True, kw_only=True)
class Check:
    """Outcome of one realisability check.

    Attributes
    ----------
    name
        ``"dissipative"``, ``"monotone"``, ``"force limit"``, ``"power limit"``.
    ok
        Verdict.
    margin
        Smallest value of the checked quantity over the range (secant damping
        ``F/v`` and slope ``∂F/∂v`` in N·s/m, ``limit - |F|`` in N,
        ``limit - |F v|`` in W); negative when violated.
    worst
        ``(v, x)`` where the margin is attained.
    violations
        Velocity intervals (m/s) where the check fails, at the checked
        displacement (exact for polynomial laws).
    detail
        One line.
    """

    name: str
    ok: bool
    margin: float
    worst: tuple[float, float]
    violations: list[tuple[float, float]] = field(default_factory=list)
    detail: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"name": self.name, "ok": self.ok, "margin": self.margin, "worst": list(self.worst),
                "violations": [list(v) for v in self.violations], "detail": self.detail}


def _range(v_range: Any) -> tuple[float, float]:
    try:
        lo, hi = (_real(x, "velocity range") for x in v_range)
    except (TypeError, ValueError):
        raise OfrfError("velocity range: expected (lo, hi), two finite numbers in m/s") from None
    if not lo < hi:
        raise OfrfError(f"velocity range: expected finite lo < hi, got ({lo:g}, {hi:g})")
    return lo, hi


def _real(value: Any, what: str, *, positive: bool = False) -> float:
    """``value`` as a finite float (``positive``: > 0); a bool, a string or NaN is an :class:`OfrfError`."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, bool | np.bool_ | str | bytes) or not isinstance(value, numbers.Real):
        raise OfrfError(f"{what}: expected a real number, got a {type(value).__name__}")
    x = float(value)
    if not np.isfinite(x):
        raise OfrfError(f"{what}: expected a finite number, got {x}")
    if positive and not x > 0:
        raise OfrfError(f"{what}: expected a positive number, got {x:g}")
    return x


def _velocity_polynomial(damper: PolynomialDamper, x: float, name: str) -> np.polynomial.Polynomial:
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            P = damper.velocity_polynomial(x)
    except OverflowError:
        P = None
    if P is None or not np.all(np.isfinite(P.coef)):
        raise OfrfError(f"{name}: the law at x = {x:g} m overflows double precision (|x| too large)")
    return P


def _finite(values: np.ndarray, name: str) -> np.ndarray:
    if not np.all(np.isfinite(values)):
        raise OfrfError(f"{name}: the law overflows double precision on the velocity range (forces too large "
                        "in magnitude)")
    return values


def _negative_intervals(poly: np.polynomial.Polynomial, lo: float, hi: float) -> list[tuple[float, float]]:
    """Sub-intervals of [lo, hi] where ``poly < 0`` (exact, from its real roots).

    A value within rounding of zero (``1e-9`` of the polynomial's scale on the range) is not a violation,
    so a law that touches the limit — a double root, as for a design on the boundary — passes.
    """
    roots = poly.roots()
    cuts = sorted({lo, hi, *[float(r.real) for r in roots if abs(r.imag) < 1e-6 and lo < r.real < hi]})
    grid = np.linspace(lo, hi, 201)
    tol = 1e-9 * max(float(np.max(np.abs(poly(grid)))), 1e-300)
    out: list[tuple[float, float]] = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        mid = np.linspace(a, b, 7)[1:-1]
        if b - a > 1e-9 * (hi - lo) and float(np.min(poly(mid))) < -tol:
            if out and abs(out[-1][1] - a) < 1e-15:
                out[-1] = (out[-1][0], b)
            else:
                out.append((a, b))
    return out


def _worst(values: np.ndarray, v: np.ndarray, x: float) -> tuple[float, tuple[float, float]]:
    i = int(np.argmin(values))
    return float(values[i]), (float(v[i]), float(x))


def _grid(lo: float, hi: float, crit: list[float], n: int = 2001) -> np.ndarray:
    return np.unique(np.r_[np.linspace(lo, hi, n), [c for c in crit if lo <= c <= hi]])


def dissipative(damper: PolynomialDamper, v_range: Any, *, x: float = 0.0) -> Check:
    """``F(v, x)·v ≥ 0`` on the velocity range: the damper never injects energy.

    The margin is the smallest secant damping ``F(v, x)/v`` (N·s/m) over the
    range — positive when the law is dissipative everywhere (``F·v`` itself is
    always 0 at ``v = 0`` and would make a useless margin). A force at
    ``v = 0`` (``F(0, x) ≠ 0``) injects energy on one side of zero.

    Parameters
    ----------
    damper
        The damper law (force in N).
    v_range
        Velocity range ``(lo, hi)``, m/s.
    x
        Relative displacement at which the law is checked, m.

    Returns
    -------
    Check

    Raises
    ------
    OfrfError
        For a velocity range that is not finite ``lo < hi``, a non-finite ``x``, or a law that overflows
        double precision on the range (one line).
    """
    lo, hi = _range(v_range)
    x = _real(x, "dissipative: x")
    P = _velocity_polynomial(damper, x, "dissipative")
    f0 = float(P.coef[0]) if P.coef.size else 0.0
    if f0 != 0.0 and lo < 0 < hi:
        side = (lo, 0.0) if f0 > 0 else (0.0, hi)
        return Check(name="dissipative", ok=False, margin=-np.inf, worst=(0.0, float(x)), violations=[side],
                     detail=f"F(0) = {f0:.4g} N ≠ 0: injects energy for v in [{side[0]:.4g}, {side[1]:.4g}] m/s")
    with np.errstate(over="ignore", invalid="ignore"):
        if f0 != 0.0:  # 0 outside the range or one of its ends: check F·v/v² directly, at v ≠ 0
            power = P * np.polynomial.Polynomial([0.0, 1.0])
            v = _grid(lo, hi, [float(r.real) for r in power.deriv().roots() if abs(r.imag) < 1e-12])
            v = v[v != 0.0]
            margin, worst = _worst(_finite(power(v) / np.abs(v) ** 2, "dissipative"), v, x)
            bad = _negative_intervals(power, lo, hi)
            if (lo == 0.0 and f0 < 0) or (hi == 0.0 and f0 > 0):  # F/v → −∞ at the end v = 0
                margin, worst = -np.inf, (0.0, float(x))
        else:  # F(0) = 0: the secant damping F/v is the polynomial Q
            Q = np.polynomial.Polynomial(P.coef[1:] if P.coef.size > 1 else [0.0])
            v = _grid(lo, hi, [float(r.real) for r in Q.deriv().roots() if abs(r.imag) < 1e-12])
            margin, worst = _worst(_finite(Q(v), "dissipative"), v, x)
            bad = _negative_intervals(Q, lo, hi)
    detail = ("dissipative on the range" if not bad else
              "injects energy (F·v < 0) for v in " + ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in bad) + " m/s")
    return Check(name="dissipative", ok=not bad, margin=margin, worst=worst, violations=bad, detail=detail)


def monotone(damper: PolynomialDamper, v_range: Any, *, x: float = 0.0) -> Check:
    """``∂F/∂v ≥ 0`` on the velocity range: no negative force–velocity slope.

    Parameters
    ----------
    damper
        The damper law (force in N).
    v_range
        Velocity range ``(lo, hi)``, m/s.
    x
        Relative displacement at which the law is checked, m.

    Returns
    -------
    Check

    Raises
    ------
    OfrfError
        For a velocity range that is not finite ``lo < hi``, a non-finite ``x``, or a law that overflows
        double precision on the range (one line).
    """
    lo, hi = _range(v_range)
    x = _real(x, "monotone: x")
    dP = _velocity_polynomial(damper, x, "monotone").deriv()
    crit = [float(r.real) for r in dP.deriv().roots() if abs(r.imag) < 1e-12]
    v = _grid(lo, hi, crit)
    with np.errstate(over="ignore", invalid="ignore"):
        margin, worst = _worst(_finite(dP(v), "monotone"), v, x)
        bad = _negative_intervals(dP, lo, hi)
    detail = ("monotone on the range" if not bad else
              "negative slope for v in " + ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in bad) +
              f" m/s (worst ∂F/∂v = {margin:.4g} N·s/m at v = {worst[0]:.4g} m/s)")
    return Check(name="monotone", ok=not bad, margin=margin, worst=worst, violations=bad, detail=detail)


def force_limit(damper: PolynomialDamper, v_range: Any, limit: float, *, x: float = 0.0) -> Check:
    """``|F| ≤ limit`` (N) on the velocity range.

    Parameters
    ----------
    damper
        The damper law (force in N).
    v_range
        Velocity range ``(lo, hi)``, m/s.
    limit
        Largest allowed force magnitude, N (finite, > 0).
    x
        Relative displacement at which the law is checked, m.

    Returns
    -------
    Check

    Raises
    ------
    OfrfError
        For a velocity range that is not finite ``lo < hi``, a non-finite ``x``, a limit that is not a finite
        positive number, or a law that overflows double precision on the range (one line).
    """
    lo, hi = _range(v_range)
    limit = _real(limit, "force limit", positive=True)
    x = _real(x, "force limit: x")
    _velocity_polynomial(damper, x, "force limit")
    v = np.linspace(lo, hi, 2001)
    with np.errstate(over="ignore", invalid="ignore"):
        margin, worst = _worst(limit - _finite(np.abs(damper.force(v, x)), "force limit"), v, x)
    return Check(name="force limit", ok=margin >= 0, margin=margin, worst=worst, violations=[],
                 detail=f"|F| ≤ {limit:g} N: margin {margin:.4g} N")


def power_limit(damper: PolynomialDamper, v_range: Any, limit: float, *, x: float = 0.0) -> Check:
    """``|F v| ≤ limit`` (W) on the velocity range.

    Parameters
    ----------
    damper
        The damper law (force in N).
    v_range
        Velocity range ``(lo, hi)``, m/s.
    limit
        Largest allowed power magnitude, W (finite, > 0).
    x
        Relative displacement at which the law is checked, m.

    Returns
    -------
    Check

    Raises
    ------
    OfrfError
        For a velocity range that is not finite ``lo < hi``, a non-finite ``x``, a limit that is not a finite
        positive number, or a law that overflows double precision on the range (one line).
    """
    lo, hi = _range(v_range)
    limit = _real(limit, "power limit", positive=True)
    x = _real(x, "power limit: x")
    _velocity_polynomial(damper, x, "power limit")
    v = np.linspace(lo, hi, 2001)
    with np.errstate(over="ignore", invalid="ignore"):
        margin, worst = _worst(limit - _finite(np.abs(damper.force(v, x) * v), "power limit"), v, x)
    return Check(name="power limit", ok=margin >= 0, margin=margin, worst=worst, violations=[],
                 detail=f"|F v| ≤ {limit:g} W: margin {margin:.4g} W")


def check_all(damper: PolynomialDamper, v_range: Any, *, x: float = 0.0, force_max: float | None = None,
              power_max: float | None = None) -> list[Check]:
    """Dissipativity, monotonicity and the optional limits.

    Parameters
    ----------
    damper
        The damper law (force in N).
    v_range
        Velocity range ``(lo, hi)``, m/s.
    x
        Relative displacement at which the law is checked, m.
    force_max
        Force limit, N (:func:`force_limit`; finite, > 0); ``None`` skips it.
    power_max
        Power limit, W (:func:`power_limit`; finite, > 0); ``None`` skips it.

    Returns
    -------
    list of Check
        In the order dissipative, monotone, force limit, power limit.

    Raises
    ------
    OfrfError
        Before any check, for a velocity range that is not finite ``lo < hi``, a non-finite ``x`` (NaN would
        make every check pass with a NaN margin), or a limit that is NaN, infinite, zero or negative; also for
        a law that overflows double precision on the range.
    """
    _range(v_range)
    x = _real(x, "x (displacement)")
    if force_max is not None:
        force_max = _real(force_max, "force_max", positive=True)
    if power_max is not None:
        power_max = _real(power_max, "power_max", positive=True)
    out = [dissipative(damper, v_range, x=x), monotone(damper, v_range, x=x)]
    if force_max is not None:
        out.append(force_limit(damper, v_range, force_max, x=x))
    if power_max is not None:
        out.append(power_limit(damper, v_range, power_max, x=x))
    return out
