"""The compiled ride integrator: many rides (designs × speeds × roads) in one numba kernel, threads across rides.

Each ride integrates ``M q̈ + C q̇ + K q + f_nl(q, q̇) = Σ_i e_i (F_i − F0_i)`` from rest at static
equilibrium with the classical fourth-order Runge–Kutta scheme at a fixed step, the road heights and rates
under the wheels precomputed at the half steps. A step across which a tyre loses or regains contact, or a
windowed term (a bump stop, a piecewise damper) enters or leaves its window, is integrated again in
:data:`SWITCH_SUBSTEPS` substeps, the road between the step's ends read by cubic Hermite interpolation: the
force's kink then falls in a step 16 times shorter, whose error it dominates. The tyre force ``F_i = F0_i + kt (zr_i − zu_i) + ct (żr_i −
żu_i)`` is clipped at zero for unilateral contact; ``C`` and ``K`` here exclude the tyres. No Python runs per
step. The nonlinear terms are the model's monomials (``W, coef, acts, pd, pv, win`` of
:mod:`ofrf.model.numeric`), evaluated at one state.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._threads import run_blocks

__all__ = ["SWITCH_SUBSTEPS", "integrate_rides"]

#: substeps of a step across which the contact or a term's window switches
SWITCH_SUBSTEPS = 16


@njit(cache=True, inline="always")
def _accel(b, q, dq, zr, dzr, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, z, v, f,
           acc):
    """``acc = M⁻¹ (Σ tyre − C q̇ − K q − f_nl)`` of ride ``b``."""
    n = q.shape[0]
    nc = W.shape[1]
    nt = coef.shape[1]
    for j in range(n):
        s = 0.0
        for m in range(n):
            s -= C[b, j, m] * dq[m] + K[b, j, m] * q[m]
        f[j] = s
    for i in range(iu.shape[0]):
        u = iu[i]
        F = F0[b, i] + kt[b] * (zr[i] - q[u]) + ct[b] * (dzr[i] - dq[u])
        if unilateral and F < 0.0:
            F = 0.0
        f[u] += F - F0[b, i]
    if nt > 0:
        for c in range(nc):
            sz = 0.0
            sv = 0.0
            for j in range(n):
                w = W[b, c, j]
                if w != 0.0:
                    sz += w * q[j]
                    sv += w * dq[j]
            z[c] = sz
            v[c] = sv
        for t in range(nt):
            val = coef[b, t]
            for c in range(nc):
                for _ in range(pd[t, c]):
                    val *= z[c]
                for _ in range(pv[t, c]):
                    val *= v[c]
            wc = int(win[t, 0])
            if wc >= 0:
                x = v[wc] if win[t, 1] > 0.5 else z[wc]
                if not (x >= win[t, 2] and x < win[t, 3]):
                    val = 0.0
            if val != 0.0:
                for j in range(n):
                    f[j] -= acts[b, t, j] * val
    for j in range(n):
        s = 0.0
        for m in range(n):
            s += Minv[b, j, m] * f[m]
        acc[j] = s


@njit(cache=True)
def _regime(b, q, dq, zr, dzr, W, win, iu, kt, ct, F0, unilateral, out):
    """Which tyres push (1) or have lifted (0), and which windowed terms are inside their windows, into ``out``."""
    n = q.shape[0]
    w = iu.shape[0]
    for i in range(w):
        u = iu[i]
        F = F0[b, i] + kt[b] * (zr[i] - q[u]) + ct[b] * (dzr[i] - dq[u])
        out[i] = 1 if (not unilateral or F >= 0.0) else 0
    for t in range(win.shape[0]):
        wc = int(win[t, 0])
        inside = 1
        if wc >= 0:
            x = 0.0
            for j in range(n):
                x += W[b, wc, j] * (dq[j] if win[t, 1] > 0.5 else q[j])
            inside = 1 if (x >= win[t, 2] and x < win[t, 3]) else 0
        out[w + t] = inside


@njit(cache=True)
def _road_between(z0, d0, z1, d1, h, theta, zr, dzr):
    """Road heights and rates at ``t_k + θ h`` by cubic Hermite interpolation between the step's ends."""
    t = theta
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    g00, g10, g01, g11 = 6 * t**2 - 6 * t, 3 * t**2 - 4 * t + 1, -6 * t**2 + 6 * t, 3 * t**2 - 2 * t
    for i in range(z0.shape[0]):
        zr[i] = h00 * z0[i] + h10 * h * d0[i] + h01 * z1[i] + h11 * h * d1[i]
        dzr[i] = (g00 * z0[i] + g01 * z1[i]) / h + g10 * d0[i] + g11 * d1[i]


