"""Road profiles: the Adams sine road (.rdf), ISO 8608 random roads, bumps and potholes; vehicle speed.

A road is a profile ``z(x)`` (m) along the travelled distance ``x`` (m), with a left and a right track.
:func:`wheel_inputs` turns a road and a speed profile into the displacement under each wheel over time,
the rear wheels following the front ones one wheelbase later.

ISO 8608 (2016) describes a road by its displacement PSD ``Gd(n) = Gd(n0) (n/n0)^(−w)``, ``n`` the spatial
frequency (cycles/m), ``n0 = 0.1 cycle/m``, waviness ``w = 2``; classes A–H have geometric-mean
``Gd(n0)`` = 16, 64, 256, 1024, 4096, 16384, 65536, 262144 × 10⁻⁶ m³. In the angular convention
(``Ω = 2πn`` rad/m) the same road has ``Φ(Ω) = Gd(n)/(2π)`` (m³/rad) with ``Ω0 = 1 rad/m``:
``Φ(Ω0) = Gd(n0)·(n0/(Ω0/2π))^w / (2π)``. :func:`iso8608_psd` gives both; the profiles are the same.

Examples
--------
>>> road = SineRoad(amplitude=0.05, wavelength=2.5, start=1.0)
>>> float(road.profile(1.0 + 2.5 / 4)[0])
0.05
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..errors import ModelError, OfrfError

__all__ = ["THESIS_ROAD", "SineRoad", "RandomRoad", "Bump", "ISO8608_CLASSES", "iso8608_psd", "iso8608_road",
           "grid_profile_and_slope", "road_psd", "ProfileRoad", "read_road_csv", "ROAD_CSV_COLUMNS", "ROAD_CSV_LIMIT",
           "read_rdf", "RDF_PARAMETERS", "RoadSampler", "RoadTiming", "profile_and_slope",
           "SpeedProfile", "wheel_inputs"]

THESIS_ROAD = Path(__file__).resolve().parent.parent / "data" / "thesis_sine_road.rdf"
"""The thesis's Adams road file (appendix F: 2-D sine road, 50 mm, 2.5 m waves from x = 1 m), shipped."""

ISO8608_CLASSES = {c: 16e-6 * 4**i for i, c in enumerate("ABCDEFGH")}
"""Class → geometric-mean ``Gd(n0)``, m³ (n0 = 0.1 cycle/m)."""
N0 = 0.1  # cycle/m


@dataclass(frozen=True)
class RoadTiming:
    """What kind of input a road is, for the settling of a ride (:mod:`ofrf.vehicle.settling`).

    Attributes
    ----------
    kind
        ``"periodic"`` (a sine road: the ride settles to a periodic response), ``"random"`` (a stationary
        random profile: it settles to a stationary response) or ``"event"`` (a bump or pothole on a flat
        road: a transient that decays).
    onset
        Distance from which the road excites the car, m.
    wavelength
        Period of a periodic road, m (else ``None``).
    end
        Distance where an event ends, m (else ``None``).
    """

    kind: Literal["periodic", "random", "event"]
    onset: float = 0.0
    wavelength: float | None = None
    end: float | None = None


class _Road:
    """Shared interface: ``profile(x, track)`` in m, and ``timing()``."""

    mu: float = 1.0

    def timing(self) -> RoadTiming:  # pragma: no cover
        """The road's :class:`RoadTiming` (overridden)."""
        raise NotImplementedError

    def profile(self, x: Any, track: Literal["left", "right"] = "left") -> np.ndarray:  # pragma: no cover
        """Height ``z(x)``, m (overridden).

        Parameters
        ----------
        x
            Distance along the road, m.
        track
            ``"left"`` or ``"right"``.
        """
        raise NotImplementedError

    def __add__(self, other: _Road) -> _Road:
        return _Sum((self, other))


@dataclass(frozen=True)
class _Sum(_Road):
    parts: tuple[_Road, ...]

    def profile(self, x: Any, track: Literal["left", "right"] = "left") -> np.ndarray:
        return sum(p.profile(x, track) for p in self.parts)  # type: ignore[return-value]

    def timing(self) -> RoadTiming:
        """Periodic if every part is, with one wavelength; an event if every part is an event (or flat);
        random otherwise (a stationary part, or sines of several wavelengths)."""
        parts = [p.timing() for p in self.parts]
        onset = min(t.onset for t in parts)
        if all(t.kind == "event" for t in parts):
            return RoadTiming("event", onset, end=max(t.end or t.onset for t in parts))
        waves = {t.wavelength for t in parts if t.kind == "periodic"}
        if all(t.kind == "periodic" for t in parts) and len(waves) == 1:
            return RoadTiming("periodic", max(t.onset for t in parts), wavelength=waves.pop())
        return RoadTiming("random", onset)


