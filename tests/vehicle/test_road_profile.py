"""Measured road profiles (CSV): strict reading, the spline between the samples, rides over them."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from ofrf.errors import DataFileError, ModelError
from ofrf.status import Status
from ofrf.vehicle import (ProfileRoad, SpeedProfile, iso8608_road, quarter_car_2dof, read_road_csv,
                          simulate_ride)
from ofrf.vehicle.roads import profile_and_slope


def write(tmp_path, text, name="road.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_columns_units_comments_and_a_missing_right_track(tmp_path):
    p = write(tmp_path, "# measured 2026\nleft [mm], distance [cm]\n0, 0\n5, 100\n0, 200\n-5, 300\n\n")
    road = read_road_csv(p)
    assert road.extent == (0.0, 3.0)
    np.testing.assert_allclose(road.left, [0.0, 0.005, 0.0, -0.005])
    np.testing.assert_array_equal(road.right, road.left)
    both = read_road_csv(write(tmp_path, "distance,left,right\n0,0,1\n1,1,2\n2,2,3\n3,3,4\n", "b.csv"))
    # heights held outside the measured stretch, slope 0 there; the spline of a straight line is the line
    z, dz = profile_and_slope(both, np.array([-1.0, 1.5, 9.0]), "right")
    np.testing.assert_allclose(z, [1.0, 2.5, 4.0])
    np.testing.assert_allclose(dz, [0.0, 1.0, 0.0])


@pytest.mark.parametrize("text,match", [
    ("distance,left\n0,0\n1,0\n1,0\n2,0\n3,0\n", r"road.csv:4: distance does not increase"),
    ("distance,left\n0,0\n2,0\n1,0\n3,0\n", r"road.csv:4: distance does not increase"),
    ("distance,height\n0,0\n1,0\n2,0\n3,0\n", "unknown column"),
    ("distance [ft],left\n0,0\n1,0\n2,0\n3,0\n", "unknown unit"),
    ("distance,right\n0,0\n1,0\n2,0\n3,0\n", "no left column"),
    ("distance,left,left\n0,0,0\n", "given twice"),
    ("distance,left\n0,0\n1,0,4\n2,0\n3,0\n", r"road.csv:3: expected 2 values, got 3"),
    ("distance,left\n0,0\n1,nan\n2,0\n3,0\n", r"road.csv:3: column left: not a plain decimal number"),
    ("distance,left\n0,0\n1,0\n", "at least 4 rows"),
    ("# nothing\n", "no header"),
])
def test_bad_profiles_are_one_line_errors_naming_the_line(tmp_path, text, match):
    with pytest.raises(DataFileError, match=match) as e:
        read_road_csv(write(tmp_path, text))
    assert "\n" not in str(e.value)


def test_a_ride_over_a_sampled_road_equals_the_ride_over_the_road_itself(tmp_path):
    """A class-C road sampled every 5 cm into a CSV, read back and driven over: the spline between samples
    gives the metrics of the road itself to its interpolation error."""
    road = iso8608_road("C", length=320.0, seed=7, coherence=0.5, components=200, n_band=(0.011, 1.0))
    x = np.arange(0.0, 320.0, 0.05)
    rows = "\n".join(f"{float(a)!r},{float(b)!r},{float(c)!r}"
                     for a, b, c in zip(x, road.profile(x, "left"), road.profile(x, "right")))
    measured = read_road_csv(write(tmp_path, "distance [m],left [m],right [m]\n" + rows + "\n"))
    car = quarter_car_2dof(damping=3000.0)
    kw = dict(duration=25.0, fs=500.0, contact="bilateral")
    a = simulate_ride(car, measured, SpeedProfile(10.0, ramp=0.0), **kw).metrics()
    b = simulate_ride(car, road, SpeedProfile(10.0, ramp=0.0), **kw).metrics()
    for k in ("body_acceleration_rms", "stroke_rms", "dynamic_tyre_load_ratio_zr"):
        assert a[k] == pytest.approx(b[k], rel=1e-3), k


def test_a_ride_past_the_end_of_the_profile_is_refused():
    x = np.linspace(0.0, 50.0, 501)
    road = ProfileRoad(x=x, left=0.01 * np.sin(x), right=0.01 * np.sin(x), source="short.csv")
    car = quarter_car_2dof(damping=3000.0)
    with pytest.raises(ModelError, match=r"past the end of the measured profile at 50 m"):
        simulate_ride(car, road, SpeedProfile(10.0, ramp=0.0), duration=6.0)
    r = simulate_ride(car, road, SpeedProfile(10.0, ramp=0.0), duration=4.9, fs=200.0)
    assert r.status in (Status.CONVERGED, Status.NOT_SETTLED) and r.kind == "random"
    with pytest.raises(ModelError, match="bump_stop"):
        r.metrics(bump_stop=0.0)
    with pytest.raises(ModelError, match="distances must increase"):
        ProfileRoad(x=x[::-1], left=x, right=x)


def test_road_show_reads_a_profile_and_refuses_a_bad_one(tmp_path):
    good = write(tmp_path, "distance,left,right\n0,0,0\n1,0.01,0\n2,0,0\n3,-0.01,0\n", "good.csv")
    bad = write(tmp_path, "distance,left\n0,0\n2,0\n1,0\n3,0\n", "bad.csv")
    run = [sys.executable, "-m", "ofrf", "road", "show"]
    ok = subprocess.run(run + [str(good)], capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0 and "measured profile, 4 points from x = 0 m to 3 m" in ok.stdout
    no = subprocess.run(run + [str(bad)], capture_output=True, text=True, timeout=60)
    assert no.returncode == 2 and "bad.csv:4: distance does not increase" in no.stderr
    assert "Traceback" not in no.stderr and len(no.stderr.strip().splitlines()) == 1
