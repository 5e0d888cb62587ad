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

import numpy as np
from numba import njit, prange

# Newton status codes
HB_CONVERGED = 0
HB_MAX_ITER = 1
HB_SINGULAR = 2
HB_NO_DESCENT = 3
HB_NONFINITE = 4

# time-domain status codes
TD_CONVERGED = 0
TD_DIVERGED = 1
TD_MAX_PERIODS = 2

# fast-math flags that allow reassociation/vectorisation but keep NaN and inf semantics
_FAST = {"reassoc", "contract", "arcp", "nsz"}


@njit(cache=True, inline="always")
def _monomial_times(val, Z, V, ed, ev, L):
    """``val[i] *= Π_c Z[c, i]^ed[c] · V[c, i]^ev[c]`` for columns ``i < L``.

    The one place where term monomials are evaluated: columns are time
    samples (harmonic balance, Floquet, outputs) or batch points (time
    domain). ``Z, V`` hold coordinate displacements and velocities, shape
    ``(nc, ≥L)``; ``ed, ev`` are integer exponents per coordinate.
    """
    for c in range(Z.shape[0]):
        for _ in range(ed[c]):
            for i in range(L):
                val[i] *= Z[c, i]
        for _ in range(ev[c]):
            for i in range(L):
                val[i] *= V[c, i]


@njit(cache=True, inline="always")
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


@njit(cache=True, parallel=True)
def nonlinear_forces_batch(q, dq, W, coef, acts, pd, pv, win):
    """Generalised nonlinear forces at samples, ``q, dq (B, N, n)`` → ``(B, N, n)``."""
    B, N, n = q.shape
    nt, nc = pd.shape
    out = np.zeros((B, N, n))
    for b in prange(B):
        Z = np.empty((nc, N))
        V = np.empty((nc, N))
        val = np.empty(N)
        dval = np.empty(N)
        Gq = np.empty((1, 1, 1))
        _nl_at_samples(q[b], dq[b], W[b], coef[b], acts[b], pd, pv, win, False, Z, V, val, dval, out[b], Gq, Gq)
    return out


@njit(cache=True)
def nonlinear_force_point(q, dq, W, coef, acts, pd, pv, win):
    """Generalised nonlinear force for one state, ``q, dq (n,)`` → ``(n,)`` (used by the scipy reference)."""
    n = q.shape[0]
    nt, nc = pd.shape
    f = np.zeros((1, n))
    Z = np.empty((nc, 1))
    V = np.empty((nc, 1))
    val = np.empty(1)
    Gq = np.empty((1, 1, 1))
    _nl_at_samples(q.reshape(1, n), dq.reshape(1, n), W, coef, acts, pd, pv, win, False, Z, V, val, val, f, Gq, Gq)
    return f[0]


@njit(cache=True, parallel=True, fastmath=_FAST)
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
    nt, nc = pd.shape
    no = out_q.shape[1]
    m = u.shape[3]
    y = np.zeros((B, no, N))
    for b in prange(B):
        Z = np.empty((nc, N))
        V = np.empty((nc, N))
        f = np.empty((N, n))
        vals = np.empty((nt, N))
        for c in range(nc):
            for i in range(N):
                sz = 0.0
                sv = 0.0
                for j in range(n):
                    sz += W[b, c, j] * q[b, i, j]
                    sv += W[b, c, j] * dq[b, i, j]
                Z[c, i] = sz
                V[c, i] = sv
        for t in range(nt):
            for i in range(N):
                vals[t, i] = coef[b, t]
            _monomial_times(vals[t], Z, V, pd[t], pv[t], N)
            _window_times(vals[t], Z, V, win[t], N)
        if solve_acc:
            for i in range(N):
                for j in range(n):
                    rhs = 0.0
                    for d in range(3):
                        for k in range(m):
                            rhs += forcing[b, d, j, k] * u[d, b, i, k]
                    for l2 in range(n):
                        rhs -= C[b, j, l2] * dq[b, i, l2] + K[b, j, l2] * q[b, i, l2]
                    for t in range(nt):
                        rhs -= acts[b, t, j] * vals[t, i]
                    f[i, j] = rhs
                for j in range(n):
                    a = 0.0
                    for l2 in range(n):
                        a += Minv[b, j, l2] * f[i, l2]
                    ddq[b, i, j] = a
        for o in range(no):
            for i in range(N):
                acc = 0.0
                for j in range(n):
                    acc += out_q[b, o, j] * q[b, i, j] + out_dq[b, o, j] * dq[b, i, j] + out_ddq[b, o, j] * ddq[b, i, j]
                for d in range(3):
                    for k in range(m):
                        acc += out_u[b, o, d, k] * u[d, b, i, k]
                for t in range(nt):
                    acc += out_terms[b, o, t] * vals[t, i]
                y[b, o, i] = acc
    return y


