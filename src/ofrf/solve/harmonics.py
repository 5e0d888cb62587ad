"""Fourier representation helpers: real/complex coefficients, synthesis, exact-period projection.

Two conventions are used:

* complex, two-sided: ``q(θ) = Σ_{k=-H..H} Q_k e^{jkθ}``, ``Q_{-k} = conj(Q_k)``;
  arrays hold ``k = 0…H`` (shape ``(..., H+1)``). The amplitude of harmonic
  ``k ≥ 1`` is ``2|Q_k|``; the mean is ``Q_0``.
* real: ``x = [a0, a1, b1, …, aH, bH]`` with
  ``q = a0 + Σ a_k cos kθ + b_k sin kθ`` (used inside the Newton solver).

``θ = ωt``; time derivatives multiply ``Q_k`` by ``(jkω)``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = [
    "fourier_tables",
    "complex_to_real",
    "real_to_complex",
    "synthesize",
    "project",
    "sample_phases",
    "projection_table",
    "synthesis_table",
    "aliasing_free_samples",
]


@lru_cache(maxsize=64)
def fourier_tables(max_harmonic: int, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Tables ``cos(mθ_i), sin(mθ_i)`` for m = 0…max_harmonic, θ_i = 2πi/samples.

    Returns two read-only arrays of shape ``(max_harmonic+1, samples)``.
    """
    theta = sample_phases(samples)
    m = np.arange(max_harmonic + 1)[:, None]
    c, s = np.cos(m * theta), np.sin(m * theta)
    c.flags.writeable = False
    s.flags.writeable = False
    return c, s


def sample_phases(samples: int) -> np.ndarray:
    """Uniform phases ``θ_i = 2πi/N`` over one period, shape ``(N,)``.

    Parameters
    ----------
    samples
        Number of samples ``N`` per period.
    """
    return 2.0 * np.pi * np.arange(samples) / samples


def aliasing_free_samples(harmonics: int, degree: int) -> int:
    """Smallest sample count for which the AFT projection of a degree-``degree``
    polynomial of signals with ``harmonics`` harmonics is exact: ``(d+1)H + 1``.

    (At least ``2H + 2`` and 8.)

    Parameters
    ----------
    harmonics
        Highest harmonic ``H`` of the signals.
    degree
        Largest total degree ``d`` of the polynomial nonlinearity (1 for a linear system).
    """
    return max((max(degree, 1) + 1) * harmonics + 1, 2 * harmonics + 2, 8)


def complex_to_real(Q: np.ndarray) -> np.ndarray:
    """``(..., H+1)`` complex → ``(..., 2H+1)`` real ``[a0, a1, b1, …]``.

    Parameters
    ----------
    Q
        Two-sided complex coefficients for k = 0…H, shape ``(..., H+1)``.
    """
    H = Q.shape[-1] - 1
    x = np.empty(Q.shape[:-1] + (2 * H + 1,))
    x[..., 0] = Q[..., 0].real
    x[..., 1::2] = 2.0 * Q[..., 1:].real
    x[..., 2::2] = -2.0 * Q[..., 1:].imag
    return x


def real_to_complex(x: np.ndarray) -> np.ndarray:
    """``(..., 2H+1)`` real → ``(..., H+1)`` complex.

    Parameters
    ----------
    x
        Real coefficients ``[a0, a1, b1, …, aH, bH]``, shape ``(..., 2H+1)``.
    """
    H = (x.shape[-1] - 1) // 2
    Q = np.empty(x.shape[:-1] + (H + 1,), dtype=complex)
    Q[..., 0] = x[..., 0]
    Q[..., 1:] = 0.5 * (x[..., 1::2] - 1j * x[..., 2::2])
    return Q


