"""Floquet stability of harmonic-balance orbits."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.excitation import BaseSine, Sine
from ofrf.solve import steady_state
from ofrf.status import Status


def test_linear_multipliers_closed_form(m2):
    """For a linear system the multipliers are exp(λ T) with λ the eigenvalues of the state matrix."""
    m, k, c = 290.0, 16812.0, 937.2
    w = 7.6
    lam = np.roots([m, c, k])
    expected = np.sort_complex(np.exp(lam * 2 * np.pi / w))
    # RK4 on the variational equation: relative error ~ (2π/steps)^4
    for steps, rtol in ((128, 1e-6), (1024, 1e-10)):
        res = steady_state(m2, BaseSine(0.05, w), floquet_steps=steps)
        got = np.sort_complex(res.floquet_multipliers[0])
        np.testing.assert_allclose(got, expected, rtol=rtol)


def test_non_dissipative_damper_is_unstable(m2):
    """a = 4000, b = 0: the damper pushes for v < -c/a; HB converges to an orbit that is unstable."""
    s = m2.with_values(a=4000.0, b=0.0)
    hb = steady_state(s, BaseSine(0.05, 7.6))
    assert hb.status[0] is Status.UNSTABLE
    assert "unstable" in hb.message[0]
    assert np.abs(hb.floquet_multipliers[0]).max() > 1.5
    # the orbit does satisfy the balance equations
    assert hb.residual[0] < 1e-10
    # from rest the time domain does not settle on it: it reports divergence
    td = steady_state(s, BaseSine(0.05, 7.6), method="time")
    assert td.status[0] is Status.DIVERGING
    assert "diverging" in td.message[0]
    # started exactly on the unstable orbit it still leaves it
    td2 = steady_state(s, BaseSine(0.05, 7.6), method="time", initial=hb, tol=1e-10)
    assert td2.status[0] is not Status.CONVERGED or abs(
        td2.amplitude("transmitted_force")[0] - hb.amplitude("transmitted_force")[0]
    ) > 1e-3 * hb.amplitude("transmitted_force")[0]


def test_stable_points_are_marked_stable(m2):
    res = steady_state(m2, BaseSine(0.05, 7.6),
                       values={"a": np.array([1882.0, 3800.0]), "b": np.array([1641.0, 4000.0])})
    assert res.all_converged
    assert np.all(np.abs(res.floquet_multipliers).max(axis=1) < 1.0)
    assert all(m.endswith("; stable") for m in res.message)  # ("stable" alone would match "unstable")


def test_hardening_duffing_three_branches():
    """y'' + 0.05 y' + y + 0.1 y^3 = 0.5 sin(1.4 t) has three periodic solutions: HB finds each from a
    different start; the middle one is unstable, the outer ones stable (confirmed by the time domain)."""
    from ofrf.model import Input, Output, Parameter, PolynomialSystem, Term

    duff = PolynomialSystem(
        dofs=("y",), mass=1, damping=0.05, stiffness=1,
        inputs=(Input("u", forcing={"y": 1}),),
        terms=(Term("k3", displacement={"y": 3}),),
        outputs=(Output("y", displacement={"y": 1}),),
        parameters=(Parameter("k3", 0.1),),
    )
    exc = Sine(0.5, 1.4)
    amp, ph = np.meshgrid(np.linspace(0.2, 5.0, 13), np.linspace(0, 2 * np.pi, 8, endpoint=False))
    Q = np.zeros((amp.size, 1, 2), dtype=complex)
    Q[:, 0, 1] = (amp * np.exp(1j * ph)).ravel() / 2
    guesses = {"k3": np.full(amp.size, 0.1)}
    r = steady_state(duff, exc, values=guesses, initial=Q, continuation="none")
    branches = {}
    for a, st in zip(r.amplitude("y"), r.status):
        if st in (Status.CONVERGED, Status.UNSTABLE):
            branches.setdefault(round(float(a), 5), set()).add(st)
    amps = sorted(branches)
    assert len(amps) == 3, branches
    assert [branches[a] for a in amps] == [{Status.CONVERGED}, {Status.UNSTABLE}, {Status.CONVERGED}]
    # single-harmonic balance (independent, approximate): [(1 - Ω² + ¾k3A²)² + (cΩ)²] A² = F²
    W, c, k3, F = 1.4, 0.05, 0.1, 0.5
    roots = np.roots([(0.75 * k3) ** 2, 2 * 0.75 * k3 * (1 - W**2), (1 - W**2) ** 2 + (c * W) ** 2, -(F**2)])
    approx = np.sort(np.sqrt(roots[np.abs(roots.imag) < 1e-9].real))
    np.testing.assert_allclose(amps, approx, rtol=0.02)
    # the time domain from rest settles on the lower branch, from near the upper one on the upper branch
    lower = steady_state(duff, exc, method="time", tol=1e-10)
    assert lower.amplitude("y")[0] == pytest.approx(amps[0], rel=1e-6)
    Qu = np.zeros((1, 1, 2), dtype=complex)
    top = np.flatnonzero(np.isclose(r.amplitude("y"), amps[2], rtol=1e-5) & r.converged)[0]
    Qu[0, 0, 1] = 0.95 * r.harmonics("y")[top, 1]
    upper = steady_state(duff, exc, method="time", initial=Qu, tol=1e-10)
    assert upper.amplitude("y")[0] == pytest.approx(amps[2], rel=1e-6)


def test_closed_form_2x2_eigenvalues_match_lapack():
    """The one-dof fast path: real, complex, repeated and nearly singular 2×2 monodromy matrices."""
    from ofrf.solve.harmonic_balance import _eigvals_2x2

    rng = np.random.default_rng(0)
    A = rng.normal(size=(2000, 2, 2))
    A[:5] = [[1.0, 0.0], [0.0, 1e-17]]
    A[5:10] = [[0.3, 1.0], [-1e-3, 0.3]]
    A[10:15] = [[0.5, 0.0], [0.0, 0.5]]
    got, ref = _eigvals_2x2(A), np.linalg.eigvals(A)
    err = np.minimum(np.abs(got - ref).max(axis=1), np.abs(got - ref[:, ::-1]).max(axis=1))
    assert err.max() < 1e-12 * np.abs(ref).max()


def test_non_finite_multipliers_leave_the_orbit_unchecked(m2, monkeypatch):
    """A converged orbit whose monodromy overflowed is neither stable nor unstable: its numbers stay (they
    solve the balance equations), its status says that stability was not checked, and why."""
    from ofrf.solve.harmonic_balance import HarmonicBalance

    floquet = HarmonicBalance._floquet

    def overflowing(self, numeric, spectrum, x, H):
        mu = floquet(self, numeric, spectrum, x, H)
        mu[1] = np.nan
        return mu

    monkeypatch.setattr(HarmonicBalance, "_floquet", overflowing)
    res = steady_state(m2, BaseSine(0.05, 7.6), harmonics=5,
                       values={"a": np.array([1882.0, 3800.0, 0.0]), "b": np.array([1641.0, 4000.0, 0.0])})
    assert [str(s) for s in res.status] == ["converged", "unchecked", "converged"]
    assert res.message[1].endswith("stability not checked: its Floquet multipliers are not finite")
    assert res.message[0] == res.message[2] == "harmonic balance converged (H=5); stable"
    assert np.isfinite(res.dof_harmonics[1]).all() and res.residual[1] < 1e-10


def test_max_over_a_short_last_axis_is_numpys():
    """The elementwise maxima that replace numpy's per-row reduction give its values, NaN included."""
    from ofrf.solve.harmonic_balance import _max_last

    a = np.random.default_rng(1).normal(size=(50, 3, 7))
    a[4, 1, 2] = np.nan
    a[7, 0, 0] = -np.inf
    np.testing.assert_array_equal(_max_last(a), a.max(axis=-1))
    np.testing.assert_array_equal(_max_last(a[..., :1]), a[..., 0])


