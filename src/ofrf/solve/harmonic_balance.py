"""Harmonic balance with alternating frequency–time evaluation of the nonlinear forces.

The periodic response is written as a truncated Fourier series with ``H``
harmonics per dof. The nonlinear forces are evaluated on ``N = (d+1)H+1``
time samples (``d`` the largest term degree, so the projection back onto
``k ≤ H`` is exact: no aliasing) and projected back; Newton's method with the
analytic Jacobian of this discrete residual (built from the Fourier
coefficients of ``∂f/∂q`` and ``∂f/∂q̇``, Toeplitz-plus-Hankel structure)
converges quadratically. Points are solved in parallel (numba).

Robustness and accuracy:

* points where Newton fails from the linear solution are re-solved by
  continuation in the input amplitude (or in the nonlinear coefficients),
  with step control and a secant predictor;
* ``harmonics="auto"`` raises ``H`` until the last retained harmonics and the
  predicted first neglected harmonic are below ``harmonic_tol`` relative to
  the largest harmonic;
* stability: Floquet multipliers from the monodromy matrix of the variational
  equation integrated over one period (RK4); a multiplier outside the unit
  circle marks the point ``unstable``.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..errors import SolverOptionError
from ..excitation.signals import InputSpectrum
from ..model import numeric as _numeric
from ..model.numeric import NumericSystem
from ..status import Status
from . import _codes as codes
from ._backend import kernels
from .forcing import forcing_coefficients
from .harmonics import (
    aliasing_free_samples,
    complex_to_real,
    fourier_tables,
    real_to_complex,
)
from .method import RawSolution

__all__ = ["HarmonicBalance", "dynamic_stiffness", "linear_response"]

#: batches with fewer unknowns in all (points × dofs × (2H+1)) run Newton on the calling thread: waking the
#: thread pool costs more than such a batch, and far more on a busy machine
_THREADED_UNKNOWNS = 2000

# --- the fallback continuation (``continuation="amplitude"`` or ``"parameter"``) in the homotopy share s ∈ [0, 1]
#: first step in s: a quarter of the way (most problems that need the fallback at all take a few steps)
_CONT_FIRST_STEP = 0.25
#: step growth after a converged Newton, and the largest step (half the way: never jump to the target at once)
_CONT_GROW, _CONT_MAX_STEP = 1.5, 0.5
#: step cut after a failed Newton (halving: the predictor's error falls about fourfold)
_CONT_SHRINK = 0.5
#: a point whose step falls below this gives up (a fold in s: its branch does not reach s = 1)
_CONT_MIN_STEP = 1e-4
#: bound on the steps of one fallback run (with the bounds above, far more than a point that arrives needs)
_CONT_MAX_STEPS = 400
#: Newton iterations per continuation step at most (a step that needs more is too long: it is halved instead)
_CONT_NEWTON_ITER = 25

# --- the truncation measures of ``_truncation`` and the harmonic growth of ``harmonics="auto"``
#: a dof's largest harmonic below this fraction of the largest dof's is rounding noise (a dof the excitation
#: does not reach, e.g. roll under a symmetric road): it has no spectrum to truncate
_NOISE_FLOOR = 1e-12
#: neglected harmonics predicted, k = H+1 … H+_PREDICTED (two: odd-only and even-only spectra both show one)
_PREDICTED = 2
#: the geometric decay rate per harmonic is measured from the last two pairs of harmonics (needs H ≥ 4) …
_DECAY_MIN_H = 4
#: … else assumed: halving per harmonic
_DECAY_DEFAULT = 0.5
#: bounds on the decay rate used to predict the harmonics needed (a flat spectrum would predict infinitely many)
_DECAY_CLIP = (1e-3, 0.95)
#: "auto" grows H to at least H + _GROW_MIN and at most _GROW_MAX_FACTOR·H + _GROW_MIN per round (the
#: prediction is a geometric guess: bounded both ways so that H neither crawls nor overshoots)
_GROW_MIN, _GROW_MAX_FACTOR = 2, 2

# --- Floquet multipliers
#: RK4 steps per period of the monodromy matrix by default (the multipliers' error scales as (2π/steps)^4:
#: see ``HarmonicBalance.floquet_steps``)
FLOQUET_STEPS = 128
#: fewest RK4 steps per period accepted for ``floquet_steps`` (fewer do not resolve even the fundamental)
MIN_FLOQUET_STEPS = 16


def dynamic_stiffness(numeric: NumericSystem, w: np.ndarray) -> np.ndarray:
    """``K - w² M + j w C`` per batch point at angular frequencies ``w (B,)``, shape ``(B, n, n)``.

    :func:`ofrf.model.numeric.dynamic_stiffness` with one frequency per point.

    Parameters
    ----------
    numeric
        Evaluated model arrays (``M``, ``C``, ``K`` of shape ``(B, n, n)``).
    w
        Angular frequency per batch point, rad/s, shape ``(B,)``.
    """
    return _numeric.dynamic_stiffness(numeric.K, numeric.M, numeric.C, np.asarray(w, dtype=float)[:, None, None])


def linear_response(numeric: NumericSystem, spectrum: InputSpectrum, H: int, *,
                    forcing: np.ndarray | None = None) -> np.ndarray:
    """Steady state of the linear part, complex dof harmonics of shape ``(B, n, H+1)``.

    Parameters
    ----------
    numeric
        Evaluated model arrays for a batch of ``B`` points.
    spectrum
        The inputs' harmonic content for the same batch.
    H
        Highest harmonic returned.
    forcing
        ``forcing_coefficients(spectrum, numeric, H)`` (:mod:`~ofrf.solve.forcing`) where already at hand,
        shape ``(B, n, H+1)``.
    """
    F = forcing_coefficients(spectrum, numeric, H) if forcing is None else forcing
    B, n = numeric.size, numeric.n
    Q = np.zeros((B, n, H + 1), dtype=complex)
    w = spectrum.omega
    for k in range(H + 1):
        if not np.any(F[:, :, k]):
            continue
        Z = dynamic_stiffness(numeric, k * w)
        if n == 1:  # (a batched solve of 1×1 systems costs a LAPACK call per point)
            z = Z[:, 0, 0]
            np.divide(F[:, 0, k], z, out=Q[:, 0, k], where=z != 0)  # (zero where the stiffness vanishes)
            continue
        try:
            Q[:, :, k] = np.linalg.solve(Z, F[:, :, k, None])[..., 0]
        except np.linalg.LinAlgError:
            Q[:, :, k] = np.einsum("bij,bj->bi", np.linalg.pinv(Z), F[:, :, k])
    return Q


def _pad(Q: np.ndarray, H: int) -> np.ndarray:
    h = Q.shape[-1] - 1
    if h == H:
        return Q
    if h > H:
        return Q[..., : H + 1]
    out = np.zeros(Q.shape[:-1] + (H + 1,), dtype=complex)
    out[..., : h + 1] = Q
    return out


def _max_last(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=-1)`` for a short last axis, as elementwise maxima of its columns (numpy's reduction along a
    short contiguous axis costs some 50 ns per row: 0.46 ms for 10⁴ rows of 7, against 0.07 ms this way)."""
    out = a[..., 0].copy()
    for k in range(1, a.shape[-1]):
        np.maximum(out, a[..., k], out=out)
    return out


