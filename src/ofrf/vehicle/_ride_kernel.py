"""The compiled ride integrator: many rides (designs × speeds × roads) in one numba kernel, threads across rides.

Each ride integrates ``M q̈ + C q̇ + K q + f_nl(q, q̇) = Σ_i e_i (F_i − F0_i)`` from rest at static
equilibrium with the classical fourth-order Runge–Kutta scheme at a fixed step, the road heights and rates
under the wheels precomputed at the half steps. The tyre force ``F_i = F0_i + kt (zr_i − zu_i) + ct (żr_i −
żu_i)`` is clipped at zero for unilateral contact; ``C`` and ``K`` here exclude the tyres. No Python runs per
step.

A step across which a tyre loses or regains contact, or a windowed term (a bump stop, a piecewise damper)
enters or leaves its window, has a kink of the force inside it, which a Runge–Kutta step does not resolve.
Such a step is integrated again in pieces that end at the switches (event location): each switch's instant
is the root, by bisection, of its switching function (the tyre force less its floor, or the term's
coordinate less the window's bound) on the cubic Hermite interpolant of its values and rates at the step's
ends; the pieces are RK4 steps of their own lengths, the road inside the step read by Hermite interpolation.

The rides go through the kernel in packs of :data:`LANES` = 8, side by side: every array has the pack's
rides as its last (contiguous) axis, and the arithmetic is written on tuples of 8 floats, one per ride, which
LLVM's superword-level-parallelism pass turns into vector instructions (numba leaves that pass off by
default; :func:`integrate_rides` turns it on while the kernel compiles). Every ride of a pack runs the same
instructions, so a ride's numbers do not depend on its pack or lane (the last pack is filled up with copies of
its first ride, whose results are dropped). A step that switches for some rides of a pack is integrated again
in pieces for the whole pack, and kept for those rides only.

The kernel works on the accelerations directly: ``M⁻¹C``, ``M⁻¹K``, the columns of ``M⁻¹`` at the wheels and
``M⁻¹`` times each nonlinear term's action are formed once per ride (:func:`_tables`), and the nonlinear
terms (the model's monomials ``W, coef, acts, pd, pv, win`` of :mod:`ofrf.model.numeric`) are evaluated from
the coordinates they use only, their factors listed once (coordinate, velocity or displacement, power).
"""

from __future__ import annotations

import numpy as np

from .._threads import run_blocks
from .._jit import compile_vectorized, jit_decorator

# the kernel called from Python, and the helpers only kernels call (compiled without a Python entry)
njit = jit_decorator(__name__)
helper = jit_decorator(__name__, helper=True)

__all__ = ["LANES", "integrate_rides"]

#: bisections locating a switch inside a step (its instant to 2⁻⁴⁰ of the step)
SWITCH_BISECTIONS = 40
#: rides integrated side by side in one thread (the lane tuples below have this many entries)
LANES = 8

_FAST = {"reassoc", "contract", "arcp", "nsz"}
_ZERO = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# lane tuples: one float per ride of the pack


@helper(cache=True, nogil=True)
def _ld1(a):
    return (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7])


@helper(cache=True, nogil=True)
def _ld2(a, i):
    return (a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5], a[i, 6], a[i, 7])


@helper(cache=True, nogil=True)
def _st2(a, i, x):
    a[i, 0], a[i, 1], a[i, 2], a[i, 3] = x[0], x[1], x[2], x[3]
    a[i, 4], a[i, 5], a[i, 6], a[i, 7] = x[4], x[5], x[6], x[7]


@helper(cache=True, nogil=True, fastmath=_FAST)
def _fma(x, y, z):
    """``x y + z``."""
    return (x[0] * y[0] + z[0], x[1] * y[1] + z[1], x[2] * y[2] + z[2], x[3] * y[3] + z[3],
            x[4] * y[4] + z[4], x[5] * y[5] + z[5], x[6] * y[6] + z[6], x[7] * y[7] + z[7])


