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
from . import kernel_entries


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
        assert np.all(np.isnan(td.dof_harmonics[0]))  # no orbit is reported: NaN, never zeros
        assert np.isnan(td.amplitude()[0]) and np.isnan(td.rms()[0]) and np.isnan(td.peak()[0])


def test_extrapolated_state_that_escapes_is_undone(m2):
    """M2 with a strong v² term (stable orbits with a bounded basin): an extrapolation from a window that
    still holds the first period from rest lands outside the basin and the response escapes within a
    period. The state it replaced is restored, and the point settles on the same orbit as plain
    integration. (From rest the first period is left out of the window, so this window is built here by
    starting from a zero state given as an orbit.)"""
    from ofrf.solve.forcing import forcing_coefficients
    from ofrf.solve.harmonic_balance import linear_response

    vals = {"a": np.array([3070.7, 3313.1, 3515.2, 4000.0]), "b": np.array([727.3, 1010.1, 1252.5, 1858.6])}
    numeric = m2.numeric(vals)
    spectrum = BaseSine(0.05, 7.6).spectrum(numeric)
    Fk = forcing_coefficients(spectrum, numeric, spectrum.max_harmonic)
    Q_lin = linear_response(numeric, spectrum, spectrum.max_harmonic, forcing=Fk)
    qscale = (np.abs(Q_lin[:, :, 0]) + 2.0 * np.abs(Q_lin[:, :, 1:]).sum(axis=2)).max(axis=1)
    opts = dict(steps_per_period=32, tol=1e-7, harmonics=8, max_periods=300)
    y0 = np.zeros((4, 2))
    code, periods, _, samples, _ = TimeDomain(**opts)._rk4(numeric, spectrum, Fk, y0, qscale, rest=False, given=True)
    code_p, periods_p, _, samples_p, _ = TimeDomain(extrapolate=False, **opts)._rk4(numeric, spectrum, Fk, y0,
                                                                                    qscale, rest=False, given=True)
    assert np.all(code == 0) and np.all(code_p == 0), (code, code_p)
    assert np.all(periods < periods_p)
    size = np.abs(samples_p).max(axis=2, keepdims=True)
    assert np.all(np.abs(samples - samples_p) < 1e-5 * size)  # (q, q̇) each relative to its own size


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
    assert np.all(np.isnan(td.dof_harmonics[0]))  # not periodic: no orbit is reported
    short = steady_state(s, BaseSine(0.05, 7.6), method="time", steps_per_period=32, harmonics=8, tol=1e-5,
                         max_periods=5, extrapolate=False)
    assert short.status[0] is Status.NOT_PERIODIC and np.all(np.isnan(short.dof_harmonics[0]))


def test_extrapolate_option_is_checked():
    with pytest.raises(SolverOptionError, match="extrapolate"):
        TimeDomain(extrapolate="yes")


def _m2_case():
    from ofrf.model import quarter_car_1dof

    vals = {"a": np.array([0.0, 1882.0, 4000.0, 3000.0, 4000.0]), "b": np.array([0.0, 1641.0, 4000.0, 0.0, 0.0])}
    return quarter_car_1dof(), BaseSine(0.05, 7.6), vals, False, True  # (mixed monomials, diverging points)


def _m1_case():
    from ofrf.model import sdof_nondimensional

    # a (y' + b y)^3: every cubic monomial, those with a power of y included (b != 0)
    vals = {"a": np.array([3.89, 3.89, 0.5, 2.0]), "b": np.array([-0.77, 0.0, 0.9, -0.3])}
    return sdof_nondimensional(form="ab"), Sine(0.3, 1.2), vals, True, False