@njit(cache=True, inline="always")
def _copy(src, dst):
    for j in range(src.shape[0]):
        dst[j] = src[j]


@njit(cache=True, inline="always")
def _stage(q, dq, kq, kv, c, qt, dqt):
    """The RK4 stage state ``(qt, dqt) = (q, dq) + c (kq, kv)``."""
    for j in range(q.shape[0]):
        qt[j] = q[j] + c * kq[j]
        dqt[j] = dq[j] + c * kv[j]


@njit(cache=True, nogil=True, fastmath={"reassoc", "contract", "arcp", "nsz"})
def _ride_rows(lo, hi, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, road_of, Z, DZ, h,
               sub, counts, Q, DQ):
    """Rides ``lo … hi-1`` (see :func:`integrate_rides`)."""
    n = Minv.shape[1]
    nc = max(W.shape[1], 1)
    q = np.zeros(n)
    dq = np.zeros(n)
    qt = np.zeros(n)
    dqt = np.zeros(n)
    k1q = np.zeros(n)
    k1v = np.zeros(n)
    k2q = np.zeros(n)
    k2v = np.zeros(n)
    k3q = np.zeros(n)
    k3v = np.zeros(n)
    a = np.zeros(n)
    f = np.zeros(n)
    z = np.zeros(nc)
    v = np.zeros(nc)
    w = iu.shape[0]
    reg0 = np.zeros(w + win.shape[0], dtype=np.int64)
    reg1 = np.zeros(w + win.shape[0], dtype=np.int64)
    q0 = np.zeros(n)
    dq0 = np.zeros(n)
    za = np.zeros(w)
    dza = np.zeros(w)
    zb = np.zeros(w)
    dzb = np.zeros(w)
    for b in range(lo, hi):
        r = road_of[b]
        for j in range(n):
            q[j] = 0.0
            dq[j] = 0.0
        _accel(b, q, dq, Z[r, 0], DZ[r, 0], Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral,
               z, v, f, a)
        for j in range(n):
            Q[b, 0, j] = 0.0
            DQ[b, 0, j] = 0.0
        steps = (counts[b] - 1) * sub
        _regime(b, q, dq, Z[r, 0], DZ[r, 0], W, win, iu, kt, ct, F0, unilateral, reg0)
        for k in range(steps):
            _copy(q, q0)
            _copy(dq, dq0)
            _rk4(b, q, dq, a, Z[r, 2 * k + 1], DZ[r, 2 * k + 1], Z[r, 2 * k + 1], DZ[r, 2 * k + 1], Z[r, 2 * k + 2],
                 DZ[r, 2 * k + 2], h, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, z, v, f,
                 qt, dqt, k1q, k1v, k2q, k2v, k3q, k3v)
            _regime(b, q, dq, Z[r, 2 * k + 2], DZ[r, 2 * k + 2], W, win, iu, kt, ct, F0, unilateral, reg1)
            switched = False
            for i in range(reg0.shape[0]):
                if reg0[i] != reg1[i]:
                    switched = True
            if switched:  # (again in substeps, the road between the step's ends by Hermite interpolation)
                _copy(q0, q)
                _copy(dq0, dq)
                hs = h / SWITCH_SUBSTEPS
                _road_between(Z[r, 2 * k], DZ[r, 2 * k], Z[r, 2 * k + 2], DZ[r, 2 * k + 2], h, 0.0, za, dza)
                _accel(b, q, dq, za, dza, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, z, v, f,
                       a)
                for m in range(SWITCH_SUBSTEPS):
                    _road_between(Z[r, 2 * k], DZ[r, 2 * k], Z[r, 2 * k + 2], DZ[r, 2 * k + 2], h,
                                  (m + 0.5) / SWITCH_SUBSTEPS, za, dza)
                    _road_between(Z[r, 2 * k], DZ[r, 2 * k], Z[r, 2 * k + 2], DZ[r, 2 * k + 2], h,
                                  (m + 1.0) / SWITCH_SUBSTEPS, zb, dzb)
                    _rk4(b, q, dq, a, za, dza, za, dza, zb, dzb, hs, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt,
                         ct, F0, unilateral, z, v, f, qt, dqt, k1q, k1v, k2q, k2v, k3q, k3v)
                    _accel(b, q, dq, zb, dzb, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, z,
                           v, f, a)
            for i in range(reg0.shape[0]):
                reg0[i] = reg1[i]
            # the acceleration at the new state (stage 1 of the next step, and the recorded tyre forces)
            _accel(b, q, dq, Z[r, 2 * k + 2], DZ[r, 2 * k + 2], Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct,
                   F0, unilateral, z, v, f, a)
            if (k + 1) % sub == 0:
                o = (k + 1) // sub
                for j in range(n):
                    Q[b, o, j] = q[j]
                    DQ[b, o, j] = dq[j]


