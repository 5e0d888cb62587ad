"""Output signals from state samples (shared by every steady-state method)."""

from __future__ import annotations

import numpy as np

from ..excitation.signals import InputSpectrum
from ..model.numeric import NumericSystem
from ._kernels import (
    harmonic_acceleration,
    nonlinear_forces_batch,
    output_combination,
    output_kernel,
    term_values,
)
from .harmonics import project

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
    return nonlinear_forces_batch(np.ascontiguousarray(q), np.ascontiguousarray(dq), numeric.W, numeric.coef,
                                  numeric.acts, numeric.pd, numeric.pv, numeric.win)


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
            u[d] = spectrum.samples(theta, d)
    acc = np.zeros_like(q) if solve_acc else np.ascontiguousarray(ddq, dtype=float)
    Minv = numeric.Minv if solve_acc else numeric.M
    y = output_kernel(
        np.ascontiguousarray(q), np.ascontiguousarray(dq), acc, u, numeric.W, numeric.coef, numeric.acts, numeric.pd,
        numeric.pv, numeric.win, numeric.out_q, numeric.out_dq, numeric.out_ddq, numeric.out_u, numeric.out_terms, Minv,
        numeric.C, numeric.K, numeric.forcing, solve_acc,
    )
    return y, acc


def output_harmonics(numeric: NumericSystem, spectrum: InputSpectrum, H: int, Q: np.ndarray, dQ: np.ndarray,
                     ddQ: np.ndarray | None, theta: np.ndarray, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Harmonics k = 0…H of every output.

    An output is linear in ``q, q̇, q̈``, the inputs and the term values, so
    its harmonics are the same combination of theirs: only the nonlinear
    terms are evaluated at the samples and projected. The result equals the
    projection of :func:`output_samples` (projection is linear) without
    forming every output at every sample.

    Parameters
    ----------
    numeric, spectrum
        Evaluated model arrays and input harmonics for a batch of ``B`` points.
    H
        Highest harmonic returned (``2H < N``).
    Q, dQ, ddQ
        Complex harmonics of ``q, q̇, q̈``, shape ``(B, n, H+1)``; ``ddQ = None``
        takes them from the equations of motion (time-domain samples).
    theta, q, dq
        Phases (rad, ``(N,)``, one period) and the states there, ``(B, N, n)``.

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(B, no, H+1)``.
    """
    T = project(term_values(np.ascontiguousarray(q), np.ascontiguousarray(dq), numeric.W, numeric.coef,
                            numeric.pd, numeric.pv, numeric.win), H, axis=2)  # (B, nt, H+1)
    Q, dQ = np.ascontiguousarray(Q, dtype=complex), np.ascontiguousarray(dQ, dtype=complex)
    if ddQ is None:
        ddQ = harmonic_acceleration(np.ascontiguousarray(spectrum.forcing_coefficients(numeric, H)), Q, dQ, T,
                                    numeric.C, numeric.K, numeric.acts, numeric.Minv)
    m = spectrum.U.shape[1]
    UD = np.zeros((3, numeric.size, m, H + 1), dtype=complex)
    for d in range(3):
        if numeric.out_u[:, :, d].any():
            UD[d] = spectrum.derivative_coefficients(H, d)
    return output_combination(Q, dQ, np.ascontiguousarray(ddQ, dtype=complex), T, UD, numeric.out_q,
                              numeric.out_dq, numeric.out_ddq, numeric.out_terms, numeric.out_u)