@pytest.mark.parametrize("case", [_m2_case, _m1_case], ids=["M2 damper in v", "M1 mixed monomials"])
def test_fused_single_dof_step_matches_the_generic_step(monkeypatch, case):
    """The fused RK4 step (one polynomial in (q, q̇); for a damper polynomial in q̇ alone, the loop that
    skips the monomials with a power of q) and the generic term-by-term step give the same orbits,
    periods and verdicts, diverging points included."""
    from ofrf.solve import _kernels as kern
    from ofrf.solve import time_domain

    system, exc, vals, mixed, diverging = case()
    opts = dict(method="time", steps_per_period=64, tol=1e-8, max_periods=300)
    fused = steady_state(system, exc, values=vals, **opts)
    P = time_domain._cubic_polynomial(system.numeric(vals))
    assert P is not None
    assert np.any(P[list(kern._CUBIC_MIXED)] != 0) == mixed  # which of the two loops the fused step takes
    monkeypatch.setattr(time_domain, "_cubic_polynomial", lambda numeric: None)
    generic = steady_state(system, exc, values=vals, **opts)
    assert list(fused.status) == list(generic.status)
    assert Status.CONVERGED in list(fused.status)
    assert (Status.DIVERGING in list(fused.status)) == diverging
    assert np.array_equal(fused.iterations, generic.iterations)
    ok = fused.converged
    out = system.output_names[0]
    assert rel_err(fused.harmonics(out)[ok], generic.harmonics(out)[ok]) < 1e-10


@pytest.mark.parametrize("fused", [True, False], ids=["fused step", "generic step"])
def test_forcing_shared_by_every_point_gives_the_per_point_results(monkeypatch, fused):
    """A batch whose points all have the same forcing (here over the damper's a, b) passes one forcing row
    to the kernel; the same points in a batch where the forcing differs (one more point of another mass)
    take the per-point forcing. Statuses, periods and harmonics agree, diverging points included."""
    from ofrf.model import quarter_car_1dof
    from ofrf.solve import _kernels as kern
    from ofrf.solve import time_domain

    if not fused:
        monkeypatch.setattr(time_domain, "_cubic_polynomial", lambda numeric: None)
    rows = []
    run = kern.td_run

    def spy(*args):
        rows.append(args[2].shape[0])  # the forcing rows the kernel is given
        return run(*args)

    monkeypatch.setattr(kern, "td_run", spy)
    system, exc = quarter_car_1dof(), BaseSine(0.05, 7.6)
    a = np.array([0.0, 1882.0, 4000.0, 3000.0])
    b = np.array([0.0, 1641.0, 4000.0, 0.0])
    opts = dict(method="time", steps_per_period=64, tol=1e-8, max_periods=300)
    shared = steady_state(system, exc, values={"a": a, "b": b}, **opts)
    wide = steady_state(system, exc, values={"a": np.append(a, 1882.0), "b": np.append(b, 1641.0),
                                             "m": np.array([290.0] * 4 + [350.0])}, **opts)
    assert rows == [1, 5]
    assert list(shared.status) == list(wide.status)[:4]
    assert Status.CONVERGED in list(shared.status) and Status.DIVERGING in list(shared.status)
    assert np.array_equal(shared.iterations, wide.iterations[:4])
    ok = shared.converged
    for out in system.output_names:
        assert rel_err(shared.harmonics(out)[ok], wide.harmonics(out)[:4][ok]) < 1e-12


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


def _secant(X, F, first=0, scale=None, max_rate=0.999):
    """Call the general multisecant step on pairs ``X, F (depth, s)`` of one point."""
    depth, ns = X.shape
    xs = np.empty(ns)
    rate, ok = kernel_entries.secant_point(np.ascontiguousarray(X[:, :, None]), np.ascontiguousarray(F[:, :, None]),
                                           first, depth, 0, np.ones(ns) if scale is None else scale, max_rate, xs,
                                           np.empty((depth, 2 * ns)), np.empty((ns, 2 * depth)),
                                           np.zeros((depth, depth)), np.zeros((3, depth, depth)), np.empty(depth),
                                           np.empty(depth))
    return rate, ok, xs


