"""Ride comfort: ISO 2631-1 frequency weightings (Wk, Wd), BS 6841 Wb, weighted RMS, VDV and crest factor.

A weighting is the product of four analogue filters (ISO 2631-1:1997 annex A, parameters as ISO 8041):

- band limiting: 2nd-order Butterworth high-pass at ``f1 = 0.4 Hz`` and low-pass at ``f2 = 100 Hz``;
- acceleration–velocity transition ``(1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)``;
- upward step ``(s² + ω5 s/Q5 + ω5²) / (s² + ω6 s/Q6 + ω6²)`` (Wk, Wb only; from ``(f5/f6)²`` at low
  frequency up to 1);
- a gain ``K`` (1, except Wb: 1.024).

======  =========  =========  =====  ========  =====  ========  =====  =====
name    f3 (Hz)    f4 (Hz)    Q4     f5 (Hz)   Q5     f6 (Hz)   Q6     K
======  =========  =========  =====  ========  =====  ========  =====  =====
Wk      12.5       12.5       0.63   2.37      0.91   3.35      0.91   1
Wd      2.0        2.0        0.63   —         —      —         —      1
Wb      16         16         0.55   2.5       0.9    4         0.95   1.024
======  =========  =========  =====  ========  =====  ========  =====  =====

Examples
--------
>>> round(float(abs(weighting_response("Wk", 4.0))), 3)      # the standard's table: 0.967
0.967
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import OfrfError

__all__ = ["Weighting", "WEIGHTINGS", "weighting_response", "weight_signal", "weighted_rms", "vdv",
           "crest_factor"]


@dataclass(frozen=True, kw_only=True)
class Weighting:
    """Parameters of one frequency weighting (frequencies in Hz; ``None`` = no upward step).

    Parameters
    ----------
    name
        ``"Wk"``, ``"Wd"``, ``"Wb"``.
    f3, f4, q4
        Acceleration–velocity transition.
    f5, q5, f6, q6
        Upward step (``None`` for none).
    gain
        ``K``.
    f1, f2
        Band-limiting corner frequencies (0.4 and 100 Hz).
    """

    name: str
    f3: float
    f4: float
    q4: float
    f5: float | None = None
    q5: float | None = None
    f6: float | None = None
    q6: float | None = None
    gain: float = 1.0
    f1: float = 0.4
    f2: float = 100.0

    def response(self, f: Any) -> np.ndarray:
        """Complex response at frequencies ``f`` (Hz), any shape.

        Parameters
        ----------
        f
            Frequencies, Hz (≥ 0).
        """
        s = 2j * np.pi * np.asarray(f, dtype=float)
        w1, w2, w3, w4 = (2 * np.pi * x for x in (self.f1, self.f2, self.f3, self.f4))
        q = 1 / np.sqrt(2.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            hh = s**2 / (s**2 + w1 * s / q + w1**2)
            hl = w2**2 / (s**2 + w2 * s / q + w2**2)
            ht = (1 + s / w3) / (1 + s / (self.q4 * w4) + (s / w4) ** 2)
            hs = 1.0
            if self.f5 is not None:
                w5, w6 = 2 * np.pi * self.f5, 2 * np.pi * self.f6
                hs = (s**2 + w5 * s / self.q5 + w5**2) / (s**2 + w6 * s / self.q6 + w6**2)
        return self.gain * hh * hl * ht * hs


WEIGHTINGS = {
    "Wk": Weighting(name="Wk", f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91),
    "Wd": Weighting(name="Wd", f3=2.0, f4=2.0, q4=0.63),
    "Wb": Weighting(name="Wb", f3=16.0, f4=16.0, q4=0.55, f5=2.5, q5=0.9, f6=4.0, q6=0.95, gain=1.024),
}
"""ISO 2631-1 Wk (vertical, seated) and Wd (horizontal); BS 6841 Wb (vertical)."""


def _weighting(name: str | Weighting) -> Weighting:
    if isinstance(name, Weighting):
        return name
    try:
        return WEIGHTINGS[name]
    except (KeyError, TypeError):
        raise OfrfError(f"unknown weighting {name!r} (known: {', '.join(WEIGHTINGS)})") from None


def weighting_response(weighting: str | Weighting, f: Any) -> np.ndarray:
    """Complex response of a weighting at ``f`` (Hz).

    Parameters
    ----------
    weighting
        ``"Wk"``, ``"Wd"``, ``"Wb"`` or a :class:`Weighting`.
    f
        Frequencies, Hz, any shape.
    """
    return _weighting(weighting).response(f)


def _signal(a: Any, fs: float) -> np.ndarray:
    x = np.asarray(a, dtype=float)
    if x.ndim not in (1, 2) or x.shape[-1] < 2:
        raise OfrfError(f"signal: expected shape (N,) or (B, N) with N ≥ 2 samples, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise OfrfError("signal: contains NaN or infinite values")
    if not (isinstance(fs, int | float) and np.isfinite(fs) and fs > 0):
        raise OfrfError(f"fs: expected a positive sampling rate in Hz, got {fs!r}")
    return x


def weight_signal(a: Any, fs: float, weighting: str | Weighting = "Wk") -> np.ndarray:
    """The frequency-weighted signal (applied in the frequency domain: exact for a record that is periodic
    over its length, e.g. a steady state over whole periods; otherwise taper or pad the record first).

    Parameters
    ----------
    a
        Acceleration samples, m/s², ``(N,)`` or ``(B, N)``, uniformly spaced.
    fs
        Sampling rate, Hz.
    weighting
        ``"Wk"``, ``"Wd"``, ``"Wb"`` or a :class:`Weighting`.

    Returns
    -------
    numpy.ndarray
        Same shape as ``a``.
    """
    x = _signal(a, fs)
    n = x.shape[-1]
    X = np.fft.rfft(x, axis=-1)
    f = np.fft.rfftfreq(n, d=1.0 / fs)
    W = _weighting(weighting).response(f)
    W[0] = 0.0  # the band-limiting high-pass removes the mean
    return np.fft.irfft(X * W, n=n, axis=-1)


def weighted_rms(a: Any, fs: float, weighting: str | Weighting = "Wk") -> np.ndarray:
    """Frequency-weighted RMS acceleration ``a_w`` (ISO 2631-1 eq. 1), m/s².

    Parameters
    ----------
    a
        Acceleration samples, m/s², ``(N,)`` or ``(B, N)``.
    fs
        Sampling rate, Hz.
    weighting
        As in :func:`weight_signal`.

    Returns
    -------
    numpy.ndarray
        ``()`` or ``(B,)``.
    """
    aw = weight_signal(a, fs, weighting)
    return np.sqrt(np.mean(aw**2, axis=-1))


def vdv(a: Any, fs: float, weighting: str | Weighting | None = "Wk") -> np.ndarray:
    """Vibration dose value ``VDV = (∫ a_w(t)⁴ dt)^{1/4}``, m/s^1.75 — a fourth-power *integral* over the
    record (it grows with exposure time), not a mean.

    Parameters
    ----------
    a
        Acceleration samples, m/s², ``(N,)`` or ``(B, N)``.
    fs
        Sampling rate, Hz.
    weighting
        As in :func:`weight_signal`, or ``None`` for an already weighted signal.

    Returns
    -------
    numpy.ndarray
        ``()`` or ``(B,)``.
    """
    aw = _signal(a, fs) if weighting is None else weight_signal(a, fs, weighting)
    return np.sum(aw**4, axis=-1) ** 0.25 * (1.0 / fs) ** 0.25


def crest_factor(a: Any, fs: float, weighting: str | Weighting | None = "Wk") -> np.ndarray:
    """Crest factor of the weighted signal: peak ``|a_w|`` over its RMS (ISO 2631-1 §6.2.1; above 9 the RMS
    method underestimates, use VDV).

    Parameters
    ----------
    a
        Acceleration samples, m/s², ``(N,)`` or ``(B, N)``.
    fs
        Sampling rate, Hz.
    weighting
        As in :func:`vdv`.
    """
    aw = _signal(a, fs) if weighting is None else weight_signal(a, fs, weighting)
    return np.max(np.abs(aw), axis=-1) / np.sqrt(np.mean(aw**2, axis=-1))
