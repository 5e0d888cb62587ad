"""Design on the OFRF surrogate, verified by HB and time domain; transmissibility curves."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.design import optimize, steepest_descent
from ofrf.errors import OfrfError
from ofrf.excitation import BaseSine, Sine
from ofrf.model import quarter_car_1dof, sdof_nondimensional
from ofrf.solve import steady_state
from ofrf.solve.transmissibility import transmissibility

THESIS_OPTIMUM = 0.251  # thesis table 2.1, (a, b) = (3.89, -0.77)


@pytest.fixture(scope="module")
def m1_design():
    m1 = sdof_nondimensional(form="ab")
    return m1, optimize(m1, Sine(0.2, 1.0), {"a": (0.0, 10.0), "b": (-1.0, 0.0)}, seed=1)


def test_thesis_box_optimum_beats_the_thesis_and_is_verified(m1_design):
    m1, res = m1_design
    assert str(res.status) == "converged", res.message
    assert res.hb_amplitude < THESIS_OPTIMUM
    assert res.solver_disagreement < 1e-4  # HB and the time domain from rest agree
    assert abs(res.time_amplitude - res.hb_amplitude) < 1e-4 * res.hb_amplitude
    assert res.max_multiplier <= 0.95 + 1e-9  # stable with the default margin
    assert res.margins["stability (1 - max |μ|)"] >= 0.05 - 1e-9
    # independent recomputation of the reported point
    hb = steady_state(m1.with_values(**res.x), Sine(0.2, 1.0), method="hb")
    assert abs(hb.amplitude("transmitted_force")[0] - res.hb_amplitude) < 1e-9 * res.hb_amplitude
    # never worse than the best stable point the solver saw while fitting
    assert res.hb_amplitude <= res.best_sampled["hb_amplitude"] * (1 + 1e-9)


def test_design_explains_the_stability_limit(m1_design):
    _, res = m1_design
    text = " ".join(res.history)
    assert "inadmissible" in text or "rejected" in text  # the unconstrained surrogate optimum is unstable


def test_steepest_descent_on_a_quadratic():
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    x = steepest_descent(lambda x: float((x[0] - 0.3) ** 2 + 3 * (x[1] + 0.2) ** 2),
                         lambda x: np.array([2 * (x[0] - 0.3), 6 * (x[1] + 0.2)]), np.array([0.9, 0.9]), lo, hi,
                         max_iter=2000, tol=1e-14)
    assert np.allclose(x, [0.3, -0.2], atol=1e-4)
    # the bound is active: minimum of (x - 2)^2 on [-1, 1] is at 1
    x = steepest_descent(lambda x: float((x[0] - 2) ** 2), lambda x: np.array([2 * (x[0] - 2)]), np.array([0.0]),
                         np.array([-1.0]), np.array([1.0]))
    assert x[0] == pytest.approx(1.0)


def test_m2_design_with_a_constraint_and_steepest_descent():
    qc = quarter_car_1dof()
    exc = BaseSine(0.05, 7.6)
    res = optimize(qc, exc, {"b": (0.0, 4000.0)}, starts=8, seed=0, method="steepest")
    assert str(res.status) == "converged" and res.x["b"] > 3000
    cons = optimize(qc, exc, {"b": (0.0, 4000.0)}, starts=8, seed=0, constraints={"b <= 2000": lambda b: 2000 - b})
    assert cons.x["b"] <= 2000 + 1e-6 and cons.margins["b <= 2000"] >= -1e-6
    assert cons.hb_amplitude >= res.hb_amplitude


def test_design_errors():
    qc = quarter_car_1dof()
    exc = BaseSine(0.05, 7.6)
    with pytest.raises(OfrfError, match="method"):
        optimize(qc, exc, {"b": (0.0, 1.0)}, method="newton")
    with pytest.raises(OfrfError, match="callable"):
        optimize(qc, exc, {"b": (0.0, 1.0)}, constraints={"x": 3})
    with pytest.raises(OfrfError, match="lo < hi"):
        optimize(qc, exc, {"b": (1.0, 0.0)})


def test_transmissibility_linear_closed_form_and_areas():
    xi = 0.25
    w = np.geomspace(0.1, 10, 50)
    c = transmissibility(sdof_nondimensional(xi=xi), Sine(0.2, 1.0), w)
    exact = np.sqrt((1 + (xi * w) ** 2) / ((1 - w**2) ** 2 + (xi * w) ** 2))
    assert np.max(np.abs(c.ratio - exact) / exact) < 1e-9
    x = np.log10(w)
    assert c.area(axis="log") == pytest.approx(float(np.sum(0.5 * (exact[1:] + exact[:-1]) * np.diff(x))), rel=1e-9)
    assert not c.multiple.any() and not c.unstable.any()


def test_transmissibility_of_the_softening_optimum_has_a_secondary_peak():
    """The thesis optimum (3.89, -0.77): softening stiffness gives a secondary peak near Ω ≈ 0.5."""
    c = transmissibility(sdof_nondimensional(form="ab", a=3.89, b=-0.77), Sine(0.2, 1.0))
    peaks = c.peaks()
    assert any(0.4 < f < 0.6 for f, _ in peaks), peaks


def test_hardening_duffing_fold_is_flagged():
    from ofrf.model import Input, Output, Parameter, PolynomialSystem, Term

    duff = PolynomialSystem(dofs=("y",), mass=1.0, damping=0.05, stiffness=1.0,
                            inputs=(Input("u", forcing={"y": 1}),), terms=(Term("k3", displacement={"y": 3}),),
                            outputs=(Output("y", displacement={"y": 1}),), parameters=(Parameter("k3", 1.0),))
    c = transmissibility(duff, Sine(0.2, 1.0), np.linspace(0.8, 2.0, 121))
    assert c.multiple.any()  # the up-sweep rides the upper branch past the fold, the down-sweep the lower one
    with pytest.raises(OfrfError, match="single-tone"):
        from ofrf.excitation import Multitone

        transmissibility(duff, Multitone([0.1, 0.1], [1.0, 2.0]))