# ---------------------------------------------------------------------------
# harmonic balance
# ---------------------------------------------------------------------------
@njit(cache=True, fastmath=_FAST)
def _nl_at_samples(qs, vs, W, coef, acts, pd, pv, win, want_jac, Z, V, val, dval, f, Gq, Gv):
    """Generalised nonlinear forces at ``N`` samples of one point (loops vectorised over the samples).

    Parameters
    ----------
    qs, vs : (N, n) displacements and velocities at the samples
    W : (nc, n); coef : (nt,); acts : (nt, n)
    want_jac : also accumulate ``Gq = ∂f/∂q`` and ``Gv = ∂f/∂q̇``, shape (N, n, n)
    Z, V : (nc, N) scratch; val, dval : (N,) scratch; f : (N, n) output
    """
    N, n = qs.shape
    nt, nc = pd.shape
    for i in range(N):
        for j in range(n):
            f[i, j] = 0.0
    if want_jac:
        for i in range(N):
            for j in range(n):
                for l2 in range(n):
                    Gq[i, j, l2] = 0.0
                    Gv[i, j, l2] = 0.0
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
                    Z[c, i] += w * qs[i, j]
                    V[c, i] += w * vs[i, j]
    ed = np.empty(nc, dtype=np.int64)
    ev = np.empty(nc, dtype=np.int64)
    for t in range(nt):
        for i in range(N):
            val[i] = coef[t]
        _monomial_times(val, Z, V, pd[t], pv[t], N)
        _window_times(val, Z, V, win[t], N)
        for j in range(n):
            a_tj = acts[t, j]
            if a_tj != 0.0:
                for i in range(N):
                    f[i, j] += a_tj * val[i]
        if not want_jac:
            continue
        for c in range(nc):
            for kind in range(2):
                p0 = pd[t, c] if kind == 0 else pv[t, c]
                if p0 == 0:
                    continue
                # partial derivative: the c-th factor loses one power
                for c2 in range(nc):
                    ed[c2] = pd[t, c2]
                    ev[c2] = pv[t, c2]
                if kind == 0:
                    ed[c] -= 1
                else:
                    ev[c] -= 1
                for i in range(N):
                    dval[i] = coef[t] * p0
                _monomial_times(dval, Z, V, ed, ev, N)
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
                                Gq[i, j, l2] += w * dval[i]
                        else:
                            for i in range(N):
                                Gv[i, j, l2] += w * dval[i]


@njit(cache=True, fastmath=_FAST)
def _hb_samples(x, omega, H, cosT, sinT, qs, vs):
    n = x.shape[0]
    N = qs.shape[0]
    for j in range(n):
        a0 = x[j, 0]
        for i in range(N):
            qs[i, j] = a0
            vs[i, j] = 0.0
        for k in range(1, H + 1):
            a = x[j, 2 * k - 1]
            bb = x[j, 2 * k]
            for i in range(N):
                c = cosT[k, i]
                sn = sinT[k, i]
                qs[i, j] += a * c + bb * sn
                vs[i, j] += k * (bb * c - a * sn)
        for i in range(N):
            vs[i, j] *= omega


