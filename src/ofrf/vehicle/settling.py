"""When a ride has settled: the analysis window of a ride, and whether its metrics are steady-state values.

A ride starts from rest at static equilibrium, so its first seconds hold a start-up transient that is not
the car's response to the road. How long it lasts follows from the slowest mode of the linearised car: a
transient decays like ``exp(−σ t)`` with ``σ = min(−Re λ)`` over the eigenvalues ``λ`` of the state matrix,
so it has fallen to :data:`SETTLE_TOL` of its size ``ln(1/SETTLE_TOL)/σ`` after the last wheel met the
road's excitation (and the speed ramp ended). The window then depends on the road
(:meth:`~ofrf.vehicle.roads.SineRoad.timing`):

* **periodic** (a sine road at constant speed): the last whole periods of the run, at least
  :data:`MIN_PERIODS` of them and :data:`PERIODIC_WINDOW` long where that many fit after the settling time;
  the ride has settled when the metrics of the window's first and last periods agree to :data:`PERIOD_TOL`
  (the response repeats: the engine's periodicity test);
* **random** (a stationary profile): from the settling time to the end, at least :data:`MIN_MODAL_PERIODS`
  periods of the slowest mode long; the metrics' error is how far they move between the window's halves;
* **event** (a bump or pothole): the whole run, which must go on until the response to the event has
  decayed as well.

A window that starts before the settling time, a run too short for one, or a periodic window whose periods
still differ gives the ride the status ``not-settled``, never ``converged``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..status import Status
from .roads import RoadTiming, SpeedProfile

__all__ = ["MIN_MODAL_PERIODS", "MIN_PERIODS", "PERIODIC_WINDOW", "PERIOD_TOL", "SETTLE_TOL", "Settling",
           "aligned_periods", "decay_of", "plan_window", "required_duration", "slowest_decay", "state_eigenvalues"]

#: the fraction of its size a start-up transient has decayed to at the settling time
SETTLE_TOL = 1e-4
#: a periodic window's first and last periods: largest relative difference of their metrics
PERIOD_TOL = 1e-3
#: whole periods a periodic window holds at least
MIN_PERIODS = 2
#: a periodic window's length (s) when that many periods fit after the settling time (its last periods)
PERIODIC_WINDOW = 1.0
#: periods of the slowest mode a random road's window lasts at least
MIN_MODAL_PERIODS = 5


@dataclass(frozen=True, kw_only=True)
class Settling:
    """The analysis window of a ride and whether it is in steady state.

    Attributes
    ----------
    window
        ``(t0, t1)``, s.
    settling_time
        When the start-up transient has decayed to :data:`SETTLE_TOL`, s (``inf`` without damping).
    kind
        The road's kind (``periodic``, ``random``, ``event``).
    period
        The response period of a periodic road, s (else ``None``).
    status
        ``converged`` or ``not-settled`` (a periodic window is confirmed by its periods, see
        :func:`plan_window`).
    message
        Why, in one line.
    """

    window: tuple[float, float]
    settling_time: float
    kind: str
    period: float | None
    status: Status
    message: str


def slowest_decay(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> tuple[float, float]:
    """Decay rate ``σ = min(−Re λ)`` (1/s) and angular frequency (rad/s) of the slowest mode of
    ``M q̈ + C q̇ + K q = 0``.

    Parameters
    ----------
    M, C, K
        Mass, damping and stiffness matrices ``(n, n)`` of the linearised car (tyres included).

    Examples
    --------
    >>> s, w = slowest_decay(np.eye(1), np.array([[0.4]]), np.array([[4.0]]))  # ζ = 0.1, ωn = 2
    >>> round(s, 12), round(w, 6)
    (0.2, 1.989975)
    """
    return decay_of(state_eigenvalues(M, C, K))


def state_eigenvalues(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Eigenvalues of the state matrix ``[[0, I], [−M⁻¹K, −M⁻¹C]]`` of ``M q̈ + C q̇ + K q = 0``, ``(2n,)``.

    Parameters
    ----------
    M, C, K
        Mass, damping and stiffness matrices ``(n, n)``.
    """
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    return np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]]))


