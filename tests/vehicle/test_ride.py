"""Roads, wheel inputs, static loads and ride simulation with unilateral tyre contact."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf import Sine, steady_state
from ofrf.errors import OfrfError
from ofrf.vehicle import full_car, quarter_car_2dof
from ofrf.vehicle.ride import GRAVITY, simulate_ride, static_wheel_loads, wheel_layout
from ofrf.vehicle.roads import (
    ISO8608_CLASSES,
    THESIS_ROAD,
    Bump,
    SineRoad,
    SpeedProfile,
    iso8608_psd,
    iso8608_road,
    read_rdf,
    wheel_inputs,
)

RDF = THESIS_ROAD


def test_thesis_road_file_in_si_units():
    road = read_rdf(RDF)
    assert (road.amplitude, road.wavelength, road.start, road.mu) == (0.05, 2.5, 1.0, 1.0)  # file in mm


@pytest.mark.parametrize("edit,match", [
    (("AMPLITUDE      = 50", "AMPLITUDE      = fifty"),
     r"thesis_sine_road.rdf:\d+: \[PARAMETERS\] AMPLITUDE: expected a number"),
    (("AMPLITUDE      = 50", ""), r"\[PARAMETERS\] AMPLITUDE: required field is missing"),
    (("LENGTH         = 'mm'", "LENGTH         = 'furlong'"), r"\[UNITS\] LENGTH: unknown unit \(known: "),
    (("ROAD_TYPE      = 'sine'", "ROAD_TYPE      = 'crg'"), "only 'sine' roads"),
    (("WAVE_LENGTH    = 2500", "WAVE_LENGTH    = 0"), r"rdf:\d+: \[PARAMETERS\] WAVE_LENGTH: must be > 0"),
])
def test_bad_road_files(tmp_path, edit, match):
    p = tmp_path / "thesis_sine_road.rdf"
    text = RDF.read_text()
    assert edit[0] in text
    p.write_text(text.replace(edit[0], edit[1]))
    with pytest.raises(OfrfError, match=match):
        read_rdf(p)


def test_static_loads_balance_the_weight():
    qc = quarter_car_2dof()
    assert static_wheel_loads(qc)["zr"] == pytest.approx((502.5 + 29.2) * GRAVITY, rel=1e-12)
    fc = full_car()
    loads = static_wheel_loads(fc)
    assert sum(loads.values()) == pytest.approx((2010 + 4 * 29.2) * GRAVITY, rel=1e-12)
    a, L = 1.40, 2.85
    assert loads["zr_fl"] == pytest.approx(2010 * GRAVITY * (L - a) / L / 2 + 29.2 * GRAVITY, rel=1e-9)
    assert [w[2] for w in wheel_layout(fc)] == [0.0, 0.0, pytest.approx(2.85), pytest.approx(2.85)]


def test_wheelbase_delay_and_speed_ramp():
    sp = SpeedProfile(10.0, ramp=0.1)
    t = np.array([0.0, 0.05, 0.1, 1.0])
    np.testing.assert_allclose(sp.distance(t), [0.0, 0.125, 0.5, 9.5])
    road = SineRoad(0.01, 3.0, start=-100.0)
    t = np.linspace(1.0, 3.0, 200)
    w = wheel_inputs(road, SpeedProfile(10.0, ramp=0.0), t, [("front", 0.0, "left"), ("rear", 2.5, "left")])
    late = wheel_inputs(road, SpeedProfile(10.0, ramp=0.0), t - 0.25, [("front", 0.0, "left")])
    np.testing.assert_allclose(w["rear"][0], late["front"][0], atol=1e-12)
    # rate = slope · speed
    np.testing.assert_allclose(w["front"][1], 0.01 * 2 * np.pi / 3.0 * 10.0 * np.cos(2 * np.pi * (10 * t + 100) / 3.0),
                               rtol=1e-6, atol=1e-9)


def test_iso8608_classes_psd_conventions_and_variance():
    assert ISO8608_CLASSES["A"] == pytest.approx(16e-6) and ISO8608_CLASSES["H"] == pytest.approx(262144e-6)
    n = np.array([0.05, 0.1, 1.0])
    np.testing.assert_allclose(iso8608_psd(n, "C"), 256e-6 * (n / 0.1) ** -2)
    # the angular convention is the same road: Φ(Ω) dΩ = Gd(n) dn with Ω = 2πn
    np.testing.assert_allclose(iso8608_psd(2 * np.pi * n, "C", convention="angular") * 2 * np.pi,
                               iso8608_psd(n, "C"))
    road = iso8608_road("C", length=2000.0, dx=0.1, seed=3, n_band=(0.05, 2.0))
    var = 256e-6 * 0.1**2 * (1 / 0.05 - 1 / 2.0)  # ∫ Gd(n0)(n/n0)^-2 dn over the band
    assert np.var(road.left) == pytest.approx(var, rel=0.15)
    again = iso8608_road("C", length=2000.0, dx=0.1, seed=3, n_band=(0.05, 2.0))
    np.testing.assert_array_equal(again.left, road.left)  # seeded: reproducible
    same = iso8608_road("B", length=100.0, dx=0.1, coherence=1.0)
    np.testing.assert_allclose(same.left, same.right)
    ind = iso8608_road("B", length=2000.0, dx=0.1, coherence=0.0, n_band=(0.05, 2.0))
    assert abs(np.corrcoef(ind.left, ind.right)[0, 1]) < 0.2
    with pytest.raises(OfrfError, match="road class"):
        iso8608_road("Z")
    with pytest.raises(OfrfError, match="coherence"):
        iso8608_road("A", coherence=1.5)


def test_bump_and_pothole():
    b = Bump(0.08, 0.5, start=2.0) + Bump(-0.05, 0.4, start=5.0, tracks="left")
    assert float(b.profile(2.25)[0]) == pytest.approx(0.08)
    assert float(b.profile(5.2, "left")[0]) == pytest.approx(-0.05)
    assert float(b.profile(5.2, "right")[0]) == 0.0


def test_bilateral_ride_equals_harmonic_balance_steady_state():
    """Constant speed on a sine road: after the transient the ride is the HB steady state at ω = 2πv/λ."""
    qc = quarter_car_2dof(damper="3000*v + 1882*v**2 + 1641*v**3")  # ζ ≈ 0.2: the start-up transient dies fast
    v, lam, A = 2.5, 2.5, 0.01  # 1 Hz: a whole number of samples per period
    w = 2 * np.pi * v / lam
    r = simulate_ride(qc, SineRoad(A, lam, start=-1e3), SpeedProfile(v, ramp=0.0), duration=10.0,
                      contact="bilateral", fs=100.0, rtol=1e-10, atol=1e-12)
    hb = steady_state(qc, Sine(A, w, phase=0.0, input="zr"))
    m = r.t >= 6.0 - 1e-9
    m[-1] = False  # [6, 10): four whole periods
    for name in ("body_acceleration", "stroke", "tyre_force"):
        c1 = 2 * np.mean(r.outputs[name][m] * np.exp(-1j * w * r.t[m]))  # first harmonic, exact projection
        assert abs(c1) == pytest.approx(hb.amplitude(name)[0], rel=1e-5), name


def test_lift_off_on_the_thesis_road_near_resonance():
    qc = quarter_car_2dof()  # linear, cs = 1000 N·s/m: lightly damped body mode at 2.14 Hz
    road = read_rdf(RDF)
    sp = SpeedProfile(5.35)  # 5.35 m/s over 2.5 m waves: 2.14 Hz
    uni = simulate_ride(qc, road, sp, duration=5.0, fs=500.0)
    bi = simulate_ride(qc, road, sp, duration=5.0, fs=500.0, contact="bilateral")
    mu, mb = uni.metrics(), bi.metrics()
    assert uni.airborne["zr"] > 0.1 and "off the ground" in uni.message
    assert mb["body_acceleration_rms"] > 3 * mu["body_acceleration_rms"]  # the bilateral tyre pulls the car down
    assert mb["body_acceleration_peak"] > 3 * 9.81  # several g: impossible for a real car
    assert mb["stroke_on_stops_fraction"] > 0 and mb["stroke_peak"] > 0.08  # and far beyond any bump stop
    assert uni.tyre_force["zr"].min() >= 0.0 and bi.tyre_force["zr"].min() < 0.0
    slow = simulate_ride(qc, road, SpeedProfile(1.0), duration=4.0, fs=500.0)
    slow_b = simulate_ride(qc, road, SpeedProfile(1.0), duration=4.0, fs=500.0, contact="bilateral")
    assert slow.airborne["zr"] == 0.0 and "stay on the ground" in slow.message
    np.testing.assert_allclose(slow.outputs["body_acceleration"], slow_b.outputs["body_acceleration"], rtol=1e-9,
                               atol=1e-9)  # in contact the two models are the same
    for k in ("body_acceleration_Wk_rms", "stroke_rms", "dynamic_tyre_load_ratio_zr", "airborne_fraction_zr"):
        assert np.isfinite(slow.metrics()[k])
    assert slow.metrics()["stroke_on_stops_fraction"] == 0.0


def test_full_car_ride_on_a_bump():
    fc = full_car(damper="1000*v + 500*v**3")
    r = simulate_ride(fc, Bump(0.05, 0.6, start=2.0, tracks="left"), SpeedProfile(5.0), duration=2.0, fs=500.0,
                      window=(0.0, 2.0))
    m = r.metrics()
    # (2 s: the run ends while the car still rocks after the bump, which the status says)
    assert r.status.value == "not-settled" and "before the response to the event has decayed" in r.message
    assert m["stroke_fl_peak"] > m["stroke_fr_peak"]  # the bump is under the left wheels
    assert np.abs(r.outputs["roll_acceleration"]).max() > 0
    for axle in "fr":
        left = np.abs(r.tyre_force[f"zr_{axle}l"] - r.static_load[f"zr_{axle}l"]).max()
        right = np.abs(r.tyre_force[f"zr_{axle}r"] - r.static_load[f"zr_{axle}r"]).max()
        assert left > 1.3 * right
    # the bump reaches the rear-left wheel at 0.05 + (2 + 2.85)/5 s (speed ramp, then one wheelbase later)
    arrival = 0.05 + (2.0 + 2.85) / 5.0
    dyn = np.abs(r.tyre_force["zr_rl"] - r.static_load["zr_rl"])
    assert dyn[r.t < arrival].max() < dyn[r.t >= arrival].max()


def test_bad_ride_input():
    qc = quarter_car_2dof()
    with pytest.raises(OfrfError, match="contact"):
        simulate_ride(qc, SineRoad(0.01, 2.0), SpeedProfile(1.0), duration=1.0, contact="sticky")
    with pytest.raises(OfrfError, match="window"):
        simulate_ride(qc, SineRoad(0.01, 2.0), SpeedProfile(1.0), duration=1.0, window=(0.5, 2.0))
    with pytest.raises(OfrfError, match="speed"):
        SpeedProfile(-1.0)


def test_ride_metric_names_carry_their_units():
    """Dimensionless metrics say so in their names (``…_ratio_…``, ``…_fraction``): a tyre force of
    3000 + 600 sin N about a static load of 3000 N gives a dynamic load *ratio* 600/√2/3000 (not 424 N), and a
    wheel 25 % of the window in the air an *airborne fraction* of 0.25."""
    from ofrf.status import Status
    from ofrf.vehicle.ride import RideResult

    fs = 200.0
    t = np.arange(int(10 * fs)) / fs
    force = 3000.0 + 600.0 * np.sin(2 * np.pi * 2.0 * t)
    stroke = 0.1 * np.sin(2 * np.pi * 1.0 * t)
    r = RideResult(t=t, outputs={"body_acceleration": np.sin(2 * np.pi * 4.0 * t), "stroke": stroke},
                   tyre_force={"zr": force}, airborne={"zr": 0.25}, static_load={"zr": 3000.0},
                   window=(0.0, float(t[-1])), contact="unilateral", status=Status.CONVERGED, message="")
    m = r.metrics(bump_stop=0.08)
    assert m["dynamic_tyre_load_ratio_zr"] == pytest.approx(600.0 / np.sqrt(2) / 3000.0, rel=1e-3)
    assert m["airborne_fraction_zr"] == 0.25
    assert 0 < m["stroke_on_stops_fraction"] < 1
    assert not {"dynamic_tyre_load_zr", "airborne_zr", "stroke_on_stops"} & set(m)
    per_input = [k for k in m if k.endswith("_zr")]
    assert sorted(per_input) == ["airborne_fraction_zr", "dynamic_tyre_load_ratio_zr"]


def test_the_full_cars_metrics_per_corner_per_axle_and_of_the_body_motion():
    """On a correlated class-C road: per-axle metrics are the worse corner of the axle, the working-space
    ratio is the peak stroke over the free stroke, pitch and roll accelerations are reported, and the
    weighted RMS of the window (the whole record through the ISO 8041 filter from rest) equals the same
    record weighted by zero-padded linear filtering (the independent path) to the filter's accuracy."""
    from ofrf.vehicle import weight_signal
    from ofrf.vehicle.ride import AXLES

    road = iso8608_road("C", length=200.0, seed=4, coherence=0.5, components=150)
    r = simulate_ride(full_car(), road, SpeedProfile(10.0, ramp=0.0), duration=12.0, fs=1000.0)
    m = r.metrics(bump_stop=0.05)
    for axle, (a, b) in AXLES.items():
        for key in ("stroke_{}_peak", "stroke_{}_rms", "body_acceleration_{}_rms"):
            assert m[key.format(axle)] == max(m[key.format(a)], m[key.format(b)]), key
        assert m[f"dynamic_tyre_load_ratio_{axle}"] == max(m[f"dynamic_tyre_load_ratio_zr_{a}"],
                                                          m[f"dynamic_tyre_load_ratio_zr_{b}"])
    assert m["stroke_fl_working_space_ratio"] == pytest.approx(m["stroke_fl_peak"] / 0.05)
    assert m["pitch_acceleration_rms"] > 0 and m["roll_acceleration_rms"] > 0
    win = (r.t >= r.window[0]) & (r.t <= r.window[1])
    padded = weight_signal(r.outputs["body_acceleration"], 1000.0, "Wk", method="padded")[win]
    assert m["body_acceleration_Wk_rms"] == pytest.approx(np.sqrt(np.mean(padded**2)), rel=2e-3)