@njit(cache=True, fastmath=_FAST)
def _hb_residual(x, omega, H, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, want_jac, R, J, scratch):
    """Residual ``R (n*(2H+1),)`` and (when ``want_jac``) Jacobian ``J`` of the AFT harmonic balance."""
    n = x.shape[0]
    N = cosT.shape[1]
    nt, nc = pd.shape
    L = 2 * H + 1
    qs, vs, f, Gq, Gv, Z, V, val, dval, Gc, Gs, Vc, Vs = scratch
    _hb_samples(x, omega, H, cosT, sinT, qs, vs)
    _nl_at_samples(qs, vs, W, coef, acts, pd, pv, win, want_jac, Z, V, val, dval, f, Gq, Gv)
    # residual: linear part + projected nonlinear force - external force
    for j in range(n):
        base = j * L
        s0 = 0.0
        for i in range(N):
            s0 += f[i, j]
        R[base] = s0 / N - Fext[j, 0]
        for k in range(1, H + 1):
            sa = 0.0
            sb = 0.0
            for i in range(N):
                sa += f[i, j] * cosT[k, i]
                sb += f[i, j] * sinT[k, i]
            R[base + 2 * k - 1] = 2.0 * sa / N - Fext[j, 2 * k - 1]
            R[base + 2 * k] = 2.0 * sb / N - Fext[j, 2 * k]
        for l2 in range(n):
            R[base] += K[j, l2] * x[l2, 0]
            for k in range(1, H + 1):
                kw = k * omega
                A = K[j, l2] - kw * kw * M[j, l2]
                Bm = k * omega * C[j, l2]
                R[base + 2 * k - 1] += A * x[l2, 2 * k - 1] + Bm * x[l2, 2 * k]
                R[base + 2 * k] += -Bm * x[l2, 2 * k - 1] + A * x[l2, 2 * k]
    if not want_jac:
        return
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
                Bm = k * omega * C[j, l2]
                J[r0 + 2 * k - 1, c0 + 2 * k - 1] += A
                J[r0 + 2 * k - 1, c0 + 2 * k] += Bm
                J[r0 + 2 * k, c0 + 2 * k - 1] += -Bm
                J[r0 + 2 * k, c0 + 2 * k] += A
            if nt == 0:
                continue
            # Fourier coefficients G_m = (1/N) Σ g_i e^{-j m θ_i}, m = 0..2H
            anyq = False
            anyv = False
            for m in range(2 * H + 1):
                sc = 0.0
                ss = 0.0
                vc = 0.0
                vsum = 0.0
                for i in range(N):
                    cm = cosT[m, i]
                    sm = sinT[m, i]
                    sc += Gq[i, j, l2] * cm
                    ss -= Gq[i, j, l2] * sm
                    vc += Gv[i, j, l2] * cm
                    vsum -= Gv[i, j, l2] * sm
                Gc[m] = sc / N
                Gs[m] = ss / N
                Vc[m] = vc / N
                Vs[m] = vsum / N
                if Gc[m] != 0.0 or Gs[m] != 0.0:
                    anyq = True
                if Vc[m] != 0.0 or Vs[m] != 0.0:
                    anyv = True
            if anyq:
                _hb_fill_block(J, r0, c0, H, Gc, Gs, 0, 1.0)
            if anyv:
                _hb_fill_block(J, r0, c0, H, Vc, Vs, 1, omega)


@njit(cache=True, inline="always")
def _g_re(Gc, m):
    return Gc[m if m >= 0 else -m]


@njit(cache=True, inline="always")
def _g_im(Gs, m):
    return Gs[m] if m >= 0 else -Gs[-m]


@njit(cache=True, fastmath=_FAST)
def _hb_fill_block(J, r0, c0, H, Gc, Gs, velocity, omega):
    """Add ``P diag(g) E`` (displacement, ``velocity=0``) or ``ω P diag(g) E'`` to block (r0, c0)."""
    # contribution of basis function "cos lθ" (l >= 0) and "sin lθ" to every row
    for l in range(0, H + 1):
        for kind in range(2):  # 0: column a_l, 1: column b_l
            if l == 0 and kind == 1:
                continue
            if velocity == 0:
                col = c0 + (0 if l == 0 else (2 * l - 1 if kind == 0 else 2 * l))
                # displacement: basis is cos lθ (kind 0) or sin lθ (kind 1), factor 1
                basis = kind
                fac = 1.0
            else:
                if l == 0:
                    continue
                col = c0 + (2 * l - 1 if kind == 0 else 2 * l)
                # d/dt of a_l cos lθ = -l ω a_l sin lθ ; of b_l sin lθ = l ω b_l cos lθ
                basis = 1 - kind
                fac = -l * omega if kind == 0 else l * omega
            for k in range(0, H + 1):
                if basis == 0:
                    # basis cos lθ: P_k = (G_{k-l} + G_{k+l})/2 (l>0), G_k (l=0)
                    if l == 0:
                        pre = _g_re(Gc, k)
                        pim = _g_im(Gs, k)
                    else:
                        pre = 0.5 * (_g_re(Gc, k - l) + _g_re(Gc, k + l))
                        pim = 0.5 * (_g_im(Gs, k - l) + _g_im(Gs, k + l))
                else:
                    # basis sin lθ: P_k = -j/2 (G_{k-l} - G_{k+l})
                    dre = _g_re(Gc, k - l) - _g_re(Gc, k + l)
                    dim = _g_im(Gs, k - l) - _g_im(Gs, k + l)
                    pre = 0.5 * dim
                    pim = -0.5 * dre
                if k == 0:
                    J[r0, col] += fac * pre
                else:
                    J[r0 + 2 * k - 1, col] += fac * 2.0 * pre
                    J[r0 + 2 * k, col] += -fac * 2.0 * pim


