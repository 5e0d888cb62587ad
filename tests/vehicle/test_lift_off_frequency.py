"""Tyre lift-off in the frequency domain: harmonic balance on the quarter car rewritten about the road
(``unilateral_tyre``) against the settled compiled ride, and rides that settle to a subharmonic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ofrf import Sine, gfrf, steady_state
from ofrf.errors import OfrfError
from ofrf.status import Status
from ofrf.vehicle import SpeedProfile, full_car, quarter_car_2dof, read_rdf, simulate_ride
from ofrf.vehicle.frequency import unilateral_tyre
from ofrf.vehicle.ride import static_wheel_loads
from ofrf.vehicle.roads import THESIS_ROAD

ROAD = read_rdf(THESIS_ROAD)  # 50 mm, 2.5 m


def hb(car, speed, harmonics=64):
    return steady_state(unilateral_tyre(car), Sine(ROAD.amplitude, 2 * math.pi * speed / ROAD.wavelength,
                                                   input="road"), harmonics=harmonics)


@pytest.mark.parametrize("damping,speed", [(1000.0, 2.0), (1000.0, 6.5), (3000.0, 4.5), (3000.0, 5.7)])
def test_harmonic_balance_with_lift_off_equals_the_settled_ride(damping, speed):
    """At 2 m/s the wheel stays on the ground; at the others it is airborne 40–56 % of the period. The
    periodic orbit of harmonic balance (64 harmonics; stable by Floquet) equals the settled ride of the
    original model with its unilateral contact to 1e-4 (measured 2e-6 … 4e-5)."""
    car = quarter_car_2dof(damping=damping)
    ride = simulate_ride(car, ROAD, SpeedProfile(speed), duration="auto", fs=1000.0)
    assert ride.status is Status.CONVERGED, ride.message
    r = hb(car, speed)
    assert r.status[0] is Status.CONVERGED and "stable" in r.message[0]
    m = ride.metrics()
    assert float(r.rms("body_acceleration")[0]) == pytest.approx(m["body_acceleration_rms"], rel=1e-4)
    assert float(r.rms("stroke")[0]) == pytest.approx(m["stroke_rms"], rel=1e-3)  # (about its mean; HB's k ≥ 1)
    F0 = static_wheel_loads(car)["zr"]
    _, f = r.time_history("tyre_force", points=4096)
    airborne = float(np.mean(f[0] <= -F0 * (1 - 1e-9)))
    assert airborne == pytest.approx(m["airborne_fraction_zr"], abs=5e-3)  # (two of the ride's samples per period)
    assert (airborne > 0.3) == (speed > 2.0)


def test_a_ride_that_settles_to_a_subharmonic_is_not_periodic():
    """The default quarter car at 5.35 m/s (the body resonance) bounces into a response that repeats every 3
    road periods: not the period-1 steady state that the road's period suggests (harmonic balance finds a
    stable period-1 orbit with 5 % more body acceleration: two coexisting responses)."""
    car = quarter_car_2dof()
    ride = simulate_ride(car, ROAD, SpeedProfile(5.35), duration="auto", fs=1000.0)
    assert ride.status is Status.NOT_PERIODIC
    assert "repeats every 3 road periods" in ride.message
    assert abs(float(hb(car, 5.35).rms("body_acceleration")[0]) / ride.metrics()["body_acceleration_rms"] - 1) > 0.03


def test_the_rewritten_model_is_refused_where_it_does_not_apply():
    with pytest.raises(OfrfError, match="needs a quarter car"):
        unilateral_tyre(full_car())
    with pytest.raises(OfrfError, match="no damping"):
        unilateral_tyre(quarter_car_2dof(tyre_damping=3100.0))
    with pytest.raises(OfrfError, match="window") as e:  # the Volterra layer: no power series of a kink
        gfrf(unilateral_tyre(quarter_car_2dof()), [10.0], output="body_acceleration")
    assert "\n" not in str(e.value)
    with pytest.raises(OfrfError, match="road input"):  # the ride takes the original model
        simulate_ride(unilateral_tyre(quarter_car_2dof()), ROAD, SpeedProfile(2.0), duration=1.0)
