"""Published numbers of the thesis (../shared/spec/reference-results.md), with our exact values pinned.

Published values come from a Simulink run read with an FFT window that is not an integer number of
periods (leakage): they sit 0.1–0.7 % above the exact harmonic amplitude at 7.6 rad/s. Our values are
exact harmonics (harmonic balance; the time domain confirms them to ~1e-9 in
tests/solve/test_hb_vs_time.py and below).
"""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.excitation import BaseSine, Sine
from ofrf.model import quarter_car_1dof, sdof_nondimensional
from ofrf.solve import steady_state

# --- thesis table 2.1 (M1, Ω = 1, Y = 0.2): (ξ, a, b, published, ours exact) ------------------
TABLE_2_1 = [
    # ξ     a     b      published  ours                 tolerance on published
    (0.01, 0.0, 0.0, 20.0, 20.000999975, 1e-4),  # closed form 0.2·sqrt(1+ξ²)/ξ; table rounds
    (0.25, 0.0, 0.0, 0.825, 0.824621125124, 1e-3),  # closed form; table rounds to 3 digits
    (0.01, 3.89, -0.77, 0.251, 0.250426311659, 1e-2),  # nonlinear (a, b) form
]


@pytest.mark.parametrize("xi, a, b, published, ours, tol", TABLE_2_1)
def test_table_2_1(xi, a, b, published, ours, tol):
    system = sdof_nondimensional(form="ab", xi=xi, a=a, b=b)
    res = steady_state(system, Sine(0.2, 1.0))
    assert res.all_converged, res.message
    amp = res.amplitude("transmitted_force")[0]
    assert amp == pytest.approx(ours, rel=1e-8)
    assert amp == pytest.approx(published, rel=tol)
    if a == 0.0:
        assert amp == pytest.approx(0.2 * np.sqrt(1 + xi**2) / xi, rel=1e-12)


# --- thesis tables 3.1, 3.2, 3.4–3.7 (M2, transmitted-force amplitude, N) ---------------------
DAMPERS = {"linear": (937.2, 0.0, 0.0), "fitted": (937.2, 1882.0, 1641.0), "designed": (937.2, 3800.0, 4000.0)}
TABLES = [
    # table, Yb,  ω,   published (linear, fitted, designed), ours with m·Yb·ω² (exact)
    ("3.1", 0.05, 7.6, (2159.9, 1536.4, 1278.0), (2146.844332, 1526.859773, 1270.431928)),
    ("3.2", 0.05, 6.0, (1087.5, 1056.4, 1027.7), (1088.881404, 1057.321741, 1028.258001)),
    ("3.4", 0.07, 7.6, (3023.8, 1931.5, 1611.7), (3005.582065, 1918.734590, 1602.015036)),
    ("3.5", 0.10, 7.6, (4319.8, 2468.6, 2105.6), (4293.688665, 2450.888539, 2090.673319)),
    ("3.6", 0.03, 7.6, (1295.9, 1065.9, 913.9), (1288.106599, 1059.792419, 909.0051551)),
    ("3.7", 0.01, 7.6, (432.0, 417.4, 399.0), (429.3688665, 414.9517477, 396.8518031)),
]
_VALUES = {k: np.array([d[i] for d in DAMPERS.values()]) for i, k in enumerate("cab")}


@pytest.mark.parametrize("table, Yb, w, published, ours", TABLES, ids=[t[0] for t in TABLES])
def test_chapter3_tables(table, Yb, w, published, ours):
    res = steady_state(quarter_car_1dof(), BaseSine(Yb, w), values=_VALUES)
    assert res.all_converged, res.message
    amp = res.amplitude("transmitted_force")
    np.testing.assert_allclose(amp, ours, rtol=1e-8)
    # published within 1 % of the exact harmonic with the physical forcing m·Yb·ω²
    np.testing.assert_allclose(amp, published, rtol=0.01)
    # the time domain (exact-period projection) gives the same numbers
    td = steady_state(quarter_car_1dof(), BaseSine(Yb, w), values=_VALUES, method="time", steps_per_period=256,
                      tol=1e-11)
    np.testing.assert_allclose(td.amplitude("transmitted_force"), ours, rtol=1e-7)


def test_chapter3_forcing_convention():
    """The thesis prints the forcing as m·Yb·ω0² = 840.6 N, but its own table 3.2 (ω = 6 rad/s) is only
    consistent with the physical m·Yb·ω²: with m·Yb·ω0² the linear damper would give 1753 N, not 1087.5 N.
    At 7.6 rad/s (≈ ω0) the two conventions differ by 0.37 %, which closes part of the leakage gap."""
    lin = quarter_car_1dof()
    at6 = steady_state(lin, BaseSine(0.05, 6.0, convention="thesis")).amplitude("transmitted_force")[0]
    assert at6 == pytest.approx(1753.474536, rel=1e-8)
    assert abs(at6 - 1087.5) / 1087.5 > 0.5
    at76 = steady_state(lin, BaseSine(0.05, 7.6, convention="thesis")).amplitude("transmitted_force")[0]
    assert at76 == pytest.approx(2154.739404, rel=1e-8)
    assert at76 == pytest.approx(2159.9, rel=0.003)
