"""Steady state by time integration: batched fixed-step RK4 (compiled) and an adaptive scipy reference.

The integration starts from rest (or from the linear steady state, or from a
given orbit), runs whole periods with an integer number of steps per period,
and watches the Poincaré points ``x(pT)``: when the estimated distance to the
periodic orbit (geometric extrapolation of successive differences) falls
below ``tol``, one more period is recorded and the harmonics are obtained by
projection onto that exact period (no window, no leakage). A response that
exceeds ``escape`` times the linear response amplitude is reported
``diverging``; one that does not settle within ``max_periods`` is
``not-periodic``.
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


def _orbit_distance(q, dq, prev_q, prev_dq, maxq, maxv, d_prev):
    """Distance between successive Poincaré points and the extrapolated distance to the orbit.

    All arguments are arrays over points (``q, dq, prev_*`` of shape ``(n, P)``).
    The difference is relative to the orbit's size over the last period; the
    remaining distance assumes geometric convergence with the observed ratio
    ``ρ = d_p / d_{p-1}``: ``d ρ/(1-ρ)``, floored at ``0.05 d``, infinite
    when ``ρ ≥ 0.95``.

    Returns
    -------
    d, estimate : numpy.ndarray
        Shape ``(P,)`` each.
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        dqn = np.where(maxq > 0, np.abs(q - prev_q).max(0) / maxq, 0.0)
        dvn = np.where(maxv > 0, np.abs(dq - prev_dq).max(0) / maxv, 0.0)
        d = np.maximum(dqn, dvn)
        rho = np.where(d_prev > 0, d / d_prev, 0.0)
        e = np.where(rho < 0.95, d * rho / (1.0 - rho), np.inf)
        e = np.where(d == 0.0, 0.0, np.where(np.isfinite(e), np.maximum(e, 0.05 * d), np.inf))
    return d, e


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
            code, periods, err, samples = self._rk4(numeric, spectrum, y0, qscale)
        else:
            code, periods, err, samples = self._scipy(numeric, spectrum, y0, qscale)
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
            d, e = _orbit_distance(q, dq, prev[:n], prev[n:], maxq, maxv, d_prev)
            transient = alive & ~recording & ~escaped
            err[idx[transient]] = e[transient]
            start_rec = transient & (p + 1 >= self.min_periods) & (e <= self.tol)
            alive = transient
            recording = start_rec
            d_prev = np.where(start_rec, d_prev, d)
            # escaped points would overflow; park them at rest until the next compaction
            q[:, escaped] = 0.0
            dq[:, escaped] = 0.0
            prev = np.concatenate([q, dq])
            if alive.sum() < 0.8 * alive.size:
                keep = alive
                alive, recording, d_prev = alive[keep], recording[keep], d_prev[keep]
                q, dq = np.ascontiguousarray(q[:, keep]), np.ascontiguousarray(dq[:, keep])
                prev = np.concatenate([q, dq])
                h = h[keep]
                idx = idx[keep]
                for name in arrays:
                    arrays[name] = np.ascontiguousarray(arrays[name][..., keep])
        return code, periods, err, samples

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
                d, e = _orbit_distance(y[:n, None], y[n:, None], prev[:n, None], prev[n:, None],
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