def test_secant_extrapolation_lands_on_the_fixed_point_of_a_linear_map():
    """The multisecant step on an affine map lands on its fixed point, from consecutive iterates or from
    unrelated pairs alike, and its rate is the map's spectral radius; an expanding map is never
    extrapolated. The closed form for a single dof makes the same decisions with the same numbers."""
    rng = np.random.default_rng(3)
    for m in range(1, 5):
        for _ in range(20):
            A = rng.normal(size=(m, m))
            expect = np.abs(np.linalg.eigvals(A)).max()
            rate = kernel_entries.spectral_radius(A.copy(), m, np.empty((m, m)), 1e-10)
            assert expect <= rate * (1 + 1e-12) and rate - expect < 1e-8 * max(1.0, expect)  # an upper bound
    for ns, multipliers in ((2, [0.9, -0.5]), (4, [0.8, -0.6, 0.3, 0.1])):
        V = np.eye(ns) + 0.3 * rng.normal(size=(ns, ns))
        A = V @ np.diag(multipliers) @ np.linalg.inv(V)
        c = rng.normal(size=ns)
        x_fix = np.linalg.solve(np.eye(ns) - A, c)
        x = [rng.normal(size=ns)]
        for _ in range(ns + 1):
            x.append(A @ x[-1] + c)
        x = np.array(x)
        # the rate: closed form for 2 states; above, an upper bound to 1e-5 (:func:`_spectral_radius`)
        rtol = 1e-9 if ns == 2 else 1e-4
        rate, ok, xs = _secant(x[:-1], np.diff(x, axis=0))  # consecutive iterates (reduced-rank extrap.)
        assert ok and abs(rate - max(np.abs(multipliers))) < rtol
        assert np.abs(xs - x_fix).max() < 1e-9 * np.abs(x_fix).max()
        X = rng.normal(size=(ns + 1, ns))  # unrelated starts: the pairs stay valid across jumps
        F = X @ A.T + c - X
        rate, ok, xs = _secant(X, F)
        assert ok and abs(rate - max(np.abs(multipliers))) < rtol
        assert np.abs(xs - x_fix).max() < 1e-9 * np.abs(x_fix).max()
        A2 = V @ np.diag([1.2] + multipliers[1:]) @ np.linalg.inv(V)  # one multiplier outside the unit circle
        F2 = X @ A2.T + c - X
        rate, ok, _ = _secant(X, F2)
        assert not ok and abs(rate - 1.2) < 1e-9
    # single dof: closed form against the general routine, ring order included, on well-conditioned pairs
    xs2, rate2, ok2 = np.empty((2, 1)), np.empty(1), np.empty(1, dtype=bool)
    lanes = []
    for trial in range(200):
        X = rng.normal(size=(3, 2))
        F = rng.normal(size=(3, 2)) * 10.0 ** rng.uniform(-6, 0)
        if trial % 2:  # the newest two residuals nearly parallel: degree 1 fits
            F[1] = F[2] * rng.uniform(1.5, 5.0) + 1e-6 * np.abs(F[2]).max() * rng.normal(size=2)
        scale = rng.uniform(0.5, 2.0, size=2)
        first = int(rng.integers(0, 3))
        order = [(first + i) % 3 for i in range(3)]
        Xr, Fr = np.empty_like(X), np.empty_like(F)
        Xr[order], Fr[order] = X, F  # ring slots, oldest at ``first``
        rate, ok, xs = _secant(Xr, Fr, first, scale)
        kernel_entries.secant_lanes2(np.ascontiguousarray(Xr[:, :, None]), np.ascontiguousarray(Fr[:, :, None]),
                                     first, scale[:1], scale[1:], 0.999, 1, xs2, rate2, ok2)
        assert ok == ok2[0] and np.isfinite(rate) == np.isfinite(rate2[0])
        if np.isfinite(rate):
            assert abs(rate2[0] - rate) <= 1e-9 * max(1.0, rate)
            assert np.abs(xs2[:, 0] - xs).max() <= 1e-9 * np.abs(xs).max()
        lanes.append((X, F, scale, rate2[0], ok2[0], xs2[:, 0].copy()))
    # all the trials at once, one per point (the vectorised loop), oldest pair in slot 0: the same decisions
    Xl, Fl, Sl = (np.ascontiguousarray(np.moveaxis(np.array([t[i] for t in lanes]), 0, -1)) for i in range(3))
    xsl, ratel, okl = np.empty((2, len(lanes))), np.empty(len(lanes)), np.empty(len(lanes), dtype=bool)
    kernel_entries.secant_lanes2(Xl, Fl, 0, Sl[0].copy(), Sl[1].copy(), 0.999, len(lanes), xsl, ratel, okl)
    one = np.array([t[3] for t in lanes])
    assert np.array_equal(okl, [t[4] for t in lanes]) and np.array_equal(np.isfinite(ratel), np.isfinite(one))
    assert okl.sum() > 30 and np.abs(ratel - one)[np.isfinite(one)].max() <= 1e-12
    assert np.all([np.abs(xsl[:, i] - t[5]).max() <= 1e-12 * np.abs(t[5]).max() for i, t in enumerate(lanes) if t[4]])


