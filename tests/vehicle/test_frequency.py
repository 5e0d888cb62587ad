"""Vehicles on a sine road in the frequency domain: the delayed single input against closed forms and rides."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf import steady_state
from ofrf.errors import OfrfError
from ofrf.vehicle import SineRoad, SpeedProfile, VehicleGeometry, full_car, half_car, simulate_ride
from ofrf.vehicle.frequency import delayed_single_input, sine_road_excitation
from ofrf.volterra import gfrf

from .test_vehicle import KT, _full_car_matrices


def test_full_car_on_a_sine_road_equals_the_closed_form_with_delays():
    g = VehicleGeometry(wheelbase=2.9, cg_to_front=1.3)
    car = full_car(geometry=g)
    v, lam = 4.0, 2.5
    one, exc = sine_road_excitation(car, SineRoad(0.02, lam), v)
    w = 2 * np.pi * v / lam
    M, C, K, G = _full_car_matrices(g)
    s = 1j * w
    tau = np.array([0, 0, 2.9, 2.9]) / v
    f = np.zeros(7, dtype=complex)
    f[3:] = KT * np.exp(-s * tau)  # every wheel: the same road, the rear ones later
    q = np.linalg.solve(M * s**2 + C * s + K, f)
    expect = {"body_acceleration": s**2 * q[0], "pitch_acceleration": s**2 * q[1], "stroke_rl": G["rl"] @ q,
              "tyre_force_rr": KT * (np.exp(-s * tau[3]) - q[6])}
    res = steady_state(one, exc)
    h1 = gfrf(one, [w], output="body_acceleration")
    assert abs(complex(h1.value[0]) / expect["body_acceleration"] - 1) < 1e-9
    for name, h in expect.items():
        assert abs(res.output_harmonics[name][0, 1] / (h * 0.02 / 2j) - 1) < 1e-9, name
    assert abs(res.amplitude("roll_acceleration")[0]) < 1e-12  # a 2-D road does not roll the car


def test_nonlinear_half_car_hb_equals_the_ride_in_the_time_domain():
    car = half_car(damper="3000*v + 1882*v**2 + 1641*v**3")
    road = SineRoad(0.01, 2.5, start=-1e3)
    v = 2.5  # 1 Hz
    one, exc = sine_road_excitation(car, road, v)
    hb = steady_state(one, exc)
    assert hb.status[0].value == "converged"
    r = simulate_ride(car, road, SpeedProfile(v, ramp=0.0), duration=10.0, contact="bilateral", fs=100.0,
                      rtol=1e-10, atol=1e-12)
    m = r.t >= 6.0 - 1e-9
    m[-1] = False  # four whole periods
    for name in ("body_acceleration", "pitch_acceleration", "stroke_r", "tyre_force_f"):
        c1 = 2 * np.mean(r.outputs[name][m] * np.exp(-1j * exc.frequency * r.t[m]))
        assert abs(c1) == pytest.approx(hb.amplitude(name)[0], rel=1e-4), name


def test_frequency_domain_result_says_when_the_tyre_would_have_to_pull():
    from ofrf.vehicle import THESIS_ROAD, read_rdf
    from ofrf.vehicle.frequency import lift_off

    road = read_rdf(THESIS_ROAD)
    one, exc = sine_road_excitation(full_car(), road, 5.35)  # the body resonance
    lifted = lift_off(steady_state(one, exc))
    assert set(lifted) == {"tyre_force_fl", "tyre_force_fr", "tyre_force_rl", "tyre_force_rr"}
    assert all(v < -1 for v in lifted.values())  # pulling with more than the static load
    one, exc = sine_road_excitation(full_car(), road, 1.0)
    assert lift_off(steady_state(one, exc)) == {}


def test_delayed_input_errors():
    car = half_car()
    with pytest.raises(OfrfError, match="every input needs one"):
        delayed_single_input(car, {"zr_f": 0.0}, 10.0)
    with pytest.raises(OfrfError, match="omega"):
        delayed_single_input(car, {"zr_f": 0.0, "zr_r": 0.1}, -1.0)
    with pytest.raises(OfrfError, match="speed"):
        sine_road_excitation(car, SineRoad(0.01, 2.0), 0.0)