@njit(cache=True, fastmath=_FAST)
def _lu_solve(A, b, out):
    """Solve ``A x = b`` by Gaussian elimination with partial pivoting (A, b overwritten).

    Returns the ratio of smallest to largest pivot magnitude (0 when singular).
    """
    n = A.shape[0]
    pmax = 0.0
    pmin = np.inf
    for k in range(n):
        p = k
        best = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > best:
                best = abs(A[i, k])
                p = i
        if best == 0.0 or not np.isfinite(best):
            return 0.0
        if best > pmax:
            pmax = best
        if best < pmin:
            pmin = best
        if p != k:
            for c in range(k, n):
                tmp = A[k, c]
                A[k, c] = A[p, c]
                A[p, c] = tmp
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            if f != 0.0:
                for c in range(k + 1, n):
                    A[i, c] -= f * A[k, c]
                b[i] -= f * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for c in range(i + 1, n):
            s -= A[i, c] * out[c]
        out[i] = s / A[i, i]
    return pmin / pmax


@njit(cache=True)
def _hb_newton_point(x, omega, H, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, tol, max_iter):
    """Damped Newton for one point (``x`` updated in place).

    Each iteration evaluates residual and Jacobian once at the trial point;
    only when the full step does not reduce the residual are cheaper
    residual-only evaluations used to backtrack.

    Returns (status, relative residual, iterations, pivot ratio).
    """
    n, L = x.shape
    nt, nc = pd.shape
    N = cosT.shape[1]
    nu = n * L
    scratch = (
        np.empty((N, n)), np.empty((N, n)), np.empty((N, n)), np.empty((N, n, n)), np.empty((N, n, n)),
        np.empty((nc, N)), np.empty((nc, N)), np.empty(N), np.empty(N),
        np.empty(2 * H + 1), np.empty(2 * H + 1), np.empty(2 * H + 1), np.empty(2 * H + 1),
    )
    R = np.empty(nu)
    J = np.empty((nu, nu))
    dx = np.empty(nu)
    xt = np.empty_like(x)
    scale = 0.0
    for j in range(n):
        for r in range(L):
            scale = max(scale, abs(Fext[j, r]))
    if scale == 0.0:
        scale = 1.0
    _hb_residual(x, omega, H, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, True, R, J, scratch)
    rnorm = _maxabs(R)
    p_ratio = 1.0
    it = 0
    while True:
        if not np.isfinite(rnorm):
            return HB_NONFINITE, rnorm / scale, it, p_ratio
        if rnorm <= tol * scale:
            return HB_CONVERGED, rnorm / scale, it, p_ratio
        if it == max_iter:
            return HB_MAX_ITER, rnorm / scale, it, p_ratio
        it += 1
        for r in range(nu):
            R[r] = -R[r]
        p_ratio = _lu_solve(J, R, dx)
        if p_ratio < 1e-15:
            return HB_SINGULAR, rnorm / scale, it, p_ratio
        # full step, with residual and Jacobian at the trial point
        for j in range(n):
            for r in range(L):
                xt[j, r] = x[j, r] + dx[j * L + r]
        _hb_residual(xt, omega, H, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, True, R, J, scratch)
        rt = _maxabs(R)
        if np.isfinite(rt) and (rt < (1.0 - 1e-4) * rnorm or rt <= tol * scale):
            x[:, :] = xt
            rnorm = rt
            continue
        # backtracking on the residual only
        alpha = 0.5
        accepted = False
        for _ in range(11):
            for j in range(n):
                for r in range(L):
                    xt[j, r] = x[j, r] + alpha * dx[j * L + r]
            _hb_residual(xt, omega, H, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, False, R, J, scratch)
            rt = _maxabs(R)
            if np.isfinite(rt) and (rt < (1.0 - 1e-4 * alpha) * rnorm or rt <= tol * scale):
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            # stagnation at rounding level counts as convergence
            if rnorm <= 1e3 * tol * scale:
                return HB_CONVERGED, rnorm / scale, it, p_ratio
            return HB_NO_DESCENT, rnorm / scale, it, p_ratio
        x[:, :] = xt
        _hb_residual(x, omega, H, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, True, R, J, scratch)
        rnorm = _maxabs(R)