def test_output_harmonics_equal_the_projection_of_the_output_samples():
    """Outputs are formed in the harmonic domain (only the terms are evaluated at samples); that must
    equal projecting every output sampled over the period, for HB and time-domain states alike, with
    windowed terms, input-weighted outputs and accelerations from the equations of motion."""
    from ofrf.excitation import Multitone
    from ofrf.solve.evaluate import output_harmonics, output_samples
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
        X = np.concatenate([q, dq], axis=2).transpose(0, 2, 1)
        Qf, fast = output_harmonics(num, spec, H, samples=X)
        assert np.abs(Qf - project(q, H, axis=1)).max() < 1e-14 * np.abs(Q).max()
        assert np.abs(fast - direct).max() < 1e-12 * np.abs(direct).max()
        # a subset of the outputs (without the terms or the accelerations where none of them needs those)
        # gives exactly the same rows, in the order asked for, and the same dof harmonics
        for index in ([2], [0], [1, 2], [2, 0]):
            for kw in ({"Q": res.dof_harmonics}, {"samples": X}):
                full = output_harmonics(num, spec, H, **kw)
                part = output_harmonics(num, spec, H, outputs=index, **kw)
                assert np.array_equal(part[0], full[0]) and np.array_equal(part[1], full[1][:, index])


@pytest.mark.parametrize("fused", [True, False])
@pytest.mark.parametrize("start", ["rest", "linear"])
def test_coarse_transient_reaches_the_full_resolution_orbit_with_fewer_steps(monkeypatch, fused, start):
    """The transient up to the first extrapolation at half resolution, then a chord step: the same statuses
    and the same orbit as the plain run (both within ``tol`` of it), on M2 from mildly to strongly nonlinear
    dampers and a non-dissipative one that diverges, with fewer RK4 steps (from rest, 15 % fewer or more)."""
    from ofrf.model import quarter_car_1dof
    from ofrf.solve import time_domain

    if not fused:
        monkeypatch.setattr(time_domain, "_cubic_polynomial", lambda numeric: None)
    system, exc = quarter_car_1dof(), BaseSine(0.05, 7.6)
    a = np.array([0.0, 500.0, 1882.0, 4000.0, 3000.0, 2500.0, 4000.0])
    b = np.array([0.0, 0.0, 1641.0, 4000.0, 0.0, 300.0, 1000.0])
    opts = dict(method="time", steps_per_period=64, tol=1e-8, max_periods=300, start=start)
    coarse = steady_state(system, exc, values={"a": a, "b": b}, **opts)
    plain = steady_state(system, exc, values={"a": a, "b": b}, coarse_transient=False, **opts)
    assert list(coarse.status) == list(plain.status)
    assert Status.DIVERGING in list(coarse.status) and coarse.converged.sum() >= 5
    ok = coarse.converged
    for out in system.output_names:
        assert rel_err(coarse.harmonics(out)[ok], plain.harmonics(out)[ok]) < 1e-7
    # RK4 steps per point: the coarse periods (skip + 2n + 1 of them) take half the steps
    n_coarse = (1 if start == "rest" else 0) + 3
    steps_coarse = 64 * (coarse.iterations[ok] - n_coarse / 2)
    steps_plain = 64 * plain.iterations[ok]
    # (from the linear response the plain run has less transient left to shorten)
    assert steps_coarse.sum() < (0.85 if start == "rest" else 0.95) * steps_plain.sum(), (coarse.iterations,
                                                                                         plain.iterations)