def decay_of(lam: np.ndarray) -> tuple[float, float]:
    """:func:`slowest_decay` from the state matrix's eigenvalues ``lam``.

    Parameters
    ----------
    lam
        :func:`state_eigenvalues`.
    """
    i = int(np.argmin(-lam.real))
    return float(max(-lam.real[i], 0.0)), float(abs(lam.imag[i]))


def aligned_periods(period: float, fs: float, lo: int, hi: int) -> int:
    """The count ``k`` in ``[lo, hi]`` of periods whose length is closest to a whole number of samples.

    Over such a window the trapezoidal mean of a periodic response is exact to its sampling (every sample
    phase appears once), whereas a window of whole periods that ends between samples carries an end error
    of the order of the squared sampling interval.

    Parameters
    ----------
    period
        s.
    fs
        Sampling rate, Hz.
    lo, hi
        Smallest and largest count (``lo ≤ hi``).

    Examples
    --------
    >>> aligned_periods(1 / 6, 200.0, 2, 12)  # 33.3 samples per period: 3 periods are 100 samples
    3
    """
    best, miss = lo, math.inf
    for k in range(lo, max(lo, hi) + 1):
        x = k * period * fs
        d = abs(x - round(x))
        if d < miss - 1e-9:
            best, miss = k, d
    return best


def plan_window(timing: RoadTiming, speed: SpeedProfile, behind: float, decay: tuple[float, float],
                duration: float, window: tuple[float, float] | None, fs: float | None = None) -> Settling:
    """The analysis window of a ride (see the module's rules) and whether it can be in steady state.

    Parameters
    ----------
    timing
        The road's :class:`~ofrf.vehicle.roads.RoadTiming`.
    speed
        The speed profile.
    behind
        Distance of the last axle behind the front axle, m.
    decay
        :func:`slowest_decay` of the car.
    duration
        Simulated time, s.
    window
        A window asked for, or ``None`` for the rule's.
    fs
        Output sampling rate, Hz: a periodic window then ends on the last sample and holds the count of periods
        (of those that fit) closest to a whole number of samples (:func:`aligned_periods`).

    Returns
    -------
    Settling
        Its status is ``not-settled`` when the window cannot hold steady-state values; a periodic window is
        ``converged`` here and confirmed or not by the periods of the simulated response.
    """
    sigma, omega = decay
    t_decay = math.log(1.0 / SETTLE_TOL) / sigma if sigma > 0 else math.inf
    start = max(speed.ramp, speed.time_at(timing.onset + behind))
    if timing.kind == "event":
        end = speed.time_at((timing.end if timing.end is not None else timing.onset) + behind)
        settle = max(speed.ramp, end) + t_decay
        win = (0.0, duration) if window is None else window
        if win[1] < settle:
            return Settling(window=win, settling_time=settle,
                            kind="event", period=None, status=Status.NOT_SETTLED, message=
                            f"the window ends before the response to the event has decayed (at {settle:.4g} s: "
                            f"the last wheel leaves it at {end:.4g} s, the slowest mode decays to "
                            f"{SETTLE_TOL:g} in {t_decay:.4g} s); run longer")
        return Settling(window=win, settling_time=settle,
                        kind="event", period=None, status=Status.CONVERGED, message=
                        f"the response to the event has decayed by {settle:.4g} s")
    settle = start + t_decay
    if not math.isfinite(settle):
        return Settling(window=window or (0.0, duration), settling_time=settle,
                        kind=timing.kind, period=None, status=Status.NOT_SETTLED, message=
                        "the car has an undamped mode: its start-up transient never decays")
    if timing.kind == "periodic":
        period = float(timing.wavelength) / speed.speed  # type: ignore[arg-type]
        if window is None:
            end = math.floor(duration * fs + 1e-9) / fs if fs else duration
            fit = math.floor((end - settle) / period + 1e-9)
            count = min(fit, max(MIN_PERIODS, math.ceil(PERIODIC_WINDOW / period - 1e-9)))
            if fs and count >= MIN_PERIODS:
                count = aligned_periods(period, fs, count, min(fit, count + 50))
            if count < MIN_PERIODS:
                return Settling(window=(max(0.0, duration - MIN_PERIODS * period), duration), settling_time=settle,
                                kind="periodic", period=period, status=Status.NOT_SETTLED, message=
                                f"the run is too short to settle: the start-up transient lasts until {settle:.4g} s "
                                f"and {MIN_PERIODS} periods of {period:.4g} s follow; run at least "
                                f"{settle + MIN_PERIODS * period:.4g} s")
            window = (end - count * period, end)
        elif window[0] < settle:
            return Settling(window=window, settling_time=settle,
                            kind="periodic", period=period, status=Status.NOT_SETTLED, message=
                            f"the window starts at {window[0]:.4g} s, before the start-up transient has decayed "
                            f"(at {settle:.4g} s)")
        return Settling(window=window, settling_time=settle,
                        kind="periodic", period=period, status=Status.CONVERGED, message=
                        f"steady state after {settle:.4g} s")
    least = MIN_MODAL_PERIODS * 2 * math.pi / omega if omega > 0 else t_decay
    # (a run that ends before the settling time still gets a window, its second half: the status says it)
    win = (settle if settle < duration else 0.5 * duration, duration) if window is None else window
    if win[0] < settle or win[1] - win[0] < least:
        why = (f"starts at {win[0]:.4g} s, before the start-up transient has decayed (at {settle:.4g} s)"
               if win[0] < settle else f"lasts {win[1] - win[0]:.4g} s, less than {least:.4g} s")
        return Settling(window=win, settling_time=settle,
                        kind="random", period=None, status=Status.NOT_SETTLED, message=
                        f"the window {why}; run at least {settle + least:.4g} s")
    return Settling(window=win, settling_time=settle,
                    kind="random", period=None, status=Status.CONVERGED, message=f"stationary after {settle:.4g} s")


