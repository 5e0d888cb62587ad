"""Output signals from state samples (shared by every steady-state method)."""

from __future__ import annotations

import numpy as np

from ..excitation.signals import InputSpectrum
from ..model.numeric import NumericSystem
from ._kernels import sample_terms

__all__ = ["output_samples", "accelerations"]


def _terms(numeric: NumericSystem, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return sample_terms(
        np.ascontiguousarray(q), np.ascontiguousarray(dq), numeric.W, numeric.coef, numeric.pd, numeric.pv,
        numeric.acts,
    )


def accelerations(numeric: NumericSystem, spectrum: InputSpectrum, theta: np.ndarray, q: np.ndarray,
                  dq: np.ndarray) -> np.ndarray:
    """``q̈`` from the equations of motion at phases ``theta``; ``q, dq`` of shape ``(B, N, n)``."""
    _, force = _terms(numeric, q, dq)
    rhs = -force
    for order in range(3):
        u = spectrum.samples(theta, order)  # (B, N, m)
        rhs += np.einsum("bnm,bsm->bsn", numeric.forcing[:, order], u)
    rhs -= np.einsum("bij,bsj->bsi", numeric.C, dq) + np.einsum("bij,bsj->bsi", numeric.K, q)
    return np.linalg.solve(numeric.M[:, None], rhs[..., None])[..., 0]


def output_samples(numeric: NumericSystem, spectrum: InputSpectrum, theta: np.ndarray, q: np.ndarray,
                   dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """Every output at the phases ``theta``.

    Parameters
    ----------
    q, dq, ddq
        States at the samples, shape ``(B, N, n)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(B, no, N)``.
    """
    vals, _ = _terms(numeric, q, dq)
    y = (
        np.einsum("bon,bsn->bos", numeric.out_q, q)
        + np.einsum("bon,bsn->bos", numeric.out_dq, dq)
        + np.einsum("bon,bsn->bos", numeric.out_ddq, ddq)
        + np.einsum("bot,bst->bos", numeric.out_terms, vals)
    )
    for order in range(3):
        if np.any(numeric.out_u[:, :, order]):
            y += np.einsum("bom,bsm->bos", numeric.out_u[:, :, order], spectrum.samples(theta, order))
    return y
