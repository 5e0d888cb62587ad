"""Handling: a yaw–roll vehicle on Fiala tyres with lateral load transfer through the suspension.

Model (ISO 8855 axes: x forward, y left, z up; small angles): lateral velocity ``v``, yaw rate ``r``, roll
angle ``φ`` (positive to the right, i.e. the body leans out of a left turn) at constant forward speed
``V``. The sprung mass ``ms`` rolls about an axis at height ``h_ra`` (its centre of gravity ``hs = h −
h_ra`` above it); the unsprung masses only translate::

    m (v̇ + V r) − ms hs φ̈ = Fyf + Fyr
    Izz ṙ = a Fyf − b Fyr
    (Ixx + ms hs²) φ̈ − ms hs (v̇ + V r) = ms g hs φ − Kφ φ − Mdamp(φ̇)

The roll moment of each axle, ``Kφi φ + Mdamp_i(φ̇)`` (springs ``ks t²/2``, anti-roll bar ``k t²``, the
corner dampers acting on ``±t φ̇/2``: any damper characteristic, so nonlinear dampers enter exactly),
moves load from the inner to the outer wheel of that axle, ``ΔFz_i = (Kφi φ + Mdamp_i)/t_i`` (plus the
direct share ``m_axle · ay · h_ra / t`` through the roll axis); each tyre's force follows the Fiala law at
its own load, so load transfer reduces an axle's grip (the load sensitivity that makes a car understeer
more as it corners harder). Slip angles ``αf = δ − (v + a r)/V``, ``αr = −(v − b r)/V``.

Steady-state cornering (:func:`steady_circle`) cannot see the dampers at all; a transient manoeuvre
(:func:`step_steer`, ISO 7401 style) can: roll rate, response times and the peak roll angle depend on
them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ModelError
from ..status import Status
from .models import BODY_MASS, DAMPING, IXX, SPRING, UNSPRUNG_MASS, VehicleGeometry

__all__ = ["HandlingModel", "handling_model", "steady_turn", "steady_circle", "SteadyCircle", "step_steer", "StepSteer"]

G = 9.80665
IZZ = 2180.0  # kg·m², thesis


@dataclass(frozen=True, kw_only=True)
class HandlingModel:
    """Parameters of the yaw–roll model (SI units).

    Attributes
    ----------
    mass, sprung_mass
        Total and sprung mass, kg.
    izz, ixx
        Yaw inertia of the whole car and roll inertia of the sprung mass about its centre of gravity, kg·m².
    geometry
        :class:`~ofrf.vehicle.models.VehicleGeometry` (wheelbase, CG position, tracks, CG height).
    roll_axis_height
        Height of the roll axis, m.
    roll_stiffness
        ``(front, rear)`` roll stiffness, N·m/rad.
    dampers
        ``(front, rear)`` corner damper force laws ``F(v)`` (N, v in m/s, extension positive).
    tyre
        :class:`~ofrf.vehicle.tyre.FialaTyre` (all four wheels).
    """

    mass: float
    sprung_mass: float
    izz: float
    ixx: float
    geometry: VehicleGeometry
    roll_axis_height: float
    roll_stiffness: tuple[float, float]
    dampers: tuple[Callable[[Any], Any], Callable[[Any], Any]] = field(repr=False)
    tyre: Any = field(repr=False)

    @property
    def hs(self) -> float:
        """Sprung centre of gravity above the roll axis, m."""
        return self.geometry.cg_height - self.roll_axis_height

    def static_axle_loads(self) -> tuple[float, float]:
        """Static loads of one front and one rear wheel, N."""
        g = self.geometry
        return (self.mass * G * g.cg_to_rear / g.wheelbase / 2, self.mass * G * g.cg_to_front / g.wheelbase / 2)

    def roll_moment(self, phi: Any, dphi: Any) -> tuple[np.ndarray, np.ndarray]:
        """Suspension roll moment of the front and rear axle, N·m (stiffness and dampers).

        Parameters
        ----------
        phi, dphi
            Roll angle (rad) and rate (rad/s).
        """
        out = []
        for i, t in enumerate((self.geometry.track_front, self.geometry.track_rear)):
            v = 0.5 * t * np.asarray(dphi, dtype=float)
            f = self.dampers[i]
            out.append(self.roll_stiffness[i] * np.asarray(phi, dtype=float) + 0.5 * t * (f(v) - f(-v)))
        return out[0], out[1]

    def axle_forces(self, alpha_f: Any, alpha_r: Any, ay: Any, phi: Any, dphi: Any) -> tuple[np.ndarray, ...]:
        """Lateral force of each axle (sum of its two Fiala tyres at their transferred loads) and the loads.

        Parameters
        ----------
        alpha_f, alpha_r
            Slip angles, rad.
        ay
            Lateral acceleration, m/s² (positive in a left turn).
        phi, dphi
            Roll angle, rad, and rate, rad/s.

        Returns
        -------
        Fyf, Fyr : numpy.ndarray
            N.
        loads : tuple
            ``(front inner, front outer, rear inner, rear outer)`` wheel loads, N.
        """
        g = self.geometry
        Mf, Mr = self.roll_moment(phi, dphi)
        Ff0, Fr0 = self.static_axle_loads()
        ay = np.asarray(ay, dtype=float)
        dff = Mf / g.track_front + self.mass * g.cg_to_rear / g.wheelbase * ay * self.roll_axis_height / g.track_front
        dfr = Mr / g.track_rear + self.mass * g.cg_to_front / g.wheelbase * ay * self.roll_axis_height / g.track_rear
        fi, fo, ri, ro = Ff0 - dff, Ff0 + dff, Fr0 - dfr, Fr0 + dfr
        Fyf = self.tyre.lateral_force(alpha_f, fi) + self.tyre.lateral_force(alpha_f, fo)
        Fyr = self.tyre.lateral_force(alpha_r, ri) + self.tyre.lateral_force(alpha_r, ro)
        return Fyf, Fyr, (fi, fo, ri, ro)


def _law(d: Any, default_c: float) -> Callable[[Any], Any]:
    from ..components.damper import PolynomialDamper

    if d is None:
        return lambda v: default_c * np.asarray(v, dtype=float)
    if isinstance(d, str):
        d = PolynomialDamper.parse(d)
    if isinstance(d, PolynomialDamper):
        return lambda v: d.force(v)
    if hasattr(d, "force"):
        return d.force
    raise ModelError(f"damper: expected a law string, a PolynomialDamper or a characteristic, got {type(d).__name__}")


def handling_model(*, geometry: VehicleGeometry | None = None, body_mass: float = BODY_MASS,
                   unsprung_mass: float = UNSPRUNG_MASS, izz: float = IZZ, ixx: float = IXX,
                   roll_axis_height: float = 0.1, stiffness: float | tuple[float, float] = SPRING,
                   anti_roll: tuple[float, float] = (0.0, 0.0), damper: Any = None, damper_rear: Any = None,
                   damping: float = DAMPING, tyre: Any = None) -> HandlingModel:
    """The yaw–roll model of the thesis's car (table 4.2 masses and suspension, the Fiala tyre of its .tir).

    Parameters
    ----------
    geometry
        :class:`~ofrf.vehicle.models.VehicleGeometry` (default SUV-like).
    body_mass, unsprung_mass
        kg (sprung mass; unsprung per wheel).
    izz, ixx
        Yaw inertia of the car and roll inertia of the body, kg·m².
    roll_axis_height
        m (default 0.1; the thesis does not give it).
    stiffness
        Corner spring stiffness, N/m: one number or ``(front, rear)``.
    anti_roll
        Anti-roll bar rates at the wheel, N/m, ``(front, rear)``.
    damper, damper_rear
        Corner damper characteristics (law strings, :class:`~ofrf.components.PolynomialDamper` or any
        characteristic with ``force(v)``); default linear ``damping``.
    damping
        Linear corner damping when no damper is given, N·s/m.
    tyre
        :class:`~ofrf.vehicle.tyre.FialaTyre` (default: the thesis's .tir file).
    """
    from .tyre import THESIS_TYRE, read_tir

    g = geometry or VehicleGeometry()
    ks = (stiffness, stiffness) if isinstance(stiffness, int | float) else tuple(stiffness)
    if len(ks) != 2 or min(ks) <= 0 or min(anti_roll) < 0:
        raise ModelError(f"stiffness, anti_roll: expected positive (front, rear) values, got {stiffness}, {anti_roll}")
    if not 0 <= roll_axis_height < g.cg_height:
        raise ModelError(f"roll_axis_height: expected 0 ≤ h < cg_height = {g.cg_height} m, got {roll_axis_height}")
    kphi = (ks[0] * g.track_front**2 / 2 + anti_roll[0] * g.track_front**2,
            ks[1] * g.track_rear**2 / 2 + anti_roll[1] * g.track_rear**2)
    front = _law(damper, damping)
    rear = front if damper_rear is None else _law(damper_rear, damping)
    return HandlingModel(mass=body_mass + 4 * unsprung_mass, sprung_mass=body_mass, izz=izz, ixx=ixx, geometry=g,
                         roll_axis_height=roll_axis_height, roll_stiffness=kphi, dampers=(front, rear),
                         tyre=tyre if tyre is not None else read_tir(THESIS_TYRE))


# ---------------------------------------------------------------------------
# steady-state circular test
# ---------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class SteadyCircle:
    """A steady circular test at fixed steering and rising speed (GB/T 6323.6 style).

    Every field is in SI units (angles in rad); the test's customary display units are the ``…_deg`` and
    ``…_deg_per_g`` properties (:attr:`slip_difference_deg`, :attr:`roll_angle_deg`,
    :attr:`understeer_gradient_deg_per_g`).

    Attributes
    ----------
    speed, radius, lateral_acceleration
        m/s, m, m/s², ``(N,)`` (NaN past the grip limit, where ``status`` is ``failed``).
    slip_difference
        ``α1 − α2`` (front minus rear slip angle), rad, ``(N,)``; > 0 understeer.
    radius_ratio
        ``R/R0``, ``(N,)``.
    roll_angle
        rad, ``(N,)``.
    understeer_gradient
        ``K = d(α1 − α2)/d(ay)`` at small ``ay``, rad/(m/s²) (rad·s²/m).
    characteristic_speed
        ``sqrt(L / K)``, m/s (``inf`` for a neutral or oversteering car).
    status
        Per speed: ``converged``, or ``failed`` where the tyres cannot hold the circle.
    steer
        Front wheel steering angle, rad; ``r0`` the radius at vanishing speed, m.
    """

    speed: np.ndarray
    radius: np.ndarray
    lateral_acceleration: np.ndarray
    slip_difference: np.ndarray
    radius_ratio: np.ndarray
    roll_angle: np.ndarray
    understeer_gradient: float
    characteristic_speed: float
    status: np.ndarray
    steer: float
    r0: float

    @property
    def slip_difference_deg(self) -> np.ndarray:
        """``α1 − α2`` in degrees, ``(N,)`` (for display; :attr:`slip_difference` is in rad)."""
        return np.degrees(self.slip_difference)

    @property
    def roll_angle_deg(self) -> np.ndarray:
        """Roll angle in degrees, ``(N,)`` (for display; :attr:`roll_angle` is in rad)."""
        return np.degrees(self.roll_angle)

    @property
    def understeer_gradient_deg_per_g(self) -> float:
        """Understeer gradient in deg/g, the test's customary unit (:attr:`understeer_gradient` is in
        rad/(m/s²))."""
        return math.degrees(self.understeer_gradient) * G


def _axle_alpha(model: HandlingModel, axle: int, force: np.ndarray, ay: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Slip angles at which one axle makes ``force`` (vectorised bisection; NaN beyond its grip)."""
    force = np.asarray(force, dtype=float)

    def f(alpha: np.ndarray) -> np.ndarray:
        zero = np.zeros_like(alpha)
        Fy = model.axle_forces(alpha, zero, ay, phi, 0.0) if axle == 0 else model.axle_forces(zero, alpha, ay, phi, 0.0)
        return Fy[axle] - force

    lo = np.zeros_like(force)
    hi = np.full_like(force, math.radians(45.0))
    beyond = f(hi) < 0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        neg = f(mid) < 0
        lo = np.where(neg, mid, lo)
        hi = np.where(neg, hi, mid)
    return np.where(beyond, np.nan, 0.5 * (lo + hi))


