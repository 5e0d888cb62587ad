"""Steady state by time integration: batched fixed-step RK4 (compiled) and an adaptive scipy reference.

The integration starts from rest (or from the linear steady state, or from a
given orbit), runs whole periods with an integer number of steps per period,
and watches the Poincaré points ``x(pT)``: when the estimated distance to the
periodic orbit (geometric extrapolation of successive differences) falls
below ``tol``, one more period is recorded and the harmonics are obtained by
projection onto that exact period (no window, no leakage). Slowly settling
transients are accelerated by reduced-rank extrapolation of the Poincaré
points where they are seen to contract (:func:`_rre_step`). A response that
exceeds ``escape`` times the linear response amplitude is reported
``diverging``; one that does not settle within ``max_periods`` (or, from its
measured contraction, would not) is ``not-periodic``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..errors import SolverOptionError
from ..excitation.signals import InputSpectrum
from ..model.numeric import NumericSystem
from ..status import Status
from . import _kernels as kern
from .harmonic_balance import linear_response
from .harmonics import project, synthesize

__all__ = ["TimeDomain"]


def _batch_last(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.moveaxis(a, 0, -1))


def _orbit_distance(q, dq, prev_q, prev_dq, maxq, maxv, d_prev, rho_measured=None):
    """Distance between successive Poincaré points and the extrapolated distance to the orbit.

    All arguments are arrays over points (``q, dq, prev_*`` of shape ``(n, P)``).
    The difference is relative to the orbit's size over the last period; the
    remaining distance assumes geometric convergence with the observed ratio
    ``ρ = d_p / d_{p-1}``: ``d ρ/(1-ρ)``, floored at ``0.05 d``, infinite
    when ``ρ ≥ 0.95`` (too slow to estimate from two differences).
    ``rho_measured`` (NaN where unknown) is a contraction rate measured over
    several periods before an extrapolation step (the largest root of the
    extrapolation polynomial): where it is known, ``ρ`` is the larger of the
    two, and rates up to 0.999 are trusted.

    Returns
    -------
    d, estimate, rho : numpy.ndarray
        Shape ``(P,)`` each; ``rho`` is the contraction rate used.
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        dqn = np.where(maxq > 0, np.abs(q - prev_q).max(0) / maxq, 0.0)
        dvn = np.where(maxv > 0, np.abs(dq - prev_dq).max(0) / maxv, 0.0)
        d = np.maximum(dqn, dvn)
        rho = np.where(d_prev > 0, d / d_prev, 0.0)
        limit = np.full(rho.shape, 0.95)
        if rho_measured is not None:
            known = np.isfinite(rho_measured)
            rho = np.where(known, np.maximum(rho, np.where(known, rho_measured, 0.0)), rho)
            limit = np.where(known, 0.999, limit)
        e = np.where(rho < limit, d * rho / (1.0 - rho), np.inf)
        e = np.where(d == 0.0, 0.0, np.where(np.isfinite(e), np.maximum(e, 0.05 * d), np.inf))
    return d, e, rho


