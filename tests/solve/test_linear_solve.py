"""The kernels' dense LU (row chunks, partial pivoting), the decorators it relies on, and the truncation
check's predicted harmonics, each against an independent computation."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from numba import njit

from ofrf._jit import compile_vectorized, jit_decorator
from ofrf.solve import _kernels as kern
from ofrf.solve._backend import _interpreted_module
from ofrf.solve.evaluate import nonlinear_forces
from ofrf.excitation import Sine
from ofrf.solve._codes import HB_CONVERGED
from ofrf.solve.harmonic_balance import HarmonicBalance, linear_response
from ofrf.solve.harmonics import complex_to_real

from ..helpers import mixed_term_system


@njit
def _solve(A, b):
    """The compiled LU on a copy, from a kernel of the test's own (helpers have no Python entry)."""
    n = A.shape[0]
    Ap, Ap3 = kern._padded_matrix(n)
    for i in range(n):
        for j in range(n):
            Ap[i, j] = A[i, j]
    x = np.empty(n)
    ratio, sign = kern._lu_solve_sign(Ap, Ap3, b.copy(), x)
    return x, ratio, sign


def _matrix(n, seed):
    """A well-conditioned matrix whose small diagonal makes partial pivoting swap rows at most steps."""
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, n)) + 1e-3 * np.eye(n)


@pytest.mark.parametrize("n", [1, 2, 3, 8, 9, 15, 16, 17, 24, 45])
def test_chunked_lu_solves_as_numpy_does(n):
    A = _matrix(n, n)
    b = np.random.default_rng(100 + n).normal(size=n)
    x, ratio, sign = _solve(A, b)
    ref = np.linalg.solve(A, b)
    # tolerance: backward-stable elimination, κ(A) times rounding
    assert np.max(np.abs(x - ref)) <= 1e-12 * np.linalg.cond(A) * np.max(np.abs(ref))
    assert sign == np.linalg.slogdet(A)[0]
    assert 0.0 < ratio <= 1.0


@pytest.mark.parametrize("n", [5, 15, 17])
def test_interpreted_lu_gives_the_compiled_answer(n):
    A = _matrix(n, 7 * n)
    b = np.random.default_rng(n).normal(size=n)
    x, ratio, sign = _solve(A, b)
    interp = _interpreted_module()
    Ap, Ap3 = interp._padded_matrix(n)
    Ap[:, :n] = A
    xi = np.empty(n)
    ratio_i, sign_i = interp._lu_solve_sign(Ap, Ap3, b.copy(), xi)
    np.testing.assert_allclose(xi, x, rtol=1e-12, atol=1e-14)
    assert (sign_i, ratio_i) == pytest.approx((sign, ratio), rel=1e-12)


def test_singular_matrix_gives_zero_pivot_ratio_and_sign():
    A = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]])
    _, ratio, sign = _solve(A, np.ones(3))
    assert (ratio, sign) == (0.0, 0.0)


def test_helpers_without_reference_counts_cannot_allocate():
    plain = jit_decorator("kernels_under_test", helper=True)
    counted = jit_decorator("kernels_under_test", helper=True, allocates=True)

    @plain
    def bad(n):
        return np.empty(n)

    @counted
    def good(n):
        return np.ones(n)

    @njit
    def use_good(n):
        return good(n).sum()

    @njit
    def use_bad(n):
        return bad(n).sum()

    assert use_good(3) == 3.0
    from numba.core.errors import TypingError

    with pytest.raises(TypingError):
        use_bad(3)


def test_a_helper_generates_no_machine_code_of_its_own_and_its_callers_run_its_code():
    plain = jit_decorator("kernels_under_test", helper=True)

    @plain(cache=True)
    def affine(x, k):
        return k * x + 1.0

    @njit
    def caller(x):
        return affine(x, 3.0) + affine(-x, 0.5)

    assert caller(2.0) == 7.0 + 0.0
    (own,) = affine.overloads.values()
    (calling,) = caller.overloads.values()
    # the helper's optimised IR is what the caller linked, and only the caller's library holds machine code
    assert own.library.get_function(own.fndesc.llvm_func_name) is not None
    assert own.library.get_pointer_to_function(own.fndesc.llvm_func_name) == 0
    assert calling.library.get_pointer_to_function(calling.fndesc.llvm_func_name) != 0


def test_a_helper_optimised_by_callers_skips_its_own_module_optimisation_and_gives_the_same_numbers(monkeypatch):
    from numba.core import codegen

    optimised: list[str] = []
    base = codegen.CPUCodeLibrary._optimize_final_module

    def counting(library):
        optimised.append(library.name)
        base(library)

    monkeypatch.setattr(codegen.CPUCodeLibrary, "_optimize_final_module", counting)
    plain = jit_decorator("kernels_under_test", helper=True)

    @plain
    def alone(x, out):
        for i in range(x.size):
            out[i] = 0.5 * x[i] * x[i] - x[i]

    @plain(optimised_by_callers=True)
    def by_callers(x, out):
        for i in range(x.size):
            out[i] = 0.5 * x[i] * x[i] - x[i]

    @njit
    def caller(x):
        a, c = np.empty_like(x), np.empty_like(x)
        alone(x, a)
        by_callers(x, c)
        return a, c

    x = np.linspace(-2.0, 3.0, 11)
    a, c = caller(x)
    np.testing.assert_array_equal(a, 0.5 * x * x - x)
    np.testing.assert_array_equal(c, a)
    (own,) = by_callers.overloads.values()
    assert own.library.name not in optimised  # (its module went unoptimised into the caller's)
    assert alone.overloads and next(iter(alone.overloads.values())).library.name in optimised
    (calling,) = caller.overloads.values()
    assert calling.library.name in optimised


