"""Compiled kernels (numba, ``cache=True``) shared by the steady-state solvers.

Conventions
-----------
Real harmonic coefficients of a signal, ``x = [a0, a1, b1, ..., aH, bH]``
(length ``2H+1``): ``q(θ) = a0 + Σ a_k cos kθ + b_k sin kθ``, ``θ = ωt``.

Nonlinear terms are described by ``coef (nt,)``, powers ``pd, pv (nt, nc)``,
windows ``win (nt, 4)``, coordinate weights ``W (nc, n)`` and generalised-force
directions ``acts (nt, n)`` (see :mod:`ofrf.model.numeric`). Monomials are
evaluated in one place, :func:`_monomial_times`, and restricted to their
windows by :func:`_window_times`, whatever the loop layout.

Integer status codes never leave this module's callers: they are mapped to
:class:`ofrf.status.Status` in the Python layer.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .._threads import run_blocks
from ._codes import (HB_CONVERGED, HB_MAX_ITER, HB_NO_DESCENT, HB_NONFINITE, HB_SINGULAR, MARCH_ACTIVE,
                     MARCH_END, MARCH_FAILED, MARCH_MAX_POINTS, TD_CONVERGED, TD_DIVERGED, TD_SLOW)
from .._jit import INTERPRETED_MODULE, compile_vectorized, jit_decorator

# numba's njit here, the identity in the interpreted copy of this module (see :mod:`._backend`): njit for the
# kernels called from Python, helper for those only other kernels call (no Python entry compiled)
njit = jit_decorator(__name__)
helper = jit_decorator(__name__, helper=True)
allocating_helper = jit_decorator(__name__, helper=True, allocates=True)
#: whether this copy is the compiled one (not :data:`~ofrf._jit.INTERPRETED_MODULE`): a constant, so numba
#: drops the branches it decides
_COMPILED = __name__ != INTERPRETED_MODULE

# largest contraction rate of a coarse-transient extrapolation that is refined at full resolution (above it
# the point restarts at full resolution: see :func:`td_run`)
_COARSE_MAX_RATE = 0.98

# Flags and integer constants passed to another kernel are written np.bool_(True), np.int64(0): numba
# compiles a call on a literal argument (True, 0) as a specialisation of its own, the whole callee again.

# fast-math flags that allow reassociation/vectorisation but keep NaN and inf semantics
_FAST = {"reassoc", "contract", "arcp", "nsz"}

#: the model arrays of the time domain's period loop, batch-last (see :func:`td_run`)
TDModel = namedtuple("TDModel", "Minv C K W coef acts pd pv win P")
#: the settings of the time domain's period loop (see :func:`td_run`)
TDSettings = namedtuple("TDSettings", "h qscale escape tol min_periods max_periods depth skip ncoarse")
#: what the time domain's period loop writes per point (see :func:`td_run`)
TDOutcome = namedtuple("TDOutcome", "samples code periods err slow_rate slow_needed")


@helper(cache=True, inline="always")
def _monomial_times(val, Z, V, ed, ev, L, drop_c=-1, drop_kind=0):
    """``val[i] *= Π_c Z[c, i]^ed[c] · V[c, i]^ev[c]`` for columns ``i < L``.

    The one place where term monomials are evaluated: columns are time
    samples (harmonic balance, Floquet, outputs) or batch points (time
    domain). ``Z, V`` hold coordinate displacements and velocities, shape
    ``(nc, ≥L)``; ``ed, ev`` are integer exponents per coordinate. With
    ``drop_c ≥ 0`` the factor of coordinate ``drop_c`` (displacement for
    ``drop_kind = 0``, velocity for 1) has one power fewer: the monomial of a
    partial derivative, up to its exponent.
    """
    for c in range(Z.shape[0]):
        pz = ed[c]
        pw = ev[c]
        if c == drop_c:
            if drop_kind == 0:
                pz -= 1
            else:
                pw -= 1
        for _ in range(pz):
            for i in range(L):
                val[i] *= Z[c, i]
        for _ in range(pw):
            for i in range(L):
                val[i] *= V[c, i]


@helper(cache=True, inline="always")
def _window_times(val, Z, V, w, L):
    """Zero ``val[i]`` where the term's window excludes sample ``i``.

    ``w = (coordinate index or -1, kind (0 displacement, 1 velocity), lo, hi)``: the term acts where
    ``lo ≤ z < hi``.
    """
    c = int(w[0])
    if c < 0:
        return
    lo = w[2]
    hi = w[3]
    if w[1] > 0.5:
        for i in range(L):
            z = V[c, i]
            if not (z >= lo and z < hi):
                val[i] = 0.0
    else:
        for i in range(L):
            z = Z[c, i]
            if not (z >= lo and z < hi):
                val[i] = 0.0


_OUT_BLOCK = 64  # rows or points per block (work arrays, parallel tasks) in the batched kernels


def _read_only(a):
    a.flags.writeable = False
    return a


#: :func:`hb_newton`'s tables of the force harmonics above H where none are wanted: empty, and read-only as
#: the real ones are (numba would compile the kernel again for writable tables)
_NO_TABLES = (_read_only(np.zeros((0, 0))), _read_only(np.zeros((0, 0))))


@helper(cache=True, fastmath=_FAST)
def _rows_times(X, rows, T, out):
    """``out[r] = X[r] @ T`` for the first ``rows`` rows (``T (K, M)`` a small table, ``out (·, M)``).

    Projection (``T`` a projection table: the complex coefficients as
    interleaved ``(re, im)`` pairs) and synthesis alike.
    """
    K, M = T.shape
    for r in range(rows):
        for c in range(M):
            out[r, c] = 0.0
        for k in range(K):
            x = X[r, k]
            if x != 0.0:  # (synthesis coefficients above a point's truncation are zero)
                for c in range(M):
                    out[r, c] += x * T[k, c]


@helper(cache=True, fastmath=_FAST)
def _project_rows(X, rows, St, out):
    """Harmonics ``out[r]`` (interleaved ``(re, im)``, k = 0…H) of the first ``rows`` rows of samples ``X``.

    The projection table is the synthesis table ``St (2(H+1), N)`` transposed and divided by ``N w_k``
    (``w_0 = 1``, else 2), so each coefficient is one dot product along the samples: a reduction over
    contiguous memory, about twice as fast here as the row-times-table update of :func:`_rows_times`.
    Two rows and the two parts of a coefficient are reduced together (four dot products per pass over
    the samples: each sample and table entry loaded once for two products); an odd last row is paired
    with itself.
    """
    M, N = St.shape
    for r in range(0, rows, 2):
        r2 = min(r + 1, rows - 1)
        for c in range(0, M, 2):
            a0 = 0.0
            a1 = 0.0
            b0 = 0.0
            b1 = 0.0
            for i in range(N):
                x = X[r, i]
                y = X[r2, i]
                s0 = St[c, i]
                s1 = St[c + 1, i]
                a0 += x * s0
                a1 += x * s1
                b0 += y * s0
                b1 += y * s1
            d = N if c < 2 else 2 * N
            out[r, c] = a0 / d
            out[r, c + 1] = a1 / d
            out[r2, c] = b0 / d
            out[r2, c + 1] = b1 / d


@njit(cache=True, nogil=True, fastmath=_FAST)
def _matmul_blocks(blk0, blk1, A, T, out):
    """Blocks ``blk0 … blk1-1`` (of :data:`_OUT_BLOCK` rows) of :func:`matmul_rows`."""
    R = A.shape[0]
    for blk in range(blk0, blk1):
        lo = blk * _OUT_BLOCK
        hi = min(R, lo + _OUT_BLOCK)
        _rows_times(A[lo:hi], hi - lo, T, out[lo:hi])


def matmul_rows(A, T):
    """``A @ T`` for many rows ``A (R, K)`` and a small table ``T (K, M)``, in parallel over blocks of rows.

    Used instead of a BLAS call for the short synthesis/projection products:
    BLAS worker threads that spin after a call would compete with the
    parallel kernels for the same cores.
    """
    A = np.ascontiguousarray(A, dtype=np.float64)
    T = np.ascontiguousarray(T, dtype=np.float64)
    R = A.shape[0]
    out = np.empty((R, T.shape[1]))
    run_blocks(_matmul_blocks, (R + _OUT_BLOCK - 1) // _OUT_BLOCK, A, T, out)
    return out


@njit(cache=True, nogil=True)
def _nonlinear_forces_rows(lo, hi, q, dq, W, coef, acts, pd, pv, win, out):
    """Points ``lo … hi-1`` of :func:`nonlinear_forces_batch`."""
    B, N, n = q.shape
    nt, nc = pd.shape
    Z = np.empty((nc, N))  # (work arrays allocated once for the range: an allocation costs as much as a point)
    V = np.empty((nc, N))
    val = np.empty(N)
    f = np.empty((n, N))
    qT = np.empty((n, N))
    dqT = np.empty((n, N))
    Gq = np.empty((1, 1, 1))
    for b in range(lo, hi):
        for i in range(N):  # (element loops: an array assignment compiles numba's shape-error messages)
            for j in range(n):
                qT[j, i] = q[b, i, j]
                dqT[j, i] = dq[b, i, j]
        _nl_at_samples(qT, dqT, W[b], coef[b], acts[b], pd, pv, win, np.bool_(True), np.bool_(False), Z, V, val, val, f,
                       Gq, Gq)
        for i in range(N):
            for j in range(n):
                out[b, i, j] = f[j, i]


def nonlinear_forces_batch(q, dq, W, coef, acts, pd, pv, win):
    """Generalised nonlinear forces at samples, ``q, dq (B, N, n)`` → ``(B, N, n)``."""
    B, N, n = q.shape
    out = np.zeros((B, N, n))
    run_blocks(_nonlinear_forces_rows, B, q, dq, W, coef, acts, pd, pv, win, out)
    return out


@njit(cache=True)
def nonlinear_force_point(q, dq, W, coef, acts, pd, pv, win):
    """Generalised nonlinear force for one state, ``q, dq (n,)`` → ``(n,)`` (used by the scipy reference)."""
    n = q.shape[0]
    nt, nc = pd.shape
    f = np.zeros((n, 1))
    Z = np.empty((nc, 1))
    V = np.empty((nc, 1))
    val = np.empty(1)
    Gq = np.empty((1, 1, 1))
    _nl_at_samples(q.copy().reshape(n, 1), dq.copy().reshape(n, 1), W, coef, acts, pd, pv, win, np.bool_(True),
                   np.bool_(False), Z, V, val, val, f, Gq, Gq)
    return f[:, 0]


@helper(cache=True, inline="always")
def _term_samples(W, coef, pd, pv, win, qT, dqT, N, Z, V, vals):
    """``vals[t, i]``: every term of one point at its samples (states sample-last, ``qT, dqT (n, N)``).

    ``W (nc, n)`` and ``coef (nt,)`` are the point's; ``Z, V (nc, N)`` receive the coordinates.
    """
    nc, n = W.shape
    Z.fill(0.0)
    V.fill(0.0)
    for c in range(nc):
        for j in range(n):
            w = W[c, j]
            if w != 0.0:
                for i in range(N):
                    Z[c, i] += w * qT[j, i]
                    V[c, i] += w * dqT[j, i]
    for t in range(pd.shape[0]):
        for i in range(N):
            vals[t, i] = coef[t]
        _monomial_times(vals[t], Z, V, pd[t], pv[t], N)
        _window_times(vals[t], Z, V, win[t], N)


@helper(cache=True, inline="always", fastmath=_FAST)
def _eom_acceleration(b, forcing, u, q, dq, vals, C, K, acts, Minv, L, f, acc):
    """``acc = M⁻¹(F − C q̇ − K q − Σ_t acts_t vals_t)`` of point ``b`` along a last axis of length ``L``.

    The axis holds samples or interleaved harmonics alike (the relation is
    linear): ``u (3, m, ·)`` the inputs and their rates and accelerations,
    ``q, dq (n, ·)``, ``vals (nt, ·)`` the terms; ``f (n, ·)`` is scratch,
    ``acc (n, ·)`` is written.
    """
    n = q.shape[0]
    m = u.shape[1]
    nt = vals.shape[0]
    for j in range(n):
        for i in range(L):
            f[j, i] = 0.0
        for d in range(3):
            for k in range(m):
                w = forcing[b, d, j, k]
                if w != 0.0:
                    for i in range(L):
                        f[j, i] += w * u[d, k, i]
        for l2 in range(n):
            wc = C[b, j, l2]
            wk = K[b, j, l2]
            for i in range(L):
                f[j, i] -= wc * dq[l2, i] + wk * q[l2, i]
        for t in range(nt):
            w = acts[b, t, j]
            if w != 0.0:
                for i in range(L):
                    f[j, i] -= w * vals[t, i]
    for j in range(n):
        for i in range(L):
            acc[j, i] = 0.0
        for l2 in range(n):
            w = Minv[b, j, l2]
            for i in range(L):
                acc[j, i] += w * f[l2, i]


@helper(cache=True, inline="always", fastmath=_FAST)
def _output_combination(b, out_q, out_dq, out_ddq, out_terms, out_u, q, dq, ddq, vals, u, L, y):
    """``y[o] = Σ`` weights of point ``b`` × ``q, q̇, q̈ (n, ·)``, terms ``vals (nt, ·)`` and inputs
    ``u (3, m, ·)``, along a last axis of length ``L`` (samples or interleaved harmonics); ``y (no, ·)``.

    The weight arrays have one row for every point or a single row shared by all."""
    if out_q.shape[0] == 1:
        b = 0
    n = q.shape[0]
    nt = vals.shape[0]
    m = u.shape[1]
    for o in range(y.shape[0]):
        acc = y[o]
        for i in range(L):
            acc[i] = 0.0
        for j in range(n):
            w1 = out_q[b, o, j]
            w2 = out_dq[b, o, j]
            w3 = out_ddq[b, o, j]
            if w1 != 0.0 or w2 != 0.0 or w3 != 0.0:
                for i in range(L):
                    acc[i] += w1 * q[j, i] + w2 * dq[j, i] + w3 * ddq[j, i]
        for d in range(3):
            for k in range(m):
                w = out_u[b, o, d, k]
                if w != 0.0:
                    for i in range(L):
                        acc[i] += w * u[d, k, i]
        for t in range(nt):
            w = out_terms[b, o, t]
            if w != 0.0:
                for i in range(L):
                    acc[i] += w * vals[t, i]


@helper(cache=True, fastmath=_FAST)
def _times_jkw(src, dst, w, M2):
    """``dst = (jkω) src`` for interleaved complex coefficients k = 0…M2/2−1."""
    for k in range(M2 // 2):
        re = src[2 * k]
        dst[2 * k] = -k * w * src[2 * k + 1]
        dst[2 * k + 1] = k * w * re


@njit(cache=True, nogil=True, fastmath=_FAST)
def _spectral_blocks(blk0, blk1, X, from_samples, St, omega, U, forcing, W, coef, pd, pv, win, C, K, acts, Minv, out_q,
                     out_dq, out_ddq, out_terms, out_u, Q, Y, need_terms, need_acc):
    """Blocks ``blk0 … blk1-1`` (of :data:`_OUT_BLOCK` points) of :func:`spectral_outputs`."""
    B, n, M2 = Q.shape
    N = St.shape[1]
    nt, nc = pd.shape
    m = U.shape[1]
    KU = min(U.shape[2], M2)
    for blk in range(blk0, blk1):
        qT = np.empty((n, N))
        dqT = np.empty((n, N))
        Z = np.empty((nc, N))
        V = np.empty((nc, N))
        vals = np.empty((nt, N))
        Xc = np.zeros((3 * n, M2))  # q, q̇, q̈ (q̈ stays zero where not needed)
        T = np.zeros((nt, M2))  # (zero where the terms are not needed)
        ud = np.zeros((3, m, M2))
        rhs = np.empty((n, M2))
        for b in range(blk * _OUT_BLOCK, min(B, (blk + 1) * _OUT_BLOCK)):
            w = omega[b]
            for i in range(m):  # inputs and their first two derivatives, (jkω)^d U_k
                for c in range(KU):
                    ud[0, i, c] = U[b, i, c]
                _times_jkw(ud[0, i], ud[1, i], w, KU)
                _times_jkw(ud[1, i], ud[2, i], w, KU)
            if from_samples:
                _project_rows(X[b], 2 * n, St, Xc)
                for j in range(n):
                    for c in range(M2):
                        Q[b, j, c] = Xc[j, c]
                    for i in range(N):
                        qT[j, i] = X[b, j, i]
                        dqT[j, i] = X[b, n + j, i]
            else:
                for j in range(n):
                    for c in range(M2):
                        Xc[j, c] = Q[b, j, c]
                    _times_jkw(Xc[j], Xc[n + j], w, M2)
                    _times_jkw(Xc[n + j], Xc[2 * n + j], w, M2)
                    for i in range(N):
                        qT[j, i] = 0.0
                        dqT[j, i] = 0.0
                    for c in range(M2):
                        a = Xc[j, c]
                        e = Xc[n + j, c]
                        for i in range(N):
                            qT[j, i] += a * St[c, i]
                            dqT[j, i] += e * St[c, i]
            if need_terms:
                _term_samples(W[b], coef[b], pd, pv, win, qT, dqT, N, Z, V, vals)
                _project_rows(vals, nt, St, T)
            if from_samples and need_acc:  # q̈ from the equations of motion, harmonic by harmonic
                _eom_acceleration(b, forcing, ud, Xc[:n], Xc[n:2 * n], T, C, K, acts, Minv, M2, rhs, Xc[2 * n:])
            _output_combination(b, out_q, out_dq, out_ddq, out_terms, out_u, Xc[:n], Xc[n:2 * n], Xc[2 * n:], T, ud,
                                M2, Y[b])


def spectral_outputs(X, from_samples, St, omega, U, forcing, W, coef, pd, pv, win, C, K, acts, Minv, out_q,
                     out_dq, out_ddq, out_terms, out_u, Q, Y, need_terms, need_acc):
    """Harmonics k = 0…H of every output, one pass per point.

    An output is linear in ``q, q̇, q̈``, the inputs and the term values, so
    its harmonics are the same combination of theirs: only the nonlinear
    terms are evaluated at samples (:func:`_term_samples`) and projected.
    Complex coefficients are held as interleaved ``(re, im)`` pairs, so that
    every combination is a real loop over ``2(H+1)`` numbers.

    Parameters
    ----------
    X : (B, 2n, N) real
        With ``from_samples``: the states ``(q, q̇)`` at ``θ_i = 2πi/N`` over one period (time domain);
        their harmonics are projected (``Q`` is written) and ``q̈``'s come from the equations of motion.
        Otherwise unused (may have zero size).
    from_samples : bool
        Otherwise ``Q`` holds the harmonics (harmonic balance): the states are synthesised at the ``N``
        phases of ``St``, ``q̇ = jkωQ``, ``q̈ = −(kω)²Q``.
    St : (2(H+1), N)
        Synthesis table (rows ``Re, −Im`` of ``w_k e^{jkθ_i}``, ``w_0 = 1``, else 2); also projects
        (:func:`_project_rows`).
    omega : (B,); U : (B, m, 2(K+1)) input harmonics (interleaved); forcing : (B, 3, n, m)
    W, coef, pd, pv, win, C, K, acts, Minv
        Model arrays (see :mod:`ofrf.model.numeric`), batch-first.
    out_q, out_dq, out_ddq, out_terms, out_u
        Output weights.
    Q : (B, n, 2(H+1))
        Dof harmonics (interleaved): input, or output with ``from_samples``.
    Y : (B, no, 2(H+1))
        Output harmonics (interleaved, written).
    need_terms, need_acc : bool
        Whether the terms' harmonics and (with ``from_samples``) ``q̈``'s are needed: the outputs use them
        (``need_acc`` implies ``need_terms``). Otherwise they are not evaluated and count as zero.
    """
    B = Q.shape[0]
    run_blocks(_spectral_blocks, (B + _OUT_BLOCK - 1) // _OUT_BLOCK, X, from_samples, St, omega, U, forcing, W, coef,
               pd, pv, win, C, K, acts, Minv, out_q, out_dq, out_ddq, out_terms, out_u, Q, Y, need_terms, need_acc)


@njit(cache=True, nogil=True, fastmath=_FAST)
def _output_blocks(blk0, blk1, q, dq, ddq, u, W, coef, acts, pd, pv, win, out_q, out_dq, out_ddq, out_u, out_terms,
                   Minv, C, K, forcing, solve_acc, y):
    """Blocks ``blk0 … blk1-1`` (of :data:`_OUT_BLOCK` points) of :func:`output_kernel`, into ``y``."""
    B, N, n = q.shape
    nt, nc = pd.shape
    m = u.shape[3]
    for blk in range(blk0, blk1):
        # work arrays once per block of points; sample-last copies so that every loop runs over the samples
        qT = np.empty((n, N))
        dqT = np.empty((n, N))
        aT = np.empty((n, N))
        uT = np.empty((3, m, N))
        Z = np.empty((nc, N))
        V = np.empty((nc, N))
        vals = np.empty((nt, N))
        f = np.empty((n, N))
        for b in range(blk * _OUT_BLOCK, min(B, (blk + 1) * _OUT_BLOCK)):
            for i in range(N):
                for j in range(n):
                    qT[j, i] = q[b, i, j]
                    dqT[j, i] = dq[b, i, j]
                    aT[j, i] = ddq[b, i, j]
                for d in range(3):
                    for k in range(m):
                        uT[d, k, i] = u[d, b, i, k]
            _term_samples(W[b], coef[b], pd, pv, win, qT, dqT, N, Z, V, vals)
            if solve_acc:
                _eom_acceleration(b, forcing, uT, qT, dqT, vals, C, K, acts, Minv, N, f, aT)
                for j in range(n):
                    for i in range(N):
                        ddq[b, i, j] = aT[j, i]
            _output_combination(b, out_q, out_dq, out_ddq, out_terms, out_u, qT, dqT, aT, vals, uT, N, y[b])


def output_kernel(q, dq, ddq, u, W, coef, acts, pd, pv, win, out_q, out_dq, out_ddq, out_u, out_terms, Minv, C, K,
                  forcing, solve_acc):
    """Outputs (and, with ``solve_acc``, accelerations from the equations of motion) at samples.

    Parameters
    ----------
    q, dq, ddq : (B, N, n); ``ddq`` is overwritten when ``solve_acc``
    u : (3, B, N, m) input, rate and acceleration at the samples
    out_* : output weights (see :mod:`ofrf.model.numeric`); Minv, C, K : (B, n, n)
    forcing : (B, 3, n, m)

    Returns
    -------
    y : (B, no, N)
    """
    B, N, n = q.shape
    y = np.zeros((B, out_q.shape[1], N))
    run_blocks(_output_blocks, (B + _OUT_BLOCK - 1) // _OUT_BLOCK, q, dq, ddq, u, W, coef, acts, pd, pv, win, out_q,
               out_dq, out_ddq, out_u, out_terms, Minv, C, K, forcing, solve_acc, y)
    return y


# ---------------------------------------------------------------------------
# harmonic balance
# ---------------------------------------------------------------------------
@helper(cache=True, optimised_by_callers=True, fastmath=_FAST)
def _nl_at_samples(qs, vs, W, coef, acts, pd, pv, win, want_f, want_jac, Z, V, val, dval, f, Gq, Gv):
    """Generalised nonlinear forces at ``N`` samples of one point (loops vectorised over the samples).

    Parameters
    ----------
    qs, vs : (n, N) displacements and velocities at the samples
    W : (nc, n); coef : (nt,); acts : (nt, n)
    want_f : the forces ``f``; want_jac : ``Gq = ∂f/∂q`` and ``Gv = ∂f/∂q̇``, shape (n, n, N)
    Z, V : (nc, N) scratch; val, dval : (N,) scratch; f : (n, N) output (left as it is without ``want_f``)
    """
    n, N = qs.shape
    nt, nc = pd.shape
    if want_f:
        for j in range(n):
            for i in range(N):
                f[j, i] = 0.0
    if want_jac:
        for j in range(n):
            for l2 in range(n):
                for i in range(N):
                    Gq[j, l2, i] = 0.0
                    Gv[j, l2, i] = 0.0
    if nt == 0:
        return
    for c in range(nc):
        for i in range(N):
            Z[c, i] = 0.0
            V[c, i] = 0.0
        for j in range(n):
            w = W[c, j]
            if w != 0.0:
                for i in range(N):
                    Z[c, i] += w * qs[j, i]
                    V[c, i] += w * vs[j, i]
    for t in range(nt):
        if want_f:
            for i in range(N):
                val[i] = coef[t]
            _monomial_times(val, Z, V, pd[t], pv[t], N)
            _window_times(val, Z, V, win[t], N)
            for j in range(n):
                a_tj = acts[t, j]
                if a_tj != 0.0:
                    for i in range(N):
                        f[j, i] += a_tj * val[i]
        if not want_jac:
            continue
        for c in range(nc):
            for kind in range(2):
                p0 = pd[t, c] if kind == 0 else pv[t, c]
                if p0 == 0:
                    continue
                # partial derivative: the c-th factor loses one power
                for i in range(N):
                    dval[i] = coef[t] * p0
                _monomial_times(dval, Z, V, pd[t], pv[t], N, c, kind)
                _window_times(dval, Z, V, win[t], N)
                for j in range(n):
                    a_tj = acts[t, j]
                    if a_tj == 0.0:
                        continue
                    for l2 in range(n):
                        w = a_tj * W[c, l2]
                        if w == 0.0:
                            continue
                        if kind == 0:
                            for i in range(N):
                                Gq[j, l2, i] += w * dval[i]
                        else:
                            for i in range(N):
                                Gv[j, l2, i] += w * dval[i]


@helper(cache=True, inline="always", fastmath=_FAST)
def _hb_samples(x, omega, H, cosT, sinT, qs, vs):
    """Displacements and velocities ``qs, vs (n, N)`` at the table's phases from real coefficients ``x``."""
    n = x.shape[0]
    N = qs.shape[1]
    for j in range(n):
        a0 = x[j, 0]
        for i in range(N):
            qs[j, i] = a0
            vs[j, i] = 0.0
        for k in range(1, H + 1):
            a = x[j, 2 * k - 1]
            bb = x[j, 2 * k]
            for i in range(N):
                c = cosT[k, i]
                sn = sinT[k, i]
                qs[j, i] += a * c + bb * sn
                vs[j, i] += k * (bb * c - a * sn)
        for i in range(N):
            vs[j, i] *= omega


