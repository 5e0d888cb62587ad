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
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..errors import ModelError
from ..status import Status

__all__ = ["RideResult", "simulate_ride", "wheel_layout", "static_wheel_loads", "constant_value", "GRAVITY"]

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
        ``converged``, or ``failed`` when the integration did not finish.
    integration_error
        Relative change of the body acceleration RMS when the tolerances are tightened tenfold (``None``
        unless checked).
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
        - per stroke output ``<stroke>``: ``<stroke>_rms`` (about its window mean) and ``<stroke>_peak``, m;
          ``<stroke>_on_stops_fraction``, the fraction of the window with ``|stroke| ≥ bump_stop``;
        - per road input ``<input>``: ``dynamic_tyre_load_ratio_<input>``, the RMS of the tyre force about the
          *static* load over the static load (not about the window mean: a mean shift counts);
          ``airborne_fraction_<input>``, the fraction of the window with the wheel off the ground.

        Parameters
        ----------
        weighting
            Weighting for the body acceleration (``"Wk"``, ``"Wd"``, ``"Wb"``).
        bump_stop
            Free stroke from static equilibrium to the bump and rebound stops, m (the stroke beyond it counts
            as stop contact; the model itself has no stops unless its spring has them).
        """
        from .comfort import crest_factor, vdv, weighted_rms

        fs = 1.0 / float(self.t[1] - self.t[0])
        a = self.in_window("body_acceleration")
        out = {"body_acceleration_rms": float(np.sqrt(np.mean(a**2))), "body_acceleration_peak": float(np.abs(a).max()),
               f"body_acceleration_{weighting}_rms": float(weighted_rms(a, fs, weighting)),
               f"body_acceleration_{weighting}_vdv": float(vdv(a, fs, weighting)),
               f"body_acceleration_{weighting}_crest": float(crest_factor(a, fs, weighting))}
        for name in self.outputs:
            if name.startswith("stroke"):
                s = self.in_window(name)
                out[f"{name}_rms"] = float(np.sqrt(np.mean((s - s.mean()) ** 2)))
                out[f"{name}_peak"] = float(np.abs(s).max())
                out[f"{name}_on_stops_fraction"] = float(np.mean(np.abs(s) >= bump_stop))
        m = (self.t >= self.window[0]) & (self.t <= self.window[1])
        for i, f in self.tyre_force.items():
            dyn = f[m] - self.static_load[i]
            out[f"dynamic_tyre_load_ratio_{i}"] = float(np.sqrt(np.mean(dyn**2)) / self.static_load[i])
            out[f"airborne_fraction_{i}"] = self.airborne[i]
        return out


def simulate_ride(system: Any, road: Any, speed: Any, *, duration: float, window: tuple[float, float] | None = None,
                  contact: Literal["unilateral", "bilateral"] = "unilateral", fs: float = 1000.0,
                  rtol: float = 1e-8, atol: float = 1e-10, check: bool = False,
                  values: Mapping[str, float] | None = None) -> RideResult:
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
        Simulated time, s.
    window
        Analysis window ``(t0, t1)``, s (default: the second half of the run).
    contact
        ``"unilateral"`` (the tyre cannot pull) or ``"bilateral"`` (the linear tyre of the frequency-domain
        models).
    fs
        Output sampling rate, Hz.
    rtol, atol
        Integration tolerances (DOP853).
    check
        Repeat with tolerances ÷ 10 and report the change in :attr:`RideResult.integration_error`.
    values
        Parameter overrides.

    Returns
    -------
    RideResult
    """
    from scipy.integrate import solve_ivp

    from ..solve.evaluate import nonlinear_forces
    from ..solve.time_domain import equations_of_motion
    from .roads import wheel_inputs

    if contact not in ("unilateral", "bilateral"):
        raise ModelError(f"contact must be 'unilateral' or 'bilateral', got {contact!r}")
    if not (math.isfinite(duration) and duration > 0):
        raise ModelError(f"duration: expected a positive time in s, got {duration}")
    if not (math.isfinite(fs) and fs > 0) or duration * fs > 2e6:
        raise ModelError(f"fs: expected a positive rate with duration·fs ≤ 2e6 samples, got {fs}")
    win = (duration / 2, duration) if window is None else (float(window[0]), float(window[1]))
    if not 0 <= win[0] < win[1] <= duration:
        raise ModelError(f"window: expected 0 ≤ t0 < t1 ≤ duration = {duration}, got {window}")
    sysv = system.with_values(**values) if values else system
    wheels = wheel_layout(sysv)
    loads = static_wheel_loads(sysv)
    num = sysv.numeric()
    M, C, K = num.M[0].copy(), num.C[0].copy(), num.K[0].copy()
    n = M.shape[0]
    kt = sysv.parameter("kt").value
    ct = sysv.parameter("ct").value if "ct" in sysv.parameter_names else 0.0
    iu = [sysv.dofs.index(zu) for _, zu, _, _ in wheels]
    for i in iu:  # the tyre forces are added explicitly
        K[i, i] -= kt
        C[i, i] -= ct
    Minv = np.linalg.inv(M)
    t_out = np.arange(int(math.floor(duration * fs + 1e-9)) + 1) / fs
    inputs = [(name, behind, track) for name, _, behind, track in wheels]
    F0 = np.array([loads[name] for name, _, _, _ in wheels])
    has_terms = num.coef.shape[1] > 0

    behind = np.array([b for _, b, _ in inputs])
    groups = [(tr, np.array([j for j, (_, _, t_) in enumerate(inputs) if t_ == tr])) for tr in ("left", "right")]
    groups = [(tr, idx) for tr, idx in groups if idx.size]
    h = 1e-4

    def road_at(t: float) -> tuple[np.ndarray, np.ndarray]:
        """Road height and rate under every wheel at time ``t`` (one profile call per track)."""
        x = float(speed.distance(t))
        v = float(speed.velocity(t))
        z = np.empty(len(inputs))
        dz = np.empty(len(inputs))
        for track, idx in groups:
            xi = x - behind[idx]
            p = road.profile(np.concatenate([xi, xi + h, xi - h]), track)
            k = idx.size
            z[idx] = p[:k]
            dz[idx] = (p[k:2 * k] - p[2 * k:]) / (2 * h) * v
        return z, dz

    def tyre(q: np.ndarray, dq: np.ndarray, zr: np.ndarray, dzr: np.ndarray) -> np.ndarray:
        f = F0 + kt * (zr - q[iu]) + ct * (dzr - dq[iu])
        return np.maximum(f, 0.0) if contact == "unilateral" else f

    def nonlinear(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return nonlinear_forces(num, q[None], dq[None])[0]

    def accel(q: np.ndarray, dq: np.ndarray, ftyre: np.ndarray) -> np.ndarray:
        """Accelerations at states ``(T, n)`` with total tyre forces ``(T, wheels)``."""
        force = np.zeros_like(q)
        force[:, iu] = ftyre - F0  # (the tyres' dynamic forces: the static loads balance the weight)
        return equations_of_motion(q, dq, force, Minv=Minv, C=C, K=K, nonlinear=nonlinear if has_terms else None)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, dq = y[:n], y[n:]
        zr, dzr = road_at(t)
        return np.concatenate([dq, accel(q[None], dq[None], tyre(q, dq, zr, dzr)[None])[0]])

    def run(rt: float, at: float) -> Any:
        return solve_ivp(rhs, (0.0, float(t_out[-1])), np.zeros(2 * n), method="DOP853", t_eval=t_out, rtol=rt, atol=at,
                         max_step=0.25 / fs * 10)

    sol = run(rtol, atol)
    if not sol.success or sol.y.shape[1] != t_out.size:
        return RideResult(t=t_out, outputs={}, tyre_force={}, airborne={}, static_load=loads, window=win,
                          contact=contact, status=Status.FAILED, message=f"integration failed: {sol.message}")
    q, dq = sol.y[:n].T, sol.y[n:].T
    zr = np.empty((t_out.size, len(wheels)))
    dzr = np.empty_like(zr)
    w = wheel_inputs(road, speed, t_out, inputs)
    for j, (name, _, _) in enumerate(inputs):
        zr[:, j], dzr[:, j] = w[name]
    F = F0 + kt * (zr - q[:, iu]) + ct * (dzr - dq[:, iu])
    if contact == "unilateral":
        F = np.maximum(F, 0.0)
    acc = accel(q, dq, F)
    outputs: dict[str, np.ndarray] = {}
    U = np.zeros((t_out.size, 3, len(sysv.inputs)))
    names_in = [i.name for i in sysv.inputs]
    for j, (name, _, _) in enumerate(inputs):
        U[:, 0, names_in.index(name)] = zr[:, j]
        U[:, 1, names_in.index(name)] = dzr[:, j]
    for o_i, o in enumerate(sysv.output_names):
        if o.startswith("tyre_force"):
            j = [name for name, _, _ in inputs].index(f"zr{o[len('tyre_force'):]}")
            outputs[o] = F[:, j] - F0[j]
            continue
        if np.any(num.out_terms[0, o_i] != 0):
            continue  # needs the nonlinear term values (suspension forces): not reported here
        outputs[o] = (q @ num.out_q[0, o_i] + dq @ num.out_dq[0, o_i] + acc @ num.out_ddq[0, o_i]
                      + np.einsum("tdi,di->t", U, num.out_u[0, o_i, :, :len(names_in)]))
    m = (t_out >= win[0]) & (t_out <= win[1])
    airborne = {name: float(np.mean(F[m, j] <= 0.0)) for j, (name, _, _) in enumerate(inputs)}
    err = None
    if check:
        fine = run(rtol / 10, atol / 10)
        if fine.success and fine.y.shape[1] == t_out.size:
            acc_f = np.gradient(fine.y[n], t_out)  # heave velocity → acceleration
            acc_c = np.gradient(sol.y[n], t_out)
            err = float(np.sqrt(np.mean((acc_f[m] - acc_c[m]) ** 2)) / max(np.sqrt(np.mean(acc_f[m] ** 2)), 1e-300))
    lifted = [name for name, v in airborne.items() if v > 0]
    msg = (f"{contact} contact; " + ("wheels off the ground: " + ", ".join(f"{k} {100 * v:.1f} %"
                                                                        for k, v in airborne.items() if v > 0)
                                     + " of the window (frequency-domain results do not apply)"
                                     if lifted else "the wheels stay on the ground"))
    return RideResult(t=t_out, outputs=outputs, tyre_force={name: F[:, j] for j, (name, _, _) in enumerate(inputs)},
                      airborne=airborne, static_load=loads, window=win, contact=contact, status=Status.CONVERGED,
                      message=msg, integration_error=err)
