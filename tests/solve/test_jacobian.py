"""The analytic harmonic-balance Jacobian against central finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.model import Input, Output, Parameter, PolynomialSystem, Term
from ofrf.solve import _kernels as kern
from ofrf.solve.harmonics import aliasing_free_samples, fourier_tables

from ..helpers import mixed_term_system
from . import kernel_entries


def residual(num, x, H, omega, want_jac):
    """The compiled residual (and Jacobian) at one point, through the kernels' batch entry."""
    n = num.n
    N = aliasing_free_samples(H, num.max_degree)
    cosT, sinT = fourier_tables(2 * H, N)
    L = 2 * H + 1
    Fext = np.zeros((1, n, L))
    Fext[0, 0, 1] = 1.0
    R, J = kern.hb_residual_batch(np.ascontiguousarray(x)[None], np.array([float(omega)]), num.M[:1], num.C[:1],
                                  num.K[:1], num.W[:1], num.coef[:1], num.acts[:1], num.pd, num.pv, num.win, Fext,
                                  cosT, sinT, H, bool(want_jac), False)
    return R[0].copy(), J[0].copy()


@pytest.mark.parametrize("H", [1, 4, 7])
def test_jacobian_matches_finite_differences(H):
    num = mixed_term_system().numeric()
    rng = np.random.default_rng(H)
    x = 0.3 * rng.normal(size=(2, 2 * H + 1))
    omega = 1.3
    _, J = residual(num, x, H, omega, True)
    eps = 1e-6
    Jfd = np.empty_like(J)
    flat = x.reshape(-1)
    for i in range(flat.size):
        xp, xm = flat.copy(), flat.copy()
        xp[i] += eps
        xm[i] -= eps
        Rp, _ = residual(num, xp.reshape(x.shape), H, omega, False)
        Rm, _ = residual(num, xm.reshape(x.shape), H, omega, False)
        Jfd[:, i] = (Rp - Rm) / (2 * eps)
    assert np.max(np.abs(J - Jfd)) < 1e-7 * np.max(np.abs(J))


def test_newton_converges_quadratically(two_dof):
    """From a good start the residual falls quadratically: few iterations to 1e-11."""
    from ofrf.excitation import BaseSine
    from ofrf.solve import steady_state

    exc = BaseSine(0.02, 8.0)
    ref = steady_state(two_dof, exc, harmonics=9)
    start = ref.dof_harmonics * (1 + 1e-3)
    again = steady_state(two_dof, exc, harmonics=9, initial=start)
    assert again.all_converged
    assert again.iterations[0] <= 3


@pytest.mark.parametrize("H", [5, 30])
def test_singular_jacobian_is_reported_by_both_linear_solvers(H):
    """An undamped oscillator driven at its natural frequency (c3 = 0): the k = 1 block is singular.
    H = 5 (11 unknowns) goes through the compiled LU, H = 30 (61) through LAPACK; both say so."""
    from ofrf.excitation import Sine
    from ofrf.solve import steady_state
    from ofrf.status import Status

    assert (2 * 5 + 1) <= kern._LAPACK_UNKNOWNS < 2 * 30 + 1
    s = PolynomialSystem(
        dofs=("y",), mass=1.0, damping=0.0, stiffness=4.0, inputs=(Input("u", forcing={"y": 1.0}),),
        terms=(Term("c3", velocity={"y": 3}, name="cubic"),), outputs=(Output("y", displacement={"y": 1}),),
        parameters=(Parameter("c3", 0.0),),
    )
    r = steady_state(s, Sine(1.0, 2.0), harmonics=H, stability=False)
    assert r.status[0] is Status.ILL_CONDITIONED
    assert "singular Jacobian" in r.message[0]
    # away from resonance the same large system solves, with a sensible conditioning indicator
    ok = steady_state(s.with_values(c3=0.1), Sine(1.0, 1.5), harmonics=H, stability=False)
    assert ok.status[0] is Status.UNCHECKED  # solved; its stability was not asked for
    assert "stability not checked" in ok.message[0]
    assert 1e-12 < ok.details["min_pivot_ratio"][0] <= 1.0


@pytest.mark.parametrize("tier", ["compiled", "interpreted"])
def test_the_lapack_solve_solves_and_flags_a_singular_matrix(tier):
    """``_lapack_solve`` (LAPACK's dgesv by its SciPy symbol when compiled, numpy's LAPACK interpreted): the
    solution of a random system of 100 unknowns to rounding, the conditioning ratio in (0, 1], a zero matrix
    and a matrix with a zero column flagged by 0; the matrix and right-hand side are left as they were."""
    from ofrf.solve._backend import kernel_tier, kernels

    with kernel_tier(tier):
        k = kernels(1 if tier == "interpreted" else 10**6)
    assert (k.__name__ == kern.__name__) == (tier == "compiled")
    rng = np.random.default_rng(3)
    A = rng.normal(size=(100, 100)) + 10.0 * np.eye(100)
    b = rng.normal(size=100)
    A0, b0, out = A.copy(), b.copy(), np.empty(100)
    lapack_solve = kernel_entries.lapack_solve if tier == "compiled" else k._lapack_solve
    ratio = lapack_solve(A, b, out)
    assert np.array_equal(A, A0) and np.array_equal(b, b0)
    assert 0.0 < ratio <= 1.0
    np.testing.assert_allclose(A @ out, b, rtol=0, atol=1e-12 * np.abs(b).max())
    assert lapack_solve(np.zeros((60, 60)), np.ones(60), np.empty(60)) == 0.0
    S = rng.normal(size=(60, 60))
    S[:, 7] = 0.0  # (an exactly zero pivot whatever the elimination's order)
    assert lapack_solve(S, np.ones(60), np.empty(60)) == 0.0
