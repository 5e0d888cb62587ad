"""Frequency-domain analysis of a vehicle on a sine road: the wheels' road inputs as one delayed input.

At constant speed ``v`` on a sine road of wavelength ``λ`` every wheel sees the same sine,
``ω = 2π v / λ``, the rear ones ``τ = wheelbase / v`` later. For a single tone a delay is exact as a
combination of the signal and its rate: ``u(t − τ) = cos(ωτ) u − sin(ωτ)/ω · u̇``. So the vehicle becomes a
one-input system whose forcing carries the delays, and every single-input tool — harmonic balance with
stability, GFRFs, the analytic OFRF, OFRF fits and design — applies to it unchanged. (The identity holds
at ``±ω`` only: the model is exact for this tone, which is all a single-tone excitation puts in; it is not
a model for other input frequencies.)

These models keep the bilateral tyre; check the design in the time domain with
:func:`~ofrf.vehicle.ride.simulate_ride`, which says when the wheels would leave the ground.
:func:`unilateral_tyre` rewrites a quarter car about the road so that its tyre cannot pull: harmonic balance
then gives the periodic response with the wheel airborne part of the period.

Examples
--------
>>> from ofrf.vehicle import full_car, SineRoad
>>> car, exc = sine_road_excitation(full_car(), SineRoad(0.05, 2.5), speed=5.0)
>>> [i.name for i in car.inputs], round(exc.frequency, 4)
(['road'], 12.5664)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import ModelError

__all__ = ["delayed_single_input", "sine_road_excitation", "lift_off", "unilateral_tyre"]


def _combine(maps: list[tuple[dict[str, Any], float]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for m, factor in maps:
        if factor == 0.0:
            continue
        for k, e in m.items():
            term = e * factor
            out[k] = term if k not in out else out[k] + term
    return out


def delayed_single_input(system: Any, delays: Mapping[str, float], omega: float, *, name: str = "road") -> Any:
    """Replace several inputs by one, each old input being the new one delayed (exact for a tone at ``ω``).

    Parameters
    ----------
    system
        A :class:`~ofrf.model.PolynomialSystem`.
    delays
        Old input name → delay τ, s (every input of the system must be listed).
    omega
        The tone's angular frequency, rad/s.
    name
        Name of the new input.

    Returns
    -------
    PolynomialSystem
        Same dofs, terms and outputs; one input ``name``.
    """
    from ..model.system import Input

    if not (math.isfinite(omega) and omega > 0):
        raise ModelError(f"omega: expected a positive angular frequency (rad/s), got {omega}")
    names = [i.name for i in system.inputs]
    missing = [n for n in names if n not in delays]
    unknown = [n for n in delays if n not in names]
    if missing or unknown:
        raise ModelError(f"delays: every input needs one ({'missing ' + ', '.join(missing) if missing else ''}"
                         f"{'unknown ' + ', '.join(unknown) if unknown else ''})")
    kinds = {i.kind for i in system.inputs}
    if len(kinds) != 1:
        raise ModelError("delayed_single_input: the inputs must all be of one kind")
    c = {n: math.cos(omega * delays[n]) for n in names}
    s = {n: math.sin(omega * delays[n]) for n in names}
    w = omega

    # u_d = c u − (s/ω) u',  u_d' = c u' + ω s u,  u_d'' = −ω² c u + ω s u'
    def to_u(f0: dict, f1: dict, f2: dict, n: str) -> list[tuple[dict[str, Any], float]]:
        return [(f0, c[n]), (f1, w * s[n]), (f2, -w * w * c[n])]

    def to_du(f0: dict, f1: dict, f2: dict, n: str) -> list[tuple[dict[str, Any], float]]:
        return [(f0, -s[n] / w), (f1, c[n]), (f2, w * s[n])]

    pieces_u, pieces_du = [], []
    for inp in system.inputs:
        f0, f1, f2 = dict(inp.forcing), dict(inp.forcing_rate), dict(inp.forcing_acceleration)
        pieces_u += to_u(f0, f1, f2, inp.name)
        pieces_du += to_du(f0, f1, f2, inp.name)
    unit = system.inputs[0].unit
    new_input = Input(name, kind=system.inputs[0].kind, forcing=_combine(pieces_u) or None,
                      forcing_rate=_combine(pieces_du) or None, unit=unit)
    outputs = []
    for o in system.outputs:
        e0, e1, e2 = dict(o.input), dict(o.input_rate), dict(o.input_acceleration)
        pu, pdu = [], []
        for n in names:
            a0 = {name: e0[n]} if n in e0 else {}
            a1 = {name: e1[n]} if n in e1 else {}
            a2 = {name: e2[n]} if n in e2 else {}
            pu += to_u(a0, a1, a2, n)
            pdu += to_du(a0, a1, a2, n)
        outputs.append(dataclasses.replace(o, input=_combine(pu) or None, input_rate=_combine(pdu) or None,
                                           input_acceleration=None))
    return dataclasses.replace(system, inputs=(new_input,), outputs=tuple(outputs),
                               name=f"{system.name}, one delayed road input",
                               description=f"{system.description}; road inputs delayed at ω = {omega:g} rad/s")


def sine_road_excitation(system: Any, road: Any, speed: float, *, name: str = "road") -> tuple[Any, Any]:
    """A vehicle model at constant speed on a sine road: the one-input model and its excitation.

    Parameters
    ----------
    system
        A model of :mod:`ofrf.vehicle.models`.
    road
        A :class:`~ofrf.vehicle.roads.SineRoad` (both tracks alike).
    speed
        m/s.
    name
        Name of the road input.

    Returns
    -------
    system : PolynomialSystem
        One input ``name`` (the road under the front wheels).
    excitation : Sine
        Amplitude of the road, ``ω = 2π v / λ``.
    """
    from ..excitation import Sine
    from .ride import wheel_layout

    if not (math.isfinite(speed) and speed > 0):
        raise ModelError(f"speed: expected a positive speed in m/s, got {speed}")
    if not hasattr(road, "wavelength") or not hasattr(road, "amplitude"):
        raise ModelError("road: expected a SineRoad")
    omega = 2 * math.pi * speed / road.wavelength
    delays = {inp: behind / speed for inp, _, behind, _ in wheel_layout(system)}
    return delayed_single_input(system, delays, omega, name=name), Sine(road.amplitude, omega, input=name)


def lift_off(result: Any, index: int = 0) -> dict[str, float]:
    """Wheels whose periodic dynamic tyre force would fall below minus the static load (the tyre would pull).

    Parameters
    ----------
    result
        A :class:`~ofrf.solve.SteadyState` of a vehicle model (bilateral tyre), with ``tyre_force…`` outputs.
    index
        Batch point.

    Returns
    -------
    dict
        Output name → the lowest total tyre load over the period as a fraction of the static load (negative:
        pulling), for the wheels that would lift off; empty when every wheel keeps contact.
    """
    from .ride import static_wheel_loads

    loads = static_wheel_loads(result.system)
    out = {}
    for name in result.output_names:
        if not name.startswith("tyre_force"):
            continue
        key = "zr" + name[len("tyre_force"):]
        if key not in loads:
            continue
        _, y = result.time_history(name, points=512)
        lowest = (loads[key] + float(y[index].min())) / loads[key]
        if lowest < 0:
            out[name] = lowest
    return out


def unilateral_tyre(system: Any, *, name: str = "road") -> Any:
    """A quarter car whose tyre cannot pull, for the frequency domain: harmonic balance (with Floquet stability)
    and the time domain then give the periodic response with the wheel airborne part of the period.

    The model is rewritten about the road: ``q = q' + e·zr`` with ``e`` the rigid translation of the car
    (every dof moves with the road), so the suspension stroke keeps its form, the tyre's deflection
    ``d = zu' = zu − zr`` becomes a coordinate of the dofs, and the road enters as the inertial forcing
    ``−M e z̈r`` (exact: the springs and the tyre do not stretch under a rigid translation). The contact force
    ``max(0, F0 − kt d)`` is the linear tyre plus two windowed terms that act where ``d ≥ F0/kt`` (the wheel
    lifted by more than its static deflection): ``F0 − kt d``, replacing the linear tyre's pull by no force.
    ``F0`` is the static wheel load (:func:`~ofrf.vehicle.ride.static_wheel_loads`).

    Outputs keep their names and meaning: ``body_acceleration`` (absolute, ``z̈s' + z̈r``), ``stroke``,
    ``suspension_force``, ``tyre_force`` (the dynamic contact force, ``−F0`` while airborne). The road input
    is called ``name`` (not ``zr``): the model is for :func:`~ofrf.solve.steady_state` and sweeps, not for
    :func:`~ofrf.vehicle.simulate_ride`, which takes the original model and treats the contact itself. The
    Volterra layer refuses it (its windowed terms have no power series).

    Parameters
    ----------
    system
        :func:`~ofrf.vehicle.models.quarter_car_2dof` (one corner), with a tyre without damping (``ct = 0``: the
        contact then depends on the tyre's deflection alone).
    name
        Name of the road input.

    Returns
    -------
    PolynomialSystem

    Raises
    ------
    ModelError
        For a model with more than one road input (a half or full car: its strokes would still hold road
        inputs after the change of coordinates) or with tyre damping.
    """
    from ..model.system import Coordinate, Input, Output, Term
    from .ride import static_wheel_loads

    inputs = [i.name for i in system.inputs]
    if inputs != ["zr"] or "zu" not in system.dofs:
        raise ModelError("unilateral_tyre: needs a quarter car (one road input zr, one wheel zu); a half or full "
                         "car's strokes would still hold road inputs after the change of coordinates")
    if "ct" in system.parameter_names and system.parameter("ct").value != 0:
        raise ModelError("unilateral_tyre: the tyre must have no damping (ct = 0): with damping the contact "
                         "depends on the deflection rate too, which a window on one coordinate cannot express")
    F0 = static_wheel_loads(system)["zr"]
    num = system.numeric()
    masses = {d: float(num.M[0][i, i]) for i, d in enumerate(system.dofs)}
    if np.count_nonzero(num.M[0] - np.diag(np.diag(num.M[0]))):
        raise ModelError("unilateral_tyre: expected a diagonal mass matrix")
    kt = system.parameter("kt").value
    tyre = Coordinate("tyre_deflection", {"zu": 1.0})
    window = ("tyre_deflection", "displacement", F0 / kt, math.inf)
    lift = [Term(-kt, displacement={"tyre_deflection": 1}, acts_on="zu", name="lift_off", window=window),
            Term(F0, acts_on="zu", name="lift_off", window=window)]
    road = Input(name, kind="displacement", forcing_acceleration={d: -m for d, m in masses.items()}, unit="m")
    outputs = []
    for o in system.outputs:
        if o.name == "tyre_force":
            outputs.append(Output("tyre_force", displacement={"zu": "-kt"}, terms={"lift_off": -1}, unit="N",
                                  description="dynamic contact force (−static load while the wheel is airborne)"))
        elif o.acceleration:  # an absolute acceleration: the body's relative one plus the road's
            outputs.append(dataclasses.replace(o, input_acceleration={name: sum(w for w in dict(o.acceleration).values())}))
        else:
            outputs.append(o)
    return dataclasses.replace(system, coordinates=tuple(system.coordinates) + (tyre,), inputs=(road,),
                               terms=tuple(system.terms) + tuple(lift), outputs=tuple(outputs),
                               name=f"{system.name}, unilateral tyre",
                               description=f"{system.description}; about the road, the tyre cannot pull "
                                           f"(static load {F0:.6g} N)")