@dataclass(frozen=True)
class SineRoad(_Road):
    """``z = offset + amplitude · sin(2π (x − start)/wavelength)`` for ``x ≥ start``, ``offset`` before (both
    tracks).

    Parameters
    ----------
    amplitude
        m.
    wavelength
        m.
    start
        Distance where the sine begins, m.
    offset
        Height of the road, m.
    mu
        Friction coefficient (for tyre models).
    """

    amplitude: float
    wavelength: float
    start: float = 0.0
    offset: float = 0.0
    mu: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.amplitude) and self.amplitude >= 0):
            raise ModelError(f"sine road: amplitude must be ≥ 0 m, got {self.amplitude}")
        if not (math.isfinite(self.wavelength) and self.wavelength > 0):
            raise ModelError(f"sine road: wavelength must be > 0 m, got {self.wavelength}")

    def profile(self, x: Any, track: Literal["left", "right"] = "left") -> np.ndarray:
        """Height, m.

        Parameters
        ----------
        x
            Distance, m (any shape).
        track
            Ignored (both tracks are the same).
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        s = self.amplitude * np.sin(2 * np.pi * (x - self.start) / self.wavelength)
        return self.offset + np.where(x >= self.start, s, 0.0)

    def timing(self) -> RoadTiming:
        """Periodic with the sine's wavelength from ``start``."""
        return RoadTiming("periodic", self.start, wavelength=self.wavelength)