@njit(cache=True, inline="always")
def _maxabs(R):
    m = 0.0
    for r in range(R.shape[0]):
        a = abs(R[r])
        if not (a <= m):  # also propagates NaN
            m = a
    return m


@njit(cache=True, parallel=True)
def hb_newton(x0, omega, M, C, K, W, coef, acts, pd, pv, win, Fext, cosT, sinT, H, tol, max_iter, blocks):
    """Damped Newton on the AFT harmonic-balance equations, in parallel over blocks of points.

    Within a block (``blocks[i] … blocks[i+1]-1``, e.g. one row of a sweep
    grid) every point after the first starts from its predecessor's solution
    (secant prediction from the two previous points when both converged):
    natural continuation along the row. A point whose warm start fails is
    retried from its own ``x0``. With ``blocks = arange(B+1)`` every point
    starts from ``x0``.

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
    pivot : (B,) smallest/largest pivot ratio of the last Jacobian
    """
    B = x0.shape[0]
    x_out = x0.copy()
    code = np.zeros(B, dtype=np.int64)
    res = np.zeros(B)
    iters = np.zeros(B, dtype=np.int64)
    piv = np.zeros(B)
    nblk = blocks.shape[0] - 1
    for blk in prange(nblk):
        for b in range(blocks[blk], blocks[blk + 1]):
            warm = b > blocks[blk] and code[b - 1] == HB_CONVERGED
            if warm:
                x_out[b] = x_out[b - 1]
                if b - 1 > blocks[blk] and code[b - 2] == HB_CONVERGED:
                    x_out[b] += x_out[b - 1] - x_out[b - 2]
            c, r, it, p = _hb_newton_point(x_out[b], omega[b], H, M[b], C[b], K[b], W[b], coef[b], acts[b], pd, pv,
                                           win, Fext[b], cosT, sinT, tol, max_iter)
            if warm and c != HB_CONVERGED:
                x_out[b] = x0[b]
                c, r, it2, p = _hb_newton_point(x_out[b], omega[b], H, M[b], C[b], K[b], W[b], coef[b], acts[b], pd,
                                                pv, win, Fext[b], cosT, sinT, tol, max_iter)
                it += it2
            code[b] = c
            res[b] = r
            iters[b] = it
            piv[b] = p
    return x_out, code, res, iters, piv