def _pad_real(x: np.ndarray, H: int) -> np.ndarray:
    """Real harmonics ``(..., 2h+1)``, ``h ≤ H``, padded with zeros to ``H`` harmonics, ``(..., 2H+1)``."""
    L = 2 * H + 1
    if x.shape[-1] == L:
        return x
    out = np.zeros(x.shape[:-1] + (L,))
    out[..., : x.shape[-1]] = x
    return out


_HB_MESSAGES = {
    codes.HB_MAX_ITER: "Newton did not converge in {it} iterations (residual {res:.2e})",
    codes.HB_SINGULAR: "singular Jacobian (fold or bifurcation point?)",
    codes.HB_NO_DESCENT: "Newton stalled: no residual decrease (residual {res:.2e})",
    codes.HB_NONFINITE: "non-finite residual",
}


@dataclass(kw_only=True)
class _Tally:
    """Per-point outcome of the Newton rounds of :meth:`HarmonicBalance.solve`, each array of shape ``(B,)``.

    Newton's ``code``, ``res`` (relative residual) and ``piv`` (smallest pivot ratio), the Newton ``iters`` summed
    over rounds, the harmonic count ``H_pt`` of the point's last round, its truncation measures ``last_rel`` and
    ``next_rel``, and, for the continuation fallback, whether it ran (``used_continuation``) and the homotopy share
    it reached (``cont_reached``).
    """

    code: np.ndarray
    res: np.ndarray
    iters: np.ndarray
    piv: np.ndarray
    H_pt: np.ndarray
    last_rel: np.ndarray
    next_rel: np.ndarray
    cont_reached: np.ndarray
    used_continuation: np.ndarray

    @classmethod
    def empty(cls, B: int, H: int) -> _Tally:
        """The tally before any round, for ``B`` points starting at ``H`` harmonics."""
        return cls(code=np.full(B, codes.HB_MAX_ITER), res=np.full(B, np.inf), iters=np.zeros(B, dtype=np.int64),
                   piv=np.ones(B), H_pt=np.full(B, H), last_rel=np.zeros(B), next_rel=np.zeros(B),
                   cont_reached=np.ones(B), used_continuation=np.zeros(B, dtype=bool))