@helper(cache=True, nogil=True, fastmath=_FAST)
def _fnma(x, y, z):
    """``z − x y``."""
    return (z[0] - x[0] * y[0], z[1] - x[1] * y[1], z[2] - x[2] * y[2], z[3] - x[3] * y[3],
            z[4] - x[4] * y[4], z[5] - x[5] * y[5], z[6] - x[6] * y[6], z[7] - x[7] * y[7])


@helper(cache=True, nogil=True, fastmath=_FAST)
def _mul(x, y):
    return (x[0] * y[0], x[1] * y[1], x[2] * y[2], x[3] * y[3], x[4] * y[4], x[5] * y[5], x[6] * y[6], x[7] * y[7])


@helper(cache=True, nogil=True, fastmath=_FAST)
def _add(x, y):
    return (x[0] + y[0], x[1] + y[1], x[2] + y[2], x[3] + y[3], x[4] + y[4], x[5] + y[5], x[6] + y[6], x[7] + y[7])


@helper(cache=True, nogil=True, fastmath=_FAST)
def _sub(x, y):
    return (x[0] - y[0], x[1] - y[1], x[2] - y[2], x[3] - y[3], x[4] - y[4], x[5] - y[5], x[6] - y[6], x[7] - y[7])


@helper(cache=True, nogil=True, fastmath=_FAST)
def _scale(c, x):
    """``c x``, ``c`` a number."""
    return (c * x[0], c * x[1], c * x[2], c * x[3], c * x[4], c * x[5], c * x[6], c * x[7])


@helper(cache=True, nogil=True)
def _max(x, y):
    return (max(x[0], y[0]), max(x[1], y[1]), max(x[2], y[2]), max(x[3], y[3]), max(x[4], y[4]), max(x[5], y[5]),
            max(x[6], y[6]), max(x[7], y[7]))


@helper(cache=True, nogil=True)
def _inside(x, y, lo, hi):
    """``x`` where ``lo ≤ y < hi``, else 0."""
    return (x[0] if lo <= y[0] < hi else 0.0, x[1] if lo <= y[1] < hi else 0.0, x[2] if lo <= y[2] < hi else 0.0,
            x[3] if lo <= y[3] < hi else 0.0, x[4] if lo <= y[4] < hi else 0.0, x[5] if lo <= y[5] < hi else 0.0,
            x[6] if lo <= y[6] < hi else 0.0, x[7] if lo <= y[7] < hi else 0.0)


# The kernel's tables, in two arrays per pack (see _tables): the floats ``F`` (rows, L) — M⁻¹C (n·n rows,
# j·n + m), M⁻¹K (n·n), the wheels' columns of M⁻¹ (w·n, i·n + j), the terms' coordinate weights (nu·n, c·n + j)
# and M⁻¹ times their actions (nt·n, t·n + j), the terms' coefficients (nt), the tyre force floors (w), kt, ct —
# and the integers ``I`` shared by the packs — n, w, nu, nt, nf, then the wheels' dofs (w), the terms' factor
# offsets (nt + 1), the factors' coordinates, kinds (1: velocity) and powers (nf each), the windows'
# coordinates (nt, −1: none) and kinds (nt), the count of windowed terms and their indices; the windows'
# bounds ``Bd`` (2, nt).


@helper(cache=True, nogil=True)
def _offsets(I):
    """The float table's row offsets: ``M⁻¹C, M⁻¹K, G, W, Am, coef, lo, kt, ct``."""
    n, w, nu, nt = I[0], I[1], I[2], I[3]
    oG = 2 * n * n
    oW = oG + w * n
    oAm = oW + nu * n
    oc = oAm + nt * n
    olo = oc + nt
    return 0, n * n, oG, oW, oAm, oc, olo, olo + w, olo + w + 1


