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

A record is weighted in one of three ways (``method=``):

- ``"filter"``: the ISO 8041 time-domain realisation, a causal digital filter run from the record's first
  sample with zero initial state (a record that starts at rest). Each analogue section becomes a biquad by
  the bilinear transform prewarped at the section's corner frequency, or at ``fs/50`` if that is lower
  (:data:`PREWARP_LIMIT`: the 100-Hz band limit, whose phase then stays right at a ride's frequencies).
  Measured against the analogue response (complex, phase included): within 3.4·10⁻⁴ up to 10 Hz and
  1.4·10⁻³ up to 20 Hz at ``fs = 1 kHz``, 4.5·10⁻⁴ up to 20 Hz at 2 kHz; it departs near the band limit
  (1.1 % at 50 Hz, 1 kHz). It needs
  ``fs ≥ 10 f2`` (:data:`FILTER_FS_FACTOR`), 1 kHz.
- ``"padded"``: the same linear filtering in the frequency domain, the record padded with zeros for the
  weighting's memory (:data:`WEIGHTING_DECAY`) so nothing wraps around: the exact analogue response at
  every frequency of the record, for any ``fs`` (the independent check of ``"filter"``).
- ``"fft"``: circular, over the record as one period — exact only for a record of whole periods of a
  periodic signal (a steady state), wrong at the ends of any other.

``"auto"`` (the default) is ``"filter"`` where ``fs`` allows it and ``"padded"`` below.

Examples
--------
>>> round(float(abs(weighting_response("Wk", 4.0))), 3)      # the standard's table: 0.967
0.967
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import math

import numpy as np

from ..errors import OfrfError

__all__ = ["Weighting", "WEIGHTINGS", "FILTER_FS_FACTOR", "WEIGHTING_DECAY", "WEIGHTING_METHODS",
           "weighting_response", "weight_signal", "weighted_rms", "vdv", "crest_factor"]

#: the time-domain filter needs ``fs ≥ FILTER_FS_FACTOR · f2`` (the band-limiting corner, 100 Hz)
FILTER_FS_FACTOR = 10.0
#: a section is prewarped at its corner, or at this fraction of ``fs`` if lower (the 100-Hz band limit: its
#: phase then stays exact at the low frequencies that carry a ride's acceleration)
PREWARP_LIMIT = 0.02
#: decay rate of the weightings' slowest pole, 1/s: the 0.4-Hz Butterworth high-pass, ``2π·0.4/√2``
WEIGHTING_DECAY = 2 * math.pi * 0.4 / math.sqrt(2)
#: how a record is weighted (see the module's text)
WEIGHTING_METHODS = ("auto", "filter", "padded", "fft")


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
        out = np.full(s.shape, complex(self.gain))
        with np.errstate(divide="ignore", invalid="ignore"):
            for (b2, b1, b0), (a2, a1, a0), _ in self.sections():
                out = out * ((b2 * s + b1) * s + b0) / ((a2 * s + a1) * s + a0)
        return out

    def sections(self) -> list[tuple[tuple[float, float, float], tuple[float, float, float], float]]:
        """The analogue sections ``(b, a, f)``: numerator and denominator coefficients of ``s²``, ``s``,
        ``1`` and the corner frequency (Hz) each is prewarped at.

        Examples
        --------
        >>> [round(f, 2) for _, _, f in WEIGHTINGS["Wk"].sections()]
        [0.4, 100.0, 12.5, 3.35]
        """
        w1, w2, w3, w4 = (2 * math.pi * x for x in (self.f1, self.f2, self.f3, self.f4))
        r2 = math.sqrt(2.0)
        out = [((1.0, 0.0, 0.0), (1.0, w1 * r2, w1**2), self.f1),
               ((0.0, 0.0, w2**2), (1.0, w2 * r2, w2**2), self.f2),
               ((0.0, w4**2 / w3, w4**2), (1.0, w4 / self.q4, w4**2), self.f4)]
        if self.f5 is not None:
            w5, w6 = 2 * math.pi * self.f5, 2 * math.pi * self.f6  # type: ignore[operator]
            out.append(((1.0, w5 / self.q5, w5**2), (1.0, w6 / self.q6, w6**2), float(self.f6)))  # type: ignore
        return out

    def sos(self, fs: float) -> np.ndarray:
        """Second-order sections of the digital filter at ``fs`` (Hz), ``(S, 6)`` as :func:`scipy.signal.sosfilt`
        takes them: each analogue section by the bilinear transform prewarped at its corner frequency, the
        gain ``K`` in the first.

        Parameters
        ----------
        fs
            Sampling rate, Hz (at least :data:`FILTER_FS_FACTOR` × ``f2``).
        """
        from scipy.signal import bilinear

        if not fs >= FILTER_FS_FACTOR * self.f2:
            raise OfrfError(f"fs: the time-domain {self.name} filter needs a sampling rate of at least "
                            f"{FILTER_FS_FACTOR:g} × {self.f2:g} Hz, got {fs:g} Hz; use method='padded'")
        rows = []
        for b, a, f in self.sections():
            w = 2 * math.pi * min(f, PREWARP_LIMIT * fs)
            c = w / math.tan(w / (2 * fs))  # (s = c (z − 1)/(z + 1) maps s = jw to z = e^{jw/fs})
            bz, az = bilinear(np.trim_zeros(np.array(b), "f"), np.array(a), fs=c / 2)
            bz = np.concatenate([np.zeros(3 - bz.size), bz])
            rows.append(np.concatenate([bz / az[0], az / az[0]]))
        out = np.array(rows)
        out[0, :3] *= self.gain
        return out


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


def weight_signal(a: Any, fs: float, weighting: str | Weighting = "Wk", *, method: str = "auto") -> np.ndarray:
    """The frequency-weighted signal.

    Parameters
    ----------
    a
        Acceleration samples, m/s², ``(N,)`` or ``(B, N)``, uniformly spaced (a record that starts at rest for
        ``"filter"`` and ``"padded"``: the filter starts from zero).
    fs
        Sampling rate, Hz.
    weighting
        ``"Wk"``, ``"Wd"``, ``"Wb"`` or a :class:`Weighting`.
    method
        ``"auto"``, ``"filter"``, ``"padded"`` or ``"fft"`` (see the module's text).

    Returns
    -------
    numpy.ndarray
        Same shape as ``a``.

    Examples
    --------
    >>> fs = 1000.0
    >>> t = np.arange(int(20 * fs)) / fs
    >>> a = np.sin(2 * np.pi * 4.0 * t) * (t < 10.25)        # a 4-Hz sine that stops: not periodic
    >>> x, y = (weight_signal(a, fs, "Wk", method=m) for m in ("filter", "padded"))
    >>> bool(np.abs(x - y).max() < 1e-3 * np.abs(y).max())
    True
    """
    x = _signal(a, fs)
    w = _weighting(weighting)
    if method not in WEIGHTING_METHODS:
        raise OfrfError(f"method: expected one of {', '.join(WEIGHTING_METHODS)}, got {method!r}")
    if method == "auto":
        method = "filter" if fs >= FILTER_FS_FACTOR * w.f2 else "padded"
    if method == "filter":
        from scipy.signal import sosfilt

        return sosfilt(w.sos(fs), x, axis=-1)
    n = x.shape[-1]
    # (padded: zeros for the memory of the slowest pole, down to 1e-10 of its size, so nothing wraps around)
    size = n if method == "fft" else n + int(math.ceil(math.log(1e10) / WEIGHTING_DECAY * fs))
    X = np.fft.rfft(x, n=size, axis=-1)
    f = np.fft.rfftfreq(size, d=1.0 / fs)
    W = w.response(f)
    W[0] = 0.0  # the band-limiting high-pass removes the mean
    return np.fft.irfft(X * W, n=size, axis=-1)[..., :n]


def weighted_rms(a: Any, fs: float, weighting: str | Weighting = "Wk", *, method: str = "auto") -> np.ndarray:
    """Frequency-weighted RMS acceleration ``a_w`` (ISO 2631-1 eq. 1), m/s².

    Parameters
    ----------
    a
        Acceleration samples, m/s², ``(N,)`` or ``(B, N)``.
    fs
        Sampling rate, Hz.
    weighting, method
        As in :func:`weight_signal`.

    Returns
    -------
    numpy.ndarray
        ``()`` or ``(B,)``.
    """
    aw = weight_signal(a, fs, weighting, method=method)
    return np.sqrt(np.mean(aw**2, axis=-1))


def vdv(a: Any, fs: float, weighting: str | Weighting | None = "Wk", *, method: str = "auto") -> np.ndarray:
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
    method
        As in :func:`weight_signal`.

    Returns
    -------
    numpy.ndarray
        ``()`` or ``(B,)``.
    """
    aw = _signal(a, fs) if weighting is None else weight_signal(a, fs, weighting, method=method)
    return np.sum(aw**4, axis=-1) ** 0.25 * (1.0 / fs) ** 0.25


def crest_factor(a: Any, fs: float, weighting: str | Weighting | None = "Wk", *, method: str = "auto") -> np.ndarray:
    """Crest factor of the weighted signal: peak ``|a_w|`` over its RMS (ISO 2631-1 §6.2.1; above 9 the RMS
    method underestimates, use VDV).

    Parameters
    ----------
    a
        Acceleration samples, m/s², ``(N,)`` or ``(B, N)``.
    fs
        Sampling rate, Hz.
    weighting, method
        As in :func:`vdv`.
    """
    aw = _signal(a, fs) if weighting is None else weight_signal(a, fs, weighting, method=method)
    return np.max(np.abs(aw), axis=-1) / np.sqrt(np.mean(aw**2, axis=-1))