@dataclass(frozen=True, kw_only=True)
class HarmonicBalance:
    """Harmonic-balance strategy for :func:`~ofrf.solve.steady_state`.

    Parameters
    ----------
    harmonics
        Number of harmonics ``H``, or ``"auto"`` (default) to choose it per
        point from ``harmonic_tol``.
    harmonic_tol
        ``"auto"`` target: the largest of the last two retained harmonics and
        of the predicted first neglected harmonic, relative to the largest
        harmonic of the same dof.
    truncation_tol
        Fixed ``harmonics``: a point whose predicted first neglected harmonics
        (``k = H+1, H+2``, relative to the largest harmonic of the same dof)
        exceed this is ``failed``, with the estimate in its message (an H too
        small for the nonlinearity gives a wrong number, not an answer).
        ``inf`` switches the check off.
    start_harmonics
        First ``H`` tried by ``"auto"`` for a nonlinear model.
    max_harmonics
        Upper bound on ``H`` for ``"auto"``.
    tol
        Newton tolerance on the max-norm of the residual relative to the
        max-norm of the forcing coefficients.
    max_iter
        Newton iterations per attempt.
    continuation
        Fallback when Newton fails from the linear solution: ``"amplitude"``
        (scale the input from 0 to 1), ``"parameter"`` (scale the nonlinear
        coefficients from 0 to 1) or ``"none"``.
    stability
        Compute Floquet multipliers and mark unstable orbits.
    floquet_steps
        RK4 steps per period for the monodromy matrix (default 128; the
        multipliers' relative error scales as ``(2π/steps)^4``, about 1e-6 at
        128 for the fundamental dynamics).
    stability_tol
        An orbit is unstable when its largest multiplier exceeds ``1 + stability_tol``.
    neighbour_seed
        Where Newton and the continuation fallback both fail, continue from
        the nearest solved point of the same batch (a homotopy from its
        model arrays and input to the failed point's, in adaptive steps) and
        start Newton from where that ends
        (applied by :func:`~ofrf.solve.steady_state`, before ``time_seed``).
    time_seed
        Where the fallbacks above all fail, start Newton once more from the
        orbit the time domain reaches from rest (applied by
        :func:`~ofrf.solve.steady_state`).
    """

    harmonics: int | Literal["auto"] = "auto"
    harmonic_tol: float = 1e-9
    truncation_tol: float = 1e-3
    start_harmonics: int = 6
    max_harmonics: int = 64
    tol: float = 1e-11
    max_iter: int = 40
    continuation: Literal["amplitude", "parameter", "none"] = "amplitude"
    stability: bool = True
    floquet_steps: int | None = None
    stability_tol: float = 1e-6
    neighbour_seed: bool = True
    time_seed: bool = True

    name = "hb"

    def __post_init__(self) -> None:
        h = self.harmonics
        if h != "auto" and (isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 1):
            raise SolverOptionError(f"harmonics must be a positive integer or 'auto', got {h!r}")
        if self.continuation not in ("amplitude", "parameter", "none"):
            raise SolverOptionError(
                f"continuation must be 'amplitude', 'parameter' or 'none', got {self.continuation!r}"
            )
        for f in ("harmonic_tol", "tol", "stability_tol"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and 0 < v < 1):
                raise SolverOptionError(f"{f} must be in (0, 1), got {v!r}")
        t = self.truncation_tol
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not t > 0 or t != t:
            raise SolverOptionError(f"truncation_tol must be a positive number (inf: no check), got {t!r}")
        for f in ("start_harmonics", "max_harmonics", "max_iter"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise SolverOptionError(f"{f} must be a positive integer, got {v!r}")
        for f in ("stability", "neighbour_seed", "time_seed"):
            if not isinstance(getattr(self, f), (bool, np.bool_)):
                raise SolverOptionError(f"{f} must be true or false, got {getattr(self, f)!r}")
        if self.floquet_steps is not None and (not isinstance(self.floquet_steps, int)
                                               or self.floquet_steps < MIN_FLOQUET_STEPS):
            raise SolverOptionError(
                f"floquet_steps must be an integer ≥ {MIN_FLOQUET_STEPS}, got {self.floquet_steps!r}")

    # ------------------------------------------------------------------
    def _newton(self, numeric: NumericSystem, spectrum: InputSpectrum, x0: np.ndarray, H: int,
                max_iter: int | None = None, chain: np.ndarray | None = None,
                tail: bool = False) -> tuple[np.ndarray, ...]:
        """The Newton kernel from ``x0``: ``x, code, residual, iterations, pivot ratio``, and with ``tail`` the
        nonlinear force's real harmonics above ``H`` at the converged points (:meth:`_neglected_forces`'s, in
        the same pass; NaN elsewhere)."""
        N = aliasing_free_samples(H, numeric.max_degree)
        cosT, sinT = fourier_tables(2 * H, N)
        Fext = complex_to_real(forcing_coefficients(spectrum, numeric, H))
        B = numeric.size
        if chain is None:
            blocks = np.arange(B + 1)
        else:
            blocks = np.append(np.flatnonzero(~np.asarray(chain, dtype=bool)), B)
            if blocks[0] != 0:
                blocks = np.insert(blocks, 0, 0)
        return kernels(B).hb_newton(
            np.ascontiguousarray(x0), spectrum.omega, numeric.M, numeric.C, numeric.K, numeric.W, numeric.coef,
            numeric.acts, numeric.pd, numeric.pv, numeric.win, np.ascontiguousarray(Fext), cosT, sinT, H,
            float(self.tol), int(self.max_iter if max_iter is None else max_iter), blocks.astype(np.int64),
            B * (2 * H + 1) * numeric.n >= _THREADED_UNKNOWNS,
            tail_tables=self._tail_tables(numeric, H) if tail else None,
        )

    @staticmethod
    def _tail_tables(numeric: NumericSystem, H: int) -> tuple[np.ndarray, np.ndarray]:
        """The tables of the truncation check's AFT: harmonics up to ``H + _PREDICTED``, samples enough for
        them."""
        H2 = H + _PREDICTED
        return fourier_tables(H2, aliasing_free_samples(H2, numeric.max_degree))

    def _continuation(self, numeric: NumericSystem, spectrum: InputSpectrum, H: int) -> tuple[np.ndarray, ...]:
        """Natural continuation from the trivial (amplitude) or linear (parameter) problem to the full one."""
        B = numeric.size
        L = 2 * H + 1
        amplitude = self.continuation == "amplitude"
        s = np.zeros(B)
        step = np.full(B, _CONT_FIRST_STEP)
        if amplitude:
            x_cur = np.zeros((B, numeric.n, L))
        else:
            x_cur = complex_to_real(linear_response(numeric, spectrum, H))
        x_prev = x_cur.copy()
        s_prev = np.full(B, np.nan)
        code = np.full(B, codes.HB_MAX_ITER)
        res = np.full(B, np.inf)
        iters = np.zeros(B, dtype=np.int64)
        piv = np.ones(B)
        active = np.ones(B, dtype=bool)
        for _ in range(_CONT_MAX_STEPS):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            s_try = np.minimum(s[idx] + step[idx], 1.0)
            x0 = x_cur[idx].copy()
            have = np.isfinite(s_prev[idx])
            if have.any():
                r = ((s_try - s[idx]) / np.where(have, s[idx] - s_prev[idx], 1.0))[:, None, None]
                x0[have] += (r * (x_cur[idx] - x_prev[idx]))[have]
            sub = numeric.take(idx)
            sp = spectrum.take(idx)
            if amplitude:
                sp = sp.scaled(s_try)
            else:
                sub = sub.with_coefficients(sub.coef * s_try[:, None])
            x, c, rr, it, pv = self._newton(sub, sp, x0, H, max_iter=min(self.max_iter, _CONT_NEWTON_ITER))
            iters[idx] += it
            ok = c == codes.HB_CONVERGED
            acc, rej = idx[ok], idx[~ok]
            x_prev[acc] = x_cur[acc]
            s_prev[acc] = s[acc]
            x_cur[acc] = x[ok]
            s[acc] = s_try[ok]
            step[acc] = np.minimum(step[acc] * _CONT_GROW, _CONT_MAX_STEP)
            done = acc[s[acc] >= 1.0]
            code[done] = codes.HB_CONVERGED
            res[done] = rr[ok][s[acc] >= 1.0]
            piv[done] = pv[ok][s[acc] >= 1.0]
            active[done] = False
            step[rej] *= _CONT_SHRINK
            res[rej] = rr[~ok]
            piv[rej] = pv[~ok]
            code[rej] = c[~ok]
            give_up = rej[step[rej] < _CONT_MIN_STEP]
            active[give_up] = False
        stopped = (code != codes.HB_CONVERGED)
        return x_cur, code, res, iters, piv, np.where(stopped, s, 1.0)

    def _truncation(self, numeric: NumericSystem, spectrum: InputSpectrum, x: np.ndarray, H: int,
                    tail: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Truncation measures, each of shape ``(B,)``.

        Returns the relative size of the last two retained harmonics, of the
        predicted first neglected harmonics (``Z_k^{-1}`` times the force the
        AFT puts at ``k = H+1, H+2``: :data:`_PREDICTED` of them) and the
        harmonic count predicted to meet ``harmonic_tol`` from the observed
        geometric decay.
        """
        # |Q_k| of real_to_complex's Q_k = (a_k - j b_k)/2, (B, n, H): the pairs (a_k, b_k) read as complex
        mag = 0.5 * np.abs(np.ascontiguousarray(x)[:, :, 1:].view(complex))
        ref = _max_last(mag)  # (B, n)
        # a dof the excitation does not reach (e.g. roll under a symmetric road) holds rounding noise only:
        # it has no spectrum to truncate
        ref = np.where(ref > _NOISE_FLOOR * ref.max(axis=1, keepdims=True), ref, 0.0)
        ref_safe = np.where(ref > 0, ref, 1.0)
        last = np.maximum(mag[:, :, -2], mag[:, :, -1]) if H >= 2 else mag[:, :, -1]
        last_rel = np.where(ref > 0, last / ref_safe, 0.0).max(axis=1)
        # predicted neglected harmonics: Z_k^{-1} F_nl,k for k = H+1, H+2 from an oversampled AFT
        Fk = self._neglected_forces(numeric, spectrum, x, H, tail)  # (B, n, _PREDICTED)
        w = spectrum.omega
        nxt = np.zeros(x.shape[:2])
        for i, k in enumerate(range(H + 1, H + _PREDICTED + 1)):
            Z = dynamic_stiffness(numeric, k * w)
            with np.errstate(divide="ignore", invalid="ignore"):  # (a singular Z_k: an infinite prediction)
                qk = Fk[:, :, i] / Z[:, :, 0] if Z.shape[-1] == 1 else np.linalg.solve(Z, Fk[:, :, i, None])[..., 0]
            nxt = np.maximum(nxt, np.abs(qk))
        next_rel = np.where(ref > 0, nxt / ref_safe, 0.0).max(axis=1)
        # geometric decay per harmonic, from pairs (robust to odd-only or even-only spectra)
        if H >= _DECAY_MIN_H:
            tail = mag[:, :, -2] + mag[:, :, -1]
            before = mag[:, :, -4] + mag[:, :, -3]
            ratio = np.where(before > 0, tail / np.where(before > 0, before, 1.0), 1.0)
            rate = np.sqrt(np.where(ref > 0, ratio, 0.0)).max(axis=1)
        else:
            rate = np.full(x.shape[0], _DECAY_DEFAULT)
        worst = np.maximum(last_rel, next_rel)
        with np.errstate(divide="ignore", invalid="ignore"):
            extra = np.log(self.harmonic_tol / worst) / np.log(np.clip(rate, *_DECAY_CLIP))
        extra = np.where(np.isfinite(extra) & (worst > self.harmonic_tol), np.ceil(extra), 0)
        predicted = H + _PREDICTED + extra.astype(int)
        return last_rel, next_rel, predicted

    def _neglected_forces(self, numeric: NumericSystem, spectrum: InputSpectrum, x: np.ndarray, H: int,
                          tail: np.ndarray | None = None) -> np.ndarray:
        """Complex harmonics ``k = H+1 … H+_PREDICTED`` of the nonlinear force of the solutions ``x`` (real
        harmonics ``(B, n, 2H+1)``), shape ``(B, n, _PREDICTED)``.

        ``tail`` holds them as real harmonics ``(B, n, 2·_PREDICTED)`` where Newton computed them (finite);
        the other points get the residual of ``x`` padded with zeros to ``H2 = H + _PREDICTED`` harmonics,
        without the forcing, from an AFT with samples enough for ``H2`` (the residual kernel's one pass:
        sampling, forces, projection): its harmonics above ``H`` are the force's alone, ``x`` having none
        there. Both are the same AFT.
        """
        if tail is None:
            real = self._residual_tail(numeric, spectrum, x, H)
        else:
            real = tail
            rest = np.flatnonzero(~np.isfinite(tail).all(axis=(1, 2)))
            if rest.size:
                real = tail.copy()
                real[rest] = self._residual_tail(numeric.take(rest), spectrum.take(rest), x[rest], H)
        return 0.5 * (real[:, :, 0::2] - 1j * real[:, :, 1::2])  # (the convention of real_to_complex)

    def _residual_tail(self, numeric: NumericSystem, spectrum: InputSpectrum, x: np.ndarray,
                       H: int) -> np.ndarray:
        """The real harmonics ``(a_k, b_k)``, k = H+1 … H+_PREDICTED, of the residual kernel's pass (see
        :meth:`_neglected_forces`), shape ``(B, n, 2·_PREDICTED)``."""
        B, n, L = x.shape
        H2 = H + _PREDICTED
        L2 = 2 * H2 + 1
        cosT, sinT = self._tail_tables(numeric, H)
        xp = np.zeros((B, n, L2))
        xp[:, :, :L] = x
        R, _ = kernels(B).hb_residual_batch(
            xp, spectrum.omega, numeric.M, numeric.C, numeric.K, numeric.W, numeric.coef, numeric.acts, numeric.pd,
            numeric.pv, numeric.win, np.zeros((B, n, L2)), cosT, sinT, H2, False, B * L2 * n >= _THREADED_UNKNOWNS)
        return R.reshape(B, n, L2)[:, :, L:]

    # ------------------------------------------------------------------
    def solve(self, numeric: NumericSystem, spectrum: InputSpectrum,
              initial: np.ndarray | None = None, chain: np.ndarray | None = None) -> RawSolution:
        """Solve every point; returns the raw arrays used to build a :class:`SteadyState`.

        ``chain[b] = True`` lets point ``b`` start from the solution of point
        ``b-1`` (natural continuation along a sweep axis).

        Parameters
        ----------
        numeric
            Evaluated model arrays for a batch of ``B`` points.
        spectrum
            The inputs' harmonic content for the same batch.
        initial
            Starting complex dof harmonics, shape ``(B, n, H'+1)`` (padded or cut to ``H``); ``None`` starts
            from the linear response.
        chain
            Boolean per point, shape ``(B,)``; ``None`` for no chaining.

        Returns
        -------
        RawSolution
            With ``dof_harmonics`` (complex, shape ``(B, n, H+1)``, ``H`` the largest ``harmonics_used``,
            zero above a point's own) and the Floquet multipliers (``None`` with ``stability=False``);
            ``details`` holds ``last_harmonic_rel``, ``next_harmonic_rel``, ``min_pivot_ratio``,
            ``continuation_used``, ``truncation_failed`` and the timings ``time_newton_s``,
            ``time_stability_s``.

        Raises
        ------
        SolverOptionError
            For fixed ``harmonics`` below the input's highest harmonic, or ``initial`` of the wrong shape.
        """
        t0 = time.perf_counter()
        B, n = numeric.size, numeric.n
        auto = self.harmonics == "auto"
        H, Q0 = self._start(numeric, spectrum, initial)
        sol, tally = self._rounds(numeric, spectrum, Q0, H, chain)
        Hmax = int(tally.H_pt.max())
        if len(sol) == 1 and sol[0][0].size == B:  # (one round over all points, in order: no copy)
            x = sol[0][1]
        else:
            x = np.zeros((B, n, 2 * Hmax + 1))
            for idx, xc in sol:
                x[idx, :, : xc.shape[-1]] = xc
        Q = real_to_complex(x)
        status, messages, trunc_bad = self._verdicts(tally)
        t1 = time.perf_counter()
        multipliers = self._stability(numeric, spectrum, x, tally, status, messages)
        messages = tuple(messages.tolist())
        t2 = time.perf_counter()
        return RawSolution(
            harmonics=Hmax,
            dof_harmonics=Q,
            status=status,
            message=messages,
            harmonics_used=tally.H_pt,
            residual=tally.res,
            iterations=tally.iters,
            floquet_multipliers=multipliers,
            details={
                "last_harmonic_rel": tally.last_rel,
                "next_harmonic_rel": tally.next_rel,
                "min_pivot_ratio": tally.piv,
                "continuation_used": tally.used_continuation,
                # (fixed H only: with "auto", another start may end at another H)
                "truncation_failed": np.asarray(trunc_bad, dtype=bool) if not auto else np.zeros(B, dtype=bool),
                "time_newton_s": t1 - t0,
                "time_stability_s": t2 - t1,
            },
        )

    def _start(self, numeric: NumericSystem, spectrum: InputSpectrum,
               initial: np.ndarray | None) -> tuple[int, np.ndarray]:
        """The first harmonic count ``H`` and the starting complex dof harmonics ``(B, n, H+1)``.

        Raises
        ------
        SolverOptionError
            For fixed ``harmonics`` below the input's highest harmonic, or ``initial`` of the wrong shape.
        """
        B, n = numeric.size, numeric.n
        d = numeric.max_degree
        Kin = spectrum.max_harmonic
        auto = self.harmonics == "auto"
        if auto:
            H = Kin if d == 1 else max(Kin, min(self.start_harmonics, self.max_harmonics))
        else:
            H = int(self.harmonics)
            if H < Kin:
                raise SolverOptionError(f"harmonics={H} cannot represent an input with harmonic {Kin}")
        if initial is not None:
            if auto:
                H = min(max(H, initial.shape[-1] - 1), self.max_harmonics)
            Q0 = _pad(np.asarray(initial, dtype=complex), H)
            if Q0.shape != (B, n, H + 1):
                raise SolverOptionError(f"initial harmonics must have shape {(B, n, H + 1)}, got {Q0.shape}")
        else:
            Q0 = linear_response(numeric, spectrum, H)
        return H, Q0

    def _rounds(self, numeric: NumericSystem, spectrum: InputSpectrum, Q0: np.ndarray, H: int,
                chain: np.ndarray | None) -> tuple[list[tuple[np.ndarray, np.ndarray]], _Tally]:
        """Newton (with the continuation fallback) at ``H``, and for ``"auto"`` again at a larger ``H`` for the
        points whose truncation measures exceed ``harmonic_tol``, until none is left or ``max_harmonics``.

        Returns the solved chunks ``(indices, real harmonics (b, n, 2H_chunk+1))`` and the per-point tally.
        """
        B = numeric.size
        d = numeric.max_degree
        auto = self.harmonics == "auto"
        sol: list[tuple[np.ndarray, np.ndarray]] = []  # (indices, x) chunks
        tally = _Tally.empty(B, H)
        pending = np.arange(B)
        x_pending = complex_to_real(Q0)
        while pending.size:
            sub = numeric.take(pending) if pending.size != B else numeric
            sp = spectrum.take(pending) if pending.size != B else spectrum
            x, c, r, it, pv, cont, reached, tl = self._newton_with_fallback(
                sub, sp, _pad_real(x_pending, H), H, chain if pending.size == B else None,
                self._checks_truncation(d))
            tally.cont_reached[pending[cont]] = reached
            tally.used_continuation[pending[cont]] = True
            tally.code[pending], tally.res[pending], tally.piv[pending] = c, r, pv
            tally.iters[pending] += it
            tally.H_pt[pending] = H
            conv = c == codes.HB_CONVERGED
            lr, nr, pred = self._round_truncation(sub, sp, x, conv, H, tl)
            tally.last_rel[pending], tally.next_rel[pending] = lr, nr
            if not auto or d == 1:
                sol.append((pending, x))
                break
            grow = conv & ((lr > self.harmonic_tol) | (nr > self.harmonic_tol)) & (H < self.max_harmonics)
            keep = ~grow
            sol.append((pending[keep], x[keep]))
            pending = pending[grow]
            x_pending = x[grow]
            if pending.size:
                H = min(self.max_harmonics, int(np.clip(pred[grow].max(), H + _GROW_MIN,
                                                        _GROW_MAX_FACTOR * H + _GROW_MIN)))
        return sol, tally

    def _newton_with_fallback(self, numeric: NumericSystem, spectrum: InputSpectrum, x0: np.ndarray, H: int,
                              chain: np.ndarray | None, tail: bool) -> tuple[Any, ...]:
        """Newton from ``x0`` (real harmonics ``(B, n, 2H+1)``), then the continuation fallback where it failed.

        Returns Newton's ``x, code, residual, iterations, pivot ratio`` (fallback results in place), the rows
        the fallback ran on (integer array, empty without one) with the homotopy share each reached, and with
        ``tail`` the force harmonics above ``H`` of :meth:`_newton` (NaN where the fallback ran; else None).
        """
        x, c, r, it, pv, *rest = self._newton(numeric, spectrum, x0, H, chain=chain, tail=tail)
        tl = rest[0] if tail else None
        failed = np.flatnonzero(c != codes.HB_CONVERGED)
        if not (failed.size and self.continuation != "none"):
            return x, c, r, it, pv, failed[:0], np.ones(0), tl
        xc, cc, rc, itc, pvc, reached = self._continuation(numeric.take(failed), spectrum.take(failed), H)
        x[failed], c[failed], r[failed], pv[failed] = xc, cc, rc, pvc
        it[failed] += itc
        return x, c, r, it, pv, failed, reached, tl

    def _checks_truncation(self, degree: int) -> bool:
        """Whether the solutions of a model of this degree get the truncation check."""
        return degree > 1 and (self.harmonics == "auto" or self.truncation_tol != np.inf)

    def _round_truncation(self, numeric: NumericSystem, spectrum: InputSpectrum, x: np.ndarray, conv: np.ndarray,
                          H: int, tail: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_truncation` at the converged points ``conv`` (boolean ``(B,)``) where it is needed: the
        measures are 0 for a linear model (no truncation error), NaN where not computed, and the predicted
        harmonic count ``H`` there. ``tail``: the force harmonics above ``H`` Newton computed (or None)."""
        d = numeric.max_degree
        B = numeric.size
        fill = 0.0 if d == 1 else np.nan  # a linear solution has no truncation error
        lr, nr = np.full(B, fill), np.full(B, fill)
        pred = np.full(B, H)
        if self._checks_truncation(d) and conv.any():
            ci = np.flatnonzero(conv)
            if ci.size == B:
                lr, nr, pred = self._truncation(numeric, spectrum, x, H, tail)
            else:
                lr[ci], nr[ci], pred[ci] = self._truncation(numeric.take(ci), spectrum.take(ci), x[ci], H,
                                                            None if tail is None else tail[ci])
        return lr, nr, pred

    def _verdicts(self, tally: _Tally) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Status and message per point from Newton's outcome and the truncation checks.

        Returns the status and message arrays (object, ``(B,)``; the messages are completed by
        :meth:`_stability`) and which converged points failed the truncation check (boolean ``(B,)``).
        """
        B = tally.code.size
        code = tally.code
        status = np.empty(B, dtype=object)
        status.fill(Status.CONVERGED)  # (np.full would turn the str-enum into plain str)
        messages = np.empty(B, dtype=object)
        conv = code == codes.HB_CONVERGED
        for b in np.flatnonzero(~conv):
            status[b] = Status.ILL_CONDITIONED if code[b] == codes.HB_SINGULAR else Status.FAILED
            msg = _HB_MESSAGES[int(code[b])].format(it=self.max_iter, res=tally.res[b])
            if tally.used_continuation[b]:
                msg += f"; {self.continuation} continuation stopped at {tally.cont_reached[b]:.3g} of the target"
            messages[b] = msg
        for msg, idx in self._converged_messages(tally, np.flatnonzero(conv)):
            messages[idx] = msg
        trunc_bad = self._truncation_verdicts(tally, conv, status, messages)
        return status, messages, trunc_bad

    def _converged_messages(self, tally: _Tally, ci: np.ndarray) -> Iterator[tuple[str, np.ndarray]]:
        """The converged points ``ci`` grouped by their message: ``(message, indices)`` pairs. They share a few
        (the numbers are in residual, harmonics_used and the multipliers), so that each group's is assigned
        at once, not built point by point."""
        keys = tally.H_pt[ci] * 2 + tally.used_continuation[ci]
        for key in np.unique(keys):
            h, cont = divmod(int(key), 2)
            via = f", via {self.continuation} continuation" if cont else ""
            yield f"harmonic balance converged (H={h}{via})", ci[keys == key]

    def _truncation_verdicts(self, tally: _Tally, conv: np.ndarray, status: np.ndarray,
                             messages: np.ndarray) -> np.ndarray:
        """Mark ``failed`` (in ``status`` and ``messages``, in place) the converged points whose truncation
        measures fail ``harmonic_tol`` (``"auto"``) or ``truncation_tol`` (fixed ``H``); returns them, boolean
        ``(B,)``."""
        H_pt, last_rel, next_rel = tally.H_pt, tally.last_rel, tally.next_rel
        if self.harmonics == "auto":
            trunc_bad = conv & ((last_rel > self.harmonic_tol) | (next_rel > self.harmonic_tol))
            for b in np.flatnonzero(trunc_bad):
                status[b] = Status.FAILED
                messages[b] = (
                    f"harmonic truncation tolerance {self.harmonic_tol:g} not met with H={H_pt[b]} "
                    f"(last harmonics {last_rel[b]:.1e}, next {next_rel[b]:.1e} of the largest)"
                )
        else:
            trunc_bad = conv & (next_rel > self.truncation_tol)  # (NaN for a linear model: never bad)
            for b in np.flatnonzero(trunc_bad):
                status[b] = Status.FAILED
                messages[b] = (
                    f"H={H_pt[b]} is too few harmonics: the neglected harmonics {H_pt[b] + 1}, {H_pt[b] + 2} are "
                    f"estimated at {next_rel[b]:.2g} of the largest (truncation_tol {self.truncation_tol:g}); "
                    "use more harmonics or harmonics='auto'"
                )
        return trunc_bad

    def _stability(self, numeric: NumericSystem, spectrum: InputSpectrum, x: np.ndarray, tally: _Tally,
                   status: np.ndarray, messages: np.ndarray) -> np.ndarray | None:
        """Floquet multipliers ``(B, 2n)`` of the converged points (NaN elsewhere; ``None`` with
        ``stability=False``) from their real harmonics ``x (B, n, 2H+1)``; marks unstable orbits and completes
        the messages of the others, in place."""
        B, n = numeric.size, numeric.n
        ci = np.flatnonzero(tally.code == codes.HB_CONVERGED)
        ok = status[ci] == Status.CONVERGED
        if not self.stability:
            good = ci[ok]
            status[good] = Status.UNCHECKED
            for msg, idx in self._converged_messages(tally, good):
                messages[idx] = msg + "; stability not checked (stability=false)"
            return None
        multipliers = np.full((B, 2 * n), np.nan + 0j)
        if ci.size:
            H = (x.shape[-1] - 1) // 2
            if ci.size == B:
                multipliers[:] = mu_ci = self._floquet(numeric, spectrum, x, H)
            else:
                multipliers[ci] = mu_ci = self._floquet(numeric.take(ci), spectrum.take(ci), x[ci], H)
            mu = _max_last(np.abs(mu_ci))
            unknown = ok & ~np.isfinite(mu)
            bad = ok & (mu > 1.0 + self.stability_tol)
            for msg, idx in self._converged_messages(tally, ci[ok & ~bad & ~unknown]):
                messages[idx] = msg + "; stable"
            for b in ci[unknown]:
                status[b] = Status.UNCHECKED
                messages[b] = (f"periodic solution found (H={tally.H_pt[b]}); stability not checked: its Floquet "
                               "multipliers are not finite")
            for b, m in zip(ci[bad], mu[bad]):
                status[b] = Status.UNSTABLE
                messages[b] = (
                    f"periodic solution found (H={tally.H_pt[b]}) but unstable: largest Floquet multiplier "
                    f"|μ| = {m:.6g} > 1"
                )
        return multipliers

    def _floquet(self, numeric: NumericSystem, spectrum: InputSpectrum, x: np.ndarray, H: int) -> np.ndarray:
        """Floquet multipliers ``(B, 2n)`` of the orbits of real harmonics ``x (B, n, 2H+1)``."""
        S = self.floquet_steps or FLOQUET_STEPS
        theta = np.pi * np.arange(2 * S + 1) / S
        k = np.arange(H + 1)[:, None]
        cosT = np.ascontiguousarray(np.cos(k * theta))
        sinT = np.ascontiguousarray(np.sin(k * theta))
        x = np.ascontiguousarray(x)
        Phi = kernels(numeric.size).monodromy(x, spectrum.omega, numeric.Minv, numeric.C, numeric.K, numeric.W,
                                              numeric.coef, numeric.acts, numeric.pd, numeric.pv, numeric.win, H,
                                              cosT, sinT)
        if Phi.shape[-1] == 2:
            return _eigvals_2x2(Phi)
        return np.linalg.eigvals(Phi)


def _eigvals_2x2(A: np.ndarray) -> np.ndarray:
    """Eigenvalues of a stack of real 2×2 matrices ``(B, 2, 2)`` in closed form, shape ``(B, 2)``.

    The larger root is taken on the side of the half-trace that avoids
    cancellation and the smaller one from the determinant, as for a
    quadratic's roots.
    """
    half = 0.5 * (A[:, 0, 0] + A[:, 1, 1])
    det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
    disc = np.sqrt((half * half - det).astype(complex))
    big = np.where((half * disc).real >= 0, half + disc, half - disc)
    with np.errstate(divide="ignore", invalid="ignore"):
        small = np.where(big != 0, det / big, 0.0)
    return np.stack([big, small], axis=1)
