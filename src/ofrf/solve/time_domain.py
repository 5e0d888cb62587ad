"""Steady state by time integration: batched fixed-step RK4 (compiled) and an adaptive scipy reference.

The integration starts from rest (or from the linear steady state, or from a
given orbit), runs whole periods with an integer number of steps per period,
and watches the Poincaré points ``x(pT)``: the distance to the periodic
orbit is estimated by geometric extrapolation of successive differences. A
period whose start was already within ``tol`` of the orbit is the recorded
one; a period that only ends within ``tol`` is followed by one more, recorded.
The harmonics are obtained by projection onto that exact period (no window,
no leakage). Transients are accelerated by extrapolating the Poincaré map
to its fixed point from the pairs (start, end) of recent periods where the
map is seen to contract (:func:`~._kernels._secant_point`). A response that exceeds ``escape`` times
the linear response amplitude is reported ``diverging``; one that does not
settle within ``max_periods`` (or, from its measured contraction, would not)
is ``not-periodic``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._threads import current_threads
from ..errors import SolverOptionError
from ..excitation.signals import InputSpectrum
from ..model.numeric import NumericSystem
from ..status import Status
from . import _codes as codes
from ._backend import compiled, kernels
from .forcing import forcing_coefficients
from .harmonic_balance import linear_response
from .harmonics import synthesis_table, synthesize
from .method import RawSolution

__all__ = ["TimeDomain", "equations_of_motion"]


def equations_of_motion(q: np.ndarray, dq: np.ndarray, force: np.ndarray, *, Minv: np.ndarray, C: np.ndarray,
                        K: np.ndarray,
                        nonlinear: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """Accelerations from the equations of motion ``M q̈ + C q̇ + K q + f_nl(q, q̇) = f``.

    ``q̈ = M⁻¹ (f − C q̇ − K q − f_nl(q, q̇))`` at one state or at many (along the leading axes).
    The state derivative of the first-order system ``y = (q, q̇)`` is ``(q̇, q̈)``.

    Parameters
    ----------
    q, dq
        Displacements and velocities of the ``n`` dofs (m, m/s for translational dofs), shape ``(..., n)``.
    force
        External generalised force on every dof at those states (N), shape ``(..., n)``.
    Minv, C, K
        Inverse mass (1/kg), damping (N·s/m) and stiffness (N/m) matrices, shape ``(n, n)``.
    nonlinear
        The nonlinear terms' generalised forces ``f_nl(q, q̇)`` (N), same shapes in and out; ``None`` for a
        linear model.

    Returns
    -------
    numpy.ndarray
        ``q̈`` (m/s²), shape ``(..., n)``.

    Examples
    --------
    >>> import numpy as np
    >>> one = np.eye(1)
    >>> equations_of_motion(np.array([0.5]), np.array([2.0]), np.array([1.0]), Minv=0.5 * one, C=one, K=one)
    array([-0.75])
    """
    f = force - dq @ C.T - q @ K.T
    if nonlinear is not None:
        f = f - nonlinear(q, dq)
    return f @ Minv.T


def _batch_last(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.moveaxis(a, 0, -1))


def _cubic_polynomial(numeric: NumericSystem) -> np.ndarray | None:
    """The acceleration of a single-dof model as a polynomial in ``(q, q̇)`` for the fused RK4 step.

    ``q̈ = F/m + Σ_m P_m q^i q̇^j`` over :data:`~._codes.CUBIC_MONOMIALS`,
    spring and damper included. ``None`` unless the model has one dof, no
    windowed terms and no monomial of total degree above 3 (such models take
    the generic step).

    Returns
    -------
    numpy.ndarray or None
        Shape ``(10, B)``.
    """
    if numeric.n != 1 or np.any(numeric.win[:, 0] >= 0):
        return None
    index = {mono: i for i, mono in enumerate(codes.CUBIC_MONOMIALS)}
    B = numeric.size
    minv = numeric.Minv[:, 0, 0]
    P = np.zeros((len(codes.CUBIC_MONOMIALS), B))
    P[index[(1, 0)]] -= minv * numeric.K[:, 0, 0]
    P[index[(0, 1)]] -= minv * numeric.C[:, 0, 0]
    w = numeric.W[:, :, 0]  # (B, nc): every coordinate is a multiple of the one dof
    for t in range(numeric.pd.shape[0]):
        mono = (int(numeric.pd[t].sum()), int(numeric.pv[t].sum()))
        if mono not in index:
            return None
        factor = minv * numeric.acts[:, t, 0] * numeric.coef[:, t]
        for c in np.flatnonzero(numeric.pd[t] + numeric.pv[t]):  # (coordinate weights to their powers)
            if np.any(w[:, c] != 1.0):
                factor = factor * w[:, c] ** int(numeric.pd[t, c] + numeric.pv[t, c])
        P[index[mono]] -= factor
    return P


@dataclass(frozen=True, kw_only=True)
class TimeDomain:
    """Time-integration strategy for :func:`~ofrf.solve.steady_state`.

    Parameters
    ----------
    steps_per_period
        Fixed RK4 steps per excitation period ``S`` (also the samples of the
        recorded period). RK4's relative error scales as ``(2π/S)^4``.
    tol
        Steady-state tolerance: estimated relative distance to the periodic
        orbit of the state that starts the recorded period.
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
        Points integrated together by one thread (inner loops vectorise across them); smaller batches
        are split so that every thread has a share.
    extrapolate
        Accelerate the transients (RK4 only): once ``2n+1`` periods have been
        integrated (from rest, not counting the first, the most nonlinear
        stretch of the transient), after each period a point not yet settled
        is extrapolated to the fixed point of its Poincaré map, from the last
        ``2n+1`` pairs of a period's start and end (a multisecant step; for
        consecutive periods, reduced-rank extrapolation; see
        :func:`~._kernels._secant_point`), where the secant model of the map
        contracts. The recorded period is still integrated and its distance
        to the orbit checked, so the result is the integrator's own periodic
        orbit; a map that does not contract is never extrapolated, so an
        unstable orbit is not reached from rest, and an extrapolated state
        that escapes is replaced by the one it came from.
    coarse_transient
        Integrate the transient up to the first extrapolation with half the
        steps (RK4 only; ``steps_per_period`` even, ``extrapolate`` on, and a
        start from rest or the linear response). Those periods only bring the
        state near the orbit and are never recorded. The first
        full-resolution period then measures the offset between the two
        Poincaré maps at the coarse fixed point, and the next extrapolation
        corrects for it (a chord step with the coarse secant model), so that
        the result is still the full-resolution orbit, checked the same way.
        About a fifth fewer steps from rest. The distance estimate after the
        chord step includes the chord's measured contraction, so an orbit near
        a fold (where the two maps differ most) is not accepted on the coarse
        model's word. A point the coarse periods do not serve (not
        extrapolated, a coarse contraction rate above 0.98, or an escape in a
        coarse period: steps too long for it) restarts from its initial state
        at full resolution. ``periods`` (the result's ``iterations``) counts
        coarse periods as whole ones.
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
    chunk: int = 512
    extrapolate: bool = True
    coarse_transient: bool = True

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
        for f in ("extrapolate", "coarse_transient"):
            if not isinstance(getattr(self, f), bool):
                raise SolverOptionError(f"{f} must be true or false, got {getattr(self, f)!r}")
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
              initial: np.ndarray | None = None, chain: np.ndarray | None = None) -> RawSolution:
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
        RawSolution
            With ``samples`` (the states ``(q, q̇)`` at the ``S`` step starts of the recorded period,
            ``θ_i = 2πi/S``, shape ``(B, 2n, S)``; their harmonics are projected by
            :func:`~.evaluate.output_harmonics`), ``harmonics`` (the ``H`` reported), the integrated
            periods as ``iterations``, no Floquet multipliers, and ``details`` ``integrator``,
            ``steps_per_period`` and ``time_integration_s``.
        """
        t0 = time.perf_counter()
        B = numeric.size
        S = int(self.steps_per_period)
        Fk, qscale, y0 = self._start(numeric, spectrum, initial)
        if self.integrator == "rk4":
            code, periods, err, samples, slow = self._rk4(numeric, spectrum, Fk, y0, qscale,
                                                          rest=initial is None and self.start == "rest",
                                                          given=initial is not None)
        else:
            code, periods, err, samples = self._scipy(numeric, spectrum, y0, qscale)
            slow = (np.full(B, np.nan), np.full(B, np.nan))
        t1 = time.perf_counter()

        Hout = int(self.harmonics)
        status, messages = self._verdicts(code, periods, err, slow)
        return RawSolution(
            harmonics=Hout,
            samples=samples,
            status=status,
            message=messages,
            harmonics_used=np.full(B, Hout),
            residual=err,
            iterations=periods,
            floquet_multipliers=None,
            details={"integrator": self.integrator, "steps_per_period": S, "time_integration_s": t1 - t0},
        )

    def _start(self, numeric: NumericSystem, spectrum: InputSpectrum,
               initial: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The forcing, the displacement scale and the initial states of the integration.

        Returns
        -------
        Fk : numpy.ndarray
            Generalised forcing harmonics, complex, shape ``(B, n, K+1)``.
        qscale : numpy.ndarray
            Bound on the linear response's displacement per point (1 where it vanishes), shape ``(B,)``.
        y0 : numpy.ndarray
            Initial states ``(q, q̇)`` at ``t = 0``: of ``initial``, of the linear response (``start="linear"``)
            or rest, shape ``(B, 2n)``.
        """
        B, n = numeric.size, numeric.n
        Fk = forcing_coefficients(spectrum, numeric, spectrum.max_harmonic)  # (B, n, K+1)
        Q_lin = linear_response(numeric, spectrum, spectrum.max_harmonic, forcing=Fk)
        bound = np.abs(Q_lin[:, :, 0])  # (B, n); harmonic by harmonic (numpy is slow on short trailing axes)
        for k in range(1, Q_lin.shape[2]):
            bound += 2.0 * np.abs(Q_lin[:, :, k])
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
        return Fk, qscale, y0

    def _verdicts(self, code: np.ndarray, periods: np.ndarray, err: np.ndarray,
                  slow: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, tuple[str, ...]]:
        """Status (object array ``(B,)``) and message per point from the integration's outcome ``code``, its
        period counts, distances to the orbit and, for a slow transient, ``slow`` (contraction per period,
        periods needed)."""
        B = code.size
        S = int(self.steps_per_period)
        status = np.empty(B, dtype=object)
        status.fill(Status.CONVERGED)
        what = "RK4" if self.integrator == "rk4" else "DOP853"
        messages = np.empty(B, dtype=object)
        # converged points share one message; their period count and distance are in iterations/residual
        messages[code == codes.TD_CONVERGED] = f"time domain ({what}, {S} steps/period) settled on a periodic orbit"
        for b in np.flatnonzero(code == codes.TD_DIVERGED):
            status[b] = Status.DIVERGING
            messages[b] = (
                f"response exceeded {self.escape:g}× the linear amplitude within {periods[b]} periods: diverging"
            )
        for b in np.flatnonzero(code == codes.TD_SLOW):
            status[b] = Status.NOT_PERIODIC
            messages[b] = (
                f"transient settling too slowly: contraction {slow[0][b]:.6f} per period, about "
                f"{slow[1][b]:.3g} periods needed for tol={self.tol:g} (max_periods={self.max_periods}); "
                "the orbit is close to losing stability"
            )
        for b in np.flatnonzero(code == codes.TD_MAX_PERIODS):
            status[b] = Status.NOT_PERIODIC
            messages[b] = (
                f"no periodic steady state within {self.max_periods} periods (distance to orbit ~{err[b]:.1e}; "
                "sub-harmonic, quasi-periodic or slow transient)"
            )
        return status, tuple(messages.tolist())

    # ------------------------------------------------------------------
    def _rk4(self, numeric: NumericSystem, spectrum: InputSpectrum, Fk: np.ndarray, y0: np.ndarray,
             qscale: np.ndarray, *, rest: bool, given: bool) -> tuple[np.ndarray, ...]:
        """Period-by-period integration of every point in one compiled loop (:func:`~._kernels.td_run`).

        ``Fk (B, n, K+1)`` are the generalised forcing harmonics, ``y0 (B, 2n)`` the initial states
        (``rest``: all zero; ``given``: a given orbit's).
        """
        B, n = numeric.size, numeric.n
        S = int(self.steps_per_period)
        Fk = np.ascontiguousarray(Fk, dtype=complex).view(float)  # (B, n, 2(K+1)), synthesised in the kernel
        Tf = np.ascontiguousarray(synthesis_table(Fk.shape[2] // 2 - 1, 2 * S).T)  # at the half-step phases πi/S
        Minv = numeric.Minv
        P = _cubic_polynomial(numeric)
        if P is None:
            P = np.zeros((len(codes.CUBIC_MONOMIALS), 0))
            fscale = np.ones(B)
            generic = [_batch_last(a) for a in (Minv, numeric.C, numeric.K, numeric.W, numeric.coef, numeric.acts)]
        else:
            fscale = Minv[:, 0, 0]  # forcing per unit mass
            generic = [np.zeros(a.shape[1:] + (0,)) for a in (Minv, numeric.C, numeric.K, numeric.W, numeric.coef,
                                                              numeric.acts)]
        rows = Fk.reshape(B, -1)
        if B > 1 and np.array_equal(rows[1:], rows[:-1]) and np.array_equal(fscale[1:], fscale[:-1]):
            # one forcing for every point (a sweep over spring and damper parameters): the kernel keeps one column
            Fk, fscale = Fk[:1], fscale[:1]
        h = 2.0 * np.pi / spectrum.omega / S
        code = np.full(B, codes.TD_MAX_PERIODS)
        periods = np.zeros(B, dtype=np.int64)
        err = np.full(B, np.inf)
        samples = np.empty((B, 2 * n, S))  # (every row is written by the kernel)
        slow_rate = np.full(B, np.nan)
        slow_needed = np.full(B, np.nan)
        depth = 2 * n + 1 if self.extrapolate else 0
        chunk = max(1, min(int(self.chunk), -(-B // current_threads())))
        # from rest the first period is the most nonlinear stretch of the transient: not used to extrapolate
        skip = 1 if rest else 0
        # the transient up to the first extrapolation at half resolution (not from a given orbit, which is
        # near the full-resolution orbit already; and only where at least two full periods remain)
        ncoarse = skip + depth
        if not (self.coarse_transient and depth > 0 and S % 2 == 0 and not given
                and self.max_periods >= ncoarse + 2):
            ncoarse = 0
        kern = kernels(B)
        model = kern.TDModel(*generic, numeric.pd, numeric.pv, numeric.win, P)
        settings = kern.TDSettings(np.ascontiguousarray(h, dtype=float), np.ascontiguousarray(qscale, dtype=float),
                                   float(self.escape), float(self.tol), int(self.min_periods), int(self.max_periods),
                                   int(depth), int(skip), int(ncoarse))
        outcome = kern.TDOutcome(samples, code, periods, err, slow_rate, slow_needed)
        kern.td_run(np.ascontiguousarray(y0[:, :n].T), np.ascontiguousarray(y0[:, n:].T), Fk, Tf,
                    np.ascontiguousarray(fscale, dtype=float), model, settings, chunk, outcome)
        return code, periods, err, samples, (slow_rate, slow_needed)

    def _scipy(self, numeric: NumericSystem, spectrum: InputSpectrum, y0: np.ndarray,
               qscale: np.ndarray) -> tuple[np.ndarray, ...]:
        """Period-by-period integration of every point with scipy's DOP853 (the adaptive reference).

        ``y0 (B, 2n)`` are the initial states and ``qscale (B,)`` the displacement scales; returns the
        outcome code, integrated periods, distance to the orbit and recorded samples ``(B, 2n, S)`` per point.
        """
        B, n = numeric.size, numeric.n
        S = int(self.steps_per_period)
        K_in = spectrum.max_harmonic
        k = np.arange(K_in + 1)
        weights = np.where(k == 0, 1.0, 2.0)
        code = np.full(B, codes.TD_MAX_PERIODS)
        periods = np.zeros(B, dtype=np.int64)
        err = np.full(B, np.inf)
        samples = np.zeros((B, 2 * n, S))
        for b in range(B):
            w = float(spectrum.omega[b])
            # generalised forcing coefficient vectors per harmonic, (n, K+1)
            Fc = sum(numeric.forcing[b, d] @ (spectrum.U[b] * (1j * k * w) ** d) for d in range(3)) * weights
            code[b], periods[b], err[b], rec = self._scipy_point(_point_rhs(numeric, b, Fc, w, k), y0[b], w,
                                                                 qscale[b])
            if rec is not None:
                samples[b] = rec
        return code, periods, err, samples

    def _scipy_point(self, rhs: Callable[[float, np.ndarray], np.ndarray], y0: np.ndarray, w: float,
                     qscale: float) -> tuple[int, int, float, np.ndarray | None]:
        """One point's periods with DOP853 from the state ``y0 (2n,)`` at angular frequency ``w`` (rad/s).

        Returns the outcome code, the periods integrated, the last distance to the orbit and the recorded
        period's states ``(2n, S)`` (``None`` unless settled).
        """
        from scipy.integrate import solve_ivp

        n = y0.size // 2
        S = int(self.steps_per_period)
        T = 2.0 * np.pi / w
        opts = dict(method="DOP853", rtol=self.rtol, atol=self.rtol * 1e-3 * qscale)
        code, periods, err = codes.TD_MAX_PERIODS, 0, np.inf
        y = y0.copy()
        prev = y.copy()
        d_prev = np.inf
        t = 0.0
        for p in range(self.max_periods + 1):
            traj = solve_ivp(rhs, (t, t + T), y, **opts).y
            y = traj[:, -1]
            t += T
            periods = p + 1
            if not np.all(np.isfinite(y)) or np.abs(traj[:n]).max() > self.escape * qscale:
                return codes.TD_DIVERGED, periods, err, None
            mq, mv = np.abs(traj[:n]).max(), np.abs(traj[n:]).max()
            d = max(np.abs(y[:n] - prev[:n]).max() / mq if mq > 0 else 0.0,
                    np.abs(y[n:] - prev[n:]).max() / mv if mv > 0 else 0.0)
            err, _ = compiled().orbit_estimate(d, d_prev, np.nan)
            if p + 1 >= self.min_periods and err <= self.tol:
                rec = solve_ivp(rhs, (t, t + T), y, t_eval=t + T * np.arange(S) / S, **opts)
                return codes.TD_CONVERGED, periods, err, rec.y
            prev, d_prev = y.copy(), d
        return code, periods, err, None


def _point_rhs(numeric: NumericSystem, b: int, Fc: np.ndarray, w: float,
               k: np.ndarray) -> Callable[[float, np.ndarray], np.ndarray]:
    """The state derivative ``(q̇, q̈)(t, y)`` of point ``b`` for :func:`scipy.integrate.solve_ivp`.

    Parameters
    ----------
    numeric
        Evaluated model arrays of the batch.
    b
        The point's index in the batch.
    Fc
        Complex generalised forcing coefficients per harmonic (N), shape ``(n, K+1)``; the force at ``t`` is
        ``Re(Fc · exp(j k w t))``.
    w
        Angular frequency, rad/s.
    k
        Harmonic numbers ``0 … K``, shape ``(K+1,)``.
    """
    n = numeric.n
    Cb, Kb, Wb, cb, ab, Minv = (numeric.C[b], numeric.K[b], numeric.W[b], numeric.coef[b], numeric.acts[b],
                                numeric.Minv[b])
    pd, pv, win = numeric.pd, numeric.pv, numeric.win

    def nonlinear(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return compiled().nonlinear_force_point(q, dq, Wb, cb, ab, pd, pv, win)

    terms = nonlinear if pd.shape[0] else None

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, dq = y[:n], y[n:]
        ddq = equations_of_motion(q, dq, np.real(Fc @ np.exp(1j * k * w * t)), Minv=Minv, C=Cb, K=Kb,
                                  nonlinear=terms)
        return np.concatenate([dq, ddq])

    return rhs