# ---------------------------------------------------------------------------
# Floquet monodromy matrix
# ---------------------------------------------------------------------------
@njit(cache=True, parallel=True, fastmath=_FAST)
def monodromy(x, omega, Minv_all, C, K, W, coef, acts, pd, pv, win, H, cosT, sinT):
    """Monodromy matrix of the variational equation about the periodic orbit ``x``.

    RK4 over one period ``2π/ω`` with ``S`` steps, where the tables
    ``cosT, sinT`` of shape ``(H+1, 2S+1)`` hold ``cos kθ, sin kθ`` at the
    half-step phases ``θ_i = πi/S``.

    Returns
    -------
    Phi : (B, 2n, 2n)
    """
    B, n, L = x.shape
    nt, nc = pd.shape
    P = cosT.shape[1]
    S = (P - 1) // 2
    ns = 2 * n
    Phi_out = np.zeros((B, ns, ns))
    for b in prange(B):
        Minv = Minv_all[b]
        A = np.zeros((P, ns, ns))
        qs = np.empty((P, n))
        vs = np.empty((P, n))
        f = np.empty((P, n))
        Gq = np.empty((P, n, n))
        Gv = np.empty((P, n, n))
        Z = np.empty((nc, P))
        V = np.empty((nc, P))
        val = np.empty(P)
        dval = np.empty(P)
        _hb_samples(x[b], omega[b], H, cosT, sinT, qs, vs)
        _nl_at_samples(qs, vs, W[b], coef[b], acts[b], pd, pv, win, True, Z, V, val, dval, f, Gq, Gv)
        for i in range(P):
            for j in range(n):
                A[i, j, n + j] = 1.0
            for j in range(n):
                for l2 in range(n):
                    sq = 0.0
                    sv2 = 0.0
                    for r in range(n):
                        sq += Minv[j, r] * (K[b, r, l2] + Gq[i, r, l2])
                        sv2 += Minv[j, r] * (C[b, r, l2] + Gv[i, r, l2])
                    A[i, n + j, l2] = -sq
                    A[i, n + j, n + l2] = -sv2
        h = 2.0 * np.pi / omega[b] / S
        Phi = np.eye(ns)
        T = np.empty((ns, ns))
        k1 = np.empty((ns, ns))
        k2 = np.empty((ns, ns))
        k3 = np.empty((ns, ns))
        k4 = np.empty((ns, ns))
        for s in range(S):
            _matmul(A[2 * s], Phi, k1)
            for r in range(ns):
                for c in range(ns):
                    T[r, c] = Phi[r, c] + 0.5 * h * k1[r, c]
            _matmul(A[2 * s + 1], T, k2)
            for r in range(ns):
                for c in range(ns):
                    T[r, c] = Phi[r, c] + 0.5 * h * k2[r, c]
            _matmul(A[2 * s + 1], T, k3)
            for r in range(ns):
                for c in range(ns):
                    T[r, c] = Phi[r, c] + h * k3[r, c]
            _matmul(A[2 * s + 2], T, k4)
            for r in range(ns):
                for c in range(ns):
                    Phi[r, c] += (h / 6.0) * (k1[r, c] + 2.0 * k2[r, c] + 2.0 * k3[r, c] + k4[r, c])
        Phi_out[b] = Phi
    return Phi_out


@njit(cache=True, inline="always")
def _matmul(A, X, out):
    m = A.shape[0]
    for r in range(m):
        for c in range(m):
            s = 0.0
            for k in range(m):
                s += A[r, k] * X[k, c]
            out[r, c] = s


# ---------------------------------------------------------------------------
# time domain: fixed-step RK4, vectorised across the batch
# ---------------------------------------------------------------------------
@njit(cache=True, fastmath=_FAST)
def _td_deriv(q, dq, Fi, Minv, C, K, W, coef, acts, pd, pv, win, Lc, z, v, val, f, acc):
    """Accelerations of the first ``Lc`` points (chunk-local, batch-last arrays), written to ``acc (n, ·)``."""
    n = q.shape[0]
    nt, nc = pd.shape
    for j in range(n):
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