def _rre_step(hist: np.ndarray, scale: np.ndarray, max_rate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reduced-rank extrapolation of converging Poincaré sequences to their fixed points.

    For a linear map ``x_{i+1} = A x_i + b`` and ``k+2`` iterates, the
    combination ``Σ γ_i x_i`` (``i = 0…k``) with ``Σ γ_i = 1`` that
    minimises ``‖Σ γ_i (x_{i+1} - x_i)‖`` is the fixed point once ``k`` is at
    least the degree of the minimal polynomial; for the nonlinear Poincaré map
    near an attracting orbit it is a quasi-Newton step. The roots of
    ``Σ γ_i z^i`` estimate the dominant Floquet multipliers: a step is taken
    only where all lie inside ``|z| < max_rate`` (an attracting orbit), so
    that a sequence moving away from an unstable orbit is never pulled onto
    it, and only where the combination cancels the differences to 1e-3 of
    their size (a sequence that is linear to that accuracy: near rounding
    level, or far from the orbit, it is not, and neither the step nor the
    rate is trusted).

    Parameters
    ----------
    hist
        Iterates, shape ``(k+2, s, P)`` (oldest first) for ``P`` points of state size ``s``.
    scale
        Per-component scale of each point's state, shape ``(s, P)`` (positive).
    max_rate
        Largest accepted multiplier estimate.

    Returns
    -------
    x_star : numpy.ndarray
        Extrapolated states, shape ``(s, P)``.
    rate : numpy.ndarray
        Largest root modulus per point, shape ``(P,)`` (infinite where the fit is not trusted).
    ok : numpy.ndarray
        Boolean per point: the step is valid.
    """
    P = hist.shape[2]
    x_star = np.zeros(hist.shape[1:])
    rate = np.full(P, np.inf)
    ok = np.zeros(P, dtype=bool)
    todo = np.arange(P)
    # the lowest polynomial degree that cancels the differences: after the fast modes have died out the
    # sequence lives in fewer dimensions than the state, and a higher degree would add spurious roots
    for m in range(1, hist.shape[0] - 1):
        if todo.size == 0:
            break
        Hm = hist[-(m + 2):, :, todo]
        U = np.diff(Hm, axis=0) / scale[None, :, todo]  # (m+1, s, p)
        # Σ γ_i u_i with γ_m = 1 - Σ_{i<m} γ_i is u_m + D c, D = [u_i - u_m]: least squares on D itself
        # (not on its Gram matrix, whose condition number is squared)
        D = np.transpose(U[:-1] - U[-1:], (2, 1, 0))  # (p, s, m)
        um = U[-1].T[:, :, None]  # (p, s, 1)
        with np.errstate(all="ignore"):
            try:
                c = -(np.linalg.pinv(D, rcond=1e-13) @ um)[..., 0]  # (p, m)
            except np.linalg.LinAlgError:
                continue
            gamma = np.concatenate([c, 1.0 - c.sum(axis=1, keepdims=True)], axis=1)  # (p, m+1)
            resid = np.sqrt(((um[..., 0] + (D @ c[..., None])[..., 0]) ** 2).sum(axis=1))
            fit = resid / np.sqrt((U**2).sum(axis=1)).max(axis=0)
            clean = np.all(np.isfinite(gamma), axis=1) & (np.abs(gamma[:, -1]) > 1e-12) & (fit <= 1e-3)
            if not clean.any():
                continue
            g = gamma[clean]
            comp = np.zeros((g.shape[0], m, m))
            comp[:, 0, :] = -g[:, -2::-1] / g[:, -1:]
            comp[:, np.arange(1, m), np.arange(m - 1)] = 1.0
            got = todo[clean]
            rate[got] = np.abs(np.linalg.eigvals(comp)).max(axis=1)
            x_star[:, got] = np.einsum("pi,isp->sp", g, Hm[:-1, :, clean])
        ok[got] = (rate[got] < max_rate) & np.all(np.isfinite(x_star[:, got]), axis=0)
        todo = todo[~clean]
    return x_star, rate, ok


@dataclass(frozen=True)
class TimeDomain:
    """Time-integration strategy for :func:`~ofrf.solve.steady_state`.

    Parameters
    ----------
    steps_per_period
        Fixed RK4 steps per excitation period ``S`` (also the samples of the
        recorded period). RK4's relative error scales as ``(2π/S)^4``.
    tol
        Steady-state tolerance: estimated relative distance of the state to
        the periodic orbit.
    min_periods, max_periods
        Bounds on the number of integrated periods.
    start
        ``"rest"`` (default), or ``"linear"`` (start on the linear steady
        state). :func:`~ofrf.solve.steady_state` also accepts an earlier
        result as its ``initial`` argument, which takes precedence.
    escape
        Divergence threshold, in multiples of the linear response amplitude.
    harmonics
        Harmonics reported (must be below ``steps_per_period / 2``).
    integrator
        ``"rk4"`` (compiled, batched) or ``"scipy"`` (``solve_ivp`` DOP853 per
        point, adaptive; the reference).
    rtol
        Relative tolerance of the scipy integrator.
    chunk
        Points integrated together by one thread (inner loops vectorise across them).
    extrapolate
        Accelerate slowly settling transients (RK4 only): every ``2n+2``
        periods, points that plain iteration would need more than another
        ``2n+2`` periods to settle are extrapolated to the fixed point of
        their Poincaré points (reduced-rank extrapolation), where the sequence
        is seen to contract (see :func:`_rre_step`). The final period is still integrated and its
        distance to the orbit checked, so the result is the integrator's own
        periodic orbit; a sequence that does not contract is never
        extrapolated, so an unstable orbit is not reached from rest.
    """

    steps_per_period: int = 128
    tol: float = 1e-9
    min_periods: int = 3
    max_periods: int = 1000
    start: Literal["rest", "linear"] = "rest"
    escape: float = 1e4
    harmonics: int = 16
    integrator: Literal["rk4", "scipy"] = "rk4"
    rtol: float = 1e-11
    chunk: int = 128
    extrapolate: bool = True

    name = "time"

    def __post_init__(self) -> None:
        for f in ("steps_per_period", "min_periods", "max_periods", "harmonics", "chunk"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise SolverOptionError(f"{f} must be a positive integer, got {v!r}")
        if self.steps_per_period < 8:
            raise SolverOptionError(f"steps_per_period must be ≥ 8, got {self.steps_per_period}")
        if 2 * self.harmonics >= self.steps_per_period:
            raise SolverOptionError(
                f"harmonics={self.harmonics} needs steps_per_period > {2 * self.harmonics}, got {self.steps_per_period}"
            )
        if self.start not in ("rest", "linear"):
            raise SolverOptionError(f"start must be 'rest' or 'linear', got {self.start!r}")
        if not isinstance(self.extrapolate, bool):
            raise SolverOptionError(f"extrapolate must be true or false, got {self.extrapolate!r}")
        if self.integrator not in ("rk4", "scipy"):
            raise SolverOptionError(f"integrator must be 'rk4' or 'scipy', got {self.integrator!r}")
        for f in ("tol", "rtol"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and 0 < v < 1):
                raise SolverOptionError(f"{f} must be in (0, 1), got {v!r}")
        if not (isinstance(self.escape, (int, float)) and self.escape > 1):
            raise SolverOptionError(f"escape must be > 1, got {self.escape!r}")

    # ------------------------------------------------------------------
    def solve(self, numeric: NumericSystem, spectrum: InputSpectrum,
              initial: np.ndarray | None = None, chain: np.ndarray | None = None) -> dict[str, Any]:
        """Integrate every point; ``chain`` is accepted for interface compatibility and ignored
        (each point integrates from its own start, so that the check stays independent).

        Parameters
        ----------
        numeric
            Evaluated model arrays for a batch of ``B`` points.
        spectrum
            The inputs' harmonic content for the same batch.
        initial
            Complex dof harmonics, shape ``(B, n, H'+1)``, whose value at ``t = 0`` is the initial state;
            ``None`` starts as set by ``start`` (rest or the linear response).
        chain
            Ignored.

        Returns
        -------
        dict
            ``Q`` (complex dof harmonics, shape ``(B, n, H+1)``), ``samples`` (``theta``, ``q``, ``dq`` over the
            last period), ``status``, ``message``, ``harmonics_used``, ``residual``, ``iterations``,
            ``floquet_multipliers`` (``None``) and ``details``.
        """
        t0 = time.perf_counter()
        B, n = numeric.size, numeric.n
        S = int(self.steps_per_period)
        Q_lin = linear_response(numeric, spectrum, spectrum.max_harmonic)
        bound = np.abs(Q_lin[:, :, 0]) + 2.0 * np.abs(Q_lin[:, :, 1:]).sum(axis=2)  # (B, n)
        qscale = bound.max(axis=1)
        qscale = np.where(qscale > 0, qscale, 1.0)
        zero = np.zeros(1)
        if initial is not None:
            Qi = np.asarray(initial, dtype=complex)
            y0 = np.concatenate([synthesize(Qi, zero, spectrum.omega, 0)[:, 0],
                                 synthesize(Qi, zero, spectrum.omega, 1)[:, 0]], axis=1)
        elif self.start == "linear":
            y0 = np.concatenate([synthesize(Q_lin, zero, spectrum.omega, 0)[:, 0],
                                 synthesize(Q_lin, zero, spectrum.omega, 1)[:, 0]], axis=1)
        else:
            y0 = np.zeros((B, 2 * n))

        if self.integrator == "rk4":
            code, periods, err, samples, slow = self._rk4(numeric, spectrum, y0, qscale)
        else:
            code, periods, err, samples = self._scipy(numeric, spectrum, y0, qscale)
            slow = (np.full(B, np.nan), np.full(B, np.nan))
        t1 = time.perf_counter()

        theta = 2.0 * np.pi * np.arange(S) / S
        q = samples[:, :, :n]
        dq = samples[:, :, n:]
        Hout = int(self.harmonics)
        Q = project(q, Hout, axis=1)  # (B, n, Hout+1)
        status = np.empty(B, dtype=object)
        status.fill(Status.CONVERGED)
        what = "RK4" if self.integrator == "rk4" else "DOP853"
        messages = np.empty(B, dtype=object)
        # converged points share one message; their period count and distance are in iterations/residual
        messages[code == kern.TD_CONVERGED] = f"time domain ({what}, {S} steps/period) settled on a periodic orbit"
        for b in np.flatnonzero(code == kern.TD_DIVERGED):
            status[b] = Status.DIVERGING
            messages[b] = (
                f"response exceeded {self.escape:g}× the linear amplitude within {periods[b]} periods: diverging"
            )
        for b in np.flatnonzero(code == kern.TD_SLOW):
            status[b] = Status.NOT_PERIODIC
            messages[b] = (
                f"transient settling too slowly: contraction {slow[0][b]:.6f} per period, about "
                f"{slow[1][b]:.3g} periods needed for tol={self.tol:g} (max_periods={self.max_periods}); "
                "the orbit is close to losing stability"
            )
        for b in np.flatnonzero(code == kern.TD_MAX_PERIODS):
            status[b] = Status.NOT_PERIODIC
            messages[b] = (
                f"no periodic steady state within {self.max_periods} periods (distance to orbit ~{err[b]:.1e}; "
                "sub-harmonic, quasi-periodic or slow transient)"
            )
        messages = tuple(messages.tolist())
        return {
            "Q": Q,
            "samples": (theta, q, dq),
            "status": status,
            "message": messages,
            "harmonics_used": np.full(B, Hout),
            "residual": err,
            "iterations": periods,
            "floquet_multipliers": None,
            "details": {"integrator": self.integrator, "steps_per_period": S, "time_integration_s": t1 - t0},
        }

    # ------------------------------------------------------------------
    def _rk4(self, numeric: NumericSystem, spectrum: InputSpectrum, y0: np.ndarray,
             qscale: np.ndarray) -> tuple[np.ndarray, ...]:
        """Period-by-period integration of all still-active points (compacted between periods)."""
        B, n = numeric.size, numeric.n
        S = int(self.steps_per_period)
        half = np.pi * np.arange(2 * S) / S
        arrays = {
            "F": np.transpose(spectrum.forcing_samples(numeric, half), (1, 2, 0)),  # (2S, n, B)
            "Minv": _batch_last(np.linalg.inv(numeric.M)),
            "C": _batch_last(numeric.C),
            "K": _batch_last(numeric.K),
            "W": _batch_last(numeric.W),
            "coef": _batch_last(numeric.coef),
            "acts": _batch_last(numeric.acts),
        }
        h = 2.0 * np.pi / spectrum.omega / S
        q = np.ascontiguousarray(y0[:, :n].T)
        dq = np.ascontiguousarray(y0[:, n:].T)
        idx = np.arange(B)  # global index of each active point
        code = np.full(B, kern.TD_MAX_PERIODS)
        periods = np.zeros(B, dtype=np.int64)
        err = np.full(B, np.inf)
        samples = np.zeros((B, S, 2 * n))
        prev = np.concatenate([q, dq])
        d_prev = np.full(B, np.inf)
        recording = np.zeros(B, dtype=bool)
        scratch = np.zeros((1, S, 2 * n))
        # extrapolation: the last 2n+2 Poincaré points of each point since its last step
        depth = 2 * n + 2 if self.extrapolate else 0
        hist = np.zeros((depth, 2 * n, B))
        count = np.zeros(B, dtype=np.int64)
        rho_meas = np.full(B, np.nan)
        slow_rate = np.full(B, np.nan)
        slow_needed = np.full(B, np.nan)
        # a point is "alive" while transient or recording; finished points are integrated on (harmlessly)
        # until the arrays are compacted
        chunk = int(self.chunk)
        alive = np.ones(B, dtype=bool)  # points of the current arrays still being tracked
        for p in range(self.max_periods + 1):
            if not alive.any() or (p == self.max_periods and not recording.any()):
                break
            rec = recording.any()
            out = np.zeros((idx.size, S, 2 * n)) if rec else scratch
            maxq, maxv = kern.td_period(q, dq, arrays["F"], arrays["Minv"], arrays["C"], arrays["K"], arrays["W"],
                                        arrays["coef"], arrays["acts"], numeric.pd, numeric.pv, numeric.win, h, rec,
                                        out, chunk)
            if rec:
                samples[idx[recording]] = out[recording]
            periods[idx[alive]] = p + 1
            finite = np.isfinite(maxq) & np.isfinite(maxv) & np.all(np.isfinite(q), 0) & np.all(np.isfinite(dq), 0)
            escaped = alive & (~finite | ~(maxq <= self.escape * qscale[idx]))
            done = recording & ~escaped
            code[idx[escaped]] = kern.TD_DIVERGED
            code[idx[done]] = kern.TD_CONVERGED
            d, e, rho = _orbit_distance(q, dq, prev[:n], prev[n:], maxq, maxv, d_prev, rho_meas if depth else None)
            transient = alive & ~recording & ~escaped
            err[idx[transient]] = e[transient]
            start_rec = transient & (p + 1 >= self.min_periods) & (e <= self.tol)
            alive = transient
            recording = start_rec
            if depth:
                # extrapolate only where plain iteration would need more than another window of periods
                with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                    ahead = np.log(self.tol / e) / np.log(rho)
                slowly = ~np.isfinite(e) | ~(ahead <= depth)
            d_prev = np.where(start_rec, d_prev, d)
            # escaped points would overflow; park them at rest until the next compaction
            q[:, escaped] = 0.0
            dq[:, escaped] = 0.0
            if depth:
                hist[:-1] = hist[1:]
                hist[-1, :n] = q
                hist[-1, n:] = dq
                count = np.minimum(count + 1, depth)
                cand = np.flatnonzero(alive & ~recording & (count == depth) & slowly)
                if cand.size:
                    scale = np.concatenate([np.broadcast_to(np.where(maxq[cand] > 0, maxq[cand], 1.0), (n, cand.size)),
                                            np.broadcast_to(np.where(maxv[cand] > 0, maxv[cand], 1.0), (n, cand.size))])
                    x_star, rate, ok = _rre_step(hist[:, :, cand], scale, 0.999)
                    # contracting, but too slowly to settle within max_periods: say so now
                    with np.errstate(divide="ignore", invalid="ignore"):
                        dist = d[cand] * rate / (1.0 - rate)
                        needed = np.log(self.tol / dist) / np.log(rate)
                    slow = ~ok & (rate >= 0.999) & (rate < 1.0) & (p + 1 + needed > self.max_periods)
                    if slow.any():
                        gone = cand[slow]
                        code[idx[gone]] = kern.TD_SLOW
                        err[idx[gone]] = dist[slow]
                        slow_rate[idx[gone]] = rate[slow]
                        slow_needed[idx[gone]] = p + 1 + needed[slow]
                        alive[gone] = False
                    jump = cand[ok]
                    q[:, jump] = x_star[:n, ok]
                    dq[:, jump] = x_star[n:, ok]
                    rho_meas[jump] = rate[ok]
                    d_prev[jump] = np.inf
                    hist[-1, :, jump] = x_star[:, ok].T
                    count[cand] = 1  # a failed step restarts the window too (fresh, more linear data)
            prev = np.concatenate([q, dq])
            if alive.sum() < 0.8 * alive.size:
                keep = alive
                alive, recording, d_prev = alive[keep], recording[keep], d_prev[keep]
                hist, count, rho_meas = np.ascontiguousarray(hist[:, :, keep]), count[keep], rho_meas[keep]
                q, dq = np.ascontiguousarray(q[:, keep]), np.ascontiguousarray(dq[:, keep])
                prev = np.concatenate([q, dq])
                h = h[keep]
                idx = idx[keep]
                for name in arrays:
                    arrays[name] = np.ascontiguousarray(arrays[name][..., keep])
        return code, periods, err, samples, (slow_rate, slow_needed)

    def _scipy(self, numeric: NumericSystem, spectrum: InputSpectrum, y0: np.ndarray,
               qscale: np.ndarray) -> tuple[np.ndarray, ...]:
        from scipy.integrate import solve_ivp

        B, n = numeric.size, numeric.n
        S = int(self.steps_per_period)
        nt = numeric.pd.shape[0]
        K_in = spectrum.max_harmonic
        k = np.arange(K_in + 1)
        weights = np.where(k == 0, 1.0, 2.0)
        code = np.full(B, kern.TD_MAX_PERIODS)
        periods = np.zeros(B, dtype=np.int64)
        err = np.full(B, np.inf)
        samples = np.zeros((B, S, 2 * n))
        pd, pv, win = numeric.pd, numeric.pv, numeric.win

        def rhs(t, y, Fc, w, Cb, Kb, Wb, cb, ab, Minv):
            q, dq = y[:n], y[n:]
            f = np.real(Fc @ np.exp(1j * k * w * t)) - Cb @ dq - Kb @ q
            if nt:
                f -= kern.nonlinear_force_point(q, dq, Wb, cb, ab, pd, pv, win)
            return np.concatenate([dq, Minv @ f])

        for b in range(B):
            w = float(spectrum.omega[b])
            T = 2.0 * np.pi / w
            # generalised forcing coefficient vectors per harmonic, (n, K+1)
            Fc = sum(numeric.forcing[b, d] @ (spectrum.U[b] * (1j * k * w) ** d) for d in range(3)) * weights
            args = (Fc, w, numeric.C[b], numeric.K[b], numeric.W[b], numeric.coef[b], numeric.acts[b],
                    np.linalg.inv(numeric.M[b]))
            opts = dict(method="DOP853", rtol=self.rtol, atol=self.rtol * 1e-3 * qscale[b], args=args)
            y = y0[b].copy()
            prev = y.copy()
            d_prev = np.array([np.inf])
            t = 0.0
            for p in range(self.max_periods + 1):
                traj = solve_ivp(rhs, (t, t + T), y, **opts).y
                y = traj[:, -1]
                t += T
                periods[b] = p + 1
                if not np.all(np.isfinite(y)) or np.abs(traj[:n]).max() > self.escape * qscale[b]:
                    code[b] = kern.TD_DIVERGED
                    break
                d, e, _ = _orbit_distance(y[:n, None], y[n:, None], prev[:n, None], prev[n:, None],
                                          np.abs(traj[:n]).max().reshape(1), np.abs(traj[n:]).max().reshape(1),
                                          d_prev)
                err[b] = e[0]
                if p + 1 >= self.min_periods and e[0] <= self.tol:
                    rec = solve_ivp(rhs, (t, t + T), y, t_eval=t + T * np.arange(S) / S, **opts)
                    samples[b] = rec.y.T
                    code[b] = kern.TD_CONVERGED
                    break
                prev, d_prev = y.copy(), d
        return code, periods, err, samples
