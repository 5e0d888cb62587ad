"""Time-domain steady states: extrapolation of slow transients and the early verdict on very slow ones."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.errors import SolverOptionError
from ofrf.excitation import BaseSine, Sine
from ofrf.model import Input, Output, Parameter, PolynomialSystem, Term
from ofrf.solve import TimeDomain, steady_state
from ofrf.status import Status

from ..conftest import rel_err


def light_oscillator(zeta: float) -> PolynomialSystem:
    """y'' + 2ζ y' + y + c3 y'^3 = u (ω_n = 1): contraction per period at ω = 1 is exp(-2πζ)."""
    return PolynomialSystem(
        dofs=("y",), mass=1.0, damping=2 * zeta, stiffness=1.0,
        inputs=(Input("u", forcing={"y": 1.0}),),
        terms=(Term("c3", velocity={"y": 3}, name="cubic"),),
        outputs=(Output("y", displacement={"y": 1}),),
        parameters=(Parameter("c3", 0.0),),
    )


def test_extrapolation_settles_a_slow_linear_transient_on_the_closed_form():
    """ζ = 0.005: the transient decays by only 3 % per period. Plain iteration cannot even estimate its
    distance to the orbit (ratio > 0.95) and gives up; with extrapolation it settles within a few
    tens of periods, on the closed form to RK4 accuracy."""
    sys_ = light_oscillator(0.005)
    w = 1.0
    exact = 1.0 / (1.0 - w**2 + 2j * 0.005 * w)  # y = Im(Y e^{jωt}) for u = sin ωt: amplitude |Y|
    opts = dict(method="time", steps_per_period=256, tol=1e-9, max_periods=400)
    fast = steady_state(sys_, Sine(1.0, w), **opts)
    assert fast.status[0] is Status.CONVERGED
    assert fast.iterations[0] < 60
    assert rel_err(fast.amplitude("y")[0], abs(exact)) < 1e-6
    plain = steady_state(sys_, Sine(1.0, w), extrapolate=False, **opts)
    assert plain.status[0] is Status.NOT_PERIODIC
    assert plain.iterations[0] == 400


def test_extrapolated_and_plain_iterations_reach_the_same_nonlinear_orbit():
    """With a cubic damper, ζ = 0.02 (contraction ~0.88 per period): both settle, on the same orbit."""
    sys_ = light_oscillator(0.02).with_values(c3=0.05)
    exc = Sine(np.array([0.5, 1.0, 2.0]), 0.9)
    opts = dict(method="time", steps_per_period=128, tol=1e-10, max_periods=2000)
    fast = steady_state(sys_, exc, **opts)
    plain = steady_state(sys_, exc, extrapolate=False, **opts)
    assert fast.all_converged and plain.all_converged
    assert np.all(fast.iterations < plain.iterations)
    for b in range(3):
        assert rel_err(fast.harmonics("y")[b, :6], plain.harmonics("y")[b, :6]) < 1e-8
    hb = steady_state(sys_, exc, harmonics=15)
    for b in range(3):
        assert rel_err(fast.harmonics("y")[b, :6], hb.harmonics("y")[b, :6]) < 1e-6


def test_unstable_orbit_is_not_reached_by_extrapolation(m2):
    """a = 4000, b = 0 (non-dissipative damper): from rest the response grows; extrapolation, which
    only acts on contracting sequences, does not pull it onto the unstable HB orbit."""
    s = m2.with_values(a=4000.0, b=0.0)
    for start in ("rest", "linear"):
        td = steady_state(s, BaseSine(0.05, 7.6), method="time", start=start)
        assert td.status[0] is Status.DIVERGING, (start, td.message[0])


def test_orbit_close_to_a_fold_is_reported_as_settling_too_slowly(m2):
    """At a = 3232, b = 808 the HB orbit is stable with a multiplier 0.99979: from rest it would need
    ~10⁴ periods. The time domain says so early, with the contraction it measured."""
    a, b = 3232.3232323232323, 808.0808080808081
    s = m2.with_values(a=a, b=b)
    hb = steady_state(s, BaseSine(0.05, 7.6), harmonic_tol=1e-12)
    mu = np.abs(hb.floquet_multipliers[0]).max()
    assert hb.status[0] is Status.CONVERGED and 0.999 < mu < 1.0
    td = steady_state(s, BaseSine(0.05, 7.6), method="time", steps_per_period=32, harmonics=8, tol=1e-5)
    assert td.status[0] is Status.NOT_PERIODIC
    assert "settling too slowly" in td.message[0]
    assert td.iterations[0] < 100  # well before max_periods = 1000
    rate = float(td.message[0].split("contraction ")[1].split(" ")[0])
    assert abs(rate - mu) < 1e-3


def test_extrapolate_option_is_checked():
    with pytest.raises(SolverOptionError, match="extrapolate"):
        TimeDomain(extrapolate="yes")
