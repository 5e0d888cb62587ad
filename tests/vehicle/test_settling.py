"""Settled ride metrics: the window starts after the start-up transient, a periodic window holds whole
periods that repeat, and a window that has not settled says so (status not-settled)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ofrf.excitation import Sine
from ofrf.solve import steady_state
from ofrf.status import Status
from ofrf.vehicle import Bump, SineRoad, SpeedProfile, iso8608_road, quarter_car_2dof, simulate_ride
from ofrf.vehicle import settling
from ofrf.vehicle.roads import RoadTiming
from ofrf.vehicle.settling import SETTLE_TOL, plan_window, slowest_decay

CAR = quarter_car_2dof(damping=3000.0)  # body mode ζ ≈ 0.1: settles in about 6 s
ROAD = SineRoad(0.005, 5.0, start=1.0)  # 1 Hz at 5 m/s; the wheel stays on the ground


def test_settled_sine_road_metrics_equal_the_harmonic_balance_steady_state():
    """The acceptance check: the linear quarter car's settled ride equals HB's steady state to 1e-4."""
    r = simulate_ride(CAR, ROAD, SpeedProfile(5.0, ramp=0.0), duration=9.0, fs=1000.0)
    assert r.status is Status.CONVERGED and "stay on the ground" in r.message
    assert r.kind == "periodic" and r.period == pytest.approx(1.0)
    assert r.window[0] >= r.settling_time and r.window[1] == 9.0
    assert (r.window[1] - r.window[0]) / r.period == pytest.approx(round((r.window[1] - r.window[0]) / r.period))
    m, err = r.metrics(), r.metric_errors()
    hb = steady_state(CAR, Sine(0.005, 2 * np.pi, input="zr"), harmonics=1)
    rms = hb.amplitude("body_acceleration")[0] / math.sqrt(2)
    tyre = hb.amplitude("tyre_force")[0] / math.sqrt(2)
    assert m["body_acceleration_rms"] == pytest.approx(rms, rel=1e-4)
    assert m["dynamic_tyre_load_ratio_zr"] * r.static_load["zr"] == pytest.approx(tyre, rel=1e-4)
    assert err["body_acceleration_rms"] < 1e-4 and err["dynamic_tyre_load_ratio_zr"] < 1e-4


def test_a_run_too_short_or_a_window_too_early_is_not_settled():
    short = simulate_ride(CAR, ROAD, SpeedProfile(5.0, ramp=0.0), duration=4.0, fs=200.0)
    assert short.status is Status.NOT_SETTLED
    assert "too short to settle" in short.message and "run at least" in short.message
    early = simulate_ride(CAR, ROAD, SpeedProfile(5.0, ramp=0.0), duration=9.0, fs=200.0, window=(2.0, 9.0))
    assert early.status is Status.NOT_SETTLED and "before the start-up transient has decayed" in early.message
    # the metrics of an early window carry the transient: they differ from the settled ones
    settled = simulate_ride(CAR, ROAD, SpeedProfile(5.0, ramp=0.0), duration=9.0, fs=200.0)
    assert abs(early.metrics()["body_acceleration_rms"] / settled.metrics()["body_acceleration_rms"] - 1) > 1e-3


def test_a_periodic_window_whose_periods_still_differ_is_not_settled(monkeypatch):
    monkeypatch.setattr(settling, "SETTLE_TOL", 0.5)  # (a settling time far too early: the transient remains)
    r = simulate_ride(CAR, ROAD, SpeedProfile(5.0, ramp=0.0), duration=3.0, fs=200.0)
    assert r.status is Status.NOT_SETTLED and "does not repeat yet" in r.message


def test_the_settling_time_follows_the_slowest_mode_and_the_last_wheel():
    n = CAR.numeric()
    sigma, omega = slowest_decay(n.M[0], n.C[0], n.K[0])
    lam = np.linalg.eigvals(np.block([[np.zeros((2, 2)), np.eye(2)],
                                      [-np.linalg.solve(n.M[0], n.K[0]), -np.linalg.solve(n.M[0], n.C[0])]]))
    assert sigma == pytest.approx(min(-lam.real)) and 0 < omega
    sp = SpeedProfile(10.0, ramp=1.0)
    plan = plan_window(RoadTiming("periodic", 5.0, wavelength=2.0), sp, 2.5, (sigma, omega), 60.0, None)
    # the last wheel reaches x = 5 m 2.5 m behind the front one: 7.5 m, at 0.5 + 7.5/10 s; then ln(1/tol)/σ
    assert plan.settling_time == pytest.approx(1.25 + math.log(1 / SETTLE_TOL) / sigma)
    assert plan.period == pytest.approx(0.2) and plan.window[1] == 60.0
    undamped = plan_window(RoadTiming("random"), sp, 0.0, (0.0, 1.0), 60.0, None)
    assert undamped.status is Status.NOT_SETTLED and "undamped" in undamped.message


def test_random_roads_start_after_the_transient_and_report_how_far_their_metrics_move():
    road = iso8608_road("C", length=200.0, seed=3, components=120)
    r = simulate_ride(CAR, road, SpeedProfile(10.0, ramp=0.0), duration=12.0, fs=200.0)
    assert r.kind == "random" and r.status is Status.CONVERGED
    assert r.window == (pytest.approx(r.settling_time), 12.0)
    err = r.metric_errors()
    assert 0 < err["body_acceleration_rms"] < 1  # the two halves of a finite random record differ
    short = simulate_ride(CAR, road, SpeedProfile(10.0, ramp=0.0), duration=6.0, fs=200.0)
    assert short.status is Status.NOT_SETTLED and "run at least" in short.message


def test_a_bump_is_settled_once_the_run_outlasts_its_response():
    bump = Bump(0.03, 0.5, start=1.0)
    done = simulate_ride(CAR, bump, SpeedProfile(5.0, ramp=0.0), duration=8.0, fs=200.0)
    assert done.kind == "event" and done.status is Status.CONVERGED and done.window == (0.0, 8.0)
    assert all(math.isnan(v) for v in done.metric_errors().values())
    cut = simulate_ride(CAR, bump, SpeedProfile(5.0, ramp=0.0), duration=1.5, fs=200.0)
    assert cut.status is Status.NOT_SETTLED
    # a road of sines of one wavelength is periodic, sines of two are not
    assert (SineRoad(0.01, 2.0) + SineRoad(0.02, 2.0, start=3.0)).timing() == RoadTiming("periodic", 3.0, 2.0)
    assert (SineRoad(0.01, 2.0) + SineRoad(0.02, 3.0)).timing().kind == "random"
    assert (bump + Bump(0.01, 0.2, start=4.0)).timing() == RoadTiming("event", 1.0, end=4.2)