@helper(cache=True, nogil=True, fastmath=_FAST)
def _accel(X, oq, odq, road, rz, F, I, Bd, S, out, oo):
    """The pack's accelerations ``q̈ = −M⁻¹C q̇ − M⁻¹K q + Σ_i M⁻¹e_i (F_i − F0_i) − Σ_t M⁻¹a_t m_t(q, q̇)``
    into rows ``oo …`` of ``out``, the displacements in rows ``oq …`` and the velocities in rows ``odq …`` of
    ``X``, the road's heights in rows ``rz …`` of ``road`` and its rates in the ``w`` rows after them (tables
    ``F, I, Bd``: see above). ``S``: scratch (2 nu + nt + w rows: the terms' coordinates and rates, their
    values, the tyres' dynamic forces)."""
    n, w, nu, nt, nf = I[0], I[1], I[2], I[3], I[4]
    oA, oK, oG, oW, oAm, oc, olo, okt, oct_ = _offsets(I)
    ktv, ctv = _ld2(F, okt), _ld2(F, oct_)
    sv_, sval, sdf = nu, 2 * nu, 2 * nu + nt
    for i in range(w):  # the tyres' dynamic forces, floored at −F0 where the contact is unilateral
        u = I[5 + i]
        d = _fma(ktv, _sub(_ld2(road, rz + i), _ld2(X, oq + u)),
                 _mul(ctv, _sub(_ld2(road, rz + w + i), _ld2(X, odq + u))))
        _st2(S, sdf + i, _max(d, _ld2(F, olo + i)))
    if nt > 0:
        of = 5 + w  # (the factor offsets; then the factors' coordinates, kinds, powers; the windows)
        for c in range(nu):  # the coordinates the terms use
            sz = _ZERO
            sv = _ZERO
            for j in range(n):
                wj = _ld2(F, oW + c * n + j)
                sz = _fma(wj, _ld2(X, oq + j), sz)
                sv = _fma(wj, _ld2(X, odq + j), sv)
            _st2(S, c, sz)
            _st2(S, sv_ + c, sv)
        for t in range(nt):  # the terms' values
            x = _ld2(F, oc + t)
            for f in range(I[of + t], I[of + t + 1]):
                y = _ld2(S, I[of + nt + 1 + f] + (sv_ if I[of + nt + 1 + nf + f] else 0))
                for _ in range(I[of + nt + 1 + 2 * nf + f]):
                    x = _mul(x, y)
            c = I[of + nt + 1 + 3 * nf + t]
            if c >= 0:
                x = _inside(x, _ld2(S, c + (sv_ if I[of + 2 * nt + 1 + 3 * nf + t] else 0)), Bd[0, t], Bd[1, t])
            _st2(S, sval + t, x)
    for j in range(n):
        s = _ZERO
        for m in range(n):
            s = _fnma(_ld2(F, oA + j * n + m), _ld2(X, odq + m), s)
            s = _fnma(_ld2(F, oK + j * n + m), _ld2(X, oq + m), s)
        for i in range(w):
            s = _fma(_ld2(F, oG + i * n + j), _ld2(S, sdf + i), s)
        for t in range(nt):
            s = _fnma(_ld2(F, oAm + t * n + j), _ld2(S, sval + t), s)
        _st2(out, oo + j, s)