@dataclass(frozen=True)
class Bump(_Road):
    """A cosine bump (``height > 0``) or pothole (``height < 0``) of ``length`` starting at ``start``.

    Parameters
    ----------
    height
        m (negative: a pothole).
    length
        m.
    start
        m.
    tracks
        ``"both"``, ``"left"`` or ``"right"``.
    """

    height: float
    length: float
    start: float = 0.0
    tracks: Literal["both", "left", "right"] = "both"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length) and self.length > 0):
            raise ModelError(f"bump: length must be > 0 m, got {self.length}")
        if self.tracks not in ("both", "left", "right"):
            raise ModelError(f"bump: tracks must be both, left or right, got {self.tracks!r}")

    def profile(self, x: Any, track: Literal["left", "right"] = "left") -> np.ndarray:
        """Height, m.

        Parameters
        ----------
        x
            Distance, m.
        track
            ``"left"`` or ``"right"``.
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        if self.tracks != "both" and track != self.tracks:
            return np.zeros_like(x)
        u = (x - self.start) / self.length
        return np.where((u >= 0) & (u <= 1), 0.5 * self.height * (1 - np.cos(2 * np.pi * u)), 0.0)

    def timing(self) -> RoadTiming:
        """An event from ``start`` to ``start + length``."""
        return RoadTiming("event", self.start, end=self.start + self.length)


@dataclass(frozen=True, kw_only=True)
class RandomRoad(_Road):
    """A random profile as a sum of cosines (spectral synthesis), evaluated exactly at any ``x`` (smooth: the
    integrator is not slowed down by interpolation kinks).

    Attributes
    ----------
    x
        Sample grid, m, ``(N,)``; ``left``, ``right`` the profile on it, m (for inspection and statistics).
    n, amplitude, phase
        Spatial frequencies (cycle/m, ``(k,)``), cosine amplitudes (m, ``(k,)``) and phases (rad, ``(2, k)``:
        the left track's and an independent set).
    coherence
        The right track is ``c·left + sqrt(1 − c²)·independent``.
    road_class, gd_n0, seed
        ISO 8608 class, ``Gd(n0)`` (m³) and the seed of the phases.
    period
        The length after which the road repeats, m, when its spatial frequencies are the harmonics
        ``k/period`` (:func:`iso8608_road` with ``period=``); else ``None`` (log-spaced, not periodic).
    """

    x: np.ndarray = field(repr=False)
    left: np.ndarray = field(repr=False)
    right: np.ndarray = field(repr=False)
    n: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    amplitude: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    phase: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    coherence: float = 0.0
    road_class: str = ""
    gd_n0: float = 0.0
    seed: int = 0
    mu: float = 1.0
    period: float | None = None

    def timing(self) -> RoadTiming:
        """Random (stationary) from the start; periodic with :attr:`period` when the road repeats."""
        if self.period is not None:
            return RoadTiming("periodic", 0.0, wavelength=self.period)
        return RoadTiming("random", 0.0)

    def _track(self, x: np.ndarray, j: int) -> np.ndarray:
        arg = 2 * np.pi * self.n[:, None] * x.reshape(1, -1) + self.phase[j][:, None]
        return (self.amplitude[:, None] * np.cos(arg)).sum(axis=0).reshape(x.shape)

    def profile(self, x: Any, track: Literal["left", "right"] = "left") -> np.ndarray:
        """Height, m.

        Parameters
        ----------
        x
            Distance, m.
        track
            ``"left"`` or ``"right"``.
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        left = self._track(x, 0)
        if track == "left" or self.coherence == 1.0:
            return left
        return self.coherence * left + math.sqrt(1 - self.coherence**2) * self._track(x, 1)

    def profile_and_slope(self, x: Any, track: Literal["left", "right"] = "left") -> tuple[np.ndarray, np.ndarray]:
        """Height (m) and slope ``dz/dx`` at ``x``, exactly (both from one complex exponential per cosine).

        Parameters
        ----------
        x
            Distance, m (1-D).
        track
            ``"left"`` or ``"right"``.
        """
        x = np.atleast_1d(np.asarray(x, dtype=float)).reshape(-1)

        def one(j: int) -> tuple[np.ndarray, np.ndarray]:
            e = np.exp(1j * (2 * np.pi * self.n[:, None] * x[None, :] + self.phase[j][:, None]))
            return self.amplitude @ e.real, -(self.amplitude * 2 * np.pi * self.n) @ e.imag

        return self._mix(one, track)

    def on_grid(self, x0: float, dx: float, count: int,
                track: Literal["left", "right"] = "left") -> tuple[np.ndarray, np.ndarray]:
        """:meth:`profile_and_slope` at ``x0 + i·dx``, ``i = 0 … count − 1``, by blocks: the exponential at
        ``x0 + (b·J + j) dx`` is the product of one at the block's start and one at ``j·dx``, so the whole grid
        is one complex matrix product (exact as the pointwise sum, hundreds of times faster for long roads).

        Parameters
        ----------
        x0, dx
            First distance and spacing, m.
        count
            Number of points.
        track
            ``"left"`` or ``"right"``.

        Returns
        -------
        tuple of numpy.ndarray
            Heights (m) and slopes, ``(count,)`` each.

        Examples
        --------
        >>> road = iso8608_road("C", length=10.0, components=50, seed=1)
        >>> z, dz = road.on_grid(0.5, 0.01, 300, "right")
        >>> ze, dze = road.profile_and_slope(0.5 + 0.01 * np.arange(300), "right")
        >>> bool(np.allclose(z, ze, rtol=0, atol=1e-14) and np.allclose(dz, dze, rtol=0, atol=1e-12))
        True
        """
        from .._threads import single_blas_thread

        J, G = 256, 32  # (points per block; blocks per matrix product, padded: every product has one shape,
        # so a point's value never depends on how long the grid is or on the BLAS's choice of kernel for it)
        blocks = -(-int(count) // J)
        groups = -(-blocks // G)
        start = float(x0) + float(dx) * J * np.arange(groups * G)
        w = 2 * np.pi * self.n
        R = np.exp(1j * w[:, None] * (float(dx) * np.arange(J))[None, :])  # (k, J)

        def one(j: int) -> tuple[np.ndarray, np.ndarray]:
            z = np.empty((groups * G, J))
            dz = np.empty((groups * G, J))
            with single_blas_thread():  # (one BLAS thread: the same rounding in every process)
                for g in range(groups):
                    rows = slice(g * G, (g + 1) * G)
                    E = np.exp(1j * (w[None, :] * start[rows, None] + self.phase[j][None, :]))  # (G, k)
                    P = np.concatenate([E * self.amplitude, E * (self.amplitude * w)]) @ R  # (2G, J)
                    z[rows], dz[rows] = P[:G].real, -P[G:].imag
            return z.reshape(-1)[:count], dz.reshape(-1)[:count]

        return self._mix(one, track)

    def _mix(self, one: Any, track: str) -> tuple[np.ndarray, np.ndarray]:
        """A track's heights and slopes from ``one(j)`` of the phase sets ``j`` (the right track's coherence)."""
        z, dz = one(0)
        if track == "right" and self.coherence != 1.0:
            z2, dz2 = one(1)
            c, s2 = self.coherence, math.sqrt(1 - self.coherence**2)
            z, dz = c * z + s2 * z2, c * dz + s2 * dz2
        return z, dz


def iso8608_psd(n: Any, road_class: str = "C", *, convention: Literal["spatial", "angular"] = "spatial",
                waviness: float = 2.0) -> np.ndarray:
    """ISO 8608 displacement PSD of a class.

    Parameters
    ----------
    n
        ``"spatial"``: spatial frequency n, cycle/m; ``"angular"``: Ω, rad/m.
    road_class
        ``"A"`` … ``"H"``.
    convention
        ``"spatial"``: ``Gd(n)`` in m³ (m²/(cycle/m)); ``"angular"``: ``Φ(Ω) = Gd(Ω/2π)/(2π)`` in m³/rad.
    waviness
        Exponent ``w`` (ISO 8608: 2).

    Returns
    -------
    numpy.ndarray
        Same shape as ``n``.
    """
    gd0 = _class(road_class)
    f = np.asarray(n, dtype=float)
    if convention == "spatial":
        return gd0 * (f / N0) ** (-waviness)
    if convention == "angular":
        return gd0 * ((f / (2 * np.pi)) / N0) ** (-waviness) / (2 * np.pi)
    raise ModelError(f"convention must be 'spatial' or 'angular', got {convention!r}")


def _class(c: str) -> float:
    try:
        return ISO8608_CLASSES[str(c).upper()]
    except KeyError:
        raise ModelError(f"ISO 8608 road class must be one of {', '.join(ISO8608_CLASSES)}, got {c!r}") from None


def iso8608_road(road_class: str = "C", *, length: float = 200.0, dx: float = 0.05, seed: int = 0,
                 n_band: tuple[float, float] = (0.011, 2.83), coherence: float = 0.0, waviness: float = 2.0,
                 mu: float = 1.0, components: int = 400, period: float | None = None) -> RandomRoad:
    """A random road of an ISO 8608 class: ``z(x) = Σ sqrt(2 Gd(n_k) Δn_k) cos(2π n_k x + φ_k)``.

    By default the ``n_k`` are log-spaced over the band (``components`` of them, midpoints of geometric
    bands ``Δn_k``): the road never repeats. With ``period`` they are the harmonics ``k/period`` inside the
    band (``Δn = 1/period``, ISO 8608's FFT synthesis) and the road repeats every ``period`` metres: at
    constant speed a ride then settles to a periodic response, and a window of whole periods holds the
    discrete spectrum exactly (no statistical error of a finite record), so its mean squares are
    ``Σ |H(ω_k)|² a_k²/2``, the closed form ``∫ |H|² Gd dn`` to the band's discretisation.

    Parameters
    ----------
    road_class
        ``"A"`` … ``"H"``.
    length
        m.
    dx
        Grid spacing, m (the band's upper end must be below ``1/(2 dx)``).
    seed
        Seed of the random phases (same seed → same road).
    n_band
        Spatial-frequency band, cycle/m (ISO 8608's 0.011 … 2.83 by default).
    coherence
        Correlation of the right track with the left one, in [0, 1] (0: independent tracks, 1: the same):
        ``right = c·left + sqrt(1 − c²)·independent``, same PSD on both.
    waviness
        PSD exponent.
    mu
        Friction coefficient.
    components
        Number of cosines (log-spaced over the band; fewer is faster to drive over, coarser in spectrum).
        Not used with ``period``.
    period
        Make the road periodic with this length, m (at least ``1/lo`` of the band, at most 5000 harmonics in
        the band); ``None``: log-spaced, not periodic.

    Returns
    -------
    RandomRoad
        Its variance equals ``∫ Gd(n) dn`` over the band (to the discretisation of the band).
    """
    gd0 = _class(road_class)
    try:
        lo, hi = (float(v) for v in n_band)
    except (TypeError, ValueError):
        raise ModelError(f"n_band: expected (lo, hi) in cycle/m, got {n_band!r}") from None
    if not 0 < lo < hi:
        raise ModelError(f"n_band: expected 0 < lo < hi cycle/m, got {n_band}")
    if not (length > 0 and dx > 0 and hi < 0.5 / dx):
        raise ModelError(f"length, dx: need length > 0 and dx < 1/(2·{hi:g}) = {0.5 / hi:g} m, got {length}, {dx}")
    if not 0.0 <= coherence <= 1.0:
        raise ModelError(f"coherence: expected a number in [0, 1], got {coherence}")
    npts = int(round(length / dx)) + 1
    if npts > 5_000_000:
        raise ModelError(f"the road has {npts} points (length/dx); at most 5e6")
    if period is None:
        if not 10 <= components <= 5000:
            raise ModelError(f"components: expected 10 … 5000 cosines, got {components}")
        k = int(components)
        edges = np.geomspace(lo, hi, k + 1)
        n = np.sqrt(edges[1:] * edges[:-1])
        dn = np.diff(edges)
    else:
        n, dn = _harmonics(lo, hi, period)
        k = n.size
    x = np.linspace(0.0, length, npts)
    amp = np.sqrt(2 * gd0 * (n / N0) ** (-waviness) * dn)
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0, 2 * np.pi, size=(2, k))
    road = RandomRoad(x=x, left=np.empty(0), right=np.empty(0), n=n, amplitude=amp, phase=phases,
                      coherence=float(coherence), road_class=str(road_class).upper(), gd_n0=gd0, seed=int(seed), mu=mu,
                      period=None if period is None else float(period))
    step = length / (npts - 1) if npts > 1 else 0.0
    object.__setattr__(road, "left", road.on_grid(0.0, step, npts, "left")[0])
    object.__setattr__(road, "right", road.on_grid(0.0, step, npts, "right")[0])
    return road


def _harmonics(lo: float, hi: float, period: Any) -> tuple[np.ndarray, np.ndarray]:
    """The harmonics ``k/period`` in ``[lo, hi]`` (cycle/m) and their spacing ``1/period``."""
    try:
        p = float(period)
    except (TypeError, ValueError):
        raise ModelError(f"period: expected a length in m, got {period!r}") from None
    if not (math.isfinite(p) and p * lo >= 1.0 - 1e-12):
        raise ModelError(f"period: expected at least 1/{lo:g} = {1 / lo:.4g} m (the band's lowest frequency "
                         f"must be a harmonic), got {period!r}")
    k = np.arange(math.ceil(lo * p - 1e-9), math.floor(hi * p + 1e-9) + 1)
    if k.size > 5000:
        raise ModelError(f"period: {k.size} harmonics in the band; at most 5000 (a period ≤ {5000 / (hi - lo):.4g} m)")
    return k / p, np.full(k.size, 1.0 / p)


#: largest road profile CSV read, bytes (64 MiB: about two million rows)
ROAD_CSV_LIMIT = 64 * 2**20
#: the column names of a road profile CSV (``right`` optional: the same as ``left``)
ROAD_CSV_COLUMNS = ("distance", "left", "right")


@dataclass(frozen=True, kw_only=True)
class ProfileRoad(_Road):
    """A measured road: heights of the left and right tracks at increasing distances, read between them by a
    cubic spline (continuous height, slope and curvature, so the ride sees no kinks), and held at the first
    and last heights outside the measured stretch (flat run-up and run-out).

    The heights are about the car's static equilibrium: a profile that does not start at 0 gives a start-up
    transient that the settling of the ride discards (:mod:`ofrf.vehicle.settling`). A ride that would run
    past the last distance is refused.

    Parameters
    ----------
    x
        Distances, m, strictly increasing, ``(N,)`` with ``N ≥ 4``.
    left, right
        Heights, m, ``(N,)`` each.
    source
        Where the profile comes from (a file name), for messages.
    mu
        Friction coefficient.

    Examples
    --------
    >>> x = np.linspace(0.0, 10.0, 101)
    >>> road = ProfileRoad(x=x, left=0.01 * np.sin(x), right=0.01 * np.cos(x))
    >>> z, dz = profile_and_slope(road, np.array([2.05]), "right")  # 0.01 cos, −0.01 sin at 2.05
    >>> round(float(z[0]), 6), round(float(dz[0]), 6), road.timing().kind
    (-0.004611, -0.008874, 'random')
    """

    x: np.ndarray = field(repr=False)
    left: np.ndarray = field(repr=False)
    right: np.ndarray = field(repr=False)
    source: str = "profile"
    mu: float = 1.0

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        tracks = [np.asarray(v, dtype=float) for v in (self.left, self.right)]
        if x.ndim != 1 or x.size < 4 or any(v.shape != x.shape for v in tracks):
            raise ModelError(f"{self.source}: expected at least 4 distances with a left and right height each")
        if not (np.all(np.isfinite(x)) and all(np.all(np.isfinite(v)) for v in tracks)):
            raise ModelError(f"{self.source}: distances and heights must be finite numbers")
        bad = np.flatnonzero(np.diff(x) <= 0)
        if bad.size:
            raise ModelError(f"{self.source}: distances must increase strictly; row {bad[0] + 2} (data row, from 1) "
                             "does not exceed the one before it")
        from scipy.interpolate import CubicSpline

        object.__setattr__(self, "x", x)
        object.__setattr__(self, "left", tracks[0])
        object.__setattr__(self, "right", tracks[1])
        object.__setattr__(self, "_splines", {k: CubicSpline(x, v, bc_type="natural")
                                              for k, v in zip(("left", "right"), tracks)})

    @property
    def extent(self) -> tuple[float, float]:
        """First and last measured distance, m."""
        return float(self.x[0]), float(self.x[-1])

    def timing(self) -> RoadTiming:
        """Random (a measured profile is treated as a stationary input) from its first distance."""
        return RoadTiming("random", float(self.x[0]))

    def profile(self, x: Any, track: Literal["left", "right"] = "left") -> np.ndarray:
        """Height, m (the end heights outside the measured stretch).

        Parameters
        ----------
        x
            Distance, m.
        track
            ``"left"`` or ``"right"``.
        """
        return self.profile_and_slope(x, track)[0]

    def profile_and_slope(self, x: Any, track: Literal["left", "right"] = "left") -> tuple[np.ndarray, np.ndarray]:
        """Height (m) and slope ``dz/dx`` of the spline (slope 0 outside the measured stretch).

        Parameters
        ----------
        x
            Distance, m.
        track
            ``"left"`` or ``"right"``.
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        spline = self._splines["right" if track == "right" else "left"]  # type: ignore[attr-defined]
        xc = np.clip(x, self.x[0], self.x[-1])
        inside = xc == x
        return spline(xc), np.where(inside, spline(xc, 1), 0.0)


def read_road_csv(path: str | Path) -> ProfileRoad:
    """A measured road profile from a CSV file: a header naming the columns, then one row per distance.

    The columns are ``distance`` and ``left`` and optionally ``right`` (the same as ``left`` when absent), in
    any order, each with an optional unit in brackets — ``distance [m], left [mm], right [mm]`` — from
    ``m``, ``cm``, ``mm`` (m when none is given). Lines starting with ``#`` are comments. Read strictly: a
    regular UTF-8 file of at most 64 MiB, plain ASCII numbers, the same number of values in every row, at
    least 4 rows, and distances that increase strictly.

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    ProfileRoad
        In metres.

    Raises
    ------
    DataFileError
        Missing, unreadable or too large file, a missing or unknown column or unit, a malformed row, or
        distances that do not increase; one line with the file and line (never the file's content).

    Examples
    --------
    >>> import tempfile, os
    >>> f = os.path.join(tempfile.mkdtemp(), "road.csv")
    >>> _ = open(f, "w").write("distance [m], left [mm]\\n0, 0\\n1, 5\\n2, 0\\n3, -5\\n")
    >>> road = read_road_csv(f)
    >>> road.extent, float(road.profile(1.0, "right")[0])
    ((0.0, 3.0), 0.005)
    """
    from .._input import number_or_reason, NumberSyntaxError, numbered_lines, read_text
    from ..errors import DataFileError

    text, name = read_text(path, limit=ROAD_CSV_LIMIT, what="road profile")
    rows = [(i, line) for i, line in numbered_lines(text) if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise DataFileError(f"{name}: no header line (expected columns {', '.join(ROAD_CSV_COLUMNS)})")
    head_line, head = rows[0]
    columns, scales = _road_csv_header(head, f"{name}:{head_line}")
    data = np.empty((len(rows) - 1, len(columns)))
    for r, (i, line) in enumerate(rows[1:]):
        cells = line.split(",")
        if len(cells) != len(columns):
            raise DataFileError(f"{name}:{i}: expected {len(columns)} values, got {len(cells)}")
        for c, cell in enumerate(cells):
            try:
                data[r, c] = number_or_reason(cell) * scales[c]
            except NumberSyntaxError as e:
                raise DataFileError(f"{name}:{i}: column {columns[c]}: {e}") from None
    if data.shape[0] < 4:
        raise DataFileError(f"{name}: expected at least 4 rows of data, got {data.shape[0]}")
    x = data[:, columns.index("distance")]
    bad = np.flatnonzero(np.diff(x) <= 0)
    if bad.size:
        raise DataFileError(f"{name}:{rows[bad[0] + 2][0]}: distance does not increase (it must increase "
                            "strictly from row to row)")
    left = data[:, columns.index("left")]
    right = data[:, columns.index("right")] if "right" in columns else left
    return ProfileRoad(x=x, left=left, right=right, source=name)


def _road_csv_header(head: str, where: str) -> tuple[list[str], list[float]]:
    """Column names and their SI scale factors from a road CSV's header line."""
    from ..errors import DataFileError

    units = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
    columns, scales = [], []
    for cell in head.split(","):
        label, _, unit = cell.strip().partition("[")
        label = label.strip().lower()
        unit = unit.removesuffix("]").strip().lower() if unit else "m"
        if label not in ROAD_CSV_COLUMNS:
            raise DataFileError(f"{where}: unknown column (expected {', '.join(ROAD_CSV_COLUMNS)}, each with an "
                                "optional unit in brackets)")
        if label in columns:
            raise DataFileError(f"{where}: column {label} given twice")
        if unit not in units:
            raise DataFileError(f"{where}: column {label}: unknown unit (expected one of {', '.join(units)})")
        columns.append(label)
        scales.append(units[unit])
    for need in ("distance", "left"):
        if need not in columns:
            raise DataFileError(f"{where}: no {need} column")
    return columns, scales


RDF_PARAMETERS = ("AMPLITUDE", "WAVE_LENGTH", "START", "OFFSET", "MU", "ROTATION_ANGLE_XY_PLANE")
"""The ``[PARAMETERS]`` keys of an Adams 2-D sine road that :func:`read_rdf` reads (any other is an error)."""


def read_rdf(path: str | Path) -> SineRoad:
    """An Adams road file (``.rdf``, TeimOrbit; the ARC901 2-D sine road) as a :class:`SineRoad` in SI units.

    Read strictly: a regular UTF-8 file of at most 1 MiB, each section and key once, plain ASCII numbers,
    only the keys of :data:`RDF_PARAMETERS` in ``[PARAMETERS]``, and in range — ``AMPLITUDE ≥ 0``,
    ``WAVE_LENGTH > 0``, ``MU > 0``; ``START`` and ``OFFSET`` of any sign.

    ``[UNITS] LENGTH`` is honoured (mm in the thesis's file), and ``ANGLE`` for the rotation. Keys that would
    change the road but that the profile ``z(x)`` along the travelled distance cannot represent are refused
    instead of ignored: ``[MODEL] METHOD`` must be ``'2D'`` and ``ROTATION_ANGLE_XY_PLANE`` 180° (the road's
    x axis along the direction of travel of an Adams vehicle, as in the thesis's file and Adams's examples;
    within 10⁻³ rad) when given.

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    SineRoad
        Amplitude, wavelength, start and offset in m; the friction coefficient ``MU`` (1 when absent).

    Raises
    ------
    DataFileError
        Missing or unreadable file, malformed line, a section or key given twice, unknown key or unit, a value
        that is not a plain number, out of range or unsupported, or a road type other than ``sine``; one line
        with the file, line and key (never the file's content). A :class:`~ofrf.errors.ModelError`.
    """
    from ..errors import DataFileError
    from ._property_file import ANGLE_UNITS, LENGTH_UNITS, read_property_file

    f = read_property_file(path, "road file")
    f.check_units()
    f.require_section("MODEL")
    if f.string("MODEL", "ROAD_TYPE").strip().lower() != "sine":
        raise DataFileError(f"{f.where('MODEL', 'ROAD_TYPE')}: only 'sine' roads are supported")
    if f.string("MODEL", "METHOD", "2D").strip().upper() != "2D":
        raise DataFileError(f"{f.where('MODEL', 'METHOD')}: only the '2D' method is supported (a sine road "
                            "along the travelled distance)")
    f.require_section("PARAMETERS")
    f.check_keys("PARAMETERS", RDF_PARAMETERS, "a sine road")
    m = f.unit("LENGTH", LENGTH_UNITS, "mm")
    if f.has("PARAMETERS", "ROTATION_ANGLE_XY_PLANE"):
        rad = f.unit("ANGLE", ANGLE_UNITS, "degree")
        angle = f.number("PARAMETERS", "ROTATION_ANGLE_XY_PLANE", scale=rad)
        if abs(math.remainder(angle - math.pi, 2 * math.pi)) > 1e-3:
            raise DataFileError(f"{f.where('PARAMETERS', 'ROTATION_ANGLE_XY_PLANE')}: only 180 degrees is "
                                "supported (the road's x axis along the direction of travel); another angle "
                                "changes the profile under the wheels")
    p = "PARAMETERS"
    return SineRoad(amplitude=f.number(p, "AMPLITUDE", scale=m, minimum=0.0),
                    wavelength=f.number(p, "WAVE_LENGTH", scale=m, minimum=0.0, exclusive=True),
                    start=f.number(p, "START", 0.0, scale=m), offset=f.number(p, "OFFSET", 0.0, scale=m),
                    mu=f.number(p, "MU", 1.0, minimum=0.0, exclusive=True))


@dataclass(frozen=True)
class SpeedProfile:
    """The speed changes linearly from ``start`` to ``speed`` in ``ramp`` seconds, then stays constant: the
    thesis's STEP from rest (``start = 0``), or a car that brakes or accelerates before a road event.

    Parameters
    ----------
    speed
        Final speed, m/s.
    ramp
        Time to reach it, s (0: constant speed from the start).
    start
        Speed at ``t = 0``, m/s (≥ 0; not used when ``ramp`` is 0).

    Examples
    --------
    >>> brake = SpeedProfile(10.0, ramp=2.0, start=20.0)     # 20 → 10 m/s in 2 s
    >>> float(brake.velocity(1.0)), float(brake.distance(2.0)), brake.time_at(30.0)
    (15.0, 30.0, 2.0)
    """

    speed: float
    ramp: float = 0.1
    start: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ModelError(f"speed: expected a positive speed in m/s, got {self.speed}")
        if not (math.isfinite(self.ramp) and self.ramp >= 0):
            raise ModelError(f"ramp: expected a time ≥ 0 s, got {self.ramp}")
        if not (math.isfinite(self.start) and self.start >= 0):
            raise ModelError(f"start speed: expected a speed ≥ 0 m/s, got {self.start}")

    def velocity(self, t: Any) -> np.ndarray:
        """Speed at times ``t``, m/s.

        Parameters
        ----------
        t
            Times, s.
        """
        t = np.asarray(t, dtype=float)
        if self.ramp == 0:
            return np.full_like(t, self.speed)
        return self.start + (self.speed - self.start) * np.clip(t / self.ramp, 0.0, 1.0)

    def distance(self, t: Any) -> np.ndarray:
        """Distance travelled at times ``t``, m.

        Parameters
        ----------
        t
            Times, s.
        """
        t = np.asarray(t, dtype=float)
        if self.ramp == 0:
            return self.speed * t
        r, a = self.ramp, (self.speed - self.start) / self.ramp
        during = self.start * t + 0.5 * a * t**2
        return np.where(t < r, during, 0.5 * (self.start + self.speed) * r + self.speed * (t - r))

    def time_at(self, distance: float) -> float:
        """The time at which the car has travelled ``distance`` (m), s (0 for a distance ≤ 0).

        Parameters
        ----------
        distance
            m.

        Examples
        --------
        >>> s = SpeedProfile(10.0, ramp=1.0)
        >>> s.time_at(5.0), s.time_at(25.0), float(s.distance(s.time_at(25.0)))
        (1.0, 3.0, 25.0)
        """
        d = float(distance)
        if d <= 0:
            return 0.0
        r = self.ramp
        reach = 0.5 * (self.start + self.speed) * r
        if r == 0 or d >= reach:
            return r + (d - reach) / self.speed
        a = (self.speed - self.start) / r
        # (the root of start·t + a t²/2 = d that comes first, in a form stable for either sign of a)
        return 2.0 * d / (self.start + math.sqrt(self.start**2 + 2.0 * a * d))


#: points per shortest wavelength of a :class:`RoadSampler`'s table
TABLE_POINTS = 32


class RoadSampler:
    """Heights and slopes of a road over a stretch ``[x_lo, x_hi]``, fast for many points.

    A :class:`SineRoad` or :class:`Bump` is evaluated exactly at every call (cheap). Any other road (a random
    profile: a sum of hundreds of cosines per point) is tabulated once on a grid of :data:`TABLE_POINTS`
    points per shortest wavelength, with its exact heights and slopes, and read by cubic Hermite
    interpolation (relative error below 1e-5 on the shortest wavelength's component, far less on the longer
    ones that carry the variance); outside the stretch it is evaluated exactly.

    Parameters
    ----------
    road
        A road of this module.
    x_lo, x_hi
        The stretch, m.
    """

    def __init__(self, road: Any, x_lo: float, x_hi: float) -> None:
        self.road = road
        self.table: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.count = 0  # (points of the tables; 0: none, the road is evaluated exactly)
        n_max = _highest_spatial_frequency(road)
        if n_max is None:
            return
        self.dx = 1.0 / (TABLE_POINTS * n_max)
        count = int(math.ceil((x_hi - x_lo) / self.dx)) + 2
        if count > 4_000_000:  # (a stretch too long to tabulate: exact evaluation)
            return
        self.x0 = float(x_lo)
        self.count = count

    def _table(self, track: str) -> tuple[np.ndarray, np.ndarray]:
        """A track's table, built on first use."""
        if track not in self.table:
            self.table[track] = grid_profile_and_slope(self.road, self.x0, self.dx, self.count, track)
        return self.table[track]

    def __call__(self, x: np.ndarray, track: str) -> tuple[np.ndarray, np.ndarray]:
        """Heights (m) and slopes ``dz/dx`` at the distances ``x`` on one track."""
        x = np.asarray(x, dtype=float)
        if not self.count:
            return profile_and_slope(self.road, x, track)
        z, dz = self._table(track)
        u = (x - self.x0) / self.dx
        i = np.floor(u).astype(np.int64)
        inside = (i >= 0) & (i < self.count - 1)
        i = np.clip(i, 0, self.count - 2)
        t = u - i
        # (the cubic Hermite interpolant a + b t + c t² + d t³ through the heights and slopes at i, i + 1)
        a, a1 = z[i], z[i + 1]
        b, b1 = self.dx * dz[i], self.dx * dz[i + 1]
        d = 2.0 * (a - a1) + b + b1
        c = (a1 - a) - b - d
        zi = a + t * (b + t * (c + t * d))
        dzi = (b + t * (2.0 * c + t * (3.0 * d))) / self.dx
        if not inside.all():
            ze, dze = profile_and_slope(self.road, x[~inside], track)
            zi[~inside], dzi[~inside] = ze, dze
        return zi, dzi


def _highest_spatial_frequency(road: Any) -> float | None:
    """The highest spatial frequency (cycle/m) of a road worth tabulating, ``None`` for one evaluated exactly."""
    if isinstance(road, RandomRoad):
        return float(np.max(road.n)) if road.n is not None and road.n.size else None
    if isinstance(road, _Sum):
        parts = [_highest_spatial_frequency(p) for p in road.parts]
        parts += [1.0 / p.wavelength for p in road.parts if isinstance(p, SineRoad)]
        parts += [2.0 / p.length for p in road.parts if isinstance(p, Bump)]
        known = [p for p in parts if p is not None]
        return max(known) if known and any(isinstance(p, (RandomRoad, _Sum)) for p in road.parts) else None
    return None


def profile_and_slope(road: Any, x: np.ndarray, track: str) -> tuple[np.ndarray, np.ndarray]:
    """Height (m) and slope ``dz/dx`` of any road: exact for a random or measured profile (its spline), central
    differences (±0.1 mm) otherwise.

    Parameters
    ----------
    road
        A road of this module.
    x
        Distances, m.
    track
        ``"left"`` or ``"right"``.
    """
    if isinstance(road, (RandomRoad, ProfileRoad)):
        z, dz = road.profile_and_slope(np.reshape(x, -1), track)  # type: ignore[arg-type]
        return z.reshape(np.shape(x)), dz.reshape(np.shape(x))
    if isinstance(road, _Sum):
        parts = [profile_and_slope(p, x, track) for p in road.parts]
        return sum(p[0] for p in parts), sum(p[1] for p in parts)  # type: ignore[return-value]
    h = 1e-4
    z = road.profile(x, track)
    return z, (road.profile(x + h, track) - road.profile(x - h, track)) / (2 * h)


def grid_profile_and_slope(road: Any, x0: float, dx: float, count: int, track: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`profile_and_slope` on the grid ``x0 + i·dx`` (``i < count``): random profiles by
    :meth:`RandomRoad.on_grid`, the other roads pointwise.

    Parameters
    ----------
    road
        A road of this module.
    x0, dx, count
        The grid, m.
    track
        ``"left"`` or ``"right"``.
    """
    if isinstance(road, RandomRoad):
        return road.on_grid(x0, dx, count, track)  # type: ignore[arg-type]
    if isinstance(road, _Sum):
        parts = [grid_profile_and_slope(p, x0, dx, count, track) for p in road.parts]
        return sum(p[0] for p in parts), sum(p[1] for p in parts)  # type: ignore[return-value]
    return profile_and_slope(road, x0 + dx * np.arange(count), track)


def road_psd(road: Any, *, segment: float = 100.0) -> tuple[np.ndarray, dict[str, np.ndarray]] | None:
    """The displacement PSD of a sampled road (a random or measured profile), ``Gd(n)`` in m³ against the
    spatial frequency ``n`` (cycle/m) — the ISO 8608 convention, so it lies on its class's line — by Welch's
    method (Hann segments of ``segment`` metres, half overlapping) over the road's own samples.

    Parameters
    ----------
    road
        A :class:`RandomRoad` or :class:`ProfileRoad` (a measured profile is resampled uniformly at its median
        spacing); any other road gives ``None``.
    segment
        Segment length, m (the frequency resolution is ``1/segment``).

    Returns
    -------
    tuple or None
        ``n`` (``(F,)``, without 0) and track → PSD (``(F,)`` each).

    Examples
    --------
    >>> n, psd = road_psd(iso8608_road("C", length=2000.0, seed=3))
    >>> band = (n > 0.05) & (n < 1.0)
    >>> ratio = psd["left"][band] / iso8608_psd(n[band], "C")
    >>> bool(0.7 < np.median(ratio) < 1.3)
    True
    """
    from scipy.signal import welch

    if isinstance(road, RandomRoad):
        x, tracks = road.x, {"left": road.left, "right": road.right}
    elif isinstance(road, ProfileRoad):
        dx = float(np.median(np.diff(road.x)))
        x = np.arange(road.x[0], road.x[-1], dx)
        tracks = {t: road.profile(x, t) for t in ("left", "right")}  # type: ignore[arg-type]
    else:
        return None
    if x.size < 16:
        return None
    dx = float(x[1] - x[0])
    per = int(min(x.size, max(16, round(segment / dx))))
    out = {}
    for t, z in tracks.items():
        n, p = welch(z, fs=1.0 / dx, window="hann", nperseg=per, detrend="linear")
        out[t] = p[1:]
    return n[1:], out


def wheel_inputs(road: Any, speed: SpeedProfile, t: Any, wheels: Sequence[tuple[str, float, str]],
                 *, x0: float = 0.0, sampler: RoadSampler | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Road displacement and its rate under each wheel.

    Parameters
    ----------
    road
        A road (:class:`SineRoad`, :class:`RandomRoad`, :class:`Bump`, or a sum of them).
    speed
        The speed profile.
    t
        Times, s, ``(T,)``.
    wheels
        ``(input name, distance behind the front axle (m), track)`` per wheel.
    x0
        Position of the front axle at ``t = 0``, m.
    sampler
        A :class:`RoadSampler` of ``road`` to read it from (many points); by default the road is evaluated
        directly.

    Returns
    -------
    dict
        Input name → ``(z, dz/dt)``, m and m/s, each ``(T,)`` (the rate: the profile's slope, exact for a
        random profile and by central differences otherwise, times the speed).
    """
    if not isinstance(speed, SpeedProfile):
        raise OfrfError("speed: expected a SpeedProfile")
    t = np.asarray(t, dtype=float)
    x = x0 + speed.distance(t)
    v = speed.velocity(t)
    out = {}
    read = sampler if sampler is not None else (lambda xi, track: profile_and_slope(road, xi, track))
    for name, behind, track in wheels:
        z, slope = read(x - behind, track)
        out[name] = (z, slope * v)
    return out
