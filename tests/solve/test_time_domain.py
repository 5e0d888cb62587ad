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


def test_fused_single_dof_step_matches_the_generic_step(monkeypatch):
    """M2's fused RK4 step (one polynomial in (q, q̇)) and the generic term-by-term step give the same
    orbits, periods and verdicts, diverging points included."""
    from ofrf.model import quarter_car_1dof
    from ofrf.solve import time_domain

    qc = quarter_car_1dof()
    vals = {"a": np.array([0.0, 1882.0, 4000.0, 3000.0, 4000.0]), "b": np.array([0.0, 1641.0, 4000.0, 0.0, 0.0])}
    opts = dict(method="time", steps_per_period=64, tol=1e-8, max_periods=300)
    exc = BaseSine(0.05, 7.6)
    fused = steady_state(qc, exc, values=vals, **opts)
    assert time_domain._cubic_polynomial(qc.numeric(vals)) is not None
    monkeypatch.setattr(time_domain, "_cubic_polynomial", lambda numeric: None)
    generic = steady_state(qc, exc, values=vals, **opts)
    assert list(fused.status) == list(generic.status)
    assert Status.DIVERGING in list(fused.status) and Status.CONVERGED in list(fused.status)
    assert np.array_equal(fused.iterations, generic.iterations)
    ok = fused.converged
    assert rel_err(fused.harmonics("transmitted_force")[ok], generic.harmonics("transmitted_force")[ok]) < 1e-10


def test_fused_step_is_used_only_for_single_dof_cubic_models_without_windows():
    from ofrf.solve.time_domain import _cubic_polynomial

    def check(system):
        return _cubic_polynomial(system.numeric())

    assert check(light_oscillator(0.1)) is not None
    quartic = PolynomialSystem(
        dofs=("y",), mass=1.0, damping=0.2, stiffness=1.0, inputs=(Input("u", forcing={"y": 1.0}),),
        terms=(Term(0.1, displacement={"y": 2}, velocity={"y": 2}),), outputs=(Output("y", displacement={"y": 1}),))
    assert check(quartic) is None
    windowed = PolynomialSystem(
        dofs=("y",), mass=1.0, damping=0.2, stiffness=1.0, inputs=(Input("u", forcing={"y": 1.0}),),
        terms=(Term(10.0, displacement={"y": 1}, window=("y", "displacement", 0.5, np.inf)),),
        outputs=(Output("y", displacement={"y": 1}),))
    assert check(windowed) is None
    two = PolynomialSystem(
        dofs=("x", "y"), mass=[[1.0, 0.0], [0.0, 1.0]], damping=[[0.2, 0.0], [0.0, 0.2]],
        stiffness=[[2.0, -1.0], [-1.0, 2.0]], inputs=(Input("u", forcing={"x": 1.0}),),
        terms=(Term(0.1, velocity={"x": 3}),), outputs=(Output("y", displacement={"y": 1}),))
    assert check(two) is None


def test_extrapolation_roots_and_fixed_point_of_a_linear_map():
    """Reduced-rank extrapolation on a linear 2-D map lands on its fixed point, and the root moduli used
    for the contraction rate agree with numpy's polynomial roots."""
    from ofrf.solve import _kernels as kern

    rng = np.random.default_rng(3)
    for m in range(1, 5):
        for _ in range(20):
            gamma = rng.normal(size=m + 1)
            expect = np.abs(np.roots(gamma[::-1])).max()
            assert abs(kern._max_root_modulus(gamma, m) - expect) < 1e-9 * max(1.0, expect)
    V = np.array([[1.0, 0.3], [0.2, 1.0]])
    A = V @ np.diag([0.9, -0.5]) @ np.linalg.inv(V)
    c = np.array([0.4, -1.0])
    x_fix = np.linalg.solve(np.eye(2) - A, c)
    x = [np.array([2.0, 3.0])]
    for _ in range(5):
        x.append(A @ x[-1] + c)
    hist = np.ascontiguousarray(np.array(x[-4:])[:, :, None])  # (depth 4, 2, 1 point)
    xs = np.empty(2)
    rate, ok = kern._rre_point(hist, 0, np.ones(2), 0.999, xs, np.empty((4, 2)), np.empty((2, 4)),
                               np.zeros((4, 4)), np.empty(4), np.empty(5))
    assert ok and abs(rate - 0.9) < 1e-9
    assert np.abs(xs - x_fix).max() < 1e-9
    # an expanding map (multiplier 1.2) is never extrapolated
    A2 = V @ np.diag([1.2, 0.5]) @ np.linalg.inv(V)
    x = [np.array([2.0, 3.0])]
    for _ in range(4):
        x.append(A2 @ x[-1] + c)
    hist = np.ascontiguousarray(np.array(x[-4:])[:, :, None])
    rate, ok = kern._rre_point(hist, 0, np.ones(2), 0.999, xs, np.empty((4, 2)), np.empty((2, 4)),
                               np.zeros((4, 4)), np.empty(4), np.empty(5))
    assert not ok and abs(rate - 1.2) < 1e-9