@allocating_helper(cache=True)
def hb_scratch(n, nc, N, H):
    """Work arrays of one harmonic-balance point (allocated once per thread and reused).

    ``(qs, vs, f, Gq, Gv, Z, V, val, dval, cq, sq, cv, sv)``: samples of the dof displacements, velocities
    and nonlinear forces ``(n, N)``, of their derivatives ``(n, n, N)``, coordinate samples ``(nc, N)``,
    two monomial buffers ``(N,)`` and the cosine/sine coefficients of one derivative series ``(2H+1,)``.
    """
    L = 2 * H + 1
    return (
        np.empty((n, N)), np.empty((n, N)), np.empty((n, N)), np.empty((n, n, N)), np.empty((n, n, N)),
        np.empty((nc, N)), np.empty((nc, N)), np.empty(N), np.empty(N),
        np.empty(L), np.empty(L), np.empty(L), np.empty(L),
    )


@helper(cache=True, inline="always", fastmath=_FAST)
def _harmonic_of(f, j, k, cosT, sinT):
    """The real harmonic ``(a_k, b_k) = (2/N) Σ_i f[j, i] (cos, sin)(kθ_i)`` of row ``j`` of samples ``f (·, N)``
    (the AFT's projection, k ≥ 1)."""
    N = cosT.shape[1]
    sa = 0.0
    sb = 0.0
    for i in range(N):
        sa += f[j, i] * cosT[k, i]
        sb += f[j, i] * sinT[k, i]
    return 2.0 * sa / N, 2.0 * sb / N


@helper(cache=True, optimised_by_callers=True, fastmath=_FAST)
def _hb_residual(x, omega, H, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, want_derivs, R, scratch):
    """Residual ``R (n*(2H+1),)`` of the AFT harmonic balance at ``x (n, 2H+1)``.

    With ``want_derivs`` the samples of ``∂f/∂q`` and ``∂f/∂q̇`` are left in
    ``scratch`` for :func:`_hb_jacobian`.
    """
    n = x.shape[0]
    N = cosT.shape[1]
    L = 2 * H + 1
    qs, vs, f, Gq, Gv = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    Z, V, val, dval = scratch[5], scratch[6], scratch[7], scratch[8]
    _hb_samples(x, omega, H, cosT, sinT, qs, vs)
    _nl_at_samples(qs, vs, W, coef, acts, pd, pv, win, np.bool_(True), want_derivs, Z, V, val, dval, f, Gq, Gv)
    # residual: linear part + projected nonlinear force - external force
    for j in range(n):
        base = j * L
        s0 = 0.0
        for i in range(N):
            s0 += f[j, i]
        R[base] = s0 / N - Fext[j, 0]
        for k in range(1, H + 1):
            a, bk = _harmonic_of(f, j, k, cosT, sinT)
            R[base + 2 * k - 1] = a - Fext[j, 2 * k - 1]
            R[base + 2 * k] = bk - Fext[j, 2 * k]
        for l2 in range(n):
            R[base] += K[j, l2] * x[l2, 0]
            for k in range(1, H + 1):
                kw = k * omega
                A = K[j, l2] - kw * kw * M[j, l2]
                Bm = k * omega * C[j, l2]
                R[base + 2 * k - 1] += A * x[l2, 2 * k - 1] + Bm * x[l2, 2 * k]
                R[base + 2 * k] += -Bm * x[l2, 2 * k - 1] + A * x[l2, 2 * k]


@helper(cache=True, inline="always", fastmath=_FAST)
def _fourier_cs(G, j, l2, N, M2, cosT, sinT, c, s):
    """``c_m, s_m = (1/N) Σ_i G[j, l2, i] (cos, sin)(mθ_i)`` for m = 0…M2; False (nothing written) if all zero."""
    nz = False
    for i in range(N):
        if G[j, l2, i] != 0.0:
            nz = True
            break
    if not nz:
        return False
    inv = 1.0 / N
    for m in range(M2 + 1):
        sc = 0.0
        ss = 0.0
        for i in range(N):
            g = G[j, l2, i]
            sc += g * cosT[m, i]
            ss += g * sinT[m, i]
        c[m] = sc * inv
        s[m] = ss * inv
    return True


@helper(cache=True, fastmath=_FAST)
def _hb_jacobian(omega, H, M, C, K, cosT, sinT, nt, J, scratch):
    """Jacobian ``J (n(2H+1), n(2H+1))`` of :func:`_hb_residual` from the derivative samples it left in ``scratch``.

    The nonlinear part of the block of dofs ``(j, l2)`` is ``P diag(g) E``: with
    ``c_m, s_m`` the cosine/sine Fourier coefficients of ``g = ∂f_j/∂q_l``
    (and ``∂f_j/∂q̇_l``, whose basis is differentiated), products of cosines
    and sines give the entries in closed form (Toeplitz plus Hankel in
    ``k ∓ p`` for row harmonic ``k`` and column harmonic ``p``).
    """
    n = M.shape[0]
    N = cosT.shape[1]
    L = 2 * H + 1
    Gq, Gv = scratch[3], scratch[4]
    cq, sq, cv, sv = scratch[9], scratch[10], scratch[11], scratch[12]
    nu = n * L
    for r in range(nu):
        for c in range(nu):
            J[r, c] = 0.0
    for j in range(n):
        for l2 in range(n):
            r0 = j * L
            c0 = l2 * L
            # linear block
            J[r0, c0] += K[j, l2]
            for k in range(1, H + 1):
                kw = k * omega
                A = K[j, l2] - kw * kw * M[j, l2]
                Bm = kw * C[j, l2]
                J[r0 + 2 * k - 1, c0 + 2 * k - 1] += A
                J[r0 + 2 * k - 1, c0 + 2 * k] += Bm
                J[r0 + 2 * k, c0 + 2 * k - 1] += -Bm
                J[r0 + 2 * k, c0 + 2 * k] += A
            if nt == 0:
                continue
            hq = _fourier_cs(Gq, j, l2, N, 2 * H, cosT, sinT, cq, sq)
            hv = _fourier_cs(Gv, j, l2, N, 2 * H, cosT, sinT, cv, sv)
            if hq:
                # displacement: columns a_p (basis cos pθ) and b_p (sin pθ)
                J[r0, c0] += cq[0]
                for p in range(1, H + 1):
                    J[r0, c0 + 2 * p - 1] += cq[p]
                    J[r0, c0 + 2 * p] += sq[p]
                for k in range(1, H + 1):
                    J[r0 + 2 * k - 1, c0] += 2.0 * cq[k]
                    J[r0 + 2 * k, c0] += 2.0 * sq[k]
                    for p in range(1, H + 1):
                        d = k - p
                        cd = cq[d] if d >= 0 else cq[-d]
                        sd = sq[d] if d >= 0 else -sq[-d]
                        J[r0 + 2 * k - 1, c0 + 2 * p - 1] += cd + cq[k + p]
                        J[r0 + 2 * k - 1, c0 + 2 * p] += sq[k + p] - sd
                        J[r0 + 2 * k, c0 + 2 * p - 1] += sq[k + p] + sd
                        J[r0 + 2 * k, c0 + 2 * p] += cd - cq[k + p]
            if hv:
                # velocity: ∂q̇/∂a_p = -pω sin pθ, ∂q̇/∂b_p = pω cos pθ
                for p in range(1, H + 1):
                    lw = p * omega
                    J[r0, c0 + 2 * p - 1] -= lw * sv[p]
                    J[r0, c0 + 2 * p] += lw * cv[p]
                for k in range(1, H + 1):
                    for p in range(1, H + 1):
                        lw = p * omega
                        d = k - p
                        cd = cv[d] if d >= 0 else cv[-d]
                        sd = sv[d] if d >= 0 else -sv[-d]
                        J[r0 + 2 * k - 1, c0 + 2 * p - 1] -= lw * (sv[k + p] - sd)
                        J[r0 + 2 * k - 1, c0 + 2 * p] += lw * (cd + cv[k + p])
                        J[r0 + 2 * k, c0 + 2 * p - 1] -= lw * (cd - cv[k + p])
                        J[r0 + 2 * k, c0 + 2 * p] += lw * (sv[k + p] + sd)