def test_coarse_period_that_escapes_restarts_at_full_resolution():
    """y'' + 5y' + y = sin t with 16 steps per period: the fast mode (λ = -4.79) is within RK4's stability
    at h = 2π/16 (λh = -1.9) but not at 2h. Every coarse period escapes; the point then restarts from
    rest at full resolution and gives exactly the plain run, four periods later."""
    sys_ = PolynomialSystem(
        dofs=("y",), mass=1.0, damping=5.0, stiffness=1.0,
        inputs=(Input("u", forcing={"y": 1.0}),),
        terms=(Term("c3", velocity={"y": 3}, name="cubic"),),
        outputs=(Output("y", displacement={"y": 1}),),
        parameters=(Parameter("c3", 0.01),),
    )
    opts = dict(method="time", steps_per_period=16, harmonics=7, tol=1e-9, max_periods=200)
    coarse = steady_state(sys_, Sine(1.0, 1.0), **opts)
    plain = steady_state(sys_, Sine(1.0, 1.0), coarse_transient=False, **opts)
    assert coarse.status[0] is Status.CONVERGED and plain.status[0] is Status.CONVERGED
    assert coarse.iterations[0] == plain.iterations[0] + 4
    assert rel_err(coarse.harmonics("y")[0], plain.harmonics("y")[0]) < 1e-12


def test_coarse_transient_is_not_used_from_a_given_orbit():
    """A run that starts on a given orbit (near the full-resolution one already) integrates every period
    at full resolution: the option changes nothing."""
    from ofrf.model import quarter_car_1dof

    system, exc = quarter_car_1dof(), BaseSine(0.05, 7.6)
    vals = {"a": np.array([1882.0, 500.0]), "b": np.array([1641.0, 1000.0])}
    hb = steady_state(system, exc, values=vals, harmonics=5)
    assert hb.all_converged
    opts = dict(method="time", steps_per_period=64, tol=1e-8, initial=hb, values=vals)
    on = steady_state(system, exc, **opts)
    off = steady_state(system, exc, coarse_transient=False, **opts)
    assert on.all_converged
    assert np.array_equal(on.iterations, off.iterations)
    assert np.array_equal(on.harmonics("transmitted_force"), off.harmonics("transmitted_force"))


def test_coarse_transient_option_is_checked():
    with pytest.raises(SolverOptionError, match="coarse_transient"):
        TimeDomain(coarse_transient=1)


def test_an_escape_after_an_extrapolation_is_not_a_divergence():
    """M1 at (a, b) = (10, -0.95) has a softening cubic part: a multisecant jump can leave the bounded
    orbit's basin, and the trajectory from there escapes some periods later. That says nothing of the
    system: the point restarts from rest without extrapolation and settles (as plain integration does)."""
    from ofrf import Sine, sdof_nondimensional, steady_state

    m1 = sdof_nondimensional(form="ab")
    vals = {"a": 10.0, "b": -0.95}
    plain = steady_state(m1, Sine(0.2, 1.0), values=vals, method="time", steps_per_period=1024, extrapolate=False,
                         max_periods=20000)
    fast = steady_state(m1, Sine(0.2, 1.0), values=vals, method="time", steps_per_period=1024)
    assert plain.status[0].value == "converged" and fast.status[0].value == "converged"
    assert abs(fast.mean("displacement")[0] - plain.mean("displacement")[0]) < 1e-8
