"""The compiled batch of rides against scipy's DOP853 ride by ride, and the batch against single rides."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.components import ProgressiveSpring
from ofrf.errors import OfrfError
from ofrf.vehicle import (Bump, RideCase, SpeedProfile, full_car, iso8608_road, quarter_car_2dof, read_rdf,
                          simulate_ride, simulate_rides)
from ofrf.vehicle.roads import THESIS_ROAD, RoadSampler

CASES = {
    # smooth: the wheel stays on the ground
    "quarter car, sine road": (quarter_car_2dof(damping=3000.0), read_rdf(THESIS_ROAD), 2.0, 6.0),
    # near the body resonance the wheel leaves the ground half of the time (steps across a contact switch are
    # integrated again in pieces that end at the switches)
    "quarter car, lift-off": (quarter_car_2dof(), read_rdf(THESIS_ROAD), 5.35, 5.0),
    # a bump onto stiff bump stops 2 cm from equilibrium (the spring's windowed terms switch on and off)
    "quarter car, bump stops": (quarter_car_2dof(damper=ProgressiveSpring(0.0, gap=0.02, bump_stiffness=2e5)),
                                Bump(0.08, 0.5, start=1.0), 5.0, 4.0),
    # seven dofs, cubic dampers, a bump under the left wheels
    "full car, bump": (full_car(damper="1000*v + 1641*v**3"), Bump(0.05, 0.6, start=2.0, tracks="left"), 5.0,
                       4.0),
    # a correlated class-C random road (read through the road sampler's table)
    "full car, ISO C": (full_car(damper="1000*v + 1641*v**3"),
                        iso8608_road("C", length=100.0, seed=2, coherence=0.5, components=120), 15.0, 4.0),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_compiled_ride_equals_dop853(case):
    car, road, v, duration = CASES[case]
    kw = dict(duration=duration, fs=500.0, window=(1.0, duration))
    rk4 = simulate_ride(car, road, SpeedProfile(v), **kw)
    ref = simulate_ride(car, road, SpeedProfile(v), method="dop853", rtol=1e-10, atol=1e-12, **kw)
    a, b = rk4.metrics(), ref.metrics()
    # (measured: 5e-8 sine road, 2.7e-7 with lift-off, 6e-6 on the stiff stops (their fast mode at ω h = 0.11),
    # 6e-7 the full car's bump, 1e-6 the random road)
    tol = {"full car, ISO C": 1e-5, "quarter car, bump stops": 1e-5}.get(case, 1e-6)
    keys = [k for k in b if k.endswith(("_rms", "_peak")) or k.startswith("dynamic_tyre_load")]
    for k in keys:
        assert a[k] == pytest.approx(b[k], rel=tol, abs=1e-9), k
    assert a == pytest.approx(b, rel=max(tol, 1e-4), abs=1e-6)  # (the weighted metrics, fractions too)
    assert "RK4" in rk4.message and "DOP853" in ref.message


def test_a_batch_gives_each_ride_as_alone():
    car = quarter_car_2dof()
    road = read_rdf(THESIS_ROAD)
    cases = [RideCase(road, SpeedProfile(v), {"cs": c}) for v in (2.0, 5.35) for c in (1000.0, 2500.0)]
    batch = simulate_rides(car, cases, duration=4.0, fs=200.0, threads=2)
    for c, r in zip(cases, batch):
        one = simulate_ride(car, c.road, c.speed, duration=4.0, fs=200.0, values=c.values)
        assert np.array_equal(one.outputs["body_acceleration"], r.outputs["body_acceleration"])
        assert one.status == r.status and one.window == r.window
    assert simulate_rides(car, [], duration=1.0) == []
    with pytest.raises(OfrfError, match="RideCase"):
        simulate_rides(car, [road], duration=1.0)
    with pytest.raises(OfrfError, match="method"):
        simulate_ride(car, road, SpeedProfile(1.0), duration=1.0, method="euler")


def test_a_ride_gives_the_same_numbers_in_any_lane_of_any_pack():
    """The kernel integrates the rides in packs of LANES side by side (vector instructions over the pack):
    with the batch rotated, every ride lands in another lane and pack, some beside lanes that switch contact
    (the wheel lifts off at 5.35 m/s), and its numbers stay the same to the last bit."""
    from ofrf.vehicle._ride_kernel import LANES

    car = quarter_car_2dof()
    road = read_rdf(THESIS_ROAD)
    cases = [RideCase(road, SpeedProfile(v), {"cs": c}) for v in (2.0, 5.35) for c in (800.0, 1500.0, 2500.0,
                                                                                        4000.0, 6000.0, 9000.0)]
    assert len(cases) > LANES  # (two packs, the second with filler lanes)
    ref = simulate_rides(car, cases, duration=3.0, fs=200.0)
    assert any(r.airborne["zr"] > 0 for r in ref) and any(r.airborne["zr"] == 0 for r in ref)
    for shift in (1, 3, 5):
        order = list(range(shift, len(cases))) + list(range(shift))
        got = simulate_rides(car, [cases[i] for i in order], duration=3.0, fs=200.0)
        for g, i in zip(got, order):
            assert np.array_equal(g.outputs["body_acceleration"], ref[i].outputs["body_acceleration"]), (shift, i)
            assert np.array_equal(g.tyre_force["zr"], ref[i].tyre_force["zr"]), (shift, i)


def test_the_vectorizer_setting_is_restored_after_a_ride():
    """The ride kernel compiles with numba's SLP vectorizer on (off by default): the setting is numba's again
    afterwards, for whatever else the process compiles."""
    import numba

    before = numba.config.SLP_VECTORIZE
    simulate_rides(quarter_car_2dof(), [RideCase(Bump(0.02, 0.5, start=0.1), SpeedProfile(5.0))], duration=0.2)
    assert numba.config.SLP_VECTORIZE == before


def test_the_step_resolves_the_bump_stops_fastest_mode():
    """Stiff bump stops raise the fastest mode when they engage; the RK4 step is taken from that mode."""
    soft = quarter_car_2dof(damper=ProgressiveSpring(0.0))
    stiff = quarter_car_2dof(damper=ProgressiveSpring(0.0, gap=0.02, bump_stiffness=2e5))

    def step(car):
        r = simulate_ride(car, Bump(0.01, 0.5, start=0.5), SpeedProfile(5.0), duration=1.0, fs=1000.0)
        return float(r.message.rsplit("RK4, step ", 1)[1].split(" s")[0])

    assert step(stiff) < step(soft)


def test_check_compares_the_compiled_ride_with_dop853():
    r = simulate_ride(quarter_car_2dof(damping=3000.0), read_rdf(THESIS_ROAD), SpeedProfile(2.0), duration=4.0,
                      fs=200.0, check=True)
    assert r.integration_error is not None and 0 <= r.integration_error < 1e-5


def test_the_road_sampler_reads_a_random_road_to_its_interpolation_error():
    road = iso8608_road("C", length=100.0, seed=4, coherence=0.3, components=200)
    read = RoadSampler(road, -5.0, 105.0)
    x = np.linspace(-4.0, 104.0, 5001)
    for track in ("left", "right"):
        z, dz = read(x, track)
        ze, dze = road.profile_and_slope(x, track)
        assert np.allclose(ze, road.profile(x, track), rtol=0, atol=1e-12)
        assert np.abs(z - ze).max() < 1e-5 * ze.std() and np.abs(dz - dze).max() < 1e-3 * dze.std()
    far = np.array([150.0, -20.0])  # outside the table: exact
    assert np.allclose(read(far, "left")[0], road.profile(far, "left"), atol=1e-14)


def test_a_car_braking_over_a_bump_equals_dop853_and_its_speed_profile_is_consistent():
    """20 → 8 m/s in 3 s, the bump met during the braking: the compiled ride equals DOP853 (both read the
    same speed profile), and the profile's distance, speed and inverse agree."""
    brake = SpeedProfile(8.0, ramp=3.0, start=20.0)
    t = np.linspace(0.0, 6.0, 601)
    x = brake.distance(t)
    assert np.allclose(np.gradient(x, t), brake.velocity(t), atol=0.02)  # (second-order differences)
    assert np.allclose([brake.time_at(d) for d in x[1:]], t[1:], atol=1e-12)
    car = quarter_car_2dof(damping=3000.0)
    kw = dict(duration=8.0, fs=500.0)
    bump = Bump(0.05, 0.5, start=30.0)  # reached at about 1.9 s
    a = simulate_ride(car, bump, brake, **kw).metrics()
    b = simulate_ride(car, bump, brake, method="dop853", rtol=1e-10, atol=1e-12, **kw).metrics()
    for k in ("body_acceleration_peak", "stroke_peak", "dynamic_tyre_load_ratio_zr"):
        assert a[k] == pytest.approx(b[k], rel=1e-5), k
    with pytest.raises(OfrfError, match="start speed"):
        SpeedProfile(8.0, ramp=1.0, start=-1.0)
