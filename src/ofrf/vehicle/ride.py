"""Ride simulation on a road in the time domain, with unilateral tyre contact, and ride metrics.

The vehicle models of :mod:`ofrf.vehicle.models` are written about static equilibrium with a bilateral
linear tyre. Here the tyre pushes but never pulls: the vertical force of wheel ``i`` is

    ``F_i = max(0, F0_i + kt (zr_i − zu_i) + ct (żr_i − żu_i))``

with ``F0_i`` the static wheel load (from the static deflection under gravity, ``K q0 = −g M e``), so a wheel
whose dynamic load falls below ``−F0_i`` leaves the ground. The force is continuous and only its slope
jumps at lift-off and touch-down; the adaptive Runge–Kutta integration (scipy's DOP853) resolves that to
its tolerances, and :attr:`RideResult.integration_error` reports the change of the body acceleration when
the tolerances are tightened tenfold (``check=True``). ``contact="bilateral"`` keeps the linear tyre of the
frequency-domain models (a wrong model once a wheel would lift: it then pulls the body down).

Frequency-domain results (harmonic balance, GFRFs, OFRF) assume the bilateral tyre; :func:`simulate_ride`
says when lift-off invalidates them (``status`` is ``unstable``-free but the message names the wheels).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import numpy as np

from ..errors import ModelError
from ..status import Status
from .comfort import WEIGHTING_DECAY
from .roads import RoadSampler, RoadTiming, profile_and_slope
from .settling import PERIOD_TOL, aligned_periods, decay_of, plan_window, required_duration, state_eigenvalues

__all__ = ["AXLES", "BATCH_DECAY_TIMES", "CLUSTER_CHUNK", "compile_ride_kernel", "RIDE_COMPILE_SECONDS", "ride_chunk", "REPEAT_TOL", "SUBHARMONIC_MAX", "RANDOM_BATCHES", "RK4_STEP", "RideCase", "RideResult", "simulate_ride", "simulate_rides", "wheel_layout",
           "static_wheel_loads", "constant_value", "GRAVITY"]

GRAVITY = 9.80665  # m/s²


def constant_value(e: Any) -> float:
    """The value of a constant expression (a coordinate weight of a vehicle model) or of a number.

    Parameters
    ----------
    e
        An :class:`~ofrf.model.Expr` without parameters, or a number.

    Returns
    -------
    float

    Examples
    --------
    >>> from ofrf.model import parse_expression
    >>> constant_value(parse_expression("-1.3 * 2")), constant_value(4)
    (-2.6, 4.0)
    """
    return float(np.asarray(e.evaluate({})).reshape(-1)[0]) if hasattr(e, "evaluate") else float(e)


def wheel_layout(system: Any) -> list[tuple[str, str, float, str]]:
    """Wheels of a vehicle model: ``(road input, unsprung dof, distance behind the front axle (m), track)``.

    The distances come from the model itself (the pitch weights of the strokes), so a half or full car built
    with any geometry is simulated with that geometry.

    Parameters
    ----------
    system
        A model of :mod:`ofrf.vehicle.models`.
    """
    coords = {c.name: dict(c.weights) for c in system.coordinates}
    wheels = []
    for inp in system.inputs:
        if not inp.name.startswith("zr"):
            raise ModelError(f"model input {inp.name!r}: not a road input (vehicle models name them zr…)")
        sfx = inp.name[2:]
        zu = f"zu{sfx}"
        if zu not in system.dofs:
            raise ModelError(f"model: no unsprung dof {zu!r} for road input {inp.name!r}")
        w = coords.get(f"stroke{sfx}", {})
        x = constant_value(w["theta"]) if "theta" in w else 0.0
        y = constant_value(w["phi"]) if "phi" in w else 0.0
        wheels.append((inp.name, zu, x, "left" if y >= 0 else "right"))
    x_front = max(x for _, _, x, _ in wheels)
    return [(i, zu, x_front - x, tr) for i, zu, x, tr in wheels]


def static_wheel_loads(system: Any) -> dict[str, float]:
    """Static vertical load of each wheel, N (the linear model's static deflection under gravity).

    Parameters
    ----------
    system
        A model of :mod:`ofrf.vehicle.models`.
    """
    num = system.numeric()
    M, K = num.M[0], num.K[0]
    n = len(system.dofs)
    e = np.zeros(n)
    heave = system.dofs[0]
    e[system.dofs.index(heave)] = 1.0
    for d in system.dofs:
        if d.startswith("zu"):
            e[system.dofs.index(d)] = 1.0
    q0 = np.linalg.solve(K, -GRAVITY * M @ e)
    kt = system.parameter("kt").value
    return {f"zr{d[2:]}": float(-kt * q0[system.dofs.index(d)]) for d in system.dofs if d.startswith("zu")}


@dataclass(frozen=True, kw_only=True)
class RideResult:
    """A ride over a road.

    Attributes
    ----------
    t
        Output times, s, ``(T,)``.
    outputs
        Output name → samples ``(T,)`` (the model's outputs without nonlinear-term parts; ``tyre_force…`` is
        the contact force's dynamic part, ``F − F0``).
    tyre_force
        Road input → total vertical tyre force, N, ``(T,)``.
    airborne
        Road input → fraction of the analysis window with the wheel off the ground.
    static_load
        Road input → static wheel load, N.
    window
        ``(t0, t1)`` of the analysis window, s.
    contact
        ``"unilateral"`` or ``"bilateral"``.
    status, message
        ``converged`` when the window is in steady state (:mod:`ofrf.vehicle.settling`), ``not-settled``
        when it is not (its metrics are then not steady-state values), ``failed`` when the integration did
        not finish.
    integration_error
        Relative change of the body acceleration RMS when the tolerances are tightened tenfold (``None``
        unless checked).
    settling_time
        When the start-up transient has decayed, s.
    period
        The response period on a periodic road (the window holds whole periods), s; else ``None``.
    kind
        The road's kind: ``periodic``, ``random`` or ``event``.
    decay_time
        ``1/σ`` of the car's slowest mode, s: how long the response remembers its input (the batch length of
        :meth:`metric_errors` on a random road is at least :data:`BATCH_DECAY_TIMES` of it).
    """

    t: np.ndarray = field(repr=False)
    outputs: dict[str, np.ndarray] = field(repr=False)
    tyre_force: dict[str, np.ndarray] = field(repr=False)
    airborne: dict[str, float]
    static_load: dict[str, float]
    window: tuple[float, float]
    contact: str
    status: Status
    message: str
    integration_error: float | None = None
    settling_time: float = math.nan
    period: float | None = None
    kind: str = "random"
    decay_time: float = math.nan
    _weighted: dict[tuple[str, str], np.ndarray] = field(default_factory=dict, repr=False, compare=False)

    def in_window(self, name: str) -> np.ndarray:
        """An output's samples in the analysis window.

        Parameters
        ----------
        name
            Output name.
        """
        if name not in self.outputs:
            raise ModelError(f"unknown output {name!r} (outputs: {', '.join(self.outputs)})")
        m = (self.t >= self.window[0]) & (self.t <= self.window[1])
        return self.outputs[name][m]

    def metrics(self, *, weighting: str = "Wk", bump_stop: float = 0.08) -> dict[str, float]:
        """Ride metrics over the window: body acceleration RMS, peak, weighted RMS, VDV and crest factor;
        stroke RMS and peak per corner and the fraction of time on the bump stops; dynamic tyre load RMS over
        the static load, airborne fractions.

        Values are in SI units; a name that ends in ``_ratio`` or ``_fraction`` is dimensionless:

        - ``body_acceleration_rms``, ``body_acceleration_peak``, ``body_acceleration_<W>_rms``: m/s²;
          ``body_acceleration_<W>_vdv``: m/s^1.75; ``body_acceleration_<W>_crest``: the crest factor (a ratio);
        - per corner, ``body_acceleration_<corner>_rms`` (m/s², the body's vertical acceleration above the
          wheel); ``pitch_acceleration_rms`` and ``roll_acceleration_rms`` (rad/s²) where the body pitches
          and rolls;
        - per stroke output ``<stroke>``: ``<stroke>_rms`` (about its window mean) and ``<stroke>_peak``, m;
          ``<stroke>_working_space_ratio``, the peak over the free stroke ``bump_stop`` (above 1 the
          suspension reaches its stops); ``<stroke>_on_stops_fraction``, the fraction of the window with
          ``|stroke| ≥ bump_stop``;
        - per road input ``<input>``: ``dynamic_tyre_load_ratio_<input>``, the RMS of the tyre force about the
          *static* load over the static load (not about the window mean: a mean shift counts);
          ``airborne_fraction_<input>``, the fraction of the window with the wheel off the ground;
        - per axle of the full car (``front``, ``rear``: :data:`AXLES`), every corner metric's worse value of
          the axle's two corners (``stroke_front_peak``, ``dynamic_tyre_load_ratio_rear``, …).

        Means over the window (RMS values and the stroke's mean) are integrals by the trapezoidal rule
        with the window's ends interpolated, so a window of whole periods gives the periodic response's
        values without an end error. The frequency-weighted acceleration is the whole record from rest
        through the ISO 8041 filter (:meth:`weighted`), then cut to the window, so VDV, peaks and crest
        factors carry no wrap-around error; on a periodic road the window of whole periods is weighted
        exactly in the frequency domain. The metrics are steady-state values only when :attr:`status` is
        ``converged``; :meth:`metric_errors` says how far they still move.

        Parameters
        ----------
        weighting
            Weighting for the body acceleration (``"Wk"``, ``"Wd"``, ``"Wb"``).
        bump_stop
            Free stroke from static equilibrium to the bump and rebound stops, m (the stroke beyond it counts
            as stop contact; the model itself has no stops unless its spring has them).
        """
        return self._metrics_over(self.window, weighting, bump_stop)

    def weighted(self, name: str, weighting: str) -> np.ndarray | None:
        """An output weighted over the whole record from rest (``method="auto"`` of
        :func:`~ofrf.vehicle.comfort.weight_signal`: the causal ISO 8041 filter, or its zero-padded
        frequency-domain equal below 1 kHz), ``(T,)``; ``None`` on a periodic road, whose window of whole
        periods is weighted exactly in the frequency domain instead.

        Parameters
        ----------
        name
            Output name.
        weighting
            ``"Wk"``, ``"Wd"``, ``"Wb"``.
        """
        from .comfort import weight_signal

        if self.kind == "periodic":
            return None
        key = (name, weighting)
        if key not in self._weighted:
            if name not in self.outputs:
                raise ModelError(f"unknown output {name!r} (outputs: {', '.join(self.outputs)})")
            self._weighted[key] = weight_signal(self.outputs[name], 1.0 / float(self.t[1] - self.t[0]), weighting)
        return self._weighted[key]

    def metric_errors(self, *, weighting: str = "Wk", bump_stop: float = 0.08) -> dict[str, float]:
        """How far each metric of :meth:`metrics` still moves within the window, relative to its value.

        On a periodic road the metrics of the window's first and last periods are compared (as many periods,
        up to half the window, as come closest to whole samples; zero up to rounding once the response
        repeats). On a random road the window is cut into ``B`` batches (up to :data:`RANDOM_BATCHES`, each at
        least :data:`BATCH_DECAY_TIMES` decay times of the slowest mode, at least 2) and the error is twice
        the standard error of the batch values, ``2 s_B / √B / |m|`` (about a 95 % bound on the statistical
        error of a finite record; any drift shows in it too). An event has no such estimate (NaN).

        Parameters
        ----------
        weighting, bump_stop
            As for :meth:`metrics`.

        Returns
        -------
        dict
            Metric name → ``|m₁ − m₂| / |m|`` (0 where the metric is 0).
        """
        whole = self._metrics_over(self.window, weighting, bump_stop)
        t0, t1 = self.window
        if self.kind == "periodic" and self.period:
            fs = 1.0 / float(self.t[1] - self.t[0])
            half = max(1, math.floor((t1 - t0) / self.period / 2 + 1e-9))
            k = aligned_periods(self.period, fs, 1, half) * self.period
            m1 = self._metrics_over((t0, t0 + k), weighting, bump_stop)
            m2 = self._metrics_over((t1 - k, t1), weighting, bump_stop)
            return {k: (abs(m1[k] - m2[k]) / abs(v) if v != 0 else 0.0) for k, v in whole.items()}
        if self.kind != "random":
            return {k: math.nan for k in whole}
        memory = BATCH_DECAY_TIMES * self.decay_time if math.isfinite(self.decay_time) else (t1 - t0) / 2
        count = int(min(RANDOM_BATCHES, max(2, math.floor((t1 - t0) / memory + 1e-9))))
        edges = np.linspace(t0, t1, count + 1)
        batches = [self._metrics_over((float(a), float(b)), weighting, bump_stop) for a, b in zip(edges, edges[1:])]
        spread = {k: float(np.std([m[k] for m in batches], ddof=1)) for k in whole}
        return {k: (2 * spread[k] / math.sqrt(count) / abs(v) if v != 0 else 0.0) for k, v in whole.items()}

    def _metrics_over(self, window: tuple[float, float], weighting: str, bump_stop: float) -> dict[str, float]:
        from .comfort import crest_factor, vdv

        if not (isinstance(bump_stop, int | float) and math.isfinite(bump_stop) and bump_stop > 0):
            raise ModelError(f"bump_stop: expected the free stroke to the stops, a length > 0 m, got {bump_stop!r}")
        fs = 1.0 / float(self.t[1] - self.t[0])
        t0, t1 = window
        m = (self.t >= t0) & (self.t <= t1)

        def mean(y: np.ndarray) -> float:
            return _window_mean(self.t, y, t0, t1)

        if "body_acceleration" not in self.outputs:
            raise ModelError(f"unknown output 'body_acceleration' (outputs: {', '.join(self.outputs)})")
        acc = self.outputs["body_acceleration"]
        a = acc[m]
        aw = self.weighted("body_acceleration", weighting)
        if aw is None:  # (a periodic window: weighted over its whole periods, exactly)
            from .comfort import weight_signal

            aw_in = weight_signal(a, fs, weighting, method="fft")
            aw_rms = float(np.sqrt(np.mean(aw_in**2)))
        else:
            aw_in = aw[m]
            aw_rms = math.sqrt(mean(aw**2))
        out = {"body_acceleration_rms": math.sqrt(mean(acc**2)), "body_acceleration_peak": float(np.abs(a).max()),
               f"body_acceleration_{weighting}_rms": aw_rms,
               f"body_acceleration_{weighting}_vdv": float(vdv(aw_in, fs, None)),
               f"body_acceleration_{weighting}_crest": float(crest_factor(aw_in, fs, None))}
        for name, y in self.outputs.items():
            if name.startswith("body_acceleration_") or name in ("pitch_acceleration", "roll_acceleration"):
                out[f"{name}_rms"] = math.sqrt(mean(y**2))
            if name.startswith("stroke"):
                centre = mean(y)
                out[f"{name}_rms"] = math.sqrt(max(mean((y - centre) ** 2), 0.0))
                out[f"{name}_peak"] = float(np.abs(y[m]).max())
                out[f"{name}_working_space_ratio"] = out[f"{name}_peak"] / bump_stop
                out[f"{name}_on_stops_fraction"] = float(np.mean(np.abs(y[m]) >= bump_stop))
        for i, f in self.tyre_force.items():
            out[f"dynamic_tyre_load_ratio_{i}"] = math.sqrt(mean((f - self.static_load[i]) ** 2)) / self.static_load[i]
            out[f"airborne_fraction_{i}"] = (self.airborne[i] if window == self.window and i in self.airborne
                                             else float(np.mean(f[m] <= 0.0)))
        return _per_axle(out)


#: the corners of each axle of the full car (their metrics' worst value is the axle's)
AXLES = {"front": ("fl", "fr"), "rear": ("rl", "rr")}


def _per_axle(metrics: dict[str, float]) -> dict[str, float]:
    """``metrics`` with, for a four-wheel car, each corner metric's worst value over an axle's two corners
    (``stroke_front_peak`` = the larger of ``stroke_fl_peak`` and ``stroke_fr_peak``; the airborne fraction and
    tyre-load names end in the road input, ``…_zr_fl``)."""
    out = dict(metrics)
    for axle, (a, b) in AXLES.items():
        for key, value in metrics.items():
            for sep in ("_zr_", "_"):
                if f"{sep}{a}" in key and (key.endswith(f"{sep}{a}") or f"{sep}{a}_" in key):
                    other = key.replace(f"{sep}{a}", f"{sep}{b}", 1)
                    if other in metrics:
                        name = key.replace(f"{sep}{a}", f"_{axle}", 1)
                        out.setdefault(name, max(value, metrics[other]))
                    break
    return out


def _window_mean(t: np.ndarray, y: np.ndarray, t0: float, t1: float) -> float:
    """``(1/(t1 − t0)) ∫ y dt`` over ``[t0, t1]`` by the trapezoidal rule, the ends linearly interpolated."""
    inside = (t > t0) & (t < t1)
    tt = np.concatenate([[t0], t[inside], [t1]])
    yy = np.concatenate([[np.interp(t0, t, y)], y[inside], [np.interp(t1, t, y)]])
    return float(np.sum(0.5 * (yy[1:] + yy[:-1]) * np.diff(tt)) / (t1 - t0))


@dataclass(frozen=True)
class RideCase:
    """One ride of a batch (:func:`simulate_rides`): a road, a speed profile and parameter overrides.

    Attributes
    ----------
    road
        A road of :mod:`ofrf.vehicle.roads`.
    speed
        :class:`~ofrf.vehicle.roads.SpeedProfile`.
    values
        Parameter overrides of the model (a design), or ``None``.
    duration
        This ride's simulated time (s, or ``"auto"``), instead of the batch's ``duration`` (a bump ridden
        for a fixed time beside random roads ridden until settled), or ``None``.
    """

    road: Any
    speed: Any
    values: Mapping[str, float] | None = None
    duration: float | str | None = None


#: batches of a random road's window for :meth:`RideResult.metric_errors` (at most)
RANDOM_BATCHES = 8
#: a batch lasts at least this many decay times ``1/σ`` of the slowest mode
BATCH_DECAY_TIMES = 5.0

#: RK4 step of the compiled rides: ``ω_max h ≤ RK4_STEP``, ω_max the fastest mode's angular frequency with
#: the windowed linear terms (bump stops, piecewise dampers) engaged. Measured against DOP853 at rtol 1e-11
#: (``benchmarks/ride.py``, ``tests/vehicle/test_compiled_rides.py``): metrics within 1.2e-6 on class-C roads
#: (3e-7 at 0.1, 2.9e-6 at 0.2), 6e-6 over stiff bump stops
RK4_STEP = 0.15


@dataclass(kw_only=True)
class _Design:
    """What the rides of one design (model and parameter values) share."""

    sysv: Any
    num: Any
    wheels: list[tuple[str, str, float, str]]
    loads: dict[str, float]
    Minv: np.ndarray
    C: np.ndarray
    K: np.ndarray
    kt: float
    ct: float
    iu: list[int]
    lam: np.ndarray
    omega_max: float
    outs: _OutputTable


@dataclass(frozen=True, kw_only=True)
class _OutputTable:
    """How a design's reported outputs follow from a ride's record: ``Σ_k weights[k] @ [q, q̇, q̈, zr, żr][k]``
    for the ``linear`` ones (``zr, żr``: the road heights and rates under the wheels), the dynamic contact
    force of wheel ``j`` for the ``tyre`` ones; ``order`` the model's."""

    linear: list[str]
    weights: tuple[np.ndarray, ...]
    tyre: list[tuple[str, int]]
    order: list[str]


def _output_table(sysv: Any, num: Any, wheels: list[tuple[str, str, float, str]]) -> _OutputTable:
    names, names_in = sysv.output_names, [i.name for i in sysv.inputs]
    inputs = [name for name, _, _, _ in wheels]
    tyre = [(o, inputs.index(f"zr{o[len('tyre_force'):]}")) for o in names if o.startswith("tyre_force")]
    # (outputs that need the nonlinear term values, the suspension forces, are not reported here)
    linear = [i for i, o in enumerate(names) if not o.startswith("tyre_force") and not np.any(num.out_terms[0, i])]
    cols = [names_in.index(name) for name in inputs]
    weights = tuple(np.ascontiguousarray(w) for w in (num.out_q[0, linear], num.out_dq[0, linear],
                                                      num.out_ddq[0, linear], num.out_u[0, linear, 0][:, cols],
                                                      num.out_u[0, linear, 1][:, cols]))
    reported = {names[i] for i in linear} | {o for o, _ in tyre}
    return _OutputTable(linear=[names[i] for i in linear], weights=weights, tyre=tyre,
                        order=[o for o in names if o in reported])


@dataclass(kw_only=True)
class _Ride(_Design):
    """Everything one ride needs before and after its integration: its design's, and its own."""

    F0: np.ndarray
    plan: Any
    duration: float
    decay_time: float
    case: RideCase
    sampler: Any = None


def _fastest_mode(num: Any, M: np.ndarray, C: np.ndarray, K: np.ndarray, lam: np.ndarray) -> float:
    """The largest angular frequency of the linear model and of it with every windowed linear term engaged
    (a bump stop's stiffness, a piecewise damper's slope), rad/s: the RK4 step's scale."""
    W, coef, acts, pd, pv, win = num.W[0], num.coef[0], num.acts[0], num.pd, num.pv, num.win
    Ke, Ce = K.copy(), C.copy()
    for t in range(pd.shape[0]):
        if win[t, 0] < 0 or pd[t].sum() + pv[t].sum() != 1:
            continue
        c = int(np.flatnonzero(pd[t] + pv[t])[0])
        (Ke if pd[t, c] else Ce)[:] += coef[t] * np.outer(acts[t], W[c])
    if np.array_equal(Ke, K) and np.array_equal(Ce, C):
        return float(np.abs(lam).max())
    return float(max(np.abs(lam).max(), np.abs(state_eigenvalues(M, Ce, Ke)).max()))


def _design(system: Any, values: dict[str, float]) -> _Design:
    sysv = system.with_values(**values) if values else system
    wheels = wheel_layout(sysv)
    num = sysv.numeric()
    M, C, K = num.M[0].copy(), num.C[0].copy(), num.K[0].copy()
    lam = state_eigenvalues(M, C, K)  # (the slowest mode sets the settling, the fastest the RK4 step)
    kt = sysv.parameter("kt").value
    ct = sysv.parameter("ct").value if "ct" in sysv.parameter_names else 0.0
    iu = [sysv.dofs.index(zu) for _, zu, _, _ in wheels]
    for i in iu:  # the tyre forces are added explicitly
        K[i, i] -= kt
        C[i, i] -= ct
    omega = _fastest_mode(num, M, num.C[0], num.K[0], lam)
    return _Design(sysv=sysv, num=num, wheels=wheels, loads=static_wheel_loads(sysv), Minv=np.linalg.inv(M), C=C,
                   K=K, kt=kt, ct=ct, iu=iu, lam=lam, omega_max=omega, outs=_output_table(sysv, num, wheels))


def _setup(system: Any, case: RideCase, duration: float | str, window: tuple[float, float] | None,
           fs: float, designs: dict[Any, _Design] | None = None) -> _Ride:
    """One ride's set-up (``designs``: the designs set up so far, by their parameter values)."""
    key = tuple(sorted((case.values or {}).items()))
    d = designs.get(key) if designs is not None else None
    if d is None:
        d = _design(system, case.values or {})
        if designs is not None:
            designs[key] = d
    wheels, loads = d.wheels, d.loads
    decay = decay_of(d.lam)
    road = case.road
    timing = road.timing() if hasattr(road, "timing") else RoadTiming("random")
    if timing.kind != "periodic":  # (the weighting filters run from rest too: their memory settles as well)
        decay = (min(decay[0], WEIGHTING_DECAY), decay[1])
    behind = max(b for _, _, b, _ in wheels)
    if duration == "auto":
        duration = required_duration(timing, case.speed, behind, decay) + 1.0 / fs  # (its last sample after it)
        if not (math.isfinite(duration) and duration * fs <= 2e6):
            raise ModelError(f"duration 'auto': the ride would not settle within {2e6 / fs:.4g} s "
                             f"(slowest decay rate {decay[0]:.3g} 1/s); give a duration")
    end = _road_end(road)
    if end is not None and float(case.speed.distance(float(duration))) > end:
        raise ModelError(f"road: the ride reaches x = {float(case.speed.distance(float(duration))):.6g} m, past the "
                         f"end of the measured profile at {end:.6g} m; shorten the duration or lengthen the profile")
    plan = plan_window(timing, case.speed, behind, decay, float(duration), window, fs)
    shared = {f.name: getattr(d, f.name) for f in fields(_Design)}
    return _Ride(**shared, F0=np.array([loads[name] for name, _, _, _ in wheels]), plan=plan,
                 duration=float(duration), decay_time=1.0 / decay[0] if decay[0] > 0 else math.inf, case=case)


def _road_end(road: Any) -> float | None:
    """The last distance a road is defined to (a measured profile's), m, or ``None`` for a road without end."""
    ends = [_road_end(p) for p in getattr(road, "parts", ())]
    if hasattr(road, "extent"):
        ends.append(road.extent[1])
    known = [e for e in ends if e is not None]
    return min(known) if known else None


def _check_ride_options(duration: Any, window: Any, contact: str, fs: float) -> tuple[float, float] | None:
    if contact not in ("unilateral", "bilateral"):
        raise ModelError(f"contact must be 'unilateral' or 'bilateral', got {contact!r}")
    if not (duration == "auto" or (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0)):
        raise ModelError(f"duration: expected a positive time in s or 'auto', got {duration!r}")
    if not (math.isfinite(fs) and fs > 0) or (duration != "auto" and duration * fs > 2e6):
        raise ModelError(f"fs: expected a positive rate with duration·fs ≤ 2e6 samples, got {fs}")
    asked = None if window is None else (float(window[0]), float(window[1]))
    if asked is not None and not (0 <= asked[0] < asked[1] and (duration == "auto" or asked[1] <= duration)):
        raise ModelError(f"window: expected 0 ≤ t0 < t1 ≤ duration = {duration}, got {window}")
    return asked


def simulate_rides(system: Any, cases: Any, *, duration: float | str, window: tuple[float, float] | None = None,
                   contact: Literal["unilateral", "bilateral"] = "unilateral", fs: float = 1000.0,
                   threads: int | None = None, compute: Any = None) -> list[RideResult]:
    """Many rides of one model (designs × speeds × roads) in one compiled kernel, threads across rides.

    Each ride is integrated from rest at static equilibrium by the fourth-order Runge–Kutta scheme at a
    fixed step of :data:`RK4_STEP` over its fastest mode's angular frequency (and a whole fraction of the
    output interval), the road under every wheel precomputed at the half steps; a step across which a tyre's
    contact or a term's window switches is integrated again in pieces that end at the switches
    (:mod:`ofrf.vehicle._ride_kernel`; the tests compare the metrics with DOP853's: 2.7e-7 with lift-off,
    6e-6 over stiff bump stops).

    Parameters
    ----------
    system
        A model of :mod:`ofrf.vehicle.models`.
    cases
        :class:`RideCase` per ride.
    duration
        Simulated time, s, or ``"auto"``: each ride just long enough to settle
        (:func:`~ofrf.vehicle.settling.required_duration`).
    window, contact, fs
        As for :func:`simulate_ride`.
    threads
        Threads across rides (default: by batch size and free cores, see :mod:`ofrf._threads`).
    compute
        A :class:`~ofrf.compute.Compute` to run the rides on a ``dask.distributed`` cluster, in chunks of
        :data:`CLUSTER_CHUNK` rides (a chunk whose worker is lost is run again); ``None``: in this process.

    Returns
    -------
    list of RideResult
        In the order of ``cases``; each ride's numbers do not depend on the batch it is in (its step comes
        from its own fastest mode), so a cluster's results equal the local ones.
    """
    asked = _check_ride_options(duration, window, contact, fs)
    cases = list(cases)
    if not cases:
        return []
    for c in cases:
        if not isinstance(c, RideCase):
            raise ModelError(f"cases: expected RideCase items, got {type(c).__name__}")
    for c in cases:
        if c.duration is not None:
            _check_ride_options(c.duration, window, contact, fs)
    if compute is not None and getattr(compute, "distributed", False):
        return _rides_on_cluster(system, cases, compute, duration=duration, window=window, contact=contact, fs=fs)
    designs: dict[Any, _Design] = {}
    rides = [_setup(system, c, duration if c.duration is None else c.duration, asked, fs, designs) for c in cases]
    inputs = [(name, behind, track) for name, _, behind, track in rides[0].wheels]
    behind = max(b for _, b, _ in inputs)
    longest = max(r.duration for r in rides) + 1.0 / fs
    samplers: dict[int, RoadSampler] = {}
    for r in rides:  # (one table per road, over the stretch all its rides cover; the same grid for any batch)
        if id(r.case.road) not in samplers:
            far = max(float(q.case.speed.distance(longest)) for q in rides if q.case.road is r.case.road)
            samplers[id(r.case.road)] = RoadSampler(r.case.road, -behind - 1.0, far + 1.0)
        r.sampler = samplers[id(r.case.road)]
    # (each ride's RK4 step from its own fastest mode, so a ride gives the same numbers in any batch: rides of
    # one step size are integrated together)
    subs = [max(1, math.ceil(r.omega_max / (fs * RK4_STEP))) for r in rides]
    out: list[RideResult | None] = [None] * len(rides)
    for sub in sorted(set(subs)):
        idx = [i for i, s_ in enumerate(subs) if s_ == sub]
        for i, res in zip(idx, _integrate([rides[i] for i in idx], inputs, sub, fs, contact, threads)):
            out[i] = res
    return out  # type: ignore[return-value]


#: about how long the ride kernel compiles, in seconds on 2 cores (``benchmarks/cold_start.py``; for the order
#: in which ``ofrf compile`` hands out its groups, see :data:`ofrf.solve.precompile.GROUP_SECONDS`)
RIDE_COMPILE_SECONDS = 8.0


def compile_ride_kernel() -> None:
    """Compile the ride kernel (or load it from numba's cache) by one short ride: ``ofrf compile`` does it
    ahead of the first ride. The kernel has one specialisation, for every model."""
    from .models import quarter_car_2dof
    from .roads import Bump, SpeedProfile

    simulate_rides(quarter_car_2dof(), [RideCase(Bump(0.05, 0.5, start=0.1), SpeedProfile(5.0))], duration=0.3,
                   fs=200.0, threads=1)


#: rides per task on a cluster (:func:`simulate_rides` with ``compute``)
CLUSTER_CHUNK = 16


def _rides_on_cluster(system: Any, cases: list[RideCase], compute: Any, **options: Any) -> list[RideResult]:
    """The rides in chunks on a cluster, results in the order of ``cases``."""
    from ..compute import cluster, run_tasks

    chunks = [cases[i:i + CLUSTER_CHUNK] for i in range(0, len(cases), CLUSTER_CHUNK)]
    got: dict[int, list[RideResult]] = {}
    with cluster(compute) as client:
        run_tasks(ride_chunk, [(system, chunk, options) for chunk in chunks], client=client,
                  on_result=got.__setitem__)
    return [r for i in range(len(chunks)) for r in got[i]]


def ride_chunk(system: Any, cases: list[RideCase], options: dict[str, Any]) -> list[RideResult]:
    """One cluster task of :func:`simulate_rides`: its rides in the worker's process, one thread.

    Parameters
    ----------
    system
        The model.
    cases
        The chunk's rides.
    options
        ``duration``, ``window``, ``contact``, ``fs``.
    """
    return simulate_rides(system, cases, threads=1, **options)


def _integrate(rides: list[_Ride], inputs: list[tuple[str, float, str]], sub: int, fs: float, contact: str,
               threads: int | None) -> list[RideResult]:
    """Rides of one RK4 step ``1/(fs·sub)`` in one kernel call."""
    from .._threads import SERIAL_BELOW, kernel_threads
    from ..solve import kernel_tier
    from ._ride_kernel import integrate_rides
    from .roads import wheel_inputs

    h = 1.0 / (fs * sub)
    counts = np.array([int(math.floor(r.duration * fs + 1e-9)) + 1 for r in rides], dtype=np.int64)
    roads: dict[tuple[int, Any], tuple[int, RideCase]] = {}  # (road, speed) → row of Z, DZ and a case of it
    for r in rides:
        roads.setdefault((id(r.case.road), r.case.speed), (len(roads), r.case))
    steps = int((counts.max() - 1) * sub)
    t_half = np.arange(2 * steps + 1) * (0.5 * h)
    Z = np.empty((len(roads), t_half.size, len(inputs)))
    DZ = np.empty_like(Z)
    for key, (i, case) in roads.items():
        sampler = next(r.sampler for r in rides if id(r.case.road) == key[0])
        w = wheel_inputs(case.road, case.speed, t_half, inputs, sampler=sampler)
        for j, (name, _, _) in enumerate(inputs):
            Z[i, :, j], DZ[i, :, j] = w[name]
    nums = [r.num for r in rides]
    road_of = np.array([roads[(id(r.case.road), r.case.speed)][0] for r in rides])
    stack = np.ascontiguousarray
    # (a ride is thousands of steps: worth a thread of its own, unlike a steady-state point)
    with kernel_threads(len(rides) * SERIAL_BELOW, threads=threads):
        Q, DQ, DDQ = integrate_rides(
            stack([r.Minv for r in rides]), stack([r.C for r in rides]), stack([r.K for r in rides]),
            stack([n.W[0] for n in nums]), stack([n.coef[0] for n in nums]), stack([n.acts[0] for n in nums]),
            nums[0].pd, nums[0].pv, nums[0].win, np.array(rides[0].iu, dtype=np.int64),
            np.array([r.kt for r in rides]), np.array([r.ct for r in rides]), stack([r.F0 for r in rides]),
            contact == "unilateral", road_of, Z, DZ, h, sub, counts)
    with kernel_tier("compiled"):  # (a ride's record is thousands of samples)
        # (the road at the output times: every 2·sub-th half step of the kernel's input)
        return [_assemble(r, Q[b, :counts[b]], DQ[b, :counts[b]], contact, fs, f"RK4, step {h:.3g} s",
                          road=(Z[road_of[b], ::2 * sub][:counts[b]], DZ[road_of[b], ::2 * sub][:counts[b]]),
                          ddq=DDQ[b, :counts[b]])
                for b, r in enumerate(rides)]


def simulate_ride(system: Any, road: Any, speed: Any, *, duration: float | str,
                  window: tuple[float, float] | None = None,
                  contact: Literal["unilateral", "bilateral"] = "unilateral", fs: float = 1000.0,
                  rtol: float = 1e-8, atol: float = 1e-10, check: bool = False,
                  values: Mapping[str, float] | None = None,
                  method: Literal["rk4", "dop853"] = "rk4") -> RideResult:
    """Drive a vehicle model over a road from rest at static equilibrium.

    Parameters
    ----------
    system
        A model of :mod:`ofrf.vehicle.models` (any dampers).
    road
        A road of :mod:`ofrf.vehicle.roads`.
    speed
        :class:`~ofrf.vehicle.roads.SpeedProfile` (ramp then constant speed).
    duration
        Simulated time, s, or ``"auto"`` (just long enough to settle, see
        :func:`~ofrf.vehicle.settling.required_duration`).
    window
        Analysis window ``(t0, t1)``, s (default: from the settling time of :mod:`ofrf.vehicle.settling`,
        whole periods on a periodic road, the whole run for a bump). A window that starts before the
        start-up transient has decayed gives the status ``not-settled``.
    contact
        ``"unilateral"`` (the tyre cannot pull) or ``"bilateral"`` (the linear tyre of the frequency-domain
        models).
    fs
        Output sampling rate, Hz.
    rtol, atol
        Tolerances of the DOP853 integration (``method="dop853"`` or ``check=True``).
    check
        Compare with an independent integration and report the relative RMS difference of the body
        acceleration over the window in :attr:`RideResult.integration_error`: the compiled RK4 ride
        against scipy's DOP853, a DOP853 ride against one with tolerances ÷ 10.
    values
        Parameter overrides.
    method
        ``"rk4"`` (the compiled kernel of :func:`simulate_rides`, default) or ``"dop853"`` (scipy's adaptive
        integrator with a Python right-hand side: the reference).

    Returns
    -------
    RideResult
    """
    if method not in ("rk4", "dop853"):
        raise ModelError(f"method must be 'rk4' or 'dop853', got {method!r}")
    case = RideCase(road, speed, values)
    if method == "rk4":
        res = simulate_rides(system, [case], duration=duration, window=window, contact=contact, fs=fs)[0]
        if check and res.status is not Status.FAILED:
            ref = simulate_ride(system, road, speed, duration=res.t[-1], window=res.window, contact=contact, fs=fs,
                                rtol=rtol, atol=atol, values=values, method="dop853")
            res = _with_error(res, ref)
        return res
    asked = _check_ride_options(duration, window, contact, fs)
    ride = _setup(system, case, duration, asked, fs)
    sol = _dop853(ride, contact, fs, rtol, atol)
    t_out = np.arange(int(math.floor(ride.duration * fs + 1e-9)) + 1) / fs
    if not sol.success or sol.y.shape[1] != t_out.size:
        return RideResult(t=t_out, outputs={}, tyre_force={}, airborne={}, static_load=ride.loads,
                          window=ride.plan.window, contact=contact, status=Status.FAILED,
                          message=f"integration failed: {sol.message}")
    n = ride.Minv.shape[0]
    res = _assemble(ride, sol.y[:n].T, sol.y[n:].T, contact, fs, "DOP853")
    if check:
        fine = _dop853(ride, contact, fs, rtol / 10, atol / 10)
        if fine.success and fine.y.shape[1] == t_out.size:
            res = _with_error(res, _assemble(ride, fine.y[:n].T, fine.y[n:].T, contact, fs, "DOP853"))
    return res


def _with_error(res: RideResult, ref: RideResult) -> RideResult:
    """``res`` with its integration error: the relative RMS difference of its body acceleration from
    ``ref``'s over the window."""
    from dataclasses import replace

    m = (res.t >= res.window[0]) & (res.t <= res.window[1])
    a, b = res.outputs["body_acceleration"][m], ref.outputs["body_acceleration"][m]
    err = float(np.sqrt(np.mean((a - b) ** 2)) / max(float(np.sqrt(np.mean(b**2))), 1e-300))
    return replace(res, integration_error=err)


def _dop853(ride: _Ride, contact: str, fs: float, rtol: float, atol: float) -> Any:
    """scipy's DOP853 over the ride with a Python right-hand side (the reference integration)."""
    from scipy.integrate import solve_ivp

    from ..solve.time_domain import equations_of_motion

    n = ride.Minv.shape[0]
    road, speed = ride.case.road, ride.case.speed
    inputs = [(name, behind, track) for name, _, behind, track in ride.wheels]
    behind = np.array([b for _, b, _ in inputs])
    groups = [(tr, np.array([j for j, (_, _, t_) in enumerate(inputs) if t_ == tr])) for tr in ("left", "right")]
    groups = [(tr, idx) for tr, idx in groups if idx.size]
    has_terms = ride.num.coef.shape[1] > 0
    iu, F0, kt, ct = ride.iu, ride.F0, ride.kt, ride.ct

    def road_at(t: float) -> tuple[np.ndarray, np.ndarray]:
        """Road height and rate under every wheel at time ``t`` (one profile call per track)."""
        x = float(speed.distance(t))
        v = float(speed.velocity(t))
        z = np.empty(len(inputs))
        dz = np.empty(len(inputs))
        for track, idx in groups:
            z[idx], slope = profile_and_slope(road, x - behind[idx], track)
            dz[idx] = slope * v
        return z, dz

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, dq = y[:n], y[n:]
        zr, dzr = road_at(t)
        f = F0 + kt * (zr - q[iu]) + ct * (dzr - dq[iu])
        if contact == "unilateral":
            f = np.maximum(f, 0.0)
        force = np.zeros(n)
        force[iu] = f - F0
        ddq = equations_of_motion(q, dq, force, Minv=ride.Minv, C=ride.C, K=ride.K,
                                  nonlinear=(lambda a, b: _nonlinear(ride, a[None], b[None])[0]) if has_terms
                                  else None)
        return np.concatenate([dq, ddq])

    t_out = np.arange(int(math.floor(ride.duration * fs + 1e-9)) + 1) / fs
    return solve_ivp(rhs, (0.0, float(t_out[-1])), np.zeros(2 * n), method="DOP853", t_eval=t_out, rtol=rtol,
                     atol=atol, max_step=0.25 / fs * 10)


def _nonlinear(ride: _Ride, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    from ..solve.evaluate import nonlinear_forces

    return nonlinear_forces(ride.num, q[None], dq[None])[0]


def _assemble(ride: _Ride, q: np.ndarray, dq: np.ndarray, contact: str, fs: float, integrator: str, *,
              road: tuple[np.ndarray, np.ndarray] | None = None, ddq: np.ndarray | None = None) -> RideResult:
    """The ride's outputs, tyre forces and window status from its states ``q, dq (T, n)`` at ``t = i/fs``
    (``road``: the road heights and rates under the wheels there, ``(T, w)`` each, and ``ddq`` the
    accelerations, if already known)."""
    from ..solve.time_domain import equations_of_motion
    from .roads import wheel_inputs

    num, wheels, loads, plan = ride.num, ride.wheels, ride.loads, ride.plan
    t_out = np.arange(q.shape[0]) / fs
    inputs = [(name, behind, track) for name, _, behind, track in wheels]
    iu, F0 = ride.iu, ride.F0
    if road is None:
        w = wheel_inputs(ride.case.road, ride.case.speed, t_out, inputs, sampler=ride.sampler)
        zr = np.stack([w[name][0] for name, _, _ in inputs], axis=1)
        dzr = np.stack([w[name][1] for name, _, _ in inputs], axis=1)
    else:
        zr, dzr = road
    F = F0 + ride.kt * (zr - q[:, iu]) + ride.ct * (dzr - dq[:, iu])
    if contact == "unilateral":
        F = np.maximum(F, 0.0)
    acc = ddq
    if acc is None:  # (the compiled rides record it; the DOP853 path does not)
        force = np.zeros_like(q)
        force[:, iu] = F - F0
        acc = equations_of_motion(q, dq, force, Minv=ride.Minv, C=ride.C, K=ride.K,
                                  nonlinear=(lambda a, b: _nonlinear(ride, a, b)) if num.coef.shape[1] else None)
    tab = ride.outs
    outputs: dict[str, np.ndarray] = {}
    if tab.linear:  # (all of them in a few products; no road input has a second derivative here)
        Y = sum(w @ x.T for w, x in zip(tab.weights, (q, dq, acc, zr, dzr)))
        outputs.update(zip(tab.linear, Y))
    for o, j in tab.tyre:
        outputs[o] = F[:, j] - F0[j]
    outputs = {o: outputs[o] for o in tab.order}
    win = plan.window
    m = (t_out >= win[0]) & (t_out <= win[1])
    airborne = {name: float(np.mean(F[m, j] <= 0.0)) for j, (name, _, _) in enumerate(inputs)}
    lifted = [name for name, v in airborne.items() if v > 0]
    msg = (f"{contact} contact; " + ("wheels off the ground: " + ", ".join(f"{k} {100 * v:.1f} %"
                                                                        for k, v in airborne.items() if v > 0)
                                     + " of the window (frequency-domain results do not apply)"
                                     if lifted else "the wheels stay on the ground"))
    finite = bool(np.all(np.isfinite(q)) and np.all(np.isfinite(dq)))
    res = RideResult(t=t_out, outputs=outputs, tyre_force={name: F[:, j] for j, (name, _, _) in enumerate(inputs)},
                     airborne=airborne, static_load=loads, window=win, contact=contact,
                     status=plan.status if finite else Status.DIVERGING,
                     message=(f"{plan.message}; {msg}; {integrator}" if finite
                              else f"the ride's states became non-finite ({integrator})"),
                     integration_error=None, settling_time=plan.settling_time, period=plan.period, kind=plan.kind,
                     decay_time=ride.decay_time)
    return _confirm_periodic(res)


#: longest subharmonic a ride on a periodic road is checked for (its response repeating every p road periods)
SUBHARMONIC_MAX = 8
#: a periodic ride's body acceleration over its last road period repeats the one before to this fraction of its
#: peak (sample by sample: with the wheel lifting off, the samples next to the contact switches differ by some
#: per cent from one period to the next while the metrics agree to 1e-4)
REPEAT_TOL = 0.05


def _confirm_periodic(res: RideResult) -> RideResult:
    """A periodic ride is settled only when its window's first and last periods agree (else ``not-settled``)
    and its response repeats after one road period (else ``not-periodic``: a subharmonic, whose period is
    said, or no period at all)."""
    from dataclasses import replace

    if res.kind != "periodic" or res.status is not Status.CONVERGED:
        return res
    errors = res.metric_errors()
    keys = ["body_acceleration_rms"] + [k for k in errors if k.startswith("dynamic_tyre_load_ratio")]
    worst = max(keys, key=lambda k: errors[k])
    rest = res.message.split("; ", 1)[-1]
    if errors[worst] > PERIOD_TOL:
        return replace(res, status=Status.NOT_SETTLED,
                       message=(f"the response does not repeat yet: {worst} differs by {errors[worst]:.2g} between "
                                f"the window's first and last periods (tolerance {PERIOD_TOL:g}); run longer; {rest}"))
    from scipy.interpolate import CubicSpline

    spline = CubicSpline(res.t, res.outputs["body_acceleration"])
    miss = _repeat_error(res, spline, 1)
    if miss <= REPEAT_TOL:
        return res
    tried = {p: _repeat_error(res, spline, p) for p in range(2, SUBHARMONIC_MAX + 1)}
    fits = [p for p, e in tried.items() if e <= REPEAT_TOL / 10]
    checked = [p for p, e in tried.items() if math.isfinite(e)]
    what = (f"it repeats every {fits[0]} road periods (a subharmonic response of period {fits[0] * res.period:.4g} s)"
            if fits else f"nor after 2 … {max(checked)} of them" if checked else
            "the run is too short after settling to look for a subharmonic")
    return replace(res, status=Status.NOT_PERIODIC,
                   message=(f"the response does not repeat after one road period ({res.period:.4g} s; its body "
                            f"acceleration differs by {miss:.2g} of its peak); {what}; {rest}"))


def _repeat_error(res: RideResult, spline: Any, p: int) -> float:
    """How far the body acceleration over the last road period differs from itself ``p`` periods earlier, relative
    to its peak (the earlier samples read by ``spline``, a cubic spline of the record: the period is not a whole
    number of samples); ``inf`` when the record is too short."""
    a, t = res.outputs["body_acceleration"], res.t
    T = float(res.period)  # type: ignore[arg-type]
    last = t >= t[-1] - T
    if t[-1] - (p + 1) * T < res.settling_time - 1e-9:
        return math.inf
    earlier = spline(t[last] - p * T)
    peak = float(np.abs(a[last]).max())
    return float(np.abs(a[last] - earlier).max()) / peak if peak > 0 else 0.0
