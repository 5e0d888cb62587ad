"""What the inputs do: their harmonics and samples, and the generalised forcing of the dofs per harmonic.

An :class:`~ofrf.excitation.InputSpectrum` is plain data (the fundamental ``ω`` and the two-sided
coefficients ``U_k`` of every input); the solvers derive from it, with the model's arrays, what they
need: the coefficients of the inputs' time derivatives, the generalised forcing
``B0 u + B1 u̇ + B2 ü`` of every dof harmonic by harmonic, and the inputs at sample phases.
"""

from __future__ import annotations

import numpy as np

from ..excitation.signals import InputSpectrum
from ..model.numeric import NumericSystem
from .harmonics import synthesize

__all__ = ["input_derivative_coefficients", "forcing_coefficients", "input_samples"]


def input_derivative_coefficients(spectrum: InputSpectrum, H: int, order: int) -> np.ndarray:
    """Coefficients of ``d^order u/dt^order`` for k = 0…H, shape ``(B, m, H+1)``.

    Parameters
    ----------
    spectrum
        The inputs' harmonic content for a batch of ``B`` points (``m`` inputs).
    H
        Highest harmonic returned (harmonics above the input's ``K`` are zero).
    order
        Order of the time derivative (0: ``u``, 1: ``u̇``, 2: ``ü``).

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(B, m, H+1)``, in the input's unit times ``s^-order``.
    """
    B, m, K1 = spectrum.U.shape
    out = np.zeros((B, m, H + 1), dtype=complex)
    kk = min(H + 1, K1)
    jk = np.ones(kk, dtype=complex)
    for _ in range(order):  # (jk)^order ω^order by repeated products (exact for integer k)
        jk = jk * (1j * np.arange(kk))
    w = spectrum.omega**order if order else None
    # harmonic by harmonic: every operation runs along the batch (numpy is slow on short trailing axes)
    for k in range(kk):
        if jk[k] != 0:
            out[:, :, k] = spectrum.U[:, :, k] * jk[k]
            if w is not None:
                out[:, :, k] *= w[:, None]
    return out


def forcing_coefficients(spectrum: InputSpectrum, numeric: NumericSystem, H: int) -> np.ndarray:
    """Generalised forcing ``B0 u + B1 u̇ + B2 ü`` per dof, k = 0…H, shape ``(B, n, H+1)``.

    Parameters
    ----------
    spectrum
        The inputs' harmonic content for a batch of ``B`` points.
    numeric
        Evaluated model arrays for the same batch (``forcing`` of shape ``(B, 3, n, m)``).
    H
        Highest harmonic returned.

    Returns
    -------
    numpy.ndarray
        Complex two-sided coefficients of the force on every dof (N for a translational dof),
        shape ``(B, n, H+1)``.
    """
    B, _, n, m = numeric.forcing.shape
    total = np.zeros((B, n, H + 1), dtype=complex)
    kk = min(H + 1, spectrum.U.shape[2])
    for order in range(3):
        Bd = numeric.forcing[:, order]  # (B, n, m)
        if not Bd.any():
            continue
        coeff = input_derivative_coefficients(spectrum, H, order)  # (B, m, H+1)
        for j in range(m):
            for k in range(kk):  # (along the batch, as above)
                total[:, :, k] += Bd[:, :, j] * coeff[:, j, k, None]
    return total


def input_samples(spectrum: InputSpectrum, theta: np.ndarray, order: int = 0) -> np.ndarray:
    """``d^order u/dt^order`` at phases ``theta = ωt`` (rad), shape ``(B, N, m)``.

    Parameters
    ----------
    spectrum
        The inputs' harmonic content for a batch of ``B`` points (``m`` inputs).
    theta
        Phases ``ωt``, rad, shape ``(N,)``.
    order
        Order of the time derivative (0: ``u``, 1: ``u̇``, 2: ``ü``).

    Returns
    -------
    numpy.ndarray
        Real samples, shape ``(B, N, m)``.
    """
    # the inputs' coefficients are harmonics like any others: (B, m, K+1) → samples (B, N, m)
    return synthesize(spectrum.U, np.asarray(theta, dtype=float), spectrum.omega, order)
