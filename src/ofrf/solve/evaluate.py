"""Output signals from state samples (shared by every steady-state method)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..excitation.signals import InputSpectrum
from ..model.numeric import NumericSystem
from ._backend import kernels

#: samples of a record that count as one batch point when the kernels' copy is chosen (see ._backend): a
#: steady-state point is evaluated at some tens to hundreds of samples, a ride's record at thousands
SAMPLES_PER_POINT = 512
from .forcing import input_samples
from .harmonics import aliasing_free_samples, synthesis_table

__all__ = ["output_samples", "output_harmonics", "nonlinear_forces"]


def nonlinear_forces(numeric: NumericSystem, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Generalised nonlinear forces at samples; ``q, dq`` and the result have shape ``(B, N, n)``.

    Parameters
    ----------
    numeric
        Evaluated model arrays for a batch of ``B`` points.
    q, dq
        Displacements and velocities of the dofs at ``N`` samples (m, m/s for translational dofs),
        shape ``(B, N, n)``.
    """
    # (a long record of one point is a large batch: every SAMPLES_PER_POINT samples count as a point)
    return kernels(q.shape[0] * max(1, q.shape[1] // SAMPLES_PER_POINT)).nonlinear_forces_batch(np.ascontiguousarray(q), np.ascontiguousarray(dq),
                                                        numeric.W, numeric.coef, numeric.acts, numeric.pd,
                                                        numeric.pv, numeric.win)


def output_samples(numeric: NumericSystem, spectrum: InputSpectrum, theta: np.ndarray, q: np.ndarray,
                   dq: np.ndarray, ddq: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Every output at the phases ``theta``.

    Parameters
    ----------
    numeric
        Evaluated model arrays for a batch of ``B`` points.
    spectrum
        The inputs' harmonic content for the same batch.
    theta
        Phases ``ωt`` of the samples, rad, shape ``(N,)``.
    q, dq
        States at the samples, shape ``(B, N, n)``.
    ddq
        Accelerations at the samples; ``None`` to obtain them from the
        equations of motion (time-domain samples).

    Returns
    -------
    y : numpy.ndarray
        Outputs, shape ``(B, no, N)``.
    ddq : numpy.ndarray
        The accelerations used, shape ``(B, N, n)``.
    """
    solve_acc = ddq is None
    # u and its derivatives, (3, B, N, m); orders that neither an output nor the forcing uses stay zero
    u = np.zeros((3, numeric.size, np.size(theta), spectrum.U.shape[1]))
    for d in range(3):
        if numeric.out_u[:, :, d].any() or (solve_acc and numeric.forcing[:, d].any()):
            u[d] = input_samples(spectrum, theta, d)
    acc = np.zeros_like(q) if solve_acc else np.ascontiguousarray(ddq, dtype=float)
    Minv = numeric.Minv if solve_acc else numeric.M
    y = kernels(numeric.size * max(1, np.size(theta) // SAMPLES_PER_POINT)).output_kernel(
        np.ascontiguousarray(q), np.ascontiguousarray(dq), acc, u, numeric.W, numeric.coef, numeric.acts, numeric.pd,
        numeric.pv, numeric.win, numeric.out_q, numeric.out_dq, numeric.out_ddq, numeric.out_u, numeric.out_terms, Minv,
        numeric.C, numeric.K, numeric.forcing, solve_acc,
    )
    return y, acc


def output_harmonics(numeric: NumericSystem, spectrum: InputSpectrum, H: int, *, Q: np.ndarray | None = None,
                     samples: np.ndarray | None = None,
                     outputs: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Harmonics k = 0…H of the dofs and of every output, from HB harmonics or time-domain samples.

    An output is linear in ``q, q̇, q̈``, the inputs and the term values, so
    its harmonics are the same combination of theirs: only the nonlinear
    terms are evaluated at samples and projected (one compiled pass per point,
    :func:`~._kernels.spectral_outputs`). The result equals the projection of
    :func:`output_samples` (projection is linear) without forming every
    output at every sample. The terms and (from time-domain samples) the
    accelerations are only evaluated where an output asked for uses them.

    Parameters
    ----------
    numeric, spectrum
        Evaluated model arrays and input harmonics for a batch of ``B`` points.
    H
        Highest harmonic returned.
    Q
        Complex dof harmonics of a harmonic-balance solution, shape ``(B, n, H'+1)`` with ``H' ≥ H``
        (those above ``H`` are ignored): the terms are sampled at the aliasing-free count for ``H``,
        ``q̇ = jkωQ`` and ``q̈ = −(kω)²Q``.
    samples
        Time-domain states ``(q, q̇)`` at ``θ_i = 2πi/N`` over one exact period, shape ``(B, 2n, N)``
        with ``2H < N``: the dof harmonics are their projection and ``q̈``'s come from the equations of
        motion. Exactly one of ``Q`` and ``samples`` is given.
    outputs
        Indices of the outputs computed, in this order (default: all, in the model's order).

    Returns
    -------
    Q : numpy.ndarray
        Complex dof harmonics, shape ``(B, n, H+1)``.
    Y : numpy.ndarray
        Complex output harmonics, shape ``(B, no, H+1)`` (``no`` outputs computed).
    """
    if (Q is None) == (samples is None):
        raise ValueError("give exactly one of Q and samples")
    B, n = numeric.size, numeric.n
    if samples is not None:
        X = np.ascontiguousarray(samples, dtype=float)
        N = X.shape[-1]
        if 2 * H >= N:
            raise ValueError(f"{N} samples per period resolve harmonics below {N // 2}, asked for {H}")
        Qout = np.empty((B, n, 2 * (H + 1)))
    else:
        X = np.zeros((B, 2 * n, 0))
        N = aliasing_free_samples(H, numeric.max_degree)
        Qout = np.ascontiguousarray(np.asarray(Q)[:, :, :H + 1], dtype=complex).view(float)
    St = synthesis_table(H, N)  # synthesises and projects
    weights = (numeric.out_q, numeric.out_dq, numeric.out_ddq, numeric.out_terms, numeric.out_u)
    if outputs is not None:
        index = np.asarray(outputs, dtype=np.int64)
        weights = tuple(np.ascontiguousarray(w[:, index]) for w in weights)
    out_q, out_dq, out_ddq, out_terms, out_u = weights
    need_acc = samples is not None and bool(np.any(out_ddq != 0.0))
    need_terms = need_acc or bool(np.any(out_terms != 0.0))
    # complex coefficients as interleaved (re, im) pairs inside the kernel
    Y = np.empty((B, out_q.shape[1], 2 * (H + 1)))
    U = np.ascontiguousarray(spectrum.U, dtype=complex).view(float)
    kernels(numeric.size).spectral_outputs(
        X, samples is not None, St, np.asarray(spectrum.omega, dtype=float), U, numeric.forcing, numeric.W,
        numeric.coef, numeric.pd, numeric.pv, numeric.win, numeric.C, numeric.K, numeric.acts, numeric.Minv, out_q,
        out_dq, out_ddq, out_terms, out_u, Qout, Y, need_terms, need_acc)
    return Qout.view(complex), Y.view(complex)
