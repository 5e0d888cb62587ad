"""The pinned nonlinear values of the thesis tables, recomputed without ofrf's solvers.

Each equation of motion is written here by hand, its periodic orbit found by shooting (scipy's
``fsolve`` on the period map integrated by DOP853 at rtol 1e-12), and the transmitted force's
fundamental taken by an exact-period DFT of 512 samples of the orbit. The pinned values (``ours`` in
ofrf/data/thesis_reference.toml, which tests/reference/test_thesis_tables.py checks the solvers against)
must agree to 1e-7: they are then not just the code's own output.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from .reference_data import entry

M, K, C = 290.0, 16812.0, 937.2  # M2: sprung mass (kg), spring (N/m), linear damping (N s/m)


def _orbit(rhs, w: float, guess: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The periodic orbit of ``rhs`` with period 2π/w: 512 equally spaced states over one period."""
    T = 2 * math.pi / w

    def period_map(y0: np.ndarray) -> np.ndarray:
        sol = solve_ivp(rhs, (0.0, T), y0, method="DOP853", rtol=1e-12, atol=1e-14)
        return sol.y[:, -1] - y0

    y0, info, ok, msg = fsolve(period_map, guess, xtol=1e-13, full_output=True)
    # (5, "not making good progress": the period map's residual is down at the integrator's noise, below what
    # xtol asks; the residual check below decides whether the orbit is periodic)
    assert ok in (1, 5), msg
    t = np.arange(512) * T / 512
    sol = solve_ivp(rhs, (0.0, T), y0, method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True)
    assert np.max(np.abs(period_map(y0))) < 1e-9 * max(1.0, np.max(np.abs(y0)))
    return t, sol.sol(t)


def _fundamental(signal: np.ndarray) -> float:
    """2|Y_1| of one period of samples."""
    n = signal.size
    return 2.0 * abs(np.sum(signal * np.exp(-2j * np.pi * np.arange(n) / n)) / n)


def _settle(rhs, w: float, periods: int) -> np.ndarray:
    """The state after ``periods`` periods from rest (a start for the shooting that ofrf did not give)."""
    sol = solve_ivp(rhs, (0.0, periods * 2 * math.pi / w), np.zeros(2), method="DOP853", rtol=1e-9, atol=1e-12)
    return sol.y[:, -1]


@pytest.mark.parametrize("key", ["3.1-fitted", "3.1-designed"])
def test_m2_transmitted_force_pins(key):
    """m x'' + c x' + k x + a x'² + b x'³ = m Yb ω² sin ωt (base input Yb sin ωt, x relative), table 3.1."""
    e = entry(key)
    Yb, w, a, b, pinned = e["inputs"]["Yb"], e["inputs"]["omega"], e["inputs"]["a"], e["inputs"]["b"], e["ours"]
    assert e["inputs"]["c"] == C

    def rhs(t, y):
        x, v = y
        return [v, (M * Yb * w**2 * math.sin(w * t) - C * v - K * x - a * v**2 - b * v**3) / M]

    t, (x, v) = _orbit(rhs, w, _settle(rhs, w, 40))
    force = K * x + C * v + a * v**2 + b * v**3
    assert _fundamental(force) == pytest.approx(pinned, rel=1e-7)


def test_m1_transmitted_force_pin():
    """y'' + ξ y' + y + a (y' + b y)³ = Y sin τ with ξ = 0.01, a = 3.89, b = −0.77, Y = 0.2 (table 2.1)."""
    e = entry("2.1-nonlinear")
    xi, a, b, Y = (e["inputs"][k] for k in ("xi", "a", "b", "Y"))
    assert e["inputs"]["Omega"] == 1.0

    def rhs(t, y):
        x, v = y
        return [v, Y * math.sin(t) - xi * v - x - a * (v + b * x) ** 3]

    t, (x, v) = _orbit(rhs, 1.0, _settle(rhs, 1.0, 200))
    force = x + xi * v + a * (v + b * x) ** 3
    assert _fundamental(force) == pytest.approx(e["ours"], rel=1e-7)