@njit(cache=True)
def _rk4(b, q, dq, a, z2, d2, z3, d3, z4, d4, h, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0,
         unilateral, z, v, f, qt, dqt, k1q, k1v, k2q, k2v, k3q, k3v):
    """One RK4 step of length ``h`` from ``(q, dq)`` (``a``: the acceleration there) with the road ``(z2, d2)``,
    ``(z3, d3)`` at stages 2 and 3 and ``(z4, d4)`` at stage 4; ``q, dq`` updated in place, ``a`` overwritten."""
    n = q.shape[0]
    _copy(dq, k1q)
    _copy(a, k1v)
    _stage(q, dq, k1q, k1v, 0.5 * h, qt, dqt)
    _accel(b, qt, dqt, z2, d2, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, z, v, f, k2v)
    _copy(dqt, k2q)
    _stage(q, dq, k2q, k2v, 0.5 * h, qt, dqt)
    _accel(b, qt, dqt, z3, d3, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, z, v, f, k3v)
    _copy(dqt, k3q)
    _stage(q, dq, k3q, k3v, h, qt, dqt)
    _accel(b, qt, dqt, z4, d4, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, z, v, f, a)
    for j in range(n):
        q[j] += (h / 6.0) * (k1q[j] + 2.0 * k2q[j] + 2.0 * k3q[j] + dqt[j])
        dq[j] += (h / 6.0) * (k1v[j] + 2.0 * k2v[j] + 2.0 * k3v[j] + a[j])


def integrate_rides(Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, road_of, Z, DZ, h, sub,
                    counts):
    """Integrate a batch of rides; returns ``(Q, DQ)`` at the output times.

    Parameters
    ----------
    Minv, C, K : (B, n, n)
        Inverse mass and the damping and stiffness matrices without the tyres.
    W, coef, acts, pd, pv, win
        The nonlinear terms (batch-first where the model has them per point).
    iu : (w,) int
        The unsprung dof of each wheel.
    kt, ct : (B,)
        Tyre stiffness and damping.
    F0 : (B, w)
        Static wheel loads.
    unilateral : bool
        Clip the tyre forces at zero.
    road_of : (B,) int
        The road (row of ``Z``, ``DZ``) of each ride.
    Z, DZ : (R, 2S+1, w)
        Road heights and rates under the wheels at the half steps ``t = i h / 2``.
    h : float
        Step, s.
    sub : int
        Steps per output sample.
    counts : (B,) int
        Output samples of each ride.

    Returns
    -------
    Q, DQ : (B, max(counts), n)
        States at the output times (NaN beyond a ride's count).
    """
    B, n = Minv.shape[0], Minv.shape[1]
    T = int(counts.max())
    Q = np.full((B, T, n), np.nan)
    DQ = np.full((B, T, n), np.nan)
    run_blocks(_ride_rows, B, Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, np.bool_(unilateral), road_of,
               Z, DZ, float(h), int(sub), counts, Q, DQ)
    return Q, DQ