def _roll_steady(model: HandlingModel, ay: Any) -> np.ndarray:
    kphi = sum(model.roll_stiffness)
    denom = kphi - model.sprung_mass * G * model.hs
    if denom <= 0:
        raise ModelError("the roll stiffness cannot hold the body up (Kφ ≤ ms g hs)")
    return model.sprung_mass * np.asarray(ay, dtype=float) * model.hs / denom


def _slips_at(model: HandlingModel, ay: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    g = model.geometry
    ay = np.asarray(ay, dtype=float)
    phi = _roll_steady(model, ay)
    af = _axle_alpha(model, 0, model.mass * ay * g.cg_to_rear / g.wheelbase, ay, phi)
    ar = _axle_alpha(model, 1, model.mass * ay * g.cg_to_front / g.wheelbase, ay, phi)
    return af, ar, phi


def steady_turn(model: HandlingModel, speed: Any, steer: float) -> tuple[np.ndarray, ...]:
    """Steady turns at fixed front steering ``steer`` (rad): ``δ = L/R + αf − αr`` with ``ay = V²/R``.

    Parameters
    ----------
    model
        :class:`HandlingModel`.
    speed
        Speeds, m/s (array).
    steer
        Front wheel angle, rad (> 0: a left turn).

    Returns
    -------
    radius, lateral_acceleration, alpha_f, alpha_r, roll : numpy.ndarray
        m, m/s², rad, rad, rad; NaN where the tyres cannot hold the turn.
    """
    V = np.atleast_1d(np.asarray(speed, dtype=float))
    L = model.geometry.wheelbase
    if not steer > 0:
        raise ModelError(f"steer: expected a positive angle, got {steer}")
    lo = np.zeros_like(V)
    hi = steer * V**2 / L  # the kinematic (neutral) turn bounds ay
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        af, ar, _ = _slips_at(model, mid)
        gm = L * mid / V**2 + af - ar - steer
        up = np.isfinite(gm) & (gm < 0)
        lo = np.where(up, mid, lo)
        hi = np.where(up, hi, mid)
    ay = 0.5 * (lo + hi)
    af, ar, phi = _slips_at(model, ay)
    resid = L * ay / V**2 + af - ar - steer
    bad = ~np.isfinite(resid) | (np.abs(resid) > 1e-9 + 1e-6 * steer)
    nan = np.where(bad, np.nan, 1.0)
    return V**2 / ay * nan, ay * nan, af * nan, ar * nan, phi * nan


def steady_circle(model: HandlingModel, *, radius0: float = 15.0, speeds: Any = None) -> SteadyCircle:
    """Fixed steering set for ``radius0`` at crawling speed; speed raised slowly (quasi-static states).

    Parameters
    ----------
    model
        :class:`HandlingModel`.
    radius0
        Initial radius, m (GB/T 6323.6: 15 m); the steering angle is ``δ = L/R0``.
    speeds
        Speeds, m/s (default 1 … 20 m/s in 0.5 m/s steps).
    """
    L = model.geometry.wheelbase
    if not radius0 > L:
        raise ModelError(f"radius0: expected a radius larger than the wheelbase ({L} m), got {radius0}")
    V = np.arange(1.0, 20.01, 0.5) if speeds is None else np.asarray(speeds, dtype=float)
    delta = L / radius0
    R, ay, af, ar, phi = steady_turn(model, V, delta)
    status = np.array([Status.CONVERGED if np.isfinite(x) else Status.FAILED for x in R], dtype=object)
    d = 0.01 * G
    a1, r1, _ = _slips_at(model, np.array([d]))
    k = float(a1[0] - r1[0]) / d  # rad per m/s², at 0.01 g (the linear range)
    vch = math.sqrt(L / k) if k > 0 else math.inf
    return SteadyCircle(speed=V, radius=R, lateral_acceleration=ay, slip_difference=af - ar, radius_ratio=R / radius0,
                        roll_angle=phi, understeer_gradient=k, characteristic_speed=vch, status=status, steer=delta,
                        r0=radius0)


# ---------------------------------------------------------------------------
# transient: step steer
# ---------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class StepSteer:
    """A step-steer response (ISO 7401 style).

    Every value is in SI units (angles in rad, rates in rad/s), the same unit for a quantity in the time
    series, :attr:`peak` and :attr:`steady`; convert for display (``math.degrees``).

    Attributes
    ----------
    t
        s, ``(T,)``.
    yaw_rate, lateral_acceleration, roll_angle, roll_rate
        rad/s, m/s², rad, rad/s, ``(T,)``.
    response_time
        Time from 50 % steering input to 90 % of the steady value, s: keys ``yaw_rate``,
        ``lateral_acceleration``, ``roll_angle``.
    peak
        Peak magnitudes: ``yaw_rate`` (rad/s), ``roll_angle`` (rad), ``roll_rate`` (rad/s); ``overshoot_yaw``
        (peak over steady value − 1, a ratio).
    steady
        Final values (end of the run): ``yaw_rate`` (rad/s), ``lateral_acceleration`` (m/s²), ``roll_angle``
        (rad).
    status, message
        ``converged``, or ``failed`` when the integration fails or the car leaves the tyres' range.
    """

    t: np.ndarray = field(repr=False)
    yaw_rate: np.ndarray = field(repr=False)
    lateral_acceleration: np.ndarray = field(repr=False)
    roll_angle: np.ndarray = field(repr=False)
    roll_rate: np.ndarray = field(repr=False)
    response_time: dict[str, float]
    peak: dict[str, float]
    steady: dict[str, float]
    status: Status
    message: str


def step_steer(model: HandlingModel, *, speed: float = 22.2, steer: float = math.radians(1.0),
               ramp: float = 0.1, duration: float = 6.0, fs: float = 200.0) -> StepSteer:
    """Steer the front wheels from 0 to ``steer`` in ``ramp`` seconds at constant ``speed``.

    Parameters
    ----------
    model
        :class:`HandlingModel`.
    speed
        m/s (default 80 km/h).
    steer
        Front wheel angle, rad.
    ramp
        Steering ramp time, s (ISO 7401: fast, 0.15 s at the steering wheel or less).
    duration
        s.
    fs
        Output sampling rate, Hz.
    """
    from scipy.integrate import solve_ivp

    if not (speed > 0 and duration > ramp >= 0 and fs > 0):
        raise ModelError("step_steer: need speed > 0, duration > ramp ≥ 0 and fs > 0")
    g = model.geometry
    a, b = g.cg_to_front, g.cg_to_rear
    m, ms, hs = model.mass, model.sprung_mass, model.hs
    Ixx = model.ixx + ms * hs**2  # about the roll axis
    A = np.array([[m, 0.0, -ms * hs], [0.0, model.izz, 0.0], [-ms * hs, 0.0, Ixx]])
    Ainv = np.linalg.inv(A)

    def delta(t: float) -> float:
        return steer * (min(t / ramp, 1.0) if ramp > 0 else 1.0)

    def forces(t: float, y: np.ndarray) -> tuple[float, float, float, float]:
        v, r, phi, dphi = y
        af = delta(t) - (v + a * r) / speed
        ar = -(v - b * r) / speed
        ay_est = speed * r  # the direct load transfer through the roll axis uses V r (exact in a steady turn)
        Fyf, Fyr, _ = model.axle_forces(af, ar, ay_est, phi, dphi)
        Mf, Mr = model.roll_moment(phi, dphi)
        return float(Fyf), float(Fyr), float(Mf + Mr), ay_est

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        v, r, phi, dphi = y
        Fyf, Fyr, Mroll, _ = forces(t, y)
        rhs_vec = np.array([Fyf + Fyr - m * speed * r, a * Fyf - b * Fyr,
                            ms * G * hs * phi - Mroll + ms * hs * speed * r])
        vd, rd, phidd = Ainv @ rhs_vec
        return np.array([vd, rd, dphi, phidd])

    t_out = np.arange(int(math.floor(duration * fs)) + 1) / fs
    sol = solve_ivp(rhs, (0.0, float(t_out[-1])), np.zeros(4), method="DOP853", t_eval=t_out, rtol=1e-9,
                    atol=1e-12, max_step=0.5 * min(ramp, 0.05) if ramp > 0 else 0.01)
    if not sol.success:
        nan = [np.full(t_out.size, np.nan) for _ in range(4)]
        return StepSteer(t=t_out, yaw_rate=nan[0], lateral_acceleration=nan[1], roll_angle=nan[2], roll_rate=nan[3],
                         response_time={}, peak={}, steady={}, status=Status.FAILED,
                         message=f"integration failed: {sol.message}")
    v, r, phi, dphi = sol.y
    dv = np.array([rhs(t, y)[0] for t, y in zip(t_out, sol.y.T)])
    ay = dv + speed * r
    t50 = 0.5 * ramp
    out = {"yaw_rate": r, "lateral_acceleration": ay, "roll_angle": phi}
    steady = {k: float(x[-1]) for k, x in out.items()}
    rt = {}
    for k, x in out.items():
        hit = np.flatnonzero(np.abs(x) >= 0.9 * abs(steady[k]))
        rt[k] = float(t_out[hit[0]] - t50) if hit.size else math.nan
    peak = {"yaw_rate": float(np.max(np.abs(r))), "roll_angle": float(np.max(np.abs(phi))),
            "roll_rate": float(np.max(np.abs(dphi))),
            "overshoot_yaw": float(np.max(np.abs(r)) / abs(steady["yaw_rate"]) - 1) if steady["yaw_rate"] else 0.0}
    tail = t_out >= duration - 0.5
    settled = all(np.ptp(x[tail]) <= 1e-3 * max(abs(steady[k]), 1e-12) for k, x in out.items())
    status = Status.CONVERGED if settled else Status.NOT_PERIODIC
    msg = "settled to a steady turn" if settled else "not settled at the end of the run (lengthen duration)"
    return StepSteer(t=t_out, yaw_rate=r, lateral_acceleration=ay, roll_angle=phi, roll_rate=dphi, response_time=rt,
                     peak=peak, steady=steady, status=status, message=msg)
