"""Compiled kernels (numba, ``cache=True``) shared by the steady-state solvers.

Conventions
-----------
Real harmonic coefficients of a signal, ``x = [a0, a1, b1, ..., aH, bH]``
(length ``2H+1``): ``q(θ) = a0 + Σ a_k cos kθ + b_k sin kθ``, ``θ = ωt``.

Nonlinear terms are described by ``coef (nt,)``, powers ``pd, pv (nt, nc)``,
coordinate weights ``W (nc, n)`` and generalised-force directions
``acts (nt, n)`` (see :mod:`ofrf.model.numeric`).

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


@njit(cache=True, inline="always")
def _ipow(x, p):
    r = 1.0
    for _ in range(p):
        r *= x
    return r


@njit(cache=True)
def term_values(z, v, coef, pd, pv, vals):
    """Values of every term for coordinate displacements ``z`` and velocities ``v``."""
    nt, nc = pd.shape
    for t in range(nt):
        r = coef[t]
        for c in range(nc):
            if pd[t, c] > 0:
                r *= _ipow(z[c], pd[t, c])
            if pv[t, c] > 0:
                r *= _ipow(v[c], pv[t, c])
        vals[t] = r


@njit(cache=True)
def term_values_and_partials(z, v, coef, pd, pv, vals, dz, dv, fz, fv):
    """Term values and their partial derivatives ``dz, dv (nt, nc)``.

    ``fz, fv`` are scratch arrays of length ``nc``.
    """
    nt, nc = pd.shape
    for t in range(nt):
        for c in range(nc):
            fz[c] = _ipow(z[c], pd[t, c])
            fv[c] = _ipow(v[c], pv[t, c])
        total = coef[t]
        for c in range(nc):
            total *= fz[c] * fv[c]
        vals[t] = total
        for c in range(nc):
            dz[t, c] = 0.0
            dv[t, c] = 0.0
            if pd[t, c] > 0 or pv[t, c] > 0:
                rest = coef[t]
                for c2 in range(nc):
                    if c2 != c:
                        rest *= fz[c2] * fv[c2]
                if pd[t, c] > 0:
                    dz[t, c] = rest * pd[t, c] * _ipow(z[c], pd[t, c] - 1) * fv[c]
                if pv[t, c] > 0:
                    dv[t, c] = rest * pv[t, c] * _ipow(v[c], pv[t, c] - 1) * fz[c]


@njit(cache=True, parallel=True)
def sample_terms(q, dq, W, coef, pd, pv, acts):
    """Term values and generalised nonlinear forces at samples.

    Parameters
    ----------
    q, dq : (B, N, n)
    W : (B, nc, n); coef : (B, nt); acts : (B, nt, n)

    Returns
    -------
    vals : (B, N, nt)
    force : (B, N, n)
    """
    B, N, n = q.shape
    nt, nc = pd.shape
    vals = np.zeros((B, N, nt))
    force = np.zeros((B, N, n))
    for b in prange(B):
        z = np.empty(nc)
        v = np.empty(nc)
        tv = np.empty(nt)
        for i in range(N):
            for c in range(nc):
                sz = 0.0
                sv = 0.0
                for j in range(n):
                    sz += W[b, c, j] * q[b, i, j]
                    sv += W[b, c, j] * dq[b, i, j]
                z[c] = sz
                v[c] = sv
            term_values(z, v, coef[b], pd, pv, tv)
            for t in range(nt):
                vals[b, i, t] = tv[t]
                for j in range(n):
                    force[b, i, j] += acts[b, t, j] * tv[t]
    return vals, force


# ---------------------------------------------------------------------------
# harmonic balance
# ---------------------------------------------------------------------------
@njit(cache=True)
def _hb_samples(x, omega, H, cosT, sinT, qs, vs):
    n = x.shape[0]
    N = qs.shape[0]
    for i in range(N):
        for j in range(n):
            s = x[j, 0]
            sv = 0.0
            for k in range(1, H + 1):
                a = x[j, 2 * k - 1]
                bb = x[j, 2 * k]
                c = cosT[k, i]
                sn = sinT[k, i]
                s += a * c + bb * sn
                sv += k * (bb * c - a * sn)
            qs[i, j] = s
            vs[i, j] = omega * sv


@njit(cache=True)
def _hb_residual(x, omega, H, M, C, K, W, coef, acts, pd, pv, Fext, cosT, sinT, want_jac, R, J, scratch):
    """Residual ``R (n*(2H+1),)`` and (when ``want_jac``) Jacobian ``J`` of the AFT harmonic balance."""
    n = x.shape[0]
    N = cosT.shape[1]
    nt, nc = pd.shape
    L = 2 * H + 1
    qs, vs, f, Gq, Gv, z, v, vals, dz, dv, fz, fv = scratch
    _hb_samples(x, omega, H, cosT, sinT, qs, vs)
    for i in range(N):
        for j in range(n):
            f[i, j] = 0.0
            if want_jac:
                for l2 in range(n):
                    Gq[i, j, l2] = 0.0
                    Gv[i, j, l2] = 0.0
        if nt == 0:
            continue
        for c in range(nc):
            sz = 0.0
            sv = 0.0
            for j in range(n):
                sz += W[c, j] * qs[i, j]
                sv += W[c, j] * vs[i, j]
            z[c] = sz
            v[c] = sv
        if want_jac:
            term_values_and_partials(z, v, coef, pd, pv, vals, dz, dv, fz, fv)
        else:
            term_values(z, v, coef, pd, pv, vals)
        for t in range(nt):
            for j in range(n):
                a_tj = acts[t, j]
                if a_tj == 0.0:
                    continue
                f[i, j] += a_tj * vals[t]
                if want_jac:
                    for c in range(nc):
                        gz = a_tj * dz[t, c]
                        gv = a_tj * dv[t, c]
                        if gz != 0.0 or gv != 0.0:
                            for l2 in range(n):
                                Gq[i, j, l2] += gz * W[c, l2]
                                Gv[i, j, l2] += gv * W[c, l2]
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
                A = K[j, l2] - (k * omega) ** 2 * M[j, l2]
                Bm = k * omega * C[j, l2]
                R[base + 2 * k - 1] += A * x[l2, 2 * k - 1] + Bm * x[l2, 2 * k]
                R[base + 2 * k] += -Bm * x[l2, 2 * k - 1] + A * x[l2, 2 * k]
    if not want_jac:
        return
    nu = n * L
    for r in range(nu):
        for c in range(nu):
            J[r, c] = 0.0
    Gc = np.empty(2 * H + 1)
    Gs = np.empty(2 * H + 1)
    Vc = np.empty(2 * H + 1)
    Vs = np.empty(2 * H + 1)
    for j in range(n):
        for l2 in range(n):
            r0 = j * L
            c0 = l2 * L
            # linear block
            J[r0, c0] += K[j, l2]
            for k in range(1, H + 1):
                A = K[j, l2] - (k * omega) ** 2 * M[j, l2]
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


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True, parallel=True)
def hb_newton(x0, omega, M, C, K, W, coef, acts, pd, pv, Fext, cosT, sinT, H, tol, max_iter):
    """Damped Newton on the AFT harmonic-balance equations, one point per batch entry.

    Parameters
    ----------
    x0 : (B, n, 2H+1) initial coefficients; omega : (B,)
    M, C, K : (B, n, n); W : (B, nc, n); coef : (B, nt); acts : (B, nt, n)
    Fext : (B, n, 2H+1) real coefficients of the generalised forcing
    cosT, sinT : (2H+1, N) tables of cos(mθ_i), sin(mθ_i)

    Returns
    -------
    x : (B, n, 2H+1); code : (B,) int; residual : (B,) relative; iterations : (B,);
    pivot : (B,) smallest/largest pivot ratio of the last Jacobian
    """
    B, n, L = x0.shape
    nt, nc = pd.shape
    N = cosT.shape[1]
    nu = n * L
    x_out = x0.copy()
    code = np.zeros(B, dtype=np.int64)
    res = np.zeros(B)
    iters = np.zeros(B, dtype=np.int64)
    piv = np.zeros(B)
    for b in prange(B):
        scratch = (
            np.empty((N, n)),
            np.empty((N, n)),
            np.empty((N, n)),
            np.empty((N, n, n)),
            np.empty((N, n, n)),
            np.empty(nc),
            np.empty(nc),
            np.empty(nt),
            np.empty((nt, nc)),
            np.empty((nt, nc)),
            np.empty(nc),
            np.empty(nc),
        )
        R = np.empty(nu)
        Rt = np.empty(nu)
        J = np.empty((nu, nu))
        dx = np.empty(nu)
        x = x0[b].copy()
        xt = np.empty_like(x)
        scale = 0.0
        for j in range(n):
            for r in range(L):
                scale = max(scale, abs(Fext[b, j, r]))
        if scale == 0.0:
            scale = 1.0
        status = HB_MAX_ITER
        rnorm = np.inf
        it = 0
        p_ratio = 1.0
        for it in range(max_iter + 1):
            _hb_residual(x, omega[b], H, M[b], C[b], K[b], W[b], coef[b], acts[b], pd, pv, Fext[b],
                         cosT, sinT, True, R, J, scratch)
            rnorm = 0.0
            for r in range(nu):
                rnorm = max(rnorm, abs(R[r]))
            if not np.isfinite(rnorm):
                status = HB_NONFINITE
                break
            if rnorm <= tol * scale:
                status = HB_CONVERGED
                break
            if it == max_iter:
                break
            for r in range(nu):
                R[r] = -R[r]
            p_ratio = _lu_solve(J, R, dx)
            if p_ratio < 1e-15:
                status = HB_SINGULAR
                break
            # backtracking line search on the max-norm of the residual
            alpha = 1.0
            accepted = False
            for _ in range(12):
                for j in range(n):
                    for r in range(L):
                        xt[j, r] = x[j, r] + alpha * dx[j * L + r]
                _hb_residual(xt, omega[b], H, M[b], C[b], K[b], W[b], coef[b], acts[b], pd, pv, Fext[b],
                             cosT, sinT, False, Rt, J, scratch)
                rt = 0.0
                for r in range(nu):
                    rt = max(rt, abs(Rt[r]))
                if np.isfinite(rt) and (rt < (1.0 - 1e-4 * alpha) * rnorm or rt <= tol * scale):
                    accepted = True
                    break
                alpha *= 0.5
            if not accepted:
                # stagnation at rounding level counts as convergence
                if rnorm <= 1e3 * tol * scale:
                    status = HB_CONVERGED
                else:
                    status = HB_NO_DESCENT
                break
            for j in range(n):
                for r in range(L):
                    x[j, r] = xt[j, r]
        for j in range(n):
            for r in range(L):
                x_out[b, j, r] = x[j, r]
        code[b] = status
        res[b] = rnorm / scale
        iters[b] = it
        piv[b] = p_ratio
    return x_out, code, res, iters, piv


# ---------------------------------------------------------------------------
# Floquet monodromy matrix
# ---------------------------------------------------------------------------
@njit(cache=True, parallel=True)
def monodromy(x, omega, M, C, K, W, coef, acts, pd, pv, H, cosT, sinT):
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
        Minv = np.linalg.inv(M[b])
        A = np.zeros((P, ns, ns))
        qs = np.empty((P, n))
        vs = np.empty((P, n))
        z = np.empty(nc)
        v = np.empty(nc)
        vals = np.empty(nt)
        dz = np.empty((nt, nc))
        dv = np.empty((nt, nc))
        fz = np.empty(nc)
        fv = np.empty(nc)
        Gq = np.empty((n, n))
        Gv = np.empty((n, n))
        _hb_samples(x[b], omega[b], H, cosT, sinT, qs, vs)
        for i in range(P):
            for j in range(n):
                for l2 in range(n):
                    Gq[j, l2] = K[b, j, l2]
                    Gv[j, l2] = C[b, j, l2]
            if nt > 0:
                for c in range(nc):
                    sz = 0.0
                    sv = 0.0
                    for j in range(n):
                        sz += W[b, c, j] * qs[i, j]
                        sv += W[b, c, j] * vs[i, j]
                    z[c] = sz
                    v[c] = sv
                term_values_and_partials(z, v, coef[b], pd, pv, vals, dz, dv, fz, fv)
                for t in range(nt):
                    for j in range(n):
                        if acts[b, t, j] != 0.0:
                            for c in range(nc):
                                for l2 in range(n):
                                    Gq[j, l2] += acts[b, t, j] * dz[t, c] * W[b, c, l2]
                                    Gv[j, l2] += acts[b, t, j] * dv[t, c] * W[b, c, l2]
            for j in range(n):
                A[i, j, n + j] = 1.0
            for j in range(n):
                for l2 in range(n):
                    sq = 0.0
                    sv2 = 0.0
                    for r in range(n):
                        sq += Minv[j, r] * Gq[r, l2]
                        sv2 += Minv[j, r] * Gv[r, l2]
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
@njit(cache=True)
def _td_deriv(q, dq, Ftab_i, Minv, C, K, W, coef, acts, pd, pv, lo, hi, z, v, val, f, acc):
    """Accelerations for points lo..hi (batch-last arrays), written to ``acc (n, Lc)``."""
    n = q.shape[0]
    nt, nc = pd.shape
    Lc = hi - lo
    for j in range(n):
        for b in range(Lc):
            f[j, b] = Ftab_i[j, lo + b]
    for j in range(n):
        for l2 in range(n):
            for b in range(Lc):
                f[j, b] -= C[j, l2, lo + b] * dq[l2, b] + K[j, l2, lo + b] * q[l2, b]
    if nt > 0:
        for c in range(nc):
            for b in range(Lc):
                sz = 0.0
                sv = 0.0
                for j in range(n):
                    sz += W[c, j, lo + b] * q[j, b]
                    sv += W[c, j, lo + b] * dq[j, b]
                z[c, b] = sz
                v[c, b] = sv
        for t in range(nt):
            for b in range(Lc):
                val[b] = coef[t, lo + b]
            for c in range(nc):
                for _ in range(pd[t, c]):
                    for b in range(Lc):
                        val[b] *= z[c, b]
                for _ in range(pv[t, c]):
                    for b in range(Lc):
                        val[b] *= v[c, b]
            for j in range(n):
                for b in range(Lc):
                    f[j, b] -= acts[t, j, lo + b] * val[b]
    for j in range(n):
        for b in range(Lc):
            acc[j, b] = 0.0
        for l2 in range(n):
            for b in range(Lc):
                acc[j, b] += Minv[j, l2, lo + b] * f[l2, b]


@njit(cache=True, parallel=True)
def td_integrate(y0, omega, Ftab, Minv, C, K, W, coef, acts, pd, pv, qscale, steps, min_periods, max_periods,
                 tol, escape, chunk):
    """Integrate from ``y0`` until the orbit is periodic, then record one period.

    All per-point arrays are batch-last (the batch index is the last axis) so
    that the inner loops vectorise across points.

    Parameters
    ----------
    y0 : (2n, B) initial state (q then q̇); omega : (B,)
    Ftab : (2S, n, B) generalised forcing at the half-step phases of one period
    Minv, C, K : (n, n, B); W : (nc, n, B); coef : (nt, B); acts : (nt, n, B)
    qscale : (B,) displacement scale for the escape test
    steps : steps per period S; tol : steady-state tolerance (relative)
    escape : factor on ``qscale`` beyond which the response counts as diverging

    Returns
    -------
    code : (B,) ; periods : (B,) ; err : (B,) estimated relative distance to
    the periodic orbit ; samples : (B, S, 2n) state at the step starts of the
    recorded period
    """
    ns, B = y0.shape
    n = ns // 2
    nt, nc = pd.shape
    S = steps
    code = np.full(B, TD_MAX_PERIODS, dtype=np.int64)
    periods = np.zeros(B, dtype=np.int64)
    err = np.full(B, np.inf)
    samples = np.zeros((B, S, ns))
    nchunks = (B + chunk - 1) // chunk
    for ch in prange(nchunks):
        lo = ch * chunk
        hi = min(B, lo + chunk)
        Lc = hi - lo
        q = np.empty((n, Lc))
        dq = np.empty((n, Lc))
        for j in range(n):
            for b in range(Lc):
                q[j, b] = y0[j, lo + b]
                dq[j, b] = y0[n + j, lo + b]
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
        prev = np.empty((ns, Lc))
        for j in range(ns):
            for b in range(Lc):
                prev[j, b] = y0[j, lo + b]
        maxq = np.zeros(Lc)
        maxv = np.zeros(Lc)
        d_prev = np.full(Lc, np.inf)
        phase = np.zeros(Lc, dtype=np.int64)  # 0 transient, 1 recording, 2 done, 3 diverged
        h = np.empty(Lc)
        for b in range(Lc):
            h[b] = 2.0 * np.pi / omega[lo + b] / S
        for p in range(max_periods + 1):
            for b in range(Lc):
                maxq[b] = 0.0
                maxv[b] = 0.0
            for s in range(S):
                for b in range(Lc):
                    if phase[b] == 1:
                        for j in range(n):
                            samples[lo + b, s, j] = q[j, b]
                            samples[lo + b, s, n + j] = dq[j, b]
                i0 = 2 * s
                i1 = 2 * s + 1
                i2 = (2 * s + 2) % (2 * S)
                # k1
                _td_deriv(q, dq, Ftab[i0], Minv, C, K, W, coef, acts, pd, pv, lo, hi, z, v, val, f, k1v)
                for j in range(n):
                    for b in range(Lc):
                        k1q[j, b] = dq[j, b]
                        qt[j, b] = q[j, b] + 0.5 * h[b] * dq[j, b]
                        dqt[j, b] = dq[j, b] + 0.5 * h[b] * k1v[j, b]
                _td_deriv(qt, dqt, Ftab[i1], Minv, C, K, W, coef, acts, pd, pv, lo, hi, z, v, val, f, k2v)
                for j in range(n):
                    for b in range(Lc):
                        k2q[j, b] = dqt[j, b]
                        qt[j, b] = q[j, b] + 0.5 * h[b] * k2q[j, b]
                        dqt[j, b] = dq[j, b] + 0.5 * h[b] * k2v[j, b]
                _td_deriv(qt, dqt, Ftab[i1], Minv, C, K, W, coef, acts, pd, pv, lo, hi, z, v, val, f, k3v)
                for j in range(n):
                    for b in range(Lc):
                        k3q[j, b] = dqt[j, b]
                        qt[j, b] = q[j, b] + h[b] * k3q[j, b]
                        dqt[j, b] = dq[j, b] + h[b] * k3v[j, b]
                _td_deriv(qt, dqt, Ftab[i2], Minv, C, K, W, coef, acts, pd, pv, lo, hi, z, v, val, f, k4v)
                for j in range(n):
                    for b in range(Lc):
                        hb6 = h[b] / 6.0
                        q[j, b] += hb6 * (k1q[j, b] + 2.0 * k2q[j, b] + 2.0 * k3q[j, b] + dqt[j, b])
                        dq[j, b] += hb6 * (k1v[j, b] + 2.0 * k2v[j, b] + 2.0 * k3v[j, b] + k4v[j, b])
                        aq = abs(q[j, b])
                        av = abs(dq[j, b])
                        if aq > maxq[b] or not (aq == aq):
                            maxq[b] = aq if aq == aq else np.inf
                        if av > maxv[b] or not (av == av):
                            maxv[b] = av if av == av else np.inf
            # end of period: bookkeeping per point
            active = 0
            for b in range(Lc):
                gb = lo + b
                if phase[b] >= 2:
                    continue
                if not (maxq[b] <= escape * qscale[gb]) or not np.isfinite(maxv[b]):
                    phase[b] = 3
                    code[gb] = TD_DIVERGED
                    periods[gb] = p + 1
                    for j in range(n):
                        q[j, b] = 0.0
                        dq[j, b] = 0.0
                    continue
                if phase[b] == 1:
                    phase[b] = 2
                    code[gb] = TD_CONVERGED
                    continue
                dmax_q = 0.0
                dmax_v = 0.0
                for j in range(n):
                    dmax_q = max(dmax_q, abs(q[j, b] - prev[j, b]))
                    dmax_v = max(dmax_v, abs(dq[j, b] - prev[n + j, b]))
                d = 0.0
                if maxq[b] > 0:
                    d = max(d, dmax_q / maxq[b])
                if maxv[b] > 0:
                    d = max(d, dmax_v / maxv[b])
                rho = d / d_prev[b] if d_prev[b] > 0 else 0.0
                e = d * rho / (1.0 - rho) if rho < 0.95 else np.inf
                if d == 0.0:
                    e = 0.0
                err[gb] = max(e, 0.05 * d) if e != np.inf else np.inf
                periods[gb] = p + 1
                if p + 1 >= min_periods and err[gb] <= tol:
                    phase[b] = 1
                    active += 1
                    continue
                d_prev[b] = d
                for j in range(n):
                    prev[j, b] = q[j, b]
                    prev[n + j, b] = dq[j, b]
                active += 1
            if active == 0:
                break
            if p == max_periods - 1:
                # no more transient periods: stop unless a point is recording
                anyrec = False
                for b in range(Lc):
                    if phase[b] == 1:
                        anyrec = True
                if not anyrec:
                    break
    return code, periods, err, samples