def _variational_monodromy(Q, w, state_matrix):
    """Φ(T) of ``Φ' = A(t) Φ`` along the orbit ``y(t) = Q_0 + 2 Re Σ_k Q_k e^{ikωt}`` by DOP853 (rtol 1e-12):
    the reference of the kernels' RK4, from the orbit's harmonics alone."""
    from scipy.integrate import solve_ivp

    k = np.arange(Q.size)

    def rhs(t, z):
        e = np.exp(1j * k * w * t)
        y = (Q[0] + 2 * np.sum(Q[1:] * e[1:])).real
        v = (2 * np.sum(1j * k[1:] * w * Q[1:] * e[1:])).real
        return (state_matrix(y, v) @ z.reshape(2, 2)).ravel()

    sol = solve_ivp(rhs, (0.0, 2 * np.pi / w), np.eye(2).ravel(), method="DOP853", rtol=1e-12, atol=1e-14)
    return sol.y[:, -1].reshape(2, 2)


@pytest.mark.parametrize("tier", ["compiled", "interpreted"])
def test_one_dof_monodromy_matches_a_dop853_variational_integration(tier):
    """The one-dof monodromy (its RK4 held in scalars, whole tiles of state matrices, a last chunk of 6
    points) against DOP853 on the hand-written variational equation of a Duffing oscillator with a cubic
    spring and a cubic damper: y'' + 0.05 y' + y + k3 y³ + 0.02 y'³ = 0.3 sin(0.8 t), 70 values of k3."""
    from ofrf.model import Input, Output, Parameter, PolynomialSystem, Term
    from ofrf.solve._backend import kernel_tier

    duff = PolynomialSystem(
        dofs=("y",), mass=1, damping=0.05, stiffness=1,
        inputs=(Input("u", forcing={"y": 1}),),
        terms=(Term("k3", displacement={"y": 3}), Term("c3", velocity={"y": 3})),
        outputs=(Output("y", displacement={"y": 1}),),
        parameters=(Parameter("k3", 0.1), Parameter("c3", 0.02)),
    )
    k3 = np.linspace(0.0, 0.3, 70)
    w = 0.8
    with kernel_tier(tier):
        res = steady_state(duff, Sine(0.3, w), values={"k3": k3}, harmonics=9, floquet_steps=1024)
    assert all(s is Status.CONVERGED for s in res.status)
    for b in range(0, 70, 3 if tier == "compiled" else 23):
        Phi = _variational_monodromy(
            res.dof_harmonics[b, 0], w, lambda y, v: np.array([[0.0, 1.0], [-1.0 - 3 * k3[b] * y * y, -0.05 - 0.06 * v * v]]))
        ref, got = np.linalg.eigvals(Phi), res.floquet_multipliers[b]
        # RK4's error at 1024 steps per period, (2π/1024)⁴ ~ 1e-9, well above the orbit's truncation error
        # (real and imaginary parts sorted apart: a conjugate pair's real parts differ in their last bits)
        for part in (np.real, np.imag):
            np.testing.assert_allclose(np.sort(part(got)), np.sort(part(ref)), rtol=0, atol=1e-8)