def test_output_harmonics_equal_the_projection_of_the_output_samples():
    """Outputs are formed in the harmonic domain (only the terms are evaluated at samples); that must
    equal projecting every output sampled over the period, for HB and time-domain states alike, with
    windowed terms, input-weighted outputs and accelerations from the equations of motion."""
    from ofrf.excitation import Multitone
    from ofrf.solve._evaluate import output_harmonics, output_samples
    from ofrf.solve.harmonics import aliasing_free_samples, project, sample_phases, synthesize

    two = PolynomialSystem(
        dofs=("x", "y"), mass=[[2.0, 0.0], [0.0, 1.0]], damping=[[0.3, -0.1], [-0.1, 0.2]],
        stiffness=[[3.0, -1.0], [-1.0, 2.0]],
        inputs=(Input("u", kind="displacement", forcing={"x": 3.0}, forcing_rate={"x": 0.3}),),
        terms=(Term(0.4, velocity={"x": 2}, name="sq"),
               Term(0.2, displacement={"x": 1, "y": 2}, acts_on="y", name="mix"),
               Term(1.0, displacement={"y": 1}, window=("y", "displacement", 0.0, np.inf), name="stop")),
        outputs=(Output("force", displacement={"x": 3.0}, velocity={"x": 0.3}, input={"u": -3.0},
                        input_rate={"u": -0.3}, terms={"sq": 1.0}),
                 Output("acc", acceleration={"y": 1.0}, input_acceleration={"u": 0.5}, terms={"*": 1.0}),
                 Output("rel", displacement={"x": 1.0, "y": -1.0})),
    )
    exc = Multitone([0.1, 0.03], [0.8, 1.6], [0.0, 0.5], input="u")
    num = two.numeric()
    spec = exc.spectrum(num)
    H = 9
    for method in ("hb", "time"):
        res = steady_state(two, exc, method=method, harmonics=H)
        assert res.all_converged
        Q = res.dof_harmonics[:, :, :H + 1]
        # harmonic-balance states: sampled at the aliasing-free count, q̈ = −(kω)²Q
        theta = sample_phases(aliasing_free_samples(H, num.max_degree))
        q, dq, ddq = (synthesize(Q, theta, spec.omega, d) for d in range(3))
        direct = project(output_samples(num, spec, theta, q, dq, ddq)[0], H, axis=2)
        Qf, fast = output_harmonics(num, spec, H, Q=res.dof_harmonics)
        assert np.array_equal(Qf, Q)
        assert np.abs(fast - direct).max() < 1e-12 * np.abs(direct).max()
        # time-domain samples: the dof harmonics are projected, q̈ comes from the equations of motion
        theta = sample_phases(64)
        q, dq = (synthesize(Q, theta, spec.omega, d) for d in range(2))
        direct = project(output_samples(num, spec, theta, q, dq)[0], H, axis=2)
        Qf, fast = output_harmonics(num, spec, H, samples=np.concatenate([q, dq], axis=2).transpose(0, 2, 1))
        assert np.abs(Qf - project(q, H, axis=1)).max() < 1e-14 * np.abs(Q).max()
        assert np.abs(fast - direct).max() < 1e-12 * np.abs(direct).max()