def test_compile_vectorized_compiles_on_an_empty_range_and_restores_the_setting():
    import numba

    before = numba.config.SLP_VECTORIZE

    @njit
    def fill(lo, hi, out):
        for i in range(lo, hi):
            out[i] = i

    out = np.full(4, -1.0)
    compile_vectorized(fill, out)
    assert fill.overloads and out.tolist() == [-1.0] * 4  # (compiled; the empty range ran nothing)
    assert numba.config.SLP_VECTORIZE == before

    def plain(lo, hi, out):  # (the interpreted copy's plain functions are left alone)
        raise AssertionError("called")

    compile_vectorized(plain, out)


def test_the_collector_is_paused_while_a_kernel_of_ofrf_compiles_and_only_then():
    """While numba compiles a function of an ``ofrf.`` module (nested compilations included) the cyclic
    collector is off; it is on again after, a failed compilation too, and other functions' compilations and
    a collector the caller disabled are left as they are."""
    import gc

    from numba.core import event
    from numba.core.errors import TypingError

    jit_decorator(kern.__name__)  # (installs the pause, once per process)
    seen: list[tuple[str, bool]] = []

    class Probe(event.Listener):  # (called after the pause's listener: registered later)
        def on_start(self, ev):
            seen.append((ev.data["dispatcher"].py_func.__name__, gc.isenabled()))

        def on_end(self, ev):
            pass

    def inner(x):
        return x + 1.0

    inner.__module__ = "ofrf.solve._probe"
    inner_jit = njit(inner)

    def kernel(x):
        return inner_jit(x) * 2.0

    def broken(x):
        return x + "text"

    def theirs(x):
        return x - 1.0

    kernel.__module__ = broken.__module__ = inner.__module__
    with event.install_listener("numba:compile", Probe()):
        assert njit(kernel)(1.0) == 4.0
        assert gc.isenabled()
        with pytest.raises(TypingError):
            njit(broken)(1.0)
        assert gc.isenabled()
        assert njit(theirs)(1.0) == 0.0
        theirs.__module__ = None  # (a function may have no module)
        assert njit(theirs)(2.0) == 1.0
        gc.disable()
        try:
            njit(inner)(2.0)
            assert not gc.isenabled()
        finally:
            gc.enable()
    assert seen == [("kernel", False), ("inner", False), ("broken", False), ("theirs", True), ("theirs", True),
                    ("inner", False)]


@pytest.mark.parametrize("H", [2, 5])
def test_predicted_harmonics_match_an_fft_of_the_forces(H):
    """The residual kernel's harmonics above H against numpy: samples of x, the model's forces, an FFT."""
    num = mixed_term_system().numeric()
    omega = 1.3
    rng = np.random.default_rng(H)
    x = 0.3 * rng.normal(size=(1, num.n, 2 * H + 1))
    got = HarmonicBalance()._neglected_forces(num, SimpleNamespace(omega=np.array([omega])), x, H)
    N = 64  # (more samples than any aliasing-free count here: an independent grid)
    theta = 2 * np.pi * np.arange(N) / N
    k = np.arange(1, H + 1)[:, None]
    a, b = x[0, :, 1::2], x[0, :, 2::2]
    q = x[0, :, :1] + a @ np.cos(k * theta) + b @ np.sin(k * theta)  # (n, N)
    dq = omega * (b * k.T) @ np.cos(k * theta) - omega * (a * k.T) @ np.sin(k * theta)
    f = nonlinear_forces(num, q.T[None], dq.T[None])[0]  # (N, n)
    F = np.fft.rfft(f, axis=0) / N  # two-sided coefficients, as real_to_complex's
    want = F[H + 1:H + 3].T
    np.testing.assert_allclose(got[0], want, rtol=0, atol=1e-12 * np.abs(F).max())


@pytest.mark.parametrize("tier", ["compiled", "interpreted"])
def test_newton_computes_the_truncation_checks_harmonics_in_its_pass(tier, monkeypatch):
    """The force harmonics above H that the Newton kernel computes at its converged points (the truncation
    check's, in the same pass) against the residual kernel's separate pass at the same solutions."""
    monkeypatch.setenv("OFRF_KERNELS", tier)
    num = mixed_term_system().numeric({"k2": np.linspace(0.2, 1.0, 6)})
    sp = Sine(0.8, 1.3).spectrum(num)
    H = 5
    hb = HarmonicBalance(harmonics=H)
    x, code, *_, tail = hb._newton(num, sp, complex_to_real(linear_response(num, sp, H)), H, tail=True)
    assert (code == HB_CONVERGED).all()
    separate = hb._neglected_forces(num, sp, x, H)
    assert np.abs(separate).max() > 0
    np.testing.assert_allclose(hb._neglected_forces(num, sp, x, H, tail), separate, rtol=0,
                               atol=1e-13 * np.abs(separate).max())
    # a point Newton did not solve (the continuation fallback's: NaN there) takes the separate pass
    tail[2] = np.nan
    mixed = hb._neglected_forces(num, sp, x, H, tail)
    np.testing.assert_allclose(mixed, separate, rtol=0, atol=1e-13 * np.abs(separate).max())
    assert np.isfinite(mixed).all()