@njit(cache=True, parallel=True, fastmath=_FAST)
def td_period(q, dq, Ftab, Minv, C, K, W, coef, acts, pd, pv, win, h, record, samples, chunk):
    """Advance every point by one period of ``S`` RK4 steps (``S = Ftab.shape[0] // 2``), in place.

    Arrays are batch-last (the point index is the last axis) so that the
    inner loops vectorise across points; chunks of ``chunk`` points run in
    parallel.

    Parameters
    ----------
    q, dq : (n, B) state, updated in place
    Ftab : (2S, n, B) generalised forcing at the half-step phases of one period
    Minv, C, K : (n, n, B); W : (nc, n, B); coef : (nt, B); acts : (nt, n, B)
    h : (B,) step size
    record : if true, the state at each step start is written to ``samples (B, S, 2n)``

    Returns
    -------
    maxq, maxv : (B,) largest |q| and |q̇| over the period
    """
    n, B = q.shape
    nt, nc = pd.shape
    S = Ftab.shape[0] // 2
    maxq = np.zeros(B)
    maxv = np.zeros(B)
    nchunks = (B + chunk - 1) // chunk
    for ch in prange(nchunks):
        lo = ch * chunk
        hi = min(B, lo + chunk)
        Lc = hi - lo
        ql = q[:, lo:hi].copy()
        dql = dq[:, lo:hi].copy()
        Ml = Minv[:, :, lo:hi].copy()
        Cl = C[:, :, lo:hi].copy()
        Kl = K[:, :, lo:hi].copy()
        Wl = W[:, :, lo:hi].copy()
        cl = coef[:, lo:hi].copy()
        al = acts[:, :, lo:hi].copy()
        hl = h[lo:hi].copy()
        Fi = np.empty((n, Lc))
        qt = np.empty((n, Lc))
        dqt = np.empty((n, Lc))
        k1q = np.empty((n, Lc))
        k1v = np.empty((n, Lc))
        k2q = np.empty((n, Lc))
        k2v = np.empty((n, Lc))
        k3q = np.empty((n, Lc))
        k3v = np.empty((n, Lc))
        k4v = np.empty((n, Lc))
        z = np.empty((nc, Lc))
        v = np.empty((nc, Lc))
        val = np.empty(Lc)
        f = np.empty((n, Lc))
        mq = np.zeros(Lc)
        mv = np.zeros(Lc)
        for s in range(S):
            if record:
                for b in range(Lc):
                    for j in range(n):
                        samples[lo + b, s, j] = ql[j, b]
                        samples[lo + b, s, n + j] = dql[j, b]
            for j in range(n):
                for b in range(Lc):
                    Fi[j, b] = Ftab[2 * s, j, lo + b]
            _td_deriv(ql, dql, Fi, Ml, Cl, Kl, Wl, cl, al, pd, pv, win, Lc, z, v, val, f, k1v)
            for j in range(n):
                for b in range(Lc):
                    k1q[j, b] = dql[j, b]
                    qt[j, b] = ql[j, b] + 0.5 * hl[b] * dql[j, b]
                    dqt[j, b] = dql[j, b] + 0.5 * hl[b] * k1v[j, b]
                    Fi[j, b] = Ftab[2 * s + 1, j, lo + b]
            _td_deriv(qt, dqt, Fi, Ml, Cl, Kl, Wl, cl, al, pd, pv, win, Lc, z, v, val, f, k2v)
            for j in range(n):
                for b in range(Lc):
                    k2q[j, b] = dqt[j, b]
                    qt[j, b] = ql[j, b] + 0.5 * hl[b] * k2q[j, b]
                    dqt[j, b] = dql[j, b] + 0.5 * hl[b] * k2v[j, b]
            _td_deriv(qt, dqt, Fi, Ml, Cl, Kl, Wl, cl, al, pd, pv, win, Lc, z, v, val, f, k3v)
            i2 = (2 * s + 2) % (2 * S)
            for j in range(n):
                for b in range(Lc):
                    k3q[j, b] = dqt[j, b]
                    qt[j, b] = ql[j, b] + hl[b] * k3q[j, b]
                    dqt[j, b] = dql[j, b] + hl[b] * k3v[j, b]
                    Fi[j, b] = Ftab[i2, j, lo + b]
            _td_deriv(qt, dqt, Fi, Ml, Cl, Kl, Wl, cl, al, pd, pv, win, Lc, z, v, val, f, k4v)
            for j in range(n):
                for b in range(Lc):
                    hb6 = hl[b] / 6.0
                    ql[j, b] += hb6 * (k1q[j, b] + 2.0 * k2q[j, b] + 2.0 * k3q[j, b] + dqt[j, b])
                    dql[j, b] += hb6 * (k1v[j, b] + 2.0 * k2v[j, b] + 2.0 * k3v[j, b] + k4v[j, b])
                    mq[b] = max(mq[b], abs(ql[j, b]))
                    mv[b] = max(mv[b], abs(dql[j, b]))
        for j in range(n):
            for b in range(Lc):
                q[j, lo + b] = ql[j, b]
                dq[j, lo + b] = dql[j, b]
        for b in range(Lc):
            maxq[lo + b] = mq[b]
            maxv[lo + b] = mv[b]
    return maxq, maxv