@helper(cache=True, nogil=True, fastmath=_FAST)
def _guards(X, oq, odq, road, rz, F, I, Bd, g):
    """The switching functions of the pack at one state into ``g`` (rows: the wheels' tyre forces less their
    floors, ≥ 0 in contact; then per windowed term its coordinate less the window's lower and upper bounds,
    inside the window where the first is ≥ 0 and the second < 0); the state and the road as in :func:`_accel`."""
    n, w, nt, nf = I[0], I[1], I[3], I[4]
    offs = _offsets(I)
    oW, olo, okt, oct_ = offs[3], offs[6], offs[7], offs[8]
    ktv, ctv = _ld2(F, okt), _ld2(F, oct_)
    for i in range(w):
        u = I[5 + i]
        d = _fma(ktv, _sub(_ld2(road, rz + i), _ld2(X, oq + u)),
                 _mul(ctv, _sub(_ld2(road, rz + w + i), _ld2(X, odq + u))))
        _st2(g, i, _sub(d, _ld2(F, olo + i)))
    ow = 5 + w + nt + 1 + 3 * nf
    for k in range(I[ow + 2 * nt]):  # (the windowed terms only)
        t = I[ow + 2 * nt + 1 + k]
        c = I[ow + t]
        x = _ZERO
        vel = I[ow + nt + t]
        for j in range(n):
            x = _fma(_ld2(F, oW + c * n + j), _ld2(X, (odq if vel else oq) + j), x)
        b0, b1 = Bd[0, t], Bd[1, t]
        _st2(g, w + 2 * k, _sub(x, (b0, b0, b0, b0, b0, b0, b0, b0)))
        _st2(g, w + 2 * k + 1, _sub(x, (b1, b1, b1, b1, b1, b1, b1, b1)))


@helper(cache=True, nogil=True)
def _road_between(road, w, h, theta, r):
    """The pack's road heights and rates at ``t_k + θ_l h`` by cubic Hermite interpolation between the step's
    ends (rows ``0 … 2w`` and ``4w … 6w`` of ``road``) into rows ``r … r + 2w`` (``theta``: (L,))."""
    for l in range(LANES):
        t = theta[l]
        h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
        g00, g10, g01, g11 = 6 * t**2 - 6 * t, 3 * t**2 - 4 * t + 1, -6 * t**2 + 6 * t, 3 * t**2 - 2 * t
        for i in range(w):
            z0, d0, z1, d1 = road[i, l], road[w + i, l], road[4 * w + i, l], road[5 * w + i, l]
            road[r + i, l] = h00 * z0 + h10 * h * d0 + h01 * z1 + h11 * h * d1
            road[r + w + i, l] = (g00 * z0 + g01 * z1) / h + g10 * d0 + g11 * d1


@helper(cache=True, nogil=True)
def _cubic(y0, s0, y1, s1, t):
    """The cubic with values ``y0, y1`` and slopes ``s0, s1`` (per unit ``t``) at ``t = 0, 1``, at ``t``."""
    return ((2 * t - 3) * t * t + 1) * y0 + ((t - 2) * t + 1) * t * s0 + (3 - 2 * t) * t * t * y1 + (t - 1) * t * t * s1


@helper(cache=True, nogil=True)
def _root(y0, s0, y1, s1):
    """The root in ``(0, 1)`` of the cubic of :func:`_cubic` whose ends differ in sign, by bisection."""
    a, b = 0.0, 1.0
    neg = y0 < 0.0
    for _ in range(SWITCH_BISECTIONS):
        m = 0.5 * (a + b)
        if (_cubic(y0, s0, y1, s1, m) < 0.0) == neg:
            a = m
        else:
            b = m
    return 0.5 * (a + b)