#: columns the LU's row operations take at a time: its matrices' rows are padded to a multiple of this with
#: zeros (:func:`_padded_row`), and LLVM's superword-level-parallelism pass turns each group into vector
#: instructions (see :func:`ofrf._jit.compile_vectorized`)
_ROW_CHUNK = 8
# (the interpreted copy runs the plain loops over the columns instead: there a chunk's tuples cost more than
# the arithmetic they carry)
_CHUNKED = _COMPILED


@helper(cache=True)
def _padded_row(n):
    """Row length of an ``n × n`` matrix for :func:`_lu_solve_sign`: ``n`` rounded up to :data:`_ROW_CHUNK`."""
    return _ROW_CHUNK * ((n + _ROW_CHUNK - 1) // _ROW_CHUNK)


@helper(cache=True)
def _chunk(A3, i, j):
    return (A3[i, j, 0], A3[i, j, 1], A3[i, j, 2], A3[i, j, 3], A3[i, j, 4], A3[i, j, 5], A3[i, j, 6], A3[i, j, 7])


@helper(cache=True)
def _put_chunk(A3, i, j, x):
    A3[i, j, 0], A3[i, j, 1], A3[i, j, 2], A3[i, j, 3] = x[0], x[1], x[2], x[3]
    A3[i, j, 4], A3[i, j, 5], A3[i, j, 6], A3[i, j, 7] = x[4], x[5], x[6], x[7]


@helper(cache=True, fastmath=_FAST)
def _less_times(x, f, y):
    """``x − f y`` for a chunk ``x, y`` and a number ``f``."""
    return (x[0] - f * y[0], x[1] - f * y[1], x[2] - f * y[2], x[3] - f * y[3], x[4] - f * y[4], x[5] - f * y[5],
            x[6] - f * y[6], x[7] - f * y[7])


@helper(cache=True, fastmath=_FAST)
def _lu_solve_sign(A, A3, b, out):
    """Solve ``A x = b`` into ``out`` by Gaussian elimination with partial pivoting (``A``, ``b`` overwritten).

    ``A`` is ``(n, m)``: an ``n × n`` matrix whose rows are padded with zeros to ``m = _padded_row(n)``
    columns; ``A3`` is the same memory as ``(n, m // 8, 8)`` (:func:`_padded_matrix`). The row operations run
    on chunks of :data:`_ROW_CHUNK` columns from the one holding the pivot's (entries left of the pivot are
    never read again, so updating those of its chunk is harmless), two chunks of a pivot row held while they
    go down the rows below it; ``out`` (an array other than ``b``) holds the step's multipliers until the back
    substitution, which goes by columns (two at a time) with the pivots' reciprocals kept on the diagonal.
    Returns the ratio of smallest to largest pivot magnitude and the sign of ``det A`` (both 0 when
    singular or not finite).
    """
    n = A.shape[0]
    nch = A3.shape[1] if _CHUNKED else 0
    pmax = 0.0
    pmin = np.inf
    sign = 1.0
    for k in range(n):
        p = k
        best = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > best:
                best = abs(A[i, k])
                p = i
        if best == 0.0 or not np.isfinite(best):
            return 0.0, 0.0
        pmax = max(pmax, best)
        pmin = min(pmin, best)
        k0 = k // _ROW_CHUNK
        if p != k:
            sign = -sign
            for ch in range(k0, nch):
                row = _chunk(A3, k, ch)
                _put_chunk(A3, k, ch, _chunk(A3, p, ch))
                _put_chunk(A3, p, ch, row)
            if not _CHUNKED:
                for c in range(k, n):
                    tmp = A[k, c]
                    A[k, c] = A[p, c]
                    A[p, c] = tmp
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
        if A[k, k] < 0.0:
            sign = -sign
        inv = 1.0 / A[k, k]
        A[k, k] = inv  # (read again only by the back substitution)
        bk = b[k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            out[i] = f
            b[i] -= f * bk
        ch = k0
        while ch + 1 < nch:
            p0 = _chunk(A3, k, ch)
            p1 = _chunk(A3, k, ch + 1)
            for i in range(k + 1, n):
                f = out[i]
                if f != 0.0:
                    _put_chunk(A3, i, ch, _less_times(_chunk(A3, i, ch), f, p0))
                    _put_chunk(A3, i, ch + 1, _less_times(_chunk(A3, i, ch + 1), f, p1))
            ch += 2
        if ch < nch:
            p0 = _chunk(A3, k, ch)
            for i in range(k + 1, n):
                f = out[i]
                if f != 0.0:
                    _put_chunk(A3, i, ch, _less_times(_chunk(A3, i, ch), f, p0))
        if not _CHUNKED:
            for i in range(k + 1, n):
                f = out[i]
                if f != 0.0:
                    for c in range(k + 1, n):
                        A[i, c] -= f * A[k, c]
    # back substitution, two columns at a time: x_c, x_{c-1}, then their terms out of the rows above
    c = n - 1
    while c >= 1:
        x1 = b[c] * A[c, c]
        x0 = (b[c - 1] - A[c - 1, c] * x1) * A[c - 1, c - 1]
        out[c] = x1
        out[c - 1] = x0
        for i in range(c - 1):
            b[i] -= A[i, c] * x1 + A[i, c - 1] * x0
        c -= 2
    if c == 0:
        out[0] = b[0] * A[0, 0]
    return pmin / pmax, sign


@allocating_helper(cache=True)
def _padded_matrix(n):
    """A zero ``n × n`` matrix for :func:`_lu_solve_sign`: its rows padded to :func:`_padded_row` columns, and
    the same memory as chunks of :data:`_ROW_CHUNK` columns."""
    m = _padded_row(n)
    A = np.zeros((n, m))
    return A, A.reshape(n, m // _ROW_CHUNK, _ROW_CHUNK)


# above this many unknowns LAPACK's blocked LU beats the loop above (2.5× at 105, 7× at 679, one thread)
_LAPACK_UNKNOWNS = 48

if _COMPILED:
    # LAPACK's dgesv as SciPy exports it: the routine numpy.linalg.solve reaches in numba, without its wrapper,
    # whose checks and error messages took some 5 s of compilation. Called by the symbol's name, so a cached
    # kernel finds it again in a new process (registered here, before any kernel is loaded).
    import llvmlite.binding as _llvm
    from numba import types as _types
    from numba.extending import get_cython_function_address as _cython_address

    _llvm.add_symbol("ofrf_dgesv", _cython_address("scipy.linalg.cython_lapack", "dgesv"))
    _dgesv = _types.ExternalFunction("ofrf_dgesv", _types.void(*([_types.voidptr] * 8)))

    @helper(cache=True)
    def _gesv(a, x, ipiv, ints):
        """LAPACK ``dgesv``: ``a`` (``n²``, Fortran order) → its LU factors, ``x`` (``n``) → the solution;
        ``ints`` holds ``n, 1, info, n``."""
        _dgesv(ints[0:].ctypes, ints[1:].ctypes, a.ctypes, ints[3:].ctypes, ipiv.ctypes, x.ctypes, ints[3:].ctypes,
               ints[2:].ctypes)
else:
    def _gesv(a, x, ipiv, ints):
        """The same by numpy's LAPACK (the interpreted copy loads no numba: rounding may differ)."""
        n = int(ints[0])
        try:
            x[:] = np.linalg.solve(a.reshape(n, n).T, x)
        except np.linalg.LinAlgError:
            ints[2] = 1


@allocating_helper(cache=True)
def _lapack_solve(A, b, out):
    """Solve ``A x = b`` by LAPACK (``gesv``) into ``out``; returns ``‖b‖∞ / (‖A‖∞ ‖x‖∞)``.

    That ratio lies between ``1/κ∞(A)`` and 1, so a tiny value flags a
    (nearly) singular matrix as the pivot ratio of :func:`_lu_solve_sign` does; 0
    when LAPACK finds the matrix singular or the solution is not finite.
    """
    n = A.shape[0]
    anorm = 0.0
    bnorm = 0.0
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += abs(A[i, j])
        anorm = max(anorm, s)
        bnorm = max(bnorm, abs(b[i]))
    a = np.empty(n * n)  # A in Fortran (column) order, overwritten by its LU factors
    for i in range(n):
        for j in range(n):
            a[j * n + i] = A[i, j]
    x = np.empty(n)
    for i in range(n):
        x[i] = b[i]
    ipiv = np.empty(n, dtype=np.int32)
    ints = np.empty(4, dtype=np.int32)  # n, nrhs, info, and n again as lda = ldb
    ints[0] = n
    ints[1] = 1
    ints[2] = 0
    ints[3] = n
    _gesv(a, x, ipiv, ints)
    if ints[2] != 0:  # (a zero pivot: singular)
        return 0.0
    xn = 0.0
    for i in range(n):
        if not np.isfinite(x[i]):
            return 0.0
        xn = max(xn, abs(x[i]))
        out[i] = x[i]
    if xn == 0.0 or anorm == 0.0:
        return 1.0
    return bnorm / (anorm * xn)


@helper(cache=True, inline="always")
def _maxabs(R):
    m = 0.0
    for r in range(R.shape[0]):
        a = abs(R[r])
        if not (a <= m):  # also propagates NaN
            m = a
    return m


@njit(cache=True, nogil=True)
def _hb_newton_blocks(b0, b1, x0, x_out, omega, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, H, tol,
                      max_iter, blocks, code, res, iters, piv, cosT2, sinT2, tail):
    """Blocks ``b0 … b1-1`` of :func:`hb_newton` (work arrays allocated once for them).

    Per point, a damped Newton: each iteration evaluates the residual at the
    full step; the Jacobian is assembled only when the step is accepted and
    the point has not yet converged, and cheaper residual-only evaluations
    backtrack when the full step does not reduce the residual. (The Newton
    loop is written here, not as a function of one point called from here:
    numba would compile it twice, in its own module and again in this one.)
    """
    B, n, L = x0.shape
    nt, nc = pd.shape
    N = cosT.shape[1]
    nu = n * L
    scratch = hb_scratch(n, nc, N, H)
    want_tail = cosT2.shape[0] > H + 1
    scratch2 = hb_scratch(n, nc, cosT2.shape[1] if want_tail else 1, 0)  # (the truncation check's samples)
    R = np.empty(nu)
    J, J3 = _padded_matrix(nu)  # (rows padded for the LU: see _lu_solve_sign)
    dx = np.empty(nu)
    xt = np.empty((n, L))
    for blk in range(b0, b1):
        for b in range(blocks[blk], blocks[blk + 1]):
            warm = b > blocks[blk] and code[b - 1] == HB_CONVERGED
            if warm:
                secant = b - 1 > blocks[blk] and code[b - 2] == HB_CONVERGED
                for j in range(n):
                    for r in range(L):
                        x_out[b, j, r] = x_out[b - 1, j, r]
                        if secant:
                            x_out[b, j, r] += x_out[b - 1, j, r] - x_out[b - 2, j, r]
            x, om, Mb, Cb, Kb, Wb, cb, ab, Fb = x_out[b], omega[b], M[b], C[b], K[b], W[b], coef[b], acts[b], Fext[b]
            scale = 0.0
            for j in range(n):
                for r in range(L):
                    scale = max(scale, abs(Fb[j, r]))
            if scale == 0.0:
                scale = 1.0
            total = 0
            c = HB_MAX_ITER
            rnorm = np.inf
            p_ratio = 1.0
            # a warm start that fails is retried once from the point's own x0
            for attempt in range(2):
                if attempt == 1:
                    if not warm or c == HB_CONVERGED:
                        break
                    for j in range(n):
                        for r in range(L):
                            x[j, r] = x0[b, j, r]
                _hb_residual(x, om, H, Mb, Cb, Kb, Wb, cb, ab, pd, pv, win, Fb, cosT, sinT, np.bool_(True), R,
                             scratch)
                rnorm = _maxabs(R)
                p_ratio = 1.0
                it = 0
                while True:
                    if not np.isfinite(rnorm):
                        c = HB_NONFINITE
                        break
                    if rnorm <= tol * scale:
                        c = HB_CONVERGED
                        break
                    if it == max_iter:
                        c = HB_MAX_ITER
                        break
                    it += 1
                    _hb_jacobian(om, H, Mb, Cb, Kb, cosT, sinT, nt, J, scratch)
                    for r in range(nu):
                        R[r] = -R[r]
                    p_ratio = _lapack_solve(J, R, dx) if nu > _LAPACK_UNKNOWNS else _lu_solve_sign(J, J3, R, dx)[0]
                    if p_ratio < 1e-15:
                        c = HB_SINGULAR
                        break
                    # full step first, then backtracking on the residual
                    alpha = 1.0
                    accepted = False
                    rt = np.inf
                    for _ in range(12):
                        for j in range(n):
                            for r in range(L):
                                xt[j, r] = x[j, r] + alpha * dx[j * L + r]
                        _hb_residual(xt, om, H, Mb, Cb, Kb, Wb, cb, ab, pd, pv, win, Fb, cosT, sinT,
                                     np.bool_(True), R, scratch)
                        rt = _maxabs(R)
                        if np.isfinite(rt) and (rt < (1.0 - 1e-4 * alpha) * rnorm or rt <= tol * scale):
                            accepted = True
                            break
                        alpha *= 0.5
                    if not accepted:
                        # stagnation at rounding level counts as convergence
                        c = HB_CONVERGED if rnorm <= 1e3 * tol * scale else HB_NO_DESCENT
                        break
                    for j in range(n):  # (element loops, not slice assignments: those compile numba's
                        for r in range(L):  # shape-error machinery, seconds of compile time)
                            x[j, r] = xt[j, r]
                    rnorm = rt
                total += it
            code[b] = c
            res[b] = rnorm / scale
            iters[b] = total
            piv[b] = p_ratio
            if want_tail and c == HB_CONVERGED:
                _tail_harmonics(x, om, H, Wb, cb, ab, pd, pv, win, cosT2, sinT2, scratch2, tail[b])


@helper(cache=True, optimised_by_callers=True, fastmath=_FAST)
def _tail_harmonics(x, omega, H, W, coef, acts, pd, pv, win, cosT2, sinT2, scratch, out):
    """The nonlinear force's real harmonics ``k = H+1 … H2`` at the solution ``x (n, 2H+1)``, into
    ``out (n, 2(H2-H))`` as ``(a_k, b_k)`` pairs, from an AFT on the tables ``cosT2, sinT2 (H2+1, N2)``
    (samples enough for ``H2``): the truncation check's predicted neglected harmonics, before ``Z_k⁻¹``."""
    n = x.shape[0]
    qs, vs, f, Gq, Gv = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    Z, V, val, dval = scratch[5], scratch[6], scratch[7], scratch[8]
    _hb_samples(x, omega, H, cosT2, sinT2, qs, vs)
    _nl_at_samples(qs, vs, W, coef, acts, pd, pv, win, np.bool_(True), np.bool_(False), Z, V, val, dval, f, Gq, Gv)
    for j in range(n):
        for m in range(out.shape[1] // 2):
            out[j, 2 * m], out[j, 2 * m + 1] = _harmonic_of(f, j, H + 1 + m, cosT2, sinT2)


def hb_newton(x0, omega, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, H, tol, max_iter, blocks, threads,
              tail_tables=None):
    """Damped Newton on the AFT harmonic-balance equations, in parallel over blocks of points.

    Within a block (``blocks[i] … blocks[i+1]-1``, e.g. one row of a sweep
    grid) every point after the first starts from its predecessor's solution
    (secant prediction from the two previous points when both converged):
    natural continuation along the row. A point whose warm start fails is
    retried from its own ``x0``. With ``blocks = arange(B+1)`` every point
    starts from ``x0``. Work arrays are allocated once per group of blocks.
    With ``threads`` False the blocks run on the calling thread (a small
    batch costs less than waking the pool, and far less on a busy machine).
    With ``tail_tables = (cosT2, sinT2)``, read-only tables ``(H2+1, N2)``
    (:func:`~ofrf.solve.harmonics.fourier_tables` for ``H2 > H`` and samples
    enough for it), each converged point also gets the real harmonics
    ``k = H+1 … H2`` of its nonlinear force (the truncation check's), in the
    same pass.

    Parameters
    ----------
    x0 : (B, n, 2H+1) initial coefficients; omega : (B,)
    M, C, K : (B, n, n); W : (B, nc, n); coef : (B, nt); acts : (B, nt, n)
    Fext : (B, n, 2H+1) real coefficients of the generalised forcing
    cosT, sinT : (2H+1, N) tables of cos(mθ_i), sin(mθ_i)
    blocks : (nblocks+1,) int block boundaries

    Returns
    -------
    x : (B, n, 2H+1); code : (B,) int; residual : (B,) relative; iterations : (B,);
    pivot : (B,) smallest/largest pivot ratio of the last Jacobian (above 48 unknowns, solved by LAPACK:
    the lower bound ``‖R‖/(‖J‖‖Δx‖)`` of ``1/κ(J)``);
    tail : (B, n, 2(H2-H)) the force harmonics ``(a_k, b_k)``, NaN where not converged (only with
    ``tail_tables``)
    """
    B, n = x0.shape[0], x0.shape[1]
    x_out = x0.copy()
    code = np.zeros(B, dtype=np.int64)
    res = np.zeros(B)
    iters = np.zeros(B, dtype=np.int64)
    piv = np.zeros(B)
    cosT2, sinT2 = _NO_TABLES if tail_tables is None else tail_tables
    tail = np.full((B, n, 2 * max(cosT2.shape[0] - 1 - H, 0)), np.nan)
    args = (x0, x_out, omega, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, H, tol, max_iter, blocks, code,
            res, iters, piv, cosT2, sinT2, tail)
    compile_vectorized(_hb_newton_blocks, *args)  # (the LU's row chunks: see _lu_solve_sign)
    run_blocks(_hb_newton_blocks, blocks.shape[0] - 1, *args, threads=None if threads else 1)
    if tail_tables is None:
        return x_out, code, res, iters, piv
    return x_out, code, res, iters, piv, tail


@njit(cache=True, nogil=True)
def _hb_residual_rows(lo, hi, x, omega, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, H, want_jac, R, J):
    """Residuals (and Jacobians) of points ``lo … hi-1`` into ``R``, ``J`` (see :func:`hb_residual_batch`)."""
    n = x.shape[1]
    nc = pd.shape[1]
    nt = pd.shape[0]
    N = cosT.shape[1]
    scratch = hb_scratch(n, nc, N, H)
    for b in range(lo, hi):
        _hb_residual(x[b], omega[b], H, M[b], C[b], K[b], W[b], coef[b], acts[b], pd, pv, win, Fext[b], cosT,
                     sinT, want_jac, R[b], scratch)
        if want_jac:
            _hb_jacobian(omega[b], H, M[b], C[b], K[b], cosT, sinT, nt, J[b], scratch)


def hb_residual_batch(x, omega, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, H, want_jac, threads):
    """Residuals (and Jacobians) of the AFT harmonic balance at given coefficients.

    The building block of arclength continuation, whose corrector solves the
    bordered systems itself. With ``threads`` False the points run on the
    calling thread (a small batch costs less than waking the pool).

    Parameters
    ----------
    x : (B, n, 2H+1) real coefficients; omega : (B,)
    M, C, K : (B, n, n); W : (B, nc, n); coef : (B, nt); acts : (B, nt, n)
    Fext : (B, n, 2H+1) real coefficients of the generalised forcing
    cosT, sinT : (2H+1, N) tables of cos(mθ_i), sin(mθ_i)
    want_jac : also return the Jacobians (else ``J`` has shape (B, 0, 0))

    Returns
    -------
    R : (B, n(2H+1)); J : (B, n(2H+1), n(2H+1)) or (B, 0, 0)
    """
    B, n, L = x.shape
    nu = n * L
    R = np.empty((B, nu))
    J = np.empty((B, nu, nu)) if want_jac else np.empty((B, 0, 0))
    run_blocks(_hb_residual_rows, B, x, omega, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, H,
               bool(want_jac), R, J, threads=None if threads else 1)
    return R, J


@helper(cache=True, fastmath=_FAST)
def _poly_eval(P, e0, z, out):
    """``out = Σ_p P[p] z^(p + e0)`` for a stack of coefficient arrays ``P (np, m)`` (flattened)."""
    m = out.shape[0]
    for i in range(m):
        out[i] = 0.0
    for p in range(P.shape[0]):
        zp = z ** (p + e0)
        for i in range(m):
            out[i] += P[p, i] * zp


@helper(cache=True, fastmath=_FAST)
def _family_arrays(lam, zref, e0, omega0, omega_is_lam, Mp, Cp, Kp, Wp, coefp, actsp, Fp, M, C, K, W, coef, acts,
                   Fext):
    """The model arrays of one lane at parameter ``lam`` from their polynomials in ``z = lam / zref``.

    Returns ω (``lam`` itself when the frequency is continued).
    """
    z = lam / zref
    _poly_eval(Mp, e0, z, M.reshape(-1))
    _poly_eval(Cp, e0, z, C.reshape(-1))
    _poly_eval(Kp, e0, z, K.reshape(-1))
    _poly_eval(Wp, e0, z, W.reshape(-1))
    _poly_eval(coefp, e0, z, coef)
    _poly_eval(actsp, e0, z, acts.reshape(-1))
    _poly_eval(Fp, e0, z, Fext.reshape(-1))
    return lam if omega_is_lam else omega0


@helper(cache=True, optimised_by_callers=True)
def _correct_lane(y, c, g, t_prev, xs, ls, fs, zref, e0, omega0, omega_is_lam, Mp, Cp, Kp, Wp, coefp, actsp, Fp,
                  pd, pv, win, cosT, sinT, H, tol, max_iter, work, t_out):
    """Bordered Newton corrector of one lane (``y`` updated in place) and the tangent at its solution.

    Solves ``R(x, λ) = 0, c·y = g`` in the scaled unknowns ``y = (x/xs, λ/ls)``
    (rows scaled by ``1/fs``); ``∂R/∂λ`` is a central difference taken once at
    the first iterate. Then ``[A; t_prev] t = e`` gives the unit tangent
    ``t_out``. Returns (converged, iterations, sign of ``det [A; t]``).
    """
    M, C, K, W, coef, acts, Fext, x, R, Rp, J, Ab, Ab3, rhs, dy, col, scratch = work
    n = M.shape[0]
    L = 2 * H + 1
    nu = n * L
    nt = pd.shape[0]
    m = nu + 1
    prev = np.inf
    ok = False
    it = 0
    while True:
        lam = y[nu] * ls
        for j in range(n):
            for r in range(L):
                x[j, r] = y[j * L + r] * xs
        w = _family_arrays(lam, zref, e0, omega0, omega_is_lam, Mp, Cp, Kp, Wp, coefp, actsp, Fp, M, C, K, W, coef,
                           acts, Fext)
        _hb_residual(x, w, H, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, np.bool_(True), R, scratch)
        _hb_jacobian(w, H, M, C, K, cosT, sinT, nt, J, scratch)
        if it == 0:
            d = 1e-6 * ls
            for sgn in (1.0, -1.0):
                wd = _family_arrays(lam + sgn * d, zref, e0, omega0, omega_is_lam, Mp, Cp, Kp, Wp, coefp, actsp,
                                    Fp, M, C, K, W, coef, acts, Fext)
                _hb_residual(x, wd, H, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, np.bool_(False), Rp, scratch)
                for r in range(nu):
                    if sgn > 0:
                        col[r] = Rp[r]
                    else:
                        col[r] = (col[r] - Rp[r]) * ls / (2.0 * d) / fs
        rn = 0.0
        for r in range(nu):
            a = abs(R[r]) / fs
            if not (a <= rn):
                rn = a
        gap = -g
        for i in range(m):
            gap += c[i] * y[i]
        if rn <= tol and abs(gap) <= 1e-12:
            ok = True
            break
        if not np.isfinite(rn) or rn > 1e3 * prev or it == max_iter:
            break
        prev = rn
        for r in range(nu):
            for k in range(nu):
                Ab[r, k] = J[r, k] * xs / fs
            Ab[r, nu] = col[r]
            rhs[r] = -R[r] / fs
        for k in range(m):
            Ab[nu, k] = c[k]
        rhs[nu] = -gap
        if _lu_solve_sign(Ab, Ab3, rhs, dy)[1] == 0.0:
            break
        for i in range(m):
            y[i] += dy[i]
        it += 1
    # the tangent at the last iterate
    for r in range(nu):
        for k in range(nu):
            Ab[r, k] = J[r, k] * xs / fs
        Ab[r, nu] = col[r]
        rhs[r] = 0.0
    for k in range(m):
        Ab[nu, k] = t_prev[k]
    rhs[nu] = 1.0
    # det [A; t] = det [A; t_prev] (t·t) / |t|: linear in the last row, whose cofactors are det [A; t_prev] times
    # the unnormalised tangent; so the tangent's own solve gives the sign
    sign = _lu_solve_sign(Ab, Ab3, rhs, t_out)[1]
    if sign == 0.0:
        return False, it, 0.0
    nrm = 0.0
    for i in range(m):
        nrm += t_out[i] * t_out[i]
    nrm = np.sqrt(nrm)
    for i in range(m):
        t_out[i] /= nrm
    return ok, it, sign


def hb_correct(y, c, g, t_prev, lanes, xs, ls, fs, zref, e0, omega0, omega_is_lam, P, pd, pv, win, cosT, sinT, H,
               tol, max_iter, threads):
    """Arclength correctors of many lanes (branch directions) in one call; see :func:`_correct_lane`.

    Run by :func:`_march_rows` (one compiled function for both: a second caller of the corrector would compile
    it again). With ``threads`` False the rows run on the calling thread (no thread-pool launch: a few lanes
    cost less than waking the pool).

    Parameters
    ----------
    y : (B, nu+1) scaled starts (overwritten with the solutions); c, t_prev : (B, nu+1); g : (B,)
    lanes : (B,) the branch of each row, indexing ``omega0 (branches,)`` and the seven polynomial coefficient
        stacks ``P = (Mp, Cp, Kp, Wp, coefp, actsp, Fp)``: ``Mp (lanes, np, n*n)``, ``Cp``, ``Kp``,
        ``Wp (lanes, np, nc*n)``, ``coefp (lanes, np, nt)``, ``actsp (lanes, np, nt*n)``, ``Fp (lanes, np, n*(2H+1))``
    xs, fs : (B,) scales of the unknowns and of the residual rows; ls, zref : scalars; e0 : lowest exponent

    Returns
    -------
    ok : (B,) bool; iterations : (B,); tangent : (B, nu+1); det_sign : (B,)
    """
    B, m = y.shape
    state = np.zeros(B, dtype=np.int64)
    iters = np.zeros(B, dtype=np.int64)
    tan = np.zeros((B, 1, m))
    det = np.zeros((B, 1))
    fopts = np.array([tol, 0.0, 0.0, 0.0, 0.0, 0.0])
    iopts = np.array([max_iter, 0], dtype=np.int64)
    args = (np.bool_(True), y, t_prev, c, g, np.zeros(B), np.zeros(B, dtype=np.int64), state, np.zeros((B, 1, m)), tan,
            det, iters, lanes, xs, ls, fs, zref, e0, omega0, omega_is_lam, P, pd, pv, win, cosT, sinT, H, fopts, iopts)
    compile_vectorized(_march_rows, *args)  # (the LU's row chunks: see _lu_solve_sign)
    run_blocks(_march_rows, B, *args, threads=None if threads else 1)
    return state == 1, iters, tan[:, 0], det[:, 0]


@allocating_helper(cache=True)
def _lane_work(n, nc, nt, H, N):
    """Work arrays of :func:`_correct_lane` for models of ``n`` dofs, ``nc`` columns and ``nt`` terms."""
    L = 2 * H + 1
    nu = n * L
    m = nu + 1
    Ab, Ab3 = _padded_matrix(m)
    return (np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty((nc, n)), np.empty(nt),
            np.empty((nt, n)), np.empty((n, L)), np.empty((n, L)), np.empty(nu), np.empty(nu),
            np.empty((nu, nu)), Ab, Ab3, np.empty(m), np.empty(m), np.empty(nu), hb_scratch(n, nc, N, H))




@njit(cache=True, nogil=True)
def _march_rows(b0, b1, correct_only, y, t, cs, gs, h, count, state, Yout, Tout, Dout, nout, lanes, xs, ls, fs,
                zref, e0, omega0, omega_is_lam, P, pd, pv, win, cosT, sinT, H, fopts, iopts):
    """Lanes ``b0 … b1-1`` of :func:`hb_march`, each until it stops or its output rows are full; with
    ``correct_only``, rows ``b0 … b1-1`` of :func:`hb_correct` (``t`` the previous tangents, ``cs, gs`` the
    hyperplanes; ``state`` 1 where the corrector converged, ``nout`` its iterations, ``Tout[:, 0]`` and
    ``Dout[:, 0]`` the tangent and the determinant's sign). Work arrays are allocated once for the rows;
    one function for both, and no loop calling a lane function: numba would compile the corrector, or the
    lane function, once in each caller."""
    m = y.shape[1]
    n = int(np.sqrt(P[0].shape[2]))
    work = _lane_work(n, P[3].shape[2] // n, P[4].shape[2], H, cosT.shape[1])
    yp, c, tn, yb, e = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    Mp, Cp, Kp, Wp, coefp, actsp, Fp = P
    tol, min_step, max_step, cos_turn, lo, hi = fopts[0], fopts[1], fopts[2], fopts[3], fopts[4], fopts[5]
    max_iter, max_points = iopts[0], iopts[1]
    if correct_only:
        for b in range(b0, b1):
            ln = lanes[b]
            ok, it, sg = _correct_lane(y[b], cs[b], gs[b], t[b], xs[b], ls, fs[b], zref, e0, omega0[ln],
                                       omega_is_lam, Mp[ln], Cp[ln], Kp[ln], Wp[ln], coefp[ln], actsp[ln], Fp[ln],
                                       pd, pv, win, cosT, sinT, H, tol, max_iter, work, Tout[b, 0])
            state[b] = 1 if ok else 0
            nout[b] = it
            Dout[b, 0] = sg
        return
    for b in range(b0, b1):
        ln = lanes[b]
        k = 0
        while state[b] == MARCH_ACTIVE and k < Yout.shape[1]:
            g = 0.0
            for i in range(m):
                c[i] = t[b, i]
                yp[i] = y[b, i] + h[b] * t[b, i]
                g += c[i] * yp[i]
            ok, it, sg = _correct_lane(yp, c, g, c, xs[b], ls, fs[b], zref, e0, omega0[ln], omega_is_lam, Mp[ln],
                                       Cp[ln], Kp[ln], Wp[ln], coefp[ln], actsp[ln], Fp[ln], pd, pv, win, cosT, sinT,
                                       H, tol, max_iter, work, tn)
            dot = 0.0
            fin = 0.0
            for i in range(m):
                dot += tn[i] * c[i]
                fin += yp[i] + tn[i]
            ok = ok and np.isfinite(fin) and dot >= cos_turn
            out = ok and (yp[m - 1] > hi or yp[m - 1] < lo)
            if out:  # the step leaves the span: the last point is put on the bound itself
                bound = hi if yp[m - 1] > hi else lo
                frac = (bound - y[b, m - 1]) / (yp[m - 1] - y[b, m - 1])
                for i in range(m):
                    yb[i] = y[b, i] + frac * (yp[i] - y[b, i])
                    e[i] = 0.0
                    c[i] = t[b, i]
                e[m - 1] = 1.0
                ok, _, sg = _correct_lane(yb, e, bound, c, xs[b], ls, fs[b], zref, e0, omega0[ln], omega_is_lam,
                                          Mp[ln], Cp[ln], Kp[ln], Wp[ln], coefp[ln], actsp[ln], Fp[ln], pd, pv, win,
                                          cosT, sinT, H, tol, max_iter, work, tn)
                fin = 0.0
                for i in range(m):
                    yp[i] = yb[i]
                    fin += yb[i] + tn[i]
                ok = ok and np.isfinite(fin)
            if ok:
                for i in range(m):
                    Yout[b, k, i] = yp[i]
                    Tout[b, k, i] = tn[i]
                    y[b, i] = yp[i]
                    t[b, i] = tn[i]
                Dout[b, k] = sg
                k += 1
                count[b] += 1
                if out:
                    state[b] = MARCH_END
                elif count[b] >= max_points:
                    state[b] = MARCH_MAX_POINTS
                else:
                    grow = 1.6 if it <= 2 else (1.25 if it <= 4 else (0.7 if it >= 7 else 1.0))
                    h[b] = min(h[b] * grow, max_step)
            else:
                h[b] *= 0.5
                if h[b] < min_step:
                    state[b] = MARCH_FAILED
        nout[b] = k


def hb_march(y, t, h, count, state, capacity, lanes, xs, ls, fs, zref, e0, omega0, omega_is_lam, P, pd, pv, win,
             cosT, sinT, H, fopts, iopts, threads):
    """Pseudo-arclength steps of many lanes (branch directions), each until it stops or ``capacity`` points.

    The predictor ``y + h t``, the corrector :func:`_correct_lane` on the
    hyperplane orthogonal to ``t``, a turn check, the last point placed on the
    span's bound, and the step control (grow after few iterations, halve on a
    failed or over-turned step) all run here, without Python per step. A lane
    that is still active when its ``capacity`` rows are full is resumed by a
    further call with the same state arrays.

    Parameters
    ----------
    y, t : (B, m) last accepted scaled point and unit tangent of each lane (updated)
    h : (B,) current step; count : (B,) accepted points so far; state : (B,) ``MARCH_*`` (all updated)
    capacity : rows of the output arrays per lane
    lanes, xs, ls, fs, zref, e0, omega0, omega_is_lam, P (the seven coefficient stacks), pd, pv, win,
        cosT, sinT, H : as for :func:`hb_correct`
    fopts : float64 ``[tol, min_step, max_step, cos(max_turn), lo, hi]`` (the span in scaled λ)
    iopts : int64 ``[max_iter, max_points]``

    Returns
    -------
    Y, T : (B, capacity, m) accepted points and tangents; det_sign : (B, capacity); rows : (B,) rows used
    """
    B, m = y.shape
    Yout = np.full((B, capacity, m), np.nan)
    Tout = np.full((B, capacity, m), np.nan)
    Dout = np.zeros((B, capacity))
    nout = np.zeros(B, dtype=np.int64)
    # (lanes differ in length: the pieces are handed out as threads come free)
    args = (np.bool_(False), y, t, np.zeros((B, m)), np.zeros(B), h, count, state, Yout, Tout, Dout, nout, lanes, xs,
            ls, fs, zref, e0, omega0, omega_is_lam, P, pd, pv, win, cosT, sinT, H, fopts, iopts)
    compile_vectorized(_march_rows, *args)  # (the LU's row chunks: see _lu_solve_sign)
    run_blocks(_march_rows, B, *args, threads=None if threads else 1)
    return Yout, Tout, Dout, nout


# ---------------------------------------------------------------------------
# Floquet monodromy matrix
# ---------------------------------------------------------------------------
@njit(cache=True, nogil=True, fastmath=_FAST)
def _monodromy_chunks(ch0, ch1, chunk, x, omega, Minv_all, C, K, W, coef, acts, pd, pv, win, H, cosT, sinT, Phi_out):
    """Chunks ``ch0 … ch1-1`` (of ``chunk`` points) of :func:`monodromy`, into ``Phi_out``."""
    B, n = x.shape[0], x.shape[1]
    P = cosT.shape[1]
    S = (P - 1) // 2
    for ch in range(ch0, ch1):
        lo = ch * chunk
        hi = min(B, lo + chunk)
        Lc = hi - lo
        Lp = (Lc + _TILE - 1) // _TILE * _TILE  # (whole tiles: see _state_matrices)
        Aq = np.empty((P, n, n, Lp))
        Av = np.empty((P, n, n, Lp))
        hl = np.empty(Lc)
        _state_matrices(lo, Lc, x, omega, Minv_all, C, K, W, coef, acts, pd, pv, win, H, cosT, sinT, S, hl, Aq, Av)
        if n == 1:
            _rk4_monodromy_1dof(Aq, Av, hl, S, Lc, lo, Phi_out)
        else:
            _rk4_monodromy(Aq, Av, hl, S, n, Lc, lo, Phi_out)


#: points whose state matrices :func:`_state_matrices` samples before it writes them batch-last (a tile of
#: the transpose: each phase's row of the tile is one cache line); one in the interpreted copy, where the
#: copies of a whole tile's padding would cost more than the cache lines
_TILE = 8 if _COMPILED else 1


@allocating_helper(cache=True, inline="always", fastmath=_FAST)
def _state_matrices(lo, Lc, x, omega, Minv_all, C, K, W, coef, acts, pd, pv, win, H, cosT, sinT, S, hl, Aq, Av):
    """The lower blocks ``Aq = -M⁻¹(K + ∂f/∂q)``, ``Av = -M⁻¹(C + ∂f/∂q̇)`` of the state matrix at the table's
    phases, batch-last ``(P, n, n, Lp)`` (``Lp ≥ Lc``, whole tiles), and the steps ``hl (Lc,)`` of RK4 at
    ``S`` steps per period, for the points ``lo … lo+Lc-1``.

    Each point's matrices are formed along its phases into a tile of :data:`_TILE` points, which is then
    written across the batch phase by phase: written point by point, every value would land on a cache line
    of its own (the batch-last rows are ``Lc`` values apart), and the stores cost more than the sampling.
    """
    n = x.shape[1]
    nc = pd.shape[1]
    P = cosT.shape[1]
    qs = np.empty((n, P))
    vs = np.empty((n, P))
    f = np.empty((n, P))
    Gq = np.empty((n, n, P))
    Gv = np.empty((n, n, P))
    Z = np.empty((nc, P))
    V = np.empty((nc, P))
    val = np.empty(P)
    dval = np.empty(P)
    Tq = np.empty((_TILE, n, n, P))
    Tv = np.empty((_TILE, n, n, P))
    for t0 in range(0, Lc, _TILE):
        tn = min(_TILE, Lc - t0)
        for tb in range(tn):
            b = lo + t0 + tb
            hl[t0 + tb] = 2.0 * np.pi / omega[b] / S
            _hb_samples(x[b], omega[b], H, cosT, sinT, qs, vs)
            _nl_at_samples(qs, vs, W[b], coef[b], acts[b], pd, pv, win, np.bool_(False), np.bool_(True), Z, V, val,
                           dval, f, Gq, Gv)
            # (the sum over r outside the loop along the phases, which then vectorises)
            for j in range(n):
                for l2 in range(n):
                    tq = Tq[tb, j, l2]
                    tv = Tv[tb, j, l2]
                    for i in range(P):
                        tq[i] = 0.0
                        tv[i] = 0.0
                    for r in range(n):
                        m = Minv_all[b, j, r]
                        kq = K[b, r, l2]
                        cv = C[b, r, l2]
                        gq = Gq[r, l2]
                        gv = Gv[r, l2]
                        for i in range(P):
                            tq[i] += m * (kq + gq[i])
                            tv[i] += m * (cv + gv[i])
                    for i in range(P):
                        tq[i] = -tq[i]
                        tv[i] = -tv[i]
        # (a whole tile, a fixed count that the loop unrolls: Aq and Av are that wide, and the columns of the
        # points past the last are never read)
        for i in range(P):
            for j in range(n):
                for l2 in range(n):
                    for tb in range(_TILE):
                        Aq[i, j, l2, t0 + tb] = Tq[tb, j, l2, i]
                        Av[i, j, l2, t0 + tb] = Tv[tb, j, l2, i]


@allocating_helper(cache=True, inline="always", fastmath=_FAST)
def _rk4_monodromy(Aq, Av, hl, S, n, Lc, lo, Phi_out):
    """RK4 of the variational equation ``Φ' = A Φ``, ``Φ(0) = I``, over ``S`` steps for ``Lc`` points
    (batch-last state matrices of :func:`_state_matrices`), into ``Phi_out[lo:lo+Lc]``."""
    ns = 2 * n
    Phi = np.zeros((ns, ns, Lc))
    for r in range(ns):
        for bl in range(Lc):
            Phi[r, r, bl] = 1.0
    T = np.empty((ns, ns, Lc))
    k = np.empty((ns, ns, Lc))
    acc = np.empty((ns, ns, Lc))
    for s in range(S):
        # the four stages in one loop (one copy of the products to compile, not four): stage ``st`` takes
        # the matrix at phase 2s + (0, 1, 1, 2)[st] and adds (1, 2, 2, 1)[st] k to the accumulated slope
        for r in range(ns):
            for c in range(ns):
                for bl in range(Lc):
                    acc[r, c, bl] = 0.0
        for st in range(4):
            _state_matmul(Aq, Av, 2 * s + (st + 1) // 2, Phi if st == 0 else T, k, n, Lc)
            if st < 3:
                wk = 1.0 if st == 0 else 2.0
                half = 1.0 if st == 2 else 0.5
                for r in range(ns):
                    for c in range(ns):
                        for bl in range(Lc):
                            acc[r, c, bl] += wk * k[r, c, bl]
                            T[r, c, bl] = Phi[r, c, bl] + half * hl[bl] * k[r, c, bl]
            else:
                for r in range(ns):
                    for c in range(ns):
                        for bl in range(Lc):
                            Phi[r, c, bl] += (hl[bl] / 6.0) * (acc[r, c, bl] + k[r, c, bl])
    for bl in range(Lc):
        for r in range(ns):
            for c in range(ns):
                Phi_out[lo + bl, r, c] = Phi[r, c, bl]


@allocating_helper(cache=True, inline="always", fastmath=_FAST)
def _rk4_monodromy_1dof(Aq, Av, hl, S, Lc, lo, Phi_out):
    """:func:`_rk4_monodromy` for one dof: the 2×2 ``Φ`` of a point and its four stages held in scalars, one
    pass along the batch per step (a vectorised loop whose values stay in registers; the general one passes
    over ``k``, ``T`` and the accumulated slope in memory at every stage)."""
    P00 = np.ones(Lc)
    P01 = np.zeros(Lc)
    P10 = np.zeros(Lc)
    P11 = np.ones(Lc)
    for s in range(S):
        i0 = 2 * s
        for bl in range(Lc):
            h = hl[bl]
            p00 = P00[bl]
            p01 = P01[bl]
            p10 = P10[bl]
            p11 = P11[bl]
            # stage 1 at phase 2s: k = A Φ, with A = [[0, 1], [a, v]]
            a = Aq[i0, 0, 0, bl]
            v = Av[i0, 0, 0, bl]
            k10 = a * p00 + v * p10
            k11 = a * p01 + v * p11
            c00, c01, c10, c11 = p10, p11, k10, k11
            t00, t01, t10, t11 = p00 + 0.5 * h * p10, p01 + 0.5 * h * p11, p10 + 0.5 * h * k10, p11 + 0.5 * h * k11
            # stages 2 and 3 at the half step
            a = Aq[i0 + 1, 0, 0, bl]
            v = Av[i0 + 1, 0, 0, bl]
            k10 = a * t00 + v * t10
            k11 = a * t01 + v * t11
            c00, c01, c10, c11 = c00 + 2.0 * t10, c01 + 2.0 * t11, c10 + 2.0 * k10, c11 + 2.0 * k11
            t00, t01, t10, t11 = p00 + 0.5 * h * t10, p01 + 0.5 * h * t11, p10 + 0.5 * h * k10, p11 + 0.5 * h * k11
            k10 = a * t00 + v * t10
            k11 = a * t01 + v * t11
            c00, c01, c10, c11 = c00 + 2.0 * t10, c01 + 2.0 * t11, c10 + 2.0 * k10, c11 + 2.0 * k11
            t00, t01, t10, t11 = p00 + h * t10, p01 + h * t11, p10 + h * k10, p11 + h * k11
            # stage 4 at phase 2s + 2
            a = Aq[i0 + 2, 0, 0, bl]
            v = Av[i0 + 2, 0, 0, bl]
            k10 = a * t00 + v * t10
            k11 = a * t01 + v * t11
            P00[bl] = p00 + (h / 6.0) * (c00 + t10)
            P01[bl] = p01 + (h / 6.0) * (c01 + t11)
            P10[bl] = p10 + (h / 6.0) * (c10 + k10)
            P11[bl] = p11 + (h / 6.0) * (c11 + k11)
    for bl in range(Lc):
        Phi_out[lo + bl, 0, 0] = P00[bl]
        Phi_out[lo + bl, 0, 1] = P01[bl]
        Phi_out[lo + bl, 1, 0] = P10[bl]
        Phi_out[lo + bl, 1, 1] = P11[bl]


def monodromy(x, omega, Minv_all, C, K, W, coef, acts, pd, pv, win, H, cosT, sinT):
    """Monodromy matrix of the variational equation about the periodic orbit ``x``.

    RK4 over one period ``2π/ω`` with ``S`` steps, where the tables
    ``cosT, sinT`` of shape ``(H+1, 2S+1)`` hold ``cos kθ, sin kθ`` at the
    half-step phases ``θ_i = πi/S``. The state matrix is
    ``[[0, I], [-M⁻¹(K + ∂f/∂q), -M⁻¹(C + ∂f/∂q̇)]]``; only its lower blocks
    are stored. Points are integrated in chunks, batch-last, so that the
    small matrix products vectorise across points; for one dof the 2×2 step
    runs on numbers held in registers (:func:`_rk4_monodromy_1dof`), the
    general one on the chunk's arrays (:func:`_rk4_monodromy`).

    Returns
    -------
    Phi : (B, 2n, 2n)
    """
    B, n, _ = x.shape
    P = cosT.shape[1]
    Phi_out = np.zeros((B, 2 * n, 2 * n))
    chunk = max(4, min(64, 524288 // (2 * P * n * n)))
    run_blocks(_monodromy_chunks, (B + chunk - 1) // chunk, chunk, x, omega, Minv_all, C, K, W, coef, acts, pd, pv,
               win, H, cosT, sinT, Phi_out)
    return Phi_out


@helper(cache=True, inline="always")
def _state_matmul(Aq, Av, i, X, out, n, Lc):
    """``out = A_i X`` for the state matrix ``A_i = [[0, I], [Aq_i, Av_i]]``, batch-last ``(2n, 2n, Lc)``."""
    ns = 2 * n
    for r in range(n):
        for c in range(ns):
            for bl in range(Lc):
                out[r, c, bl] = X[n + r, c, bl]
                out[n + r, c, bl] = 0.0
            for l2 in range(n):
                for bl in range(Lc):
                    out[n + r, c, bl] += Aq[i, r, l2, bl] * X[l2, c, bl] + Av[i, r, l2, bl] * X[n + l2, c, bl]


# ---------------------------------------------------------------------------
# time domain: fixed-step RK4, vectorised across the batch
# ---------------------------------------------------------------------------
@helper(cache=True, fastmath=_FAST)
def _td_deriv(q, dq, Fi, Minv, C, K, W, coef, acts, pd, pv, win, Lc, z, v, val, f, acc):
    """Accelerations of the first ``Lc`` points (chunk-local, batch-last arrays), written to ``acc (n, ·)``."""
    n = q.shape[0]
    nt, nc = pd.shape
    for j in range(n):
        if Fi.shape[1] == 1:  # (a forcing shared by every point)
            for b in range(Lc):
                f[j, b] = Fi[j, 0]
        else:
            for b in range(Lc):
                f[j, b] = Fi[j, b]
    for j in range(n):
        for l2 in range(n):
            for b in range(Lc):
                f[j, b] -= C[j, l2, b] * dq[l2, b] + K[j, l2, b] * q[l2, b]
    if nt > 0:
        for c in range(nc):
            for b in range(Lc):
                z[c, b] = 0.0
                v[c, b] = 0.0
            for j in range(n):
                for b in range(Lc):
                    z[c, b] += W[c, j, b] * q[j, b]
                    v[c, b] += W[c, j, b] * dq[j, b]
        for t in range(nt):
            for b in range(Lc):
                val[b] = coef[t, b]
            _monomial_times(val, z, v, pd[t], pv[t], Lc)
            _window_times(val, z, v, win[t], Lc)
            for j in range(n):
                for b in range(Lc):
                    f[j, b] -= acts[t, j, b] * val[b]
    for j in range(n):
        for b in range(Lc):
            acc[j, b] = 0.0
        for l2 in range(n):
            for b in range(Lc):
                acc[j, b] += Minv[j, l2, b] * f[l2, b]




# the monomials with a power of ``q`` and of total degree ≥ 2 (those a damper polynomial in ``q̇`` lacks)
_CUBIC_MIXED = (3, 4, 6, 7, 8)


@helper(cache=True, fastmath=_FAST)
def _cubic(P, b, x, y, mixed):
    """``Σ_m P[m, b] x^i y^j`` over :data:`~._codes.CUBIC_MONOMIALS`; without ``mixed`` (a literal) the
    monomials of :data:`_CUBIC_MIXED` are left out (zero in a damper polynomial in ``q̇``)."""
    v = P[0, b] + P[1, b] * x + y * (P[2, b] + y * (P[5, b] + P[9, b] * y))
    if mixed:
        v += x * (P[3, b] * x + P[4, b] * y + P[6, b] * (x * x) + P[7, b] * (x * y) + P[8, b] * (y * y))
    return v


@helper(cache=True, fastmath=_FAST)
def _rk4_point_cubic(q, dq, f0, f1, f2, P, b, hb, mq, mv, start, mixed):
    """One RK4 step of single-dof point ``b`` (see :func:`_rk4_step_cubic`); ``f0, f1, f2`` the forcing at
    the step's start, middle and end."""
    x = q[0, b]
    y = dq[0, b]
    start[0, b] = x
    start[1, b] = y
    a1 = f0 + _cubic(P, b, x, y, mixed)
    x2 = x + 0.5 * hb * y
    y2 = y + 0.5 * hb * a1
    a2 = f1 + _cubic(P, b, x2, y2, mixed)
    x3 = x + 0.5 * hb * y2
    y3 = y + 0.5 * hb * a2
    a3 = f1 + _cubic(P, b, x3, y3, mixed)
    x4 = x + hb * y3
    y4 = y + hb * a3
    a4 = f2 + _cubic(P, b, x4, y4, mixed)
    hb6 = hb / 6.0
    xn = x + hb6 * (y + 2.0 * y2 + 2.0 * y3 + y4)
    yn = y + hb6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    q[0, b] = xn
    dq[0, b] = yn
    # (np.maximum, not max: its store is unconditional and a NaN propagates, so the loop over the points
    # vectorises; max becomes a conditional store, which keeps the loop scalar)
    mq[b] = np.maximum(mq[b], abs(xn))
    mv[b] = np.maximum(mv[b], abs(yn))


@helper(cache=True, fastmath=_FAST, error_model="numpy")
def _rk4_step_cubic(q, dq, F, s, S, P, h, L, mq, mv, start, mixed, stride):
    """One RK4 step of the first ``L`` single-dof points, ``q̈ = F(t) + Σ_m P_m q^i q̇^j``, in place.

    One fused loop over the points (it vectorises): ``F (2S, 1, ·)`` is the
    forcing already divided by the mass at the half-step phases (``(2S, 1, 1)``:
    the same for every point), ``P (10, ·)``
    the polynomial of :data:`~._codes.CUBIC_MONOMIALS` with the linear spring and
    damper included (divided by the mass, sign of an acceleration); without
    ``mixed`` the monomials of :data:`_CUBIC_MIXED` are taken as zero (about
    half the arithmetic).
    ``mq, mv`` accumulate the largest ``|q|, |q̇|``; ``start (2, ·)`` receives the states before the step.
    ``stride`` (1 or 2) is the step in units of ``h``: with 2, step ``s`` of a period of ``S/2`` steps.
    """
    i0 = 2 * stride * s
    i1 = i0 + stride
    i2 = (i0 + 2 * stride) % (2 * S)
    # one loop per case: a forcing shared by every point or not; ``mixed`` passed on as a literal, so that
    # each loop is compiled for its own polynomial
    if F.shape[2] == 1:
        f0, f1, f2 = F[i0, 0, 0], F[i1, 0, 0], F[i2, 0, 0]
        if mixed:
            for b in range(L):
                _rk4_point_cubic(q, dq, f0, f1, f2, P, b, stride * h[b], mq, mv, start, True)
        else:
            for b in range(L):
                _rk4_point_cubic(q, dq, f0, f1, f2, P, b, stride * h[b], mq, mv, start, False)
    elif mixed:
        for b in range(L):
            _rk4_point_cubic(q, dq, F[i0, 0, b], F[i1, 0, b], F[i2, 0, b], P, b, stride * h[b], mq, mv, start,
                             True)
    else:
        for b in range(L):
            _rk4_point_cubic(q, dq, F[i0, 0, b], F[i1, 0, b], F[i2, 0, b], P, b, stride * h[b], mq, mv, start,
                             False)


@helper(cache=True, fastmath=_FAST)
def _rk4_stage(q, dq, vel, acc, kq, qt, dqt, c, h, L):
    """Store the stage slope ``kq = vel`` and form the next stage state ``q + c h vel, q̇ + c h acc``.

    ``vel`` may be ``dqt`` itself (read before it is overwritten); ``c`` includes the step's stride.
    """
    for j in range(q.shape[0]):
        for b in range(L):
            kq[j, b] = vel[j, b]
            dqt[j, b] = dq[j, b] + c * h[b] * acc[j, b]
            qt[j, b] = q[j, b] + c * h[b] * kq[j, b]


@helper(cache=True, fastmath=_FAST, error_model="numpy")
def _rk4_step(q, dq, F, s, S, Minv, C, K, W, coef, acts, pd, pv, win, h, L, work, z, v, val, mq, mv, stride):
    """One RK4 step of the first ``L`` points of any model (batch-last arrays), in place.

    ``F (2S, n, ·)`` is the generalised forcing at the half-step phases (``(2S, n, 1)``: the same for every
    point);
    ``work (10, n, ·)``, ``z, v (nc, ·)`` and ``val (·)`` are scratch. ``mq,
    mv`` accumulate the largest ``|q_j|, |q̇_j|``. ``stride`` as in :func:`_rk4_step_cubic`.
    """
    n = q.shape[0]
    qt, dqt, k1q, k1v, k2q, k2v = work[0], work[1], work[2], work[3], work[4], work[5]
    k3q, k3v, k4v, f = work[6], work[7], work[8], work[9]
    i0 = 2 * stride * s
    i1 = i0 + stride
    i2 = (i0 + 2 * stride) % (2 * S)
    _td_deriv(q, dq, F[i0], Minv, C, K, W, coef, acts, pd, pv, win, L, z, v, val, f, k1v)
    _rk4_stage(q, dq, dq, k1v, k1q, qt, dqt, 0.5 * stride, h, L)
    _td_deriv(qt, dqt, F[i1], Minv, C, K, W, coef, acts, pd, pv, win, L, z, v, val, f, k2v)
    _rk4_stage(q, dq, dqt, k2v, k2q, qt, dqt, 0.5 * stride, h, L)
    _td_deriv(qt, dqt, F[i1], Minv, C, K, W, coef, acts, pd, pv, win, L, z, v, val, f, k3v)
    _rk4_stage(q, dq, dqt, k3v, k3q, qt, dqt, 1.0 * stride, h, L)
    _td_deriv(qt, dqt, F[i2], Minv, C, K, W, coef, acts, pd, pv, win, L, z, v, val, f, k4v)
    for j in range(n):
        for b in range(L):
            hb6 = stride * h[b] / 6.0
            q[j, b] += hb6 * (k1q[j, b] + 2.0 * k2q[j, b] + 2.0 * k3q[j, b] + dqt[j, b])
            dq[j, b] += hb6 * (k1v[j, b] + 2.0 * k2v[j, b] + 2.0 * k3v[j, b] + k4v[j, b])
            mq[b] = np.maximum(mq[b], abs(q[j, b]))
            mv[b] = np.maximum(mv[b], abs(dq[j, b]))


@njit(cache=True, error_model="numpy")
def orbit_estimate(d, d_prev, rho_measured):
    """Remaining distance to the periodic orbit from two successive Poincaré differences.

    ``d, d_prev`` are the relative distances between the last two pairs of
    successive Poincaré points. The estimate assumes geometric convergence
    with ratio ``ρ = d / d_prev``: ``d ρ/(1-ρ)``, floored at ``0.05 d``,
    infinite when ``ρ ≥ 0.95`` (too slow to estimate from two differences).
    ``rho_measured`` (NaN where unknown) is a contraction rate measured over
    several periods (the largest root of an extrapolation polynomial): where
    it is known, ``ρ`` is the larger of the two and rates up to 0.999 are
    trusted.

    Returns
    -------
    estimate, rho : float
    """
    rho = d / d_prev if d_prev > 0 else 0.0
    known = np.isfinite(rho_measured)
    rho = max(rho, rho_measured) if known else rho
    limit = 0.999 if known else 0.95
    e = max(d * rho / (1.0 - rho), 0.05 * d) if rho < limit else np.inf
    return (0.0 if d == 0.0 else e), rho


@helper(cache=True, fastmath=_FAST, error_model="numpy")
def _spectral_radius(A, m, Q, rtol):
    """Largest eigenvalue modulus ``ρ`` of the leading ``m × m`` block of the real matrix ``A``.

    Closed forms for ``m ≤ 2``. Above, by repeated squaring (``A`` is
    overwritten; ``Q`` of at least the same size is scratch): the Frobenius
    norm is submultiplicative, so ``‖A^k‖^{1/k}`` (``k = 2^j``) never falls
    below ``ρ`` and decreases to it, its excess about halving with every
    squaring; it is stopped when a squaring lowers it by less than ``rtol``
    of itself (at most 60 squarings), so its excess is about ``rtol``. Each
    power is normalised, so nothing under- or overflows. The estimate is an
    upper bound: a contraction is never overstated.
    """
    if m == 1:
        return abs(A[0, 0])
    if m == 2:
        tr = A[0, 0] + A[1, 1]
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        disc = 0.25 * tr * tr - det
        if disc < 0.0:
            return np.sqrt(det)  # complex pair: |λ|² = det
        r = np.sqrt(disc)
        return max(abs(0.5 * tr + r), abs(0.5 * tr - r))
    log_est = 0.0  # log ‖A^k‖^{1/k} = Σ_i 2^{-i} log s_i over the norms s_i of the normalised powers
    weight = 1.0
    for it in range(60):
        s2 = 0.0
        for i in range(m):
            for j in range(m):
                s2 += A[i, j] * A[i, j]
        if not s2 > 0.0:
            return 0.0  # nilpotent
        if not np.isfinite(s2):
            return np.inf
        step = 0.5 * weight * np.log(s2)
        log_est += step
        if it > 0 and -step <= rtol:  # (the steps after the first are ≤ 0)
            break
        weight *= 0.5
        inv2 = 1.0 / s2
        for i in range(m):
            for j in range(m):
                r = 0.0
                for k in range(m):
                    r += A[i, k] * A[k, j]
                Q[i, j] = r * inv2
        for i in range(m):
            for j in range(m):
                A[i, j] = Q[i, j]
    return np.exp(log_est)


@helper(cache=True, fastmath=_FAST)
def _mgs_column(D, R, k0, i, ns):
    """Modified Gram-Schmidt step: column ``k0 + i`` of ``D (ns, ·)`` against columns ``k0 … k0+i-1``
    (orthonormal already), coefficients into ``R[:i+1, i]``.

    A column dependent on the others (to 1e-13 of the first column's norm) is zeroed, with ``R[i, i] = 0``.

    Returns
    -------
    bool
        The column is independent.
    """
    for jj in range(i):
        r = 0.0
        for k in range(ns):
            r += D[k, k0 + jj] * D[k, k0 + i]
        R[jj, i] = r
        for k in range(ns):
            D[k, k0 + i] -= r * D[k, k0 + jj]
    nrm = 0.0
    for k in range(ns):
        nrm += D[k, k0 + i] * D[k, k0 + i]
    nrm = np.sqrt(nrm)
    R[i, i] = nrm
    if nrm > 1e-13 * abs(R[0, 0]) and nrm > 0.0:
        inv = 1.0 / nrm
        for k in range(ns):
            D[k, k0 + i] *= inv
        return True
    R[i, i] = 0.0
    for k in range(ns):
        D[k, k0 + i] = 0.0
    return False


@helper(cache=True, fastmath=_FAST, error_model="numpy")
def _secant_point(X, F, first, count, b, scale, max_rate, xs, U, D, R, A, y, c):
    """Multisecant extrapolation of one point's Poincaré map to its fixed point.

    The map ``x ↦ P(x)`` (one period of integration) is known at ``count``
    pairs: starts ``X_i`` and residuals ``F_i = P(X_i) - X_i`` (slot
    ``(first + i) mod depth`` of ``X, F (depth, s, ·)``, oldest first; point
    ``b``). They need not be consecutive iterates: the pairs from before an
    earlier extrapolation stay valid. For an affine map and ``m + 1`` pairs
    the combination ``Σ γ_i (X_i + F_i)`` (``Σ γ_i = 1``) whose residual
    ``‖Σ γ_i F_i‖`` is least is the fixed point once the pairs span the
    map's active directions; for the nonlinear map near an attracting orbit
    it is a quasi-Newton step (Anderson mixing). For consecutive iterates,
    ``X_{i+1} = X_i + F_i``, it is reduced-rank extrapolation.

    The lowest degree ``m`` (newest ``m + 1`` pairs) whose combination
    cancels the newest residual to 1e-3 is used: once the fast modes have
    died out the pairs live in fewer dimensions than the state, and a higher
    degree would fit rounding noise. The least-squares problems of all
    degrees share one QR factorisation, grown by a column (an older pair) per
    degree. The secant model of the map on the span of the start
    differences, ``Ã = I + ΔX⁺ ΔF``, estimates the dominant Floquet
    multipliers: the step is valid only where its spectral radius
    (:func:`_spectral_radius`) is below ``max_rate`` (an attracting orbit),
    so that a sequence moving away from an unstable orbit is never pulled
    onto it.

    ``scale (s,)`` is the size of each state component; ``xs (s,)``
    receives the extrapolated state; ``U (depth, 2s)``, ``D (s, 2·depth)``,
    ``R (depth, depth)``, ``A (3, depth, depth)``, ``y (depth)``, ``c (depth)`` are scratch.

    Returns
    -------
    rate : float
        Spectral radius of the secant model (infinite where no degree fits).
    ok : bool
        The step is valid.
    """
    depth, ns = X.shape[0], X.shape[1]
    top = count - 1
    # scaled residuals U[i, :s] and starts U[i, s:], once for every degree
    for k in range(ns):
        xs[k] = 1.0 / scale[k]
    for i in range(count):
        slot = (first + i) % depth
        for k in range(ns):
            U[i, k] = F[slot, k, b] * xs[k]
            U[i, ns + k] = X[slot, k, b] * xs[k]
    size2 = 0.0
    for k in range(ns):
        size2 += U[top, k] * U[top, k]
    if not size2 > 0.0:
        return np.inf, False
    # Σ γ_i F_i with γ_top = 1 - Σ_{i<m} γ_i is F_top + ΔF c, ΔF = [F_{top-1-i} - F_top] (column i: the i-th
    # pair back): least squares on ΔF = Q R itself (modified Gram-Schmidt, not normal equations)
    proj2 = 0.0  # ‖Qᵀ F_top‖²: the residual of degree m is ‖F_top‖² - proj2
    for m in range(1, count):
        i = m - 1
        for k in range(ns):
            D[k, i] = U[top - m, k] - U[top, k]
        _mgs_column(D, R, np.int64(0), i, ns)  # (a dependent column is dropped: its coefficient is zero)
        r = 0.0
        for k in range(ns):
            r -= D[k, i] * U[top, k]
        y[i] = r
        proj2 += y[i] * y[i]
        if not size2 - proj2 <= 1e-6 * size2:  # fit ≤ 1e-3 of the newest residual
            continue
        for i2 in range(m - 1, -1, -1):
            if R[i2, i2] == 0.0:
                c[i2] = 0.0
                continue
            r = y[i2]
            for jj in range(i2 + 1, m):
                r -= R[i2, jj] * c[jj]
            c[i2] = r / R[i2, i2]
        last = 1.0
        finite = True
        for i2 in range(m):
            last -= c[i2]
            finite = finite and np.isfinite(c[i2])
        if not (finite and np.isfinite(last) and abs(last) > 1e-12):
            continue
        # the secant model on span ΔX: Ã = I + R_x⁻¹ Q_xᵀ ΔF (ΔX = Q_x R_x in columns m…2m-1 of D, R_x in A[0])
        Rx = A[0]
        for i2 in range(m):
            for k in range(ns):
                D[k, m + i2] = U[top - 1 - i2, ns + k] - U[top, ns + k]
            if not _mgs_column(D, Rx, m, i2, ns):
                return np.inf, False  # coincident starts: the model is not determined
        At = A[1]
        for jc in range(m):  # column jc of Q_xᵀ ΔF, then back substitution
            for i2 in range(m):
                r = 0.0
                for k in range(ns):
                    r += D[k, m + i2] * (U[top - 1 - jc, k] - U[top, k])
                y[i2] = r
            for i2 in range(m - 1, -1, -1):
                r = y[i2]
                for jj in range(i2 + 1, m):
                    r -= Rx[i2, jj] * At[jj, jc]
                At[i2, jc] = r / Rx[i2, i2]
        for i2 in range(m):
            At[i2, i2] += 1.0
        for i2 in range(m):  # (squared in place: a copy in A[0], R_x is no longer needed)
            for jj in range(m):
                Rx[i2, jj] = At[i2, jj]
        rate = _spectral_radius(Rx, m, A[2], 1e-5)
        if rate >= max_rate:  # not taken, perhaps slow: the precise rate decides (TD_SLOW)
            rate = _spectral_radius(At, m, A[2], 1e-10)
        ok = rate < max_rate
        for k in range(ns):
            slot = (first + top) % depth
            x = last * (X[slot, k, b] + F[slot, k, b])
            for i2 in range(m):
                slot = (first + top - 1 - i2) % depth
                x += c[i2] * (X[slot, k, b] + F[slot, k, b])
            xs[k] = x
            ok = ok and np.isfinite(x)
        return rate, ok
    return np.inf, False


# (IEEE arithmetic, no fast-math: the loop vectorises, and with fast-math its vector body and scalar remainder
# rounded differently, so a point's extrapolation depended on its column in the chunk, i.e. on the thread count)
@helper(cache=True, error_model="numpy")
def _secant_lanes2(X, F, first, mq, mv, max_rate, L, xs, rate, ok):
    """:func:`_secant_point` for a single-dof model (state of 2, three pairs), in closed form, for the
    points ``b < L`` at once.

    Same arithmetic and the same decisions as the general routine, which it
    replaces in the time-domain kernel where ``s = 2`` (that one spends most
    of its time on loop control over these tiny sizes). Both fits (degree 1
    on the newest two pairs, degree 2 on all three) are formed for every
    point and the valid one is selected, so that the loop runs branch-free
    and vectorises across the points (the conditions are combined with
    ``&``/``|``: numba's short-circuit ``and``/``or`` become branches that
    keep LLVM from vectorising the loop, about 3× slower here).

    Parameters
    ----------
    X, F : (3, 2, ≥L)
        Ring of pairs (period starts and residuals), oldest in slot ``first``.
    mq, mv : (≥L,)
        Scales of the displacement and velocity (1 where not positive).
    max_rate
        Largest contraction rate accepted.
    xs : (2, ≥L); rate, ok : (≥L,)
        Written: the extrapolated states, the secant model's contraction rate (``inf`` where no fit),
        and whether the step is taken.
    """
    i0 = first % 3
    i1 = (first + 1) % 3
    i2 = (first + 2) % 3
    for b in range(L):
        s0 = 1.0 / (mq[b] if mq[b] > 0.0 else 1.0)
        s1 = 1.0 / (mv[b] if mv[b] > 0.0 else 1.0)
        F00, F01, F10, F11, F20, F21 = F[i0, 0, b], F[i0, 1, b], F[i1, 0, b], F[i1, 1, b], F[i2, 0, b], F[i2, 1, b]
        X00, X01, X10, X11, X20, X21 = X[i0, 0, b], X[i0, 1, b], X[i1, 0, b], X[i1, 1, b], X[i2, 0, b], X[i2, 1, b]
        f00, f01, f10, f11, f20, f21 = F00 * s0, F01 * s1, F10 * s0, F11 * s1, F20 * s0, F21 * s1
        x00, x01, x10, x11, x20, x21 = X00 * s0, X01 * s1, X10 * s0, X11 * s1, X20 * s0, X21 * s1
        size2 = f20 * f20 + f21 * f21
        # degree 1: the newest two pairs
        g0, g1 = f10 - f20, f11 - f21
        gg = g0 * g0 + g1 * g1
        c = -(g0 * f20 + g1 * f21) / gg if gg > 0.0 else 0.0
        last1 = 1.0 - c
        r0, r1 = last1 * f20 + c * f10, last1 * f21 + c * f11
        e0, e1 = x10 - x20, x11 - x21
        ee = e0 * e0 + e1 * e1
        fit1 = (np.isfinite(last1) & np.isfinite(c) & (abs(last1) > 1e-12) & (r0 * r0 + r1 * r1 <= 1e-6 * size2)
                & (ee > 0.0))
        rate1 = abs(1.0 + (e0 * g0 + e1 * g1) / ee)
        y0 = c * (X10 + F10) + last1 * (X20 + F20)
        y1 = c * (X11 + F11) + last1 * (X21 + F21)
        # degree 2: all three pairs; least squares min ‖f2 + cb g + ca d‖ (columns newest first, as in the
        # general routine's modified Gram-Schmidt; a dependent second column gets ca = 0)
        d0, d1 = f00 - f20, f01 - f21
        r00 = np.sqrt(gg)
        a0, a1 = g0 / r00, g1 / r00
        r01 = a0 * d0 + a1 * d1
        q0, q1 = d0 - r01 * a0, d1 - r01 * a1
        r11 = np.sqrt(q0 * q0 + q1 * q1)
        ca = -((q0 / r11) * f20 + (q1 / r11) * f21) / r11 if (r11 > 1e-13 * r00) & (r11 > 0.0) else 0.0
        cb = (-(a0 * f20 + a1 * f21) - r01 * ca) / r00
        last2 = 1.0 - ca - cb
        t0, t1 = last2 * f20 + ca * f00 + cb * f10, last2 * f21 + ca * f01 + cb * f11
        # the secant model Ã = I + ΔX⁻¹ ΔF (ΔX, ΔF: 2 × 2, columns the oldest and the middle pair's differences
        # from the newest)
        h0, h1 = x00 - x20, x01 - x21
        det = h0 * e1 - e0 * h1
        nx = max(h0 * h0 + h1 * h1, ee)
        fit2 = ((d0 * d0 + d1 * d1 > 0.0) & np.isfinite(last2) & np.isfinite(ca) & np.isfinite(cb)
                & (abs(last2) > 1e-12) & (t0 * t0 + t1 * t1 <= 1e-6 * size2) & (nx > 0.0) & (abs(det) > 1e-13 * nx))
        a00 = 1.0 + (e1 * d0 - e0 * d1) / det
        a01 = (e1 * g0 - e0 * g1) / det
        a10 = (h0 * d1 - h1 * d0) / det
        a11 = 1.0 + (h0 * g1 - h1 * g0) / det
        tr = a00 + a11
        dt = a00 * a11 - a01 * a10
        disc = 0.25 * tr * tr - dt
        rr = np.sqrt(abs(disc))
        rate2 = np.sqrt(dt) if disc < 0.0 else max(abs(0.5 * tr + rr), abs(0.5 * tr - rr))
        z0 = ca * (X00 + F00) + cb * (X10 + F10) + last2 * (X20 + F20)
        z1 = ca * (X01 + F01) + cb * (X11 + F11) + last2 * (X21 + F21)
        # the degree-1 fit where it is good enough, else the degree-2 one; none for a zero newest residual
        valid = (size2 > 0.0) & (fit1 | fit2)
        rt = (rate1 if fit1 else rate2) if valid else np.inf
        w0 = y0 if fit1 else z0
        w1 = y1 if fit1 else z1
        rate[b] = rt
        xs[0, b] = w0
        xs[1, b] = w1
        ok[b] = valid & (rt < max_rate) & np.isfinite(w0) & np.isfinite(w1)


# Compaction of batch-last arrays: the moves ``a[..., dst[i]] = a[..., src[i]]`` (i < nm, in order), applied
# row by row, so that each row (contiguous along the batch) is read once for all the moves of a period rather
# than once per moved point.
@helper(cache=True)
def _move1(a, dst, src, nm):
    for i in range(nm):
        a[dst[i]] = a[src[i]]


@helper(cache=True)
def _move2(a, dst, src, nm):
    for r in range(a.shape[0]):
        _move1(a[r], dst, src, nm)


@helper(cache=True)
def _move3(a, dst, src, nm):
    for r in range(a.shape[0]):
        for r2 in range(a.shape[1]):
            _move1(a[r, r2], dst, src, nm)


@helper(cache=True)
def _padded_width(L):
    """Width of the batch-last work arrays of a chunk of ``L`` points: ``≡ 24 (mod 64)``, at least ``L``.

    Rows of a multiple of 512 bytes (``L`` = 512, 1024, …, the default chunk) put the same point of
    different rows and arrays at addresses equal modulo 4096 bytes, where the processor may take a load as
    dependent on an unrelated earlier store ("4K aliasing"); the RK4 loop ran 10–15 % slower there.
    """
    return 64 * ((L + 63) // 64) + 24


@allocating_helper(cache=True)
def _gather_columns(a, g, Lw):
    """``a[:, g]`` in the first ``g.size`` columns of a zeroed ``(rows, Lw)`` array."""
    out = np.zeros((a.shape[0], Lw))
    for r in range(a.shape[0]):
        for b in range(g.size):
            out[r, b] = a[r, g[b]]
    return out


@allocating_helper(cache=True)
def _gather_last(a, g):
    """``a[:, :, g]``: the columns ``g`` of a C-ordered batch-last ``(rows, rows2, B)`` array, in a new one
    (:func:`_gather_columns` on its rows)."""
    rows, rows2 = a.shape[0], a.shape[1]
    return _gather_columns(a.reshape(rows * rows2, a.shape[2]), g, g.size).reshape(rows, rows2, g.size)


@helper(cache=True)
def _restore_state(ql, dql, prev, x, b, n):
    """Point ``b`` starts the next period at the state ``x[:, b]`` (``(q, q̇)`` stacked): its states and its
    period start."""
    for j in range(n):
        ql[j, b] = x[j, b]
        dql[j, b] = x[n + j, b]
    for k in range(2 * n):
        prev[k, b] = x[k, b]


# (no fast-math here either, see _secant_lanes2: the per-period bookkeeping's loops over the points vectorise;
# the RK4 steps keep theirs, in their own functions)
@njit(cache=True, nogil=True, error_model="numpy")
def _td_chunks(ch0, ch1, nchunks, q0, dq0, Fk, Tf, fscale, model, settings, outcome):
    """Chunks ``ch0 … ch1-1`` of the ``nchunks`` of :func:`td_run`, one after the other (one thread).

    (One function rather than a loop calling a chunk function: numba re-optimises and re-emits the whole
    code of a callee in its caller's module, which cost some 9 s of compilation here.)
    """
    Minv, C, K, W, coef, acts, pd, pv, win, P = model
    h, qscale, escape, tol, min_periods, max_periods, depth, skip, ncoarse = settings
    samples, code, periods, err, slow_rate, slow_needed = outcome
    B = q0.shape[1]
    fused = P.shape[1] == B and B > 0
    run = max(1, min(_OUT_BLOCK, (B + nchunks - 1) // max(nchunks, 1)))  # (a small batch: one run per chunk)
    nruns = (B + run - 1) // run
    for ch in range(ch0, ch1):
        # every nchunks-th run of consecutive points: neighbouring regions of a grid (alike in cost) spread
        # over the threads, while the points of a run are neighbours in memory
        size = 0
        for r in range(ch, nruns, nchunks):
            size += min(B, (r + 1) * run) - r * run
        g = np.empty(size, dtype=np.int64)
        size = 0
        for r in range(ch, nruns, nchunks):
            for b in range(r * run, min(B, (r + 1) * run)):
                g[size] = b
                size += 1
        n = q0.shape[0]
        nc = pd.shape[1]
        S = Tf.shape[0] // 2
        ns = 2 * n
        hd = max(depth, 1)
        L = g.size
        Lw = _padded_width(L)  # (the batch-last work arrays are Lw wide; the first L columns are used)
        ql = _gather_columns(q0, g, Lw)
        dql = _gather_columns(dq0, g, Lw)
        # the forcing at the half-step phases, synthesised batch-last: one column where every point has the same
        shared = Fk.shape[0] == 1
        Lf = 1 if shared else L
        Fl = np.zeros((2 * S, n, 1 if shared else Lw))
        nk = Fk.shape[2]
        Al = np.empty((nk, n, Lf))
        for b in range(Lf):
            gb = 0 if shared else g[b]
            for j in range(n):
                for c in range(nk):
                    Al[c, j, b] = Fk[gb, j, c] * fscale[gb]
        for c in range(nk):
            for j in range(n):
                used = False
                for b in range(Lf):
                    used = used or Al[c, j, b] != 0.0
                if used:  # (row by row along the batch)
                    for k in range(2 * S):
                        t = Tf[k, c]
                        for b in range(Lf):
                            Fl[k, j, b] += Al[c, j, b] * t
        # the fused step takes the polynomial's columns of the chunk's points, the generic one the model's
        gp, gm = (g, g[:0]) if fused else (g[:0], g)
        Pl = _gather_columns(P, gp, Lw if fused else 0)
        mixed = np.bool_(False)  # whether the fused polynomial has monomials of _CUBIC_MIXED
        if fused:
            for m in _CUBIC_MIXED:
                for b in range(L):
                    mixed = mixed or Pl[m, b] != 0.0
        Ml, Cl, Kl, Wl, al = (_gather_last(Minv, gm), _gather_last(C, gm), _gather_last(K, gm), _gather_last(W, gm),
                              _gather_last(acts, gm))
        cl = _gather_last(coef.reshape(1, coef.shape[0], coef.shape[1]), gm)[0]
        hl = _gather_columns(h.reshape(1, -1), g, Lw)[0]
        sl = _gather_columns(qscale.reshape(1, -1), g, Lw)[0]
        prev = np.empty((ns, Lw))
        for j in range(n):
            for b in range(L):
                prev[j, b] = ql[j, b]
                prev[n + j, b] = dql[j, b]
        d_prev = np.full(L, np.inf)
        Xr = np.zeros((hd, ns, Lw))  # ring of the last ``depth`` pairs: period starts and residuals P(x) - x
        Fr = np.zeros((hd, ns, Lw))
        head = 0  # the ring slot written next (every active point adds one pair per period)
        cnt = np.full(L, -skip, dtype=np.int64)  # pairs in the window (the first ``skip`` periods do not count)
        rho_m = np.full(L, np.nan)
        rec = np.zeros(L, dtype=np.bool_)
        remove = np.zeros(L, dtype=np.bool_)
        nrec = 0
        buf = np.empty((S, ns, Lw))  # the current period's states at the step starts, batch-last
        mq = np.empty(Lw)
        mv = np.empty(Lw)
        work = np.empty((10, n, Lw))
        z = np.empty((nc, Lw))
        v = np.empty((nc, Lw))
        val = np.empty(Lw)
        scale = np.empty(ns)
        xs = np.empty(ns)
        U = np.empty((hd, 2 * ns))
        Dm = np.empty((ns, 2 * hd))
        R = np.zeros((hd, hd))
        Am = np.zeros((3, hd, hd))
        yv = np.empty(hd)
        cv = np.empty(hd)
        xs2 = np.empty((2, Lw))  # one dof: every point's extrapolation (:func:`_secant_lanes2`)
        rate2 = np.empty(Lw)
        ok2 = np.zeros(Lw, dtype=np.bool_)
        t1 = np.empty(L)
        t2 = np.empty(L)
        el = np.full(L, np.inf)  # latest estimate of the distance to the orbit
        dl = np.empty(L)
        rl = np.empty(L)
        fin = np.zeros(L, dtype=np.bool_)
        st = np.zeros(L, dtype=np.bool_)
        own = np.zeros(L, dtype=np.bool_)
        ev = np.zeros(L, dtype=np.bool_)
        jx = np.empty((ns, Lw))  # the state an extrapolation replaced, restored if the jump escapes
        x0l = prev.copy()  # the initial states (a point restarts there where the coarse periods do not serve it)
        sw = np.zeros(L, dtype=np.bool_)  # extrapolated at the end of the coarse periods (their pairs are shifted)
        chord = np.zeros(L, dtype=np.bool_)  # this period starts from a chord step
        jumped = np.zeros(L, dtype=np.bool_)  # this period started from an extrapolated state
        moved = np.zeros(L, dtype=np.bool_)  # the trajectory has been extrapolated (or integrated coarsely)
        plain = np.zeros(L, dtype=np.bool_)  # restarted from its initial state, extrapolations off
        back = np.zeros(L, dtype=np.bool_)
        late = np.zeros(L, dtype=np.bool_)
        fl = np.empty(L, dtype=np.int64)  # the points whose recorded period ends now
        mdst = np.empty(L, dtype=np.int64)  # the compaction moves of a period
        msrc = np.empty(L, dtype=np.int64)
        since = np.zeros(L, dtype=np.int64)  # consecutive iterates among the pairs (since the last jump)
        done = 0
        for p in range(max_periods + 1):
            if L == 0 or (p == max_periods and nrec == 0):
                break
            # the first ``ncoarse`` periods (the transient up to the first extrapolation) take S/2 steps of 2h
            coarse = p < ncoarse
            stride = 2 if coarse else 1
            if p == ncoarse and ncoarse > 0:  # the first period at full resolution: its map differs slightly
                for b in range(L):
                    d_prev[b] = np.inf
                    # a coarse extrapolation is refined where its contraction rate is well below 1 (the two maps'
                    # rates differ by ~1e-3, which would mislead the distance estimate d/(1-ρ) near 1); a point
                    # that was not extrapolated, or contracts slowly, restarts from its initial state
                    sw[b] = jumped[b] and rho_m[b] <= _COARSE_MAX_RATE
                    # (this period is judged by no coarse rate: unrecordable where the chord step follows)
                    rho_m[b] = np.nan
                    if not sw[b]:
                        _restore_state(ql, dql, prev, x0l, b, n)
                        cnt[b] = -skip
                        since[b] = 0
                        jumped[b] = False
            for b in range(L):
                mq[b] = 0.0
                mv[b] = 0.0
            for s in range(S // stride):
                if fused:  # (the step stores its start state in the buffer)
                    _rk4_step_cubic(ql, dql, Fl, s, S, Pl, hl, L, mq, mv, buf[s], mixed, stride)
                else:
                    for j in range(n):
                        for b in range(L):
                            buf[s, j, b] = ql[j, b]
                            buf[s, n + j, b] = dql[j, b]
                    _rk4_step(ql, dql, Fl, s, S, Ml, Cl, Kl, Wl, cl, al, pd, pv, win, hl, L, work, z, v, val,
                              mq, mv, stride)
            # per-point bookkeeping in passes along the batch (conditions combined with ``&``/``|``, which do not
            # branch as numba's short-circuit ``and``/``or`` do) ...
            for b in range(L):
                t1[b] = 0.0
                t2[b] = 0.0
                fin[b] = np.isfinite(mq[b]) & np.isfinite(mv[b])
            for j in range(n):
                for b in range(L):
                    t1[b] = max(t1[b], abs(ql[j, b] - prev[j, b]))
                    t2[b] = max(t2[b], abs(dql[j, b] - prev[n + j, b]))
                    fin[b] = fin[b] & np.isfinite(ql[j, b]) & np.isfinite(dql[j, b])
            nd = 0  # points whose extrapolation is due
            for b in range(L):
                d = max(t1[b] / mq[b] if mq[b] > 0 else 0.0, t2[b] / mv[b] if mv[b] > 0 else 0.0)
                # after a chord step with the coarse model G = (I - J_c)⁻¹ the residual shrank by
                # κ = d/d_prev (d_prev: the residual before the step); the chord iteration contracts by κ, so
                # the distance to the orbit is up to ‖G‖ d/(1-κ), ‖G‖ ≈ 1/(1-ρ_c): the rate
                # 1 - (1-ρ_c)(1-κ). Near a fold, where the two maps differ most, κ is close to 1 and the
                # estimate stays large
                kappa = min(d / d_prev[b], 1.0) if d_prev[b] > 0 else 1.0
                e, rho = orbit_estimate(d, np.inf if chord[b] else d_prev[b],
                                        1.0 - (1.0 - rho_m[b]) * (1.0 - kappa) if chord[b] else rho_m[b])
                # the period's own start was already this close to the orbit (geometric series of the differences)
                e0 = d / (1.0 - rho) if e < np.inf else np.inf
                escaped = (not fin[b]) | (not mq[b] <= escape * sl[b])
                # an escape from an extrapolated state, or in a coarse period (whose steps may be too long for the
                # model), goes back to the state before
                # an escape some periods after an extrapolation: the jump may have left the attractor's basin (a
                # softening spring's, say), so the escape says nothing of the system: the point restarts plainly
                late[b] = escaped & moved[b] & (not plain[b]) & (not jumped[b]) & (not coarse)
                back[b] = escaped & (jumped[b] | coarse | late[b])
                jumped[b] = False
                since[b] = min(since[b] + 1, depth)
                # (a distance estimate needs a contraction rate: measured over two periods or by an extrapolation)
                ok_p = ((not coarse) & (p + 1 >= min_periods) & (not escaped) & (not rec[b])
                        & ((d_prev[b] < np.inf) | np.isfinite(rho_m[b])))
                own[b] = ok_p & (e0 <= tol)
                st[b] = ok_p & (e <= tol) & (not own[b])
                el[b] = e0 if own[b] else (el[b] if escaped | rec[b] else e)
                dl[b] = d
                rl[b] = rho
                d_prev[b] = d_prev[b] if st[b] else d
                # (a chord step that did not settle the point: its coarse rate is not used again)
                rho_m[b] = (rho_m[b] if own[b] | st[b] else np.nan) if chord[b] else rho_m[b]
                chord[b] = False
                fin[b] = not escaped
                cnt[b] = min(cnt[b] + 1, depth)
                due = (depth > 0) & (cnt[b] == depth) & (not st[b]) & (not plain[b])
                ends = escaped | rec[b] | own[b]
                ev[b] = ends | due
                nd += 1 if due & (not ends) else 0
            if depth > 0:
                for j in range(n):
                    for b in range(L):
                        Xr[head, j, b] = prev[j, b]
                        Xr[head, n + j, b] = prev[n + j, b]
                        Fr[head, j, b] = ql[j, b] - prev[j, b]
                        Fr[head, n + j, b] = dql[j, b] - prev[n + j, b]
                if p == ncoarse and ncoarse > 0:
                    # the fine map is the coarse one plus a nearly constant offset: at the coarse fixed point, which
                    # the extrapolation took, that offset is this period's residual. Shifted by it, the coarse pairs
                    # describe the fine map, and the next extrapolation refines the point (a chord step)
                    for k in range(depth):
                        if k != head:
                            for j in range(ns):
                                for b in range(L):
                                    if sw[b]:
                                        Fr[k, j, b] += Fr[head, j, b]
                head = (head + 1) % depth
            for j in range(n):
                for b in range(L):
                    prev[j, b] = ql[j, b]
                    prev[n + j, b] = dql[j, b]
            # ... and the rare events (finished, diverged, extrapolation due) one by one; for one dof the
            # extrapolations of every point are formed at once (vectorised) where any is due
            if ns == 2 and nd > 0:
                _secant_lanes2(Xr, Fr, head, mq, mv, 0.999, L, xs2, rate2, ok2)
            nf = 0
            for b in range(L):
                remove[b] = False
                if not ev[b]:
                    continue
                gb = g[b]
                if late[b]:  # a late escape: from the initial state, no extrapolation
                    _restore_state(ql, dql, prev, x0l, b, n)
                    plain[b] = True
                    cnt[b] = 0
                    since[b] = 0
                    d_prev[b] = np.inf
                    rho_m[b] = np.nan
                    continue
                if back[b]:  # the extrapolated state escaped: back to the one it replaced, on fresh pairs
                    # (in a coarse period: back to the initial state)
                    _restore_state(ql, dql, prev, x0l if coarse else jx, b, n)
                    cnt[b] = -skip if coarse else 0
                    since[b] = 0
                    d_prev[b] = np.inf
                    rho_m[b] = np.nan
                    continue
                if not fin[b] or rec[b] or own[b]:
                    code[gb] = TD_CONVERGED if fin[b] else TD_DIVERGED
                    periods[gb] = p + 1
                    err[gb] = el[b]
                    remove[b] = True
                    if fin[b]:  # this period is the recorded one (copied below, with the others that finish now)
                        fl[nf] = b
                        nf += 1
                    else:
                        samples[gb] = 0.0
                    continue
                # extrapolation due (the window is full)
                for j in range(n):
                    scale[j] = mq[b] if mq[b] > 0 else 1.0
                    scale[n + j] = mv[b] if mv[b] > 0 else 1.0
                if ns == 2:  # (formed for every point above)
                    rate, ok = rate2[b], ok2[b]
                    xs[0] = xs2[0, b]
                    xs[1] = xs2[1, b]
                else:
                    rate, ok = _secant_point(Xr, Fr, (head - cnt[b]) % depth, cnt[b], b, scale, 0.999, xs, U, Dm, R,
                                             Am, yv, cv)
                slow = not ok and since[b] >= depth and rate >= 0.999 and rate < 1.0
                if slow:  # (the periods still needed, only where the step is refused for a slow contraction)
                    dist = dl[b] * rate / (1.0 - rate)
                    needed = np.log(tol / dist) / np.log(rate)
                    slow = p + 1 + needed > max_periods
                if slow:
                    # contracting, but too slowly to settle within max_periods: say so now
                    code[gb] = TD_SLOW
                    periods[gb] = p + 1
                    err[gb] = dist
                    slow_rate[gb] = rate
                    slow_needed[gb] = p + 1 + needed
                    samples[gb] = 0.0
                    remove[b] = True
                    continue
                if ok:  # the pairs stay: the next period adds the extrapolated state's own
                    for j in range(n):
                        jx[j, b] = ql[j, b]
                        jx[n + j, b] = dql[j, b]
                        ql[j, b] = xs[j]
                        dql[j, b] = xs[n + j]
                    for k in range(ns):
                        prev[k, b] = xs[k]
                    rho_m[b] = rate
                    d_prev[b] = np.inf
                    jumped[b] = True
                    moved[b] = True
                    since[b] = 0
                    if p == ncoarse and sw[b]:
                        # the chord step. Its rate is the coarse model's; the next period measures how well the
                        # step worked (see ``chord`` above). The shifted pairs leave the window (this period's own
                        # stays)
                        d_prev[b] = dl[b]
                        chord[b] = True
                        cnt[b] = 1
            for i in range(nf):  # point by point: the rows of ``samples`` are written contiguously
                gi = g[fl[i]]
                bi = fl[i]
                for k in range(ns):
                    for s in range(S):
                        samples[gi, k, s] = buf[s, k, bi]
            for b in range(L):
                rec[b] = st[b]
            done = p + 1
            # compaction: finished points leave, the last active point takes the place
            nm = 0
            b = 0
            while b < L:
                if not remove[b]:
                    b += 1
                    continue
                last = L - 1
                if b != last:
                    mdst[nm] = b
                    msrc[nm] = last
                    nm += 1
                    remove[b] = remove[last]
                L -= 1
            if nm > 0:
                _move2(ql, mdst, msrc, nm)
                _move2(dql, mdst, msrc, nm)
                if not shared:
                    _move3(Fl, mdst, msrc, nm)
                if fused:
                    _move2(Pl, mdst, msrc, nm)
                else:
                    _move3(Ml, mdst, msrc, nm)
                    _move3(Cl, mdst, msrc, nm)
                    _move3(Kl, mdst, msrc, nm)
                    _move3(Wl, mdst, msrc, nm)
                    _move2(cl, mdst, msrc, nm)
                    _move3(al, mdst, msrc, nm)
                _move1(hl, mdst, msrc, nm)
                _move1(sl, mdst, msrc, nm)
                _move1(g, mdst, msrc, nm)
                _move2(prev, mdst, msrc, nm)
                _move1(d_prev, mdst, msrc, nm)
                _move3(Xr, mdst, msrc, nm)
                _move3(Fr, mdst, msrc, nm)
                _move2(jx, mdst, msrc, nm)
                _move2(x0l, mdst, msrc, nm)
                _move1(moved, mdst, msrc, nm)
                _move1(plain, mdst, msrc, nm)
                if p == ncoarse:
                    _move1(chord, mdst, msrc, nm)
                _move1(jumped, mdst, msrc, nm)
                _move1(since, mdst, msrc, nm)
                _move1(cnt, mdst, msrc, nm)
                _move1(rho_m, mdst, msrc, nm)
                _move1(rec, mdst, msrc, nm)
                _move1(el, mdst, msrc, nm)
            nrec = 0
            for b in range(L):
                nrec += rec[b]
        for b in range(L):  # still transient after max_periods
            periods[g[b]] = done
            err[g[b]] = el[b]
            samples[g[b]] = 0.0


def td_run(q0, dq0, Fk, Tf, fscale, model, settings, chunk, outcome):
    """Integrate every point period by period until it settles on a periodic orbit, diverges or runs out.

    Arrays are batch-last (the point index is the last axis) so that the
    inner loops vectorise across points; chunks of about ``chunk`` points
    (every ``B/chunk``-th run of up to :data:`_OUT_BLOCK` consecutive points, so
    that the threads share the costly regions of a grid evenly while a chunk's
    writes of results stay close together in memory) run in parallel, each
    compacted as its points finish. Per period and point: the
    relative distance ``d`` between successive Poincaré points and the
    estimate of the remaining distance (:func:`orbit_estimate`). Every
    period's states are kept: where the period's own start was already within
    ``tol`` of the orbit (``d/(1-ρ)``, after ``min_periods``) it is the
    recorded period; where only its end is (``dρ/(1-ρ)``), one more period is
    integrated and recorded. With ``depth > 0``, every period contributes a
    pair (its start and its end minus its start) to a window of the last
    ``depth`` pairs; from the first full window on (the first ``skip`` periods
    do not count), a point not yet settled is extrapolated after each period
    (:func:`_secant_point`, closed form :func:`_secant_lanes2` for one dof).
    The pairs stay valid across extrapolations. Where an extrapolated state
    escapes within its period, the state it replaced is restored and the
    window refills. A point
    whose window holds only consecutive iterates and contracts too slowly to
    settle within ``max_periods`` is stopped with ``TD_SLOW``. A point whose
    ``|q|`` exceeds ``escape · qscale`` or turns non-finite is ``TD_DIVERGED``.

    Parameters
    ----------
    q0, dq0 : (n, B) initial state
    Fk : (B, n, 2(K+1)) generalised forcing harmonics k = 0…K, interleaved ``(re, im)``; ``(1, n, 2(K+1))``
        where every point has the same (with ``fscale`` of shape ``(1,)``)
    Tf : (2S, 2(K+1)) synthesis table at the half-step phases ``πi/S`` of one period (``S`` steps)
        (:func:`~ofrf.solve.harmonics.synthesis_table` for ``2S`` samples, transposed)
    fscale : (B,) factor on the forcing (the inverse mass for a fused single-dof model, else 1)
    model : :data:`TDModel`: ``Minv, C, K (n, n, B)``; ``W (nc, n, B)``; ``coef (nt, B)``; ``acts (nt, n, B)``;
        ``pd, pv, win`` the term tables (the batch-last arrays may have zero width for a fused model, which
        does not use them); ``P (10, B)`` the single-dof polynomial of :data:`~._codes.CUBIC_MONOMIALS`
        (fused step), or ``(10, 0)`` for the generic step
    settings : :data:`TDSettings`, as follows
    h, qscale : (B,) step size and linear response amplitude
    escape, tol, min_periods, max_periods : as the strategy's options
    depth, skip : pairs in the extrapolation window (0: no extrapolation); leading periods left out of it
    ncoarse : leading periods integrated with ``S/2`` steps of ``2h`` (``S`` even; 0: none): the transient up
        to the first extrapolation (``skip + depth``). They are never recorded; where one escapes, the point
        restarts from its initial state. A point extrapolated at the end of them with a contraction rate up
        to ``_COARSE_MAX_RATE`` goes on from there: after the first full-resolution period, the coarse pairs
        in the window are shifted by that period's residual (the offset between the two maps at the coarse
        fixed point), so that the next extrapolation is a chord step to the full-resolution orbit. Any other
        point restarts from its initial state at full resolution
    chunk : about how many points a parallel task takes
    outcome : :data:`TDOutcome`, written by the kernel:
    samples : (B, 2n, S) the recorded period's states ``(q, q̇)`` at the step starts (zero where none was
        recorded)
    code, periods, err, slow_rate, slow_needed : (B,) (``code`` preset to ``TD_MAX_PERIODS``)
    """
    B = q0.shape[1]
    nchunks = (B + chunk - 1) // chunk
    run_blocks(_td_chunks, nchunks, nchunks, q0, dq0, Fk, Tf, fscale, model, settings, outcome)