def required_duration(timing: RoadTiming, speed: SpeedProfile, behind: float, decay: tuple[float, float]) -> float:
    """The shortest run whose default window (:func:`plan_window`) can be in steady state, s.

    Periodic roads: the settling time and then :data:`MIN_PERIODS` periods (at least
    :data:`PERIODIC_WINDOW`); random roads: the settling time and :data:`MIN_MODAL_PERIODS` periods of the
    slowest mode; events: until the response to the event has decayed. ``inf`` for an undamped car.

    Parameters
    ----------
    timing, speed, behind, decay
        As for :func:`plan_window`.

    Examples
    --------
    >>> from ofrf.vehicle.roads import SpeedProfile
    >>> t = required_duration(RoadTiming("periodic", 0.0, wavelength=2.0), SpeedProfile(4.0, ramp=0.0), 0.0,
    ...                       (math.log(1 / SETTLE_TOL), 3.0))
    >>> round(t, 6)  # settled after 1 s, then 2 periods of 0.5 s and 2 s of room to align them with samples
    4.0
    """
    sigma, omega = decay
    if sigma <= 0:
        return math.inf
    t_decay = math.log(1.0 / SETTLE_TOL) / sigma
    if timing.kind == "event":
        end = speed.time_at((timing.end if timing.end is not None else timing.onset) + behind)
        return max(speed.ramp, end) + t_decay
    settle = max(speed.ramp, speed.time_at(timing.onset + behind)) + t_decay
    if timing.kind == "periodic":
        period = float(timing.wavelength) / speed.speed  # type: ignore[arg-type]
        count = max(MIN_PERIODS, math.ceil(PERIODIC_WINDOW / period - 1e-9))
        # (and up to 2 s more, room for a window of whole samples: see plan_window)
        return settle + (count + min(50, math.floor(2.0 / period))) * period + 1e-9
    return settle + (MIN_MODAL_PERIODS * 2 * math.pi / omega if omega > 0 else t_decay)