@helper(cache=True, nogil=True, fastmath=_FAST)
def _rk4(Y, road, rm, re, h, F, I, Bd, S, Wk):
    """One RK4 step of the pack, of length ``h[l]`` for ride ``l``, from the state ``Y = [q; q̇; q̈]`` (3 n, L),
    the road at the midpoint in rows ``rm …`` of ``road`` and at the end in rows ``re …`` (as in
    :func:`_accel`); ``q, q̇`` updated in place. ``Wk``: (7 n, L) scratch."""
    n = I[0]
    oqt, odqt, ok2q, ok2v, ok3q, ok3v, ok4v = np.int64(0), n, 2 * n, 3 * n, 4 * n, 5 * n, 6 * n
    hv = _ld1(h)
    hh = _scale(0.5, hv)
    for j in range(n):
        _st2(Wk, oqt + j, _fma(hh, _ld2(Y, n + j), _ld2(Y, j)))
        _st2(Wk, odqt + j, _fma(hh, _ld2(Y, 2 * n + j), _ld2(Y, n + j)))
    _accel(Wk, oqt, odqt, road, rm, F, I, Bd, S, Wk, ok2v)
    _next_stage(Y, Wk, n, hh, ok2q, ok2v)
    _accel(Wk, oqt, odqt, road, rm, F, I, Bd, S, Wk, ok3v)
    _next_stage(Y, Wk, n, hv, ok3q, ok3v)
    _accel(Wk, oqt, odqt, road, re, F, I, Bd, S, Wk, ok4v)
    h6 = _scale(1.0 / 6.0, hv)
    for j in range(n):
        sq = _add(_add(_ld2(Y, n + j), _ld2(Wk, odqt + j)), _scale(2.0, _add(_ld2(Wk, ok2q + j), _ld2(Wk, ok3q + j))))
        sv = _add(_add(_ld2(Y, 2 * n + j), _ld2(Wk, ok4v + j)),
                  _scale(2.0, _add(_ld2(Wk, ok2v + j), _ld2(Wk, ok3v + j))))
        _st2(Y, j, _fma(h6, sq, _ld2(Y, j)))
        _st2(Y, n + j, _fma(h6, sv, _ld2(Y, n + j)))


@helper(cache=True, nogil=True, fastmath=_FAST)
def _next_stage(Y, Wk, n, c, okq, okv):
    """Keep the stage's velocity (rows ``n …`` of ``Wk``) as its ``k_q`` (rows ``okq …``) and set the next
    stage's state ``(q, q̇) + c (k_q, k_v)`` in rows ``0 … 2n`` (``k_v``: rows ``okv …``; ``c``: per ride)."""
    for j in range(n):
        x = _ld2(Wk, n + j)
        _st2(Wk, okq + j, x)
        _st2(Wk, j, _fma(c, x, _ld2(Y, j)))
        _st2(Wk, n + j, _fma(c, _ld2(Wk, okv + j), _ld2(Y, n + j)))


@helper(cache=True, nogil=True)
def _load_road(Z, DZ, rows, k, road, r):
    """The pack's road heights and rates at half step ``k`` (``rows``: each ride's road) into rows ``r …`` of
    ``road``."""
    w = Z.shape[2]
    for i in range(w):
        for l in range(LANES):
            road[r + i, l] = Z[rows[l], k, i]
            road[r + w + i, l] = DZ[rows[l], k, i]


@helper(cache=True, nogil=True)
def _slope_rate(road, w, i, l, h, t):
    """The rate of change of the road's Hermite-interpolated rate at ``θ = t`` (the road's second derivative)
    for wheel ``i`` of ride ``l``."""
    z0, d0, z1, d1 = road[i, l], road[w + i, l], road[4 * w + i, l], road[5 * w + i, l]
    return ((12 * t - 6) * (z0 - z1) / h + (6 * t - 4) * d0 + (6 * t - 2) * d1) / h