def synthesize(Q: np.ndarray, theta: np.ndarray, omega: np.ndarray, order: int = 0) -> np.ndarray:
    """Time samples of ``d^order q / dt^order``.

    Parameters
    ----------
    Q
        Complex coefficients, shape ``(B, n, H+1)``.
    theta
        Phases ``ωt`` (rad), shape ``(N,)``.
    omega
        Fundamental, rad/s, shape ``(B,)``.
    order
        Order of the time derivative (0: ``q``, 1: ``q̇``, 2: ``q̈``).

    Returns
    -------
    numpy.ndarray
        Shape ``(B, N, n)``.
    """
    B, n, K1 = Q.shape
    table = _synthesis_table(K1 - 1, np.asarray(theta, dtype=float).tobytes(), order)  # (2(H+1), N)
    # Re(Σ w_k (jk)^d Q_k e^{jkθ}) with the complex coefficients viewed as interleaved (re, im) pairs
    from ._backend import kernels

    flat = np.ascontiguousarray(Q, dtype=complex).reshape(B * n, K1).view(float)
    y = kernels(B).matmul_rows(flat, table).reshape(B, n, -1)
    if order:
        y *= (np.asarray(omega, dtype=float) ** order)[:, None, None]
    return np.ascontiguousarray(y.transpose(0, 2, 1))


@lru_cache(maxsize=64)
def _synthesis_table(H: int, theta_bytes: bytes, order: int) -> np.ndarray:
    """Rows ``Re, -Im`` of ``w_k (jk)^order e^{jkθ}`` (``w_0 = 1``, else 2), interleaved per ``k``: ``(2(H+1), N)``."""
    theta = np.frombuffer(theta_bytes, dtype=float)
    k = np.arange(H + 1)
    t = (np.where(k == 0, 1.0, 2.0) * (1j * k) ** order)[:, None] * np.exp(1j * np.outer(k, theta))
    table = np.empty((2 * (H + 1), theta.size))
    table[0::2] = t.real
    table[1::2] = -t.imag
    table.flags.writeable = False
    return table


def synthesis_table(H: int, N: int) -> np.ndarray:
    """Synthesis rows ``Re, -Im`` of ``w_k e^{jkθ_i}`` (``w_0 = 1``, else 2) at ``θ_i = 2πi/N``: ``(2(H+1), N)``.

    ``Σ_k Re(Q_k) row_{2k} + Im(Q_k) row_{2k+1}`` is the signal of the
    two-sided coefficients ``Q_k``, k = 0…H (read-only, cached).

    Parameters
    ----------
    H
        Highest harmonic.
    N
        Samples per period.
    """
    return _synthesis_table(H, sample_phases(N).tobytes(), 0)


@lru_cache(maxsize=64)
def projection_table(H: int, N: int) -> np.ndarray:
    """Columns ``cos kθ_i / N, -sin kθ_i / N`` interleaved per ``k`` at ``θ_i = 2πi/N``: ``(N, 2(H+1))``.

    A row of ``N`` samples times this table gives the complex coefficients
    k = 0…H as interleaved ``(re, im)`` pairs (read-only, cached).

    Parameters
    ----------
    H
        Highest harmonic.
    N
        Samples per period.
    """
    c, s = fourier_tables(H, N)
    table = np.empty((N, 2 * (H + 1)))
    table[:, 0::2] = c.T / N
    table[:, 1::2] = -s.T / N
    table.flags.writeable = False
    return table


def project(y: np.ndarray, harmonics: int, axis: int = -1) -> np.ndarray:
    """Complex coefficients k = 0…H of uniformly sampled periodic data.

    The samples must cover exactly one period (``N`` points at ``θ_i = 2πi/N``);
    the projection is then exact for band-limited signals and spectrally
    accurate for smooth ones (no windowing, no leakage).

    Parameters
    ----------
    y
        Samples, the period along ``axis``.
    harmonics
        Highest harmonic ``H`` returned (``H < N/2``).
    axis
        Axis of ``y`` that holds the ``N`` samples of the period.

    Returns
    -------
    numpy.ndarray
        Complex coefficients, the sample axis replaced by ``H+1`` harmonics
        (moved to the last position).
    """
    y = np.moveaxis(np.asarray(y, dtype=float), axis, -1)
    N = y.shape[-1]
    if 2 * harmonics >= N:
        raise ValueError(f"{N} samples per period resolve harmonics below {N // 2}, asked for {harmonics}")
    # (1/N) Σ y_i e^{-jkθ_i} as one real matrix product whose (re, im) columns are read as complex numbers
    # (many short transforms: faster than an FFT call)
    from ._backend import kernels

    flat = np.ascontiguousarray(y.reshape(-1, N))
    out = kernels(y.shape[0] if y.ndim > 1 else 1).matmul_rows(flat, projection_table(harmonics, N)).view(complex)
    return out.reshape(y.shape[:-1] + (harmonics + 1,))
