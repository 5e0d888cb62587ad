"""Handling: steady circular test against the linear formula, step steer against the steady turn."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ofrf.errors import OfrfError
from ofrf.vehicle.handling import handling_model, steady_circle, steady_turn, step_steer

G = 9.80665


@pytest.fixture(scope="module")
def car():
    return handling_model()


def test_steady_circle_small_lateral_acceleration_matches_the_linear_formula(car):
    sc = steady_circle(car, radius0=15.0)
    L = car.geometry.wheelbase
    ok = np.array([s.value == "converged" for s in sc.status])
    # the test's own definition: α1 − α2 = 57.3 L (1/R0 − 1/R) in degrees, L (1/R0 − 1/R) in rad
    np.testing.assert_allclose(sc.slip_difference_deg[ok], 57.3 * L * (1 / 15.0 - 1 / sc.radius[ok]), rtol=2e-3)
    np.testing.assert_allclose(sc.slip_difference[ok], L * (1 / 15.0 - 1 / sc.radius[ok]), rtol=2e-3)
    # linear range: δf = L/R + (Wf/Cαf − Wr/Cαr) V²/(g R)  (method.md), Cα per axle = 2 CALPHA
    m, a, b = car.mass, car.geometry.cg_to_front, car.geometry.cg_to_rear
    Wf, Wr = m * G * b / L, m * G * a / L
    K = (Wf / (2 * car.tyre.calpha) - Wr / (2 * car.tyre.calpha))  # rad per g
    assert sc.understeer_gradient == pytest.approx(K / G, rel=0.01)  # SI: rad per m/s²
    assert sc.understeer_gradient_deg_per_g == pytest.approx(math.degrees(K), rel=0.01)
    assert sc.characteristic_speed == pytest.approx(math.sqrt(L * G / K), rel=0.01)
    lin = ok & (sc.lateral_acceleration < 0.5 * G)
    assert sc.understeer_gradient > 0 and np.all(np.diff(sc.radius_ratio[lin]) > 0)  # understeer: R grows
    # beyond the grip of the tyres the circle cannot be held (ay would exceed μ g)
    assert not ok.all() and np.nanmax(sc.lateral_acceleration) < car.tyre.umax * G
    assert sc.status[-1].value == "failed" and np.isnan(sc.radius[-1])


def test_front_roll_stiffness_adds_understeer_through_load_transfer():
    soft = handling_model()
    stiff = handling_model(anti_roll=(40e3, 0.0))
    v = np.array([10.0])
    d = math.radians(2.0)
    _, ay_s, af_s, ar_s, _ = steady_turn(soft, v, d)
    _, ay_h, af_h, ar_h, _ = steady_turn(stiff, v, d)
    # same steering and speed: the car with more front load transfer turns less tightly (more understeer)
    assert ay_h[0] < ay_s[0]
    # at small ay the Fiala cornering stiffness does not depend on load: the linear gradient is the same
    assert steady_circle(stiff, speeds=[1.0]).understeer_gradient == pytest.approx(
        steady_circle(soft, speeds=[1.0]).understeer_gradient, rel=0.01)


def test_step_steer_ends_in_the_steady_turn_and_dampers_shape_the_transient():
    results = {}
    for c in (1000.0, 2000.0, 4000.0):  # the lightest damping still decays the roll mode within the run
        results[c] = step_steer(handling_model(damping=c), speed=22.2, steer=math.radians(2.0), duration=12.0)
    R, ay, _, _, phi = steady_turn(handling_model(), 22.2, math.radians(2.0))
    for r in results.values():
        assert r.status.value == "converged"
        assert r.steady["yaw_rate"] == pytest.approx(22.2 / R[0], rel=1e-5)
        assert r.steady["lateral_acceleration"] == pytest.approx(ay[0], rel=1e-4)
        assert r.steady["roll_angle"] == pytest.approx(phi[0], rel=1e-4)
    # steady cornering cannot see the dampers; the transient can
    assert results[1000.0].steady["roll_angle"] == pytest.approx(results[4000.0].steady["roll_angle"], rel=1e-4)
    peaks = [results[c].peak["roll_rate"] for c in (1000.0, 2000.0, 4000.0)]
    assert peaks[0] > peaks[1] > peaks[2]
    assert results[4000.0].response_time["roll_angle"] > results[1000.0].response_time["roll_angle"]


def test_nonlinear_damper_law_in_the_roll_damping():
    lin = step_steer(handling_model(damper="1000*v"), steer=math.radians(2.0))
    nl = step_steer(handling_model(damper="1000*v + 1882*v**2 + 1641*v**3"), steer=math.radians(2.0))
    assert nl.steady["roll_angle"] == pytest.approx(lin.steady["roll_angle"], rel=1e-6)
    assert nl.peak["roll_rate"] < lin.peak["roll_rate"]  # the cubic term adds damping at speed
    # an even (v²) term cancels in roll: left and right strokes move in opposite senses
    ev = step_steer(handling_model(damper="1000*v + 5000*v**2"), steer=math.radians(2.0))
    assert ev.peak["roll_rate"] == pytest.approx(lin.peak["roll_rate"], rel=1e-9)


def test_bad_handling_input(car):
    with pytest.raises(OfrfError, match="radius0"):
        steady_circle(car, radius0=1.0)
    with pytest.raises(OfrfError, match="roll_axis_height"):
        handling_model(roll_axis_height=2.0)
    with pytest.raises(OfrfError, match="step_steer"):
        step_steer(car, speed=-1.0)


def test_handling_results_use_one_unit_per_quantity(car):
    """SI values under the plain names: a step steer's peak and steady roll angle are both in rad (the peak
    of |φ| is at least the steady |φ|, and within the same order of magnitude, not 57.3 times it), the roll-rate
    peak is the peak of the rad/s time series, and the steady circle's angles are rad with display conversions
    in degrees under ``…_deg`` names."""
    r = step_steer(car, steer=math.radians(2.0))
    assert r.peak["roll_angle"] == pytest.approx(float(np.max(np.abs(r.roll_angle))), rel=1e-12)
    assert r.peak["roll_rate"] == pytest.approx(float(np.max(np.abs(r.roll_rate))), rel=1e-12)
    assert abs(r.steady["roll_angle"]) <= r.peak["roll_angle"] < 2 * abs(r.steady["roll_angle"])
    assert r.peak["roll_angle"] < 0.2  # rad: a few degrees of roll in a 2° step steer
    sc = steady_circle(car, speeds=[5.0, 10.0])
    _, _, af, ar, phi = steady_turn(car, sc.speed, sc.steer)
    np.testing.assert_allclose(sc.roll_angle, phi, rtol=1e-12)
    np.testing.assert_allclose(sc.slip_difference, af - ar, rtol=1e-12)
    np.testing.assert_allclose(sc.roll_angle_deg, np.degrees(phi), rtol=1e-12)
    assert sc.understeer_gradient_deg_per_g == pytest.approx(math.degrees(sc.understeer_gradient) * G, rel=1e-12)
    assert sc.characteristic_speed == pytest.approx(math.sqrt(car.geometry.wheelbase / sc.understeer_gradient))