@helper(cache=True, nogil=True)
def _switches(st, g0, g1, road, h, F, I, moved, roots):
    """The instants (fractions of the step, ascending, 1 after the last) of the switches inside the step of the
    rides that ``moved``, into ``roots``; returns the largest count. ``st``: the step's start and end states
    ``[q; q̇; q̈]`` (6 n, L); ``g0, g1``: the switching functions there (:func:`_guards`)."""
    n, w, nt, nf = I[0], I[1], I[3], I[4]
    offs = _offsets(I)
    oW, okt, oct_ = offs[3], offs[7], offs[8]
    ow = 5 + w + nt + 1 + 3 * nf
    most = 0
    for l in range(LANES):
        k = 0
        if moved[l]:
            for e in range(g0.shape[0]):
                if (g0[e, l] >= 0.0) == (g1[e, l] >= 0.0):
                    continue
                if e < w:  # a tyre: the rate of its force (the road's and the wheel's interpolants)
                    u = I[5 + e]
                    kt, ct = F[okt, l], F[oct_, l]
                    s0 = h * (kt * (road[w + e, l] - st[n + u, l])
                              + ct * (_slope_rate(road, w, e, l, h, 0.0) - st[2 * n + u, l]))
                    s1 = h * (kt * (road[5 * w + e, l] - st[4 * n + u, l])
                              + ct * (_slope_rate(road, w, e, l, h, 1.0) - st[5 * n + u, l]))
                else:  # a window's bound: the rate of the term's coordinate
                    t = I[ow + 2 * nt + 1 + (e - w) // 2]
                    c, o = I[ow + t], n if I[ow + nt + t] else 0
                    s0 = s1 = 0.0
                    for j in range(n):
                        s0 += h * F[oW + c * n + j, l] * st[n + o + j, l]
                        s1 += h * F[oW + c * n + j, l] * st[4 * n + o + j, l]
                roots[k, l] = _root(g0[e, l], s0, g1[e, l], s1)
                k += 1
        for m in range(1, k):  # (ascending)
            r = roots[m, l]
            i = m - 1
            while i >= 0 and roots[i, l] > r:
                roots[i + 1, l] = roots[i, l]
                i -= 1
            roots[i + 1, l] = r
        for m in range(k, roots.shape[0]):
            roots[m, l] = 1.0
        most = max(most, k)
    return most


@helper(cache=True, nogil=True)
def _pieces(Y, road, h, F, I, Bd, S, Wk, roots, most, hv, theta):
    """The step from ``Y = [q; q̇; q̈]`` again, in RK4 steps that end at the switches ``roots[:most]`` and at
    the step's end (the road inside the step by Hermite interpolation into rows ``6w … 10w`` of ``road``);
    ``hv, theta``: (L,) scratch."""
    n, w = I[0], I[1]
    for m in range(most + 1):
        for l in range(LANES):
            t0 = roots[m - 1, l] if m > 0 else 0.0
            t1 = roots[m, l] if m < most else 1.0
            hv[l] = (t1 - t0) * h
            theta[l] = 0.5 * (t0 + t1)
        _road_between(road, w, h, theta, 6 * w)
        for l in range(LANES):
            theta[l] = roots[m, l] if m < most else 1.0
        _road_between(road, w, h, theta, 8 * w)
        _rk4(Y, road, 6 * w, 8 * w, hv, F, I, Bd, S, Wk)
        _accel(Y, np.int64(0), n, road, 8 * w, F, I, Bd, S, Y, 2 * n)


@njit(cache=True, nogil=True)
def _ride_packs(lo, hi, F, I, Bd, rides, road_of, Z, DZ, h, sub, counts, Q, DQ, DDQ):
    """Packs ``lo … hi-1`` (see :func:`integrate_rides`): ``F`` (packs, rows, L), ``I``, ``Bd`` the tables,
    ``rides`` (packs, L) the ride of each lane (−1: a filler lane)."""
    n, w, nu, nt = I[0], I[1], I[2], I[3]
    R = w + 2 * I[5 + w + nt + 1 + 3 * I[4] + 2 * nt]  # (two rows per windowed term)
    Y = np.zeros((3 * n, LANES))  # [q; q̇; q̈]
    st = np.zeros((6 * n, LANES))  # the step's start and its plain end
    Wk = np.zeros((7 * n, LANES))
    S = np.zeros((2 * nu + nt + w, LANES))
    g0 = np.zeros((R, LANES))
    g1 = np.zeros((R, LANES))
    road = np.zeros((10 * w, LANES))  # the road at the step's start, middle and end, and inside it
    rows = np.zeros(LANES, dtype=np.int64)
    moved = np.zeros(LANES, dtype=np.bool_)
    roots = np.ones((R, LANES))
    hfull = np.full(LANES, h)
    hv = np.zeros(LANES)
    theta = np.zeros(LANES)
    zero = np.int64(0)  # (not a literal 0: that would compile the callees a second time)
    for p in range(lo, hi):
        Fp = F[p]
        steps = 0
        for l in range(LANES):
            b = rides[p, l]
            rows[l] = road_of[b if b >= 0 else rides[p, 0]]
            if b >= 0:
                steps = max(steps, (counts[b] - 1) * sub)
        _fill(Y, 0.0)
        _load_road(Z, DZ, rows, zero, road, zero)
        _accel(Y, zero, n, road, zero, Fp, I, Bd, S, Y, 2 * n)
        _guards(Y, zero, n, road, zero, Fp, I, Bd, g0)
        _record(Y, rides[p], zero, counts, Q, DQ, DDQ)
        for k in range(steps):
            _load_road(Z, DZ, rows, 2 * k + 1, road, 2 * w)
            _load_road(Z, DZ, rows, 2 * k + 2, road, 4 * w)
            _copy_rows(Y, zero, st, zero, 3 * n)
            _rk4(Y, road, 2 * w, 4 * w, hfull, Fp, I, Bd, S, Wk)
            _guards(Y, zero, n, road, 4 * w, Fp, I, Bd, g1)
            switched = False
            for l in range(LANES):
                moved[l] = False
                for e in range(R):
                    if (g0[e, l] >= 0.0) != (g1[e, l] >= 0.0):
                        moved[l] = True
                switched = switched or moved[l]
            if switched:  # (again in pieces that end at the switches, kept for the rides that switched)
                _accel(Y, zero, n, road, 4 * w, Fp, I, Bd, S, Y, 2 * n)
                _copy_rows(Y, zero, st, 3 * n, 3 * n)
                most = _switches(st, g0, g1, road, h, Fp, I, moved, roots)
                _copy_rows(st, zero, Y, zero, 3 * n)
                _pieces(Y, road, h, Fp, I, Bd, S, Wk, roots, most, hv, theta)
                for l in range(LANES):
                    if not moved[l]:
                        for j in range(2 * n):
                            Y[j, l] = st[3 * n + j, l]
                _guards(Y, zero, n, road, 4 * w, Fp, I, Bd, g1)
            _copy_rows(g1, zero, g0, zero, R)
            # the acceleration at the new state (stage 1 of the next step)
            _accel(Y, zero, n, road, 4 * w, Fp, I, Bd, S, Y, 2 * n)
            _copy_rows(road, 4 * w, road, zero, 2 * w)
            if (k + 1) % sub == 0:
                _record(Y, rides[p], (k + 1) // sub, counts, Q, DQ, DDQ)
        for l in range(LANES):  # (NaN beyond a ride's end)
            b = rides[p, l]
            if b >= 0:
                for o in range(counts[b], Q.shape[1]):
                    for j in range(n):
                        Q[b, o, j] = np.nan
                        DQ[b, o, j] = np.nan
                        DDQ[b, o, j] = np.nan


@helper(cache=True, nogil=True)
def _copy_rows(src, s0, dst, d0, rows):
    """Rows ``s0 …`` of ``src`` into rows ``d0 …`` of ``dst`` (element loops: a slice assignment compiles
    numba's shape-error machinery, seconds of compile time)."""
    for i in range(rows):
        for l in range(LANES):
            dst[d0 + i, l] = src[s0 + i, l]


@helper(cache=True, nogil=True)
def _fill(a, v):
    for i in range(a.shape[0]):
        for l in range(LANES):
            a[i, l] = v


@helper(cache=True, nogil=True)
def _record(Y, lanes, o, counts, Q, DQ, DDQ):
    """The pack's state ``Y = [q; q̇; q̈]`` as output sample ``o`` of its rides (``lanes``: the ride of each)."""
    n = Q.shape[2]
    for l in range(LANES):
        b = lanes[l]
        if b >= 0 and o < counts[b]:
            for j in range(n):
                Q[b, o, j] = Y[j, l]
                DQ[b, o, j] = Y[n + j, l]
                DDQ[b, o, j] = Y[2 * n + j, l]


def _tables(Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, rides):
    """The kernel's tables ``F`` (packs, rows, L), ``I`` and ``Bd`` (see above)."""
    B, n, nt = Minv.shape[0], Minv.shape[1], pd.shape[0]
    used = sorted({int(c) for t in range(nt) for c in np.flatnonzero((pd[t] > 0) | (pv[t] > 0))}
                  | {int(c) for c in win[:, 0] if c >= 0})
    slot = {c: i for i, c in enumerate(used)}
    fc, fv, fp, foff = [], [], [], [0]
    for t in range(nt):
        for c in range(pd.shape[1]):
            for power, vel in ((pd[t, c], 0), (pv[t, c], 1)):
                if power > 0:
                    fc.append(slot[c])
                    fv.append(vel)
                    fp.append(int(power))
        foff.append(len(fc))
    iu = [int(i) for i in iu]
    wc = [slot[int(c)] if c >= 0 else -1 for c in win[:, 0]]
    wv = [int(x > 0.5) for x in win[:, 1]]
    windowed = [t for t in range(nt) if wc[t] >= 0]
    I = np.array([n, len(iu), len(used), nt, len(fc)] + iu + foff + fc + fv + fp + wc + wv + [len(windowed)]
                 + windowed, dtype=np.int64)
    Wu = W[:, used, :] if used else np.zeros((B, 0, n))
    lo = np.where(unilateral, -np.asarray(F0, dtype=float), -np.inf)
    per_ride = np.concatenate([  # (B, rows)
        (Minv @ C).reshape(B, -1), (Minv @ K).reshape(B, -1),
        np.transpose(Minv[:, :, iu], (0, 2, 1)).reshape(B, -1), Wu.reshape(B, -1),
        np.einsum("bjm,btm->btj", Minv, acts).reshape(B, -1), np.asarray(coef, dtype=float).reshape(B, nt),
        lo.reshape(B, -1), np.asarray(kt, dtype=float).reshape(B, 1), np.asarray(ct, dtype=float).reshape(B, 1)],
        axis=1)
    idx = np.where(rides >= 0, rides, rides[:, :1])  # (the filler lanes: copies of the pack's first ride)
    F = np.ascontiguousarray(np.moveaxis(per_ride[idx], 1, -1))  # (packs, rows, L)
    Bd = np.ascontiguousarray(win[:, 2:4].T, dtype=float).reshape(2, nt)
    return F, I, Bd


def integrate_rides(Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, unilateral, road_of, Z, DZ, h, sub,
                    counts):
    """Integrate a batch of rides; returns ``(Q, DQ, DDQ)`` at the output times.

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
    Q, DQ, DDQ : (B, max(counts), n)
        States and accelerations at the output times (NaN beyond a ride's count).
    """
    B, n = Minv.shape[0], Minv.shape[1]
    counts = np.asarray(counts, dtype=np.int64)
    Q = np.empty((B, int(counts.max()), n))
    DQ = np.empty_like(Q)
    DDQ = np.empty_like(Q)
    packs = -(-B // LANES)
    rides = np.full(packs * LANES, -1, dtype=np.int64)
    rides[:B] = np.arange(B)
    rides = rides.reshape(packs, LANES)
    F, I, Bd = _tables(Minv, C, K, W, coef, acts, pd, pv, win, iu, kt, ct, F0, bool(unilateral), rides)
    args = (F, I, Bd, rides, np.asarray(road_of, dtype=np.int64), Z, DZ, float(h), int(sub), counts, Q, DQ, DDQ)
    compile_vectorized(_ride_packs, *args)
    run_blocks(_ride_packs, packs, *args)
    return Q, DQ, DDQ
