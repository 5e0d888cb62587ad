"""Vehicle studies: builders, sine-road excitation, ride and handling steps, the chapter-4 example."""

from __future__ import annotations

import json
import re

import pytest

from ofrf.studies.runner import run_study

from ..conftest import EXAMPLES, run_cli

CH4 = EXAMPLES / "thesis_chapter4.toml"


def reduced_chapter4(tmp_path):
    """The chapter-4 example with fewer speeds and shorter roads (the full file runs in the slow suite)."""
    text = CH4.read_text()
    text = text.replace("speeds = [1.0, 5.0, 5.1, 5.2, 5.5, 6.0]", "speeds = [1.0, 5.2]")
    text = text.replace("speeds = [1.0, 5.0, 10.0, 15.0]", "speeds = [15.0]")
    text = text.replace("speeds = [10.0, 20.0]", "speeds = [8.0]")
    text = text.replace("length = 150.0", "length = 50.0").replace("components = 150", "components = 60")
    text = text.replace("starts = 8", "starts = 4")
    text = re.sub(r"(name = \"steady-circle\"[^\[]*?radius0 = 15.0)", r"\1\nspeeds = [2.0, 6.0, 10.0]", text)
    assert text.count('duration = "auto"') == 6  # every ride step runs until settled
    text = text.replace("duration = 8.0", "duration = 6.0")  # the step steer
    p = tmp_path / "thesis_chapter4.toml"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def ch4(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ch4")
    return run_study(reduced_chapter4(tmp), tmp / "out")


def _rows(res, name):
    return next(s for s in res.steps if s.name == name).summary["rows"]


def test_chapter4_example_runs(ch4):
    st = {s.name: s.status.value for s in ch4.steps}
    assert all(v == "converged" for v in st.values()), st
    design = next(s for s in ch4.steps if s.name == "corner-design")
    # the 4 kN force limit at 1 m/s binds: F(1) = 1000 + b ≤ 4000
    assert design.summary["x"]["b"] == pytest.approx(3000.0, rel=1e-3)
    lin = next(s for s in ch4.steps if s.name == "resonance-linear").summary["outputs"]["body_acceleration"]
    des = next(s for s in ch4.steps if s.name == "resonance-design").summary["outputs"]["body_acceleration"]
    # in the frequency domain (bilateral tyre) the design cuts the resonant body acceleration several-fold
    assert des["harmonics"][0]["amplitude"] < 0.5 * lin["harmonics"][0]["amplitude"]
    # … and says that the result assumes a tyre that pulls
    lin_step = next(s for s in ch4.steps if s.name == "resonance-linear")
    assert any("tyres would have to pull" in w for w in lin_step.warnings)


def test_chapter4_lift_off_and_trends(ch4):
    uni = {(r["curve"], r["speed (m/s)"]): r for r in _rows(ch4, "sine-road")}
    bi = {(r["curve"], r["speed (m/s)"]): r for r in _rows(ch4, "sine-road-bilateral")}
    near = uni[("linear", 5.2)]
    assert max(v for k, v in near.items() if k.startswith("airborne_fraction_")) > 0  # the wheels leave the ground
    assert 0 < max(v for k, v in near.items() if k.startswith("dynamic_tyre_load_ratio_")) < 10  # not N
    assert bi[("linear", 5.2)]["body_acceleration_rms"] > 2 * near["body_acceleration_rms"]  # the pulling tyre
    # far from resonance the damper hardly matters and nothing lifts
    slow_l, slow_d = uni[("linear", 1.0)], uni[("OFRF design", 1.0)]
    assert all(v == 0 for k, v in slow_l.items() if k.startswith("airborne_fraction_"))
    assert slow_d["body_acceleration_rms"] == pytest.approx(slow_l["body_acceleration_rms"], rel=0.2)
    sine = next(s for s in ch4.steps if s.name == "sine-road")
    assert any("off the ground" in w for w in sine.warnings)
    f = sine.summary["modal_frequencies_hz"]  # the default car's modes, reported with every ride
    assert f[0] == pytest.approx(2.14, abs=0.01) and min(abs(x - 19.58) for x in f) < 0.1
    html = ch4.report.read_text()
    assert "compare trends, not digits" in html and "off the ground" in html


def test_chapter4_settled_sine_road_rides_equal_the_harmonic_balance_steady_state(ch4):
    """Settled windows: where the wheels stay on the ground (and with the bilateral tyre, whose model is
    harmonic balance's) the ride's body acceleration RMS is HB's steady state; airborne rides have no HB value."""
    uni = {(r["curve"], r["speed (m/s)"]): r for r in _rows(ch4, "sine-road")}
    bi = {(r["curve"], r["speed (m/s)"]): r for r in _rows(ch4, "sine-road-bilateral")}
    for row in (uni[("linear", 1.0)], uni[("OFRF design", 1.0)], bi[("linear", 5.2)], bi[("OFRF design", 5.2)]):
        assert row["status"] == "converged" and abs(row["ride / hb − 1"]) < 1e-4, row
    assert uni[("linear", 1.0)]["body_acceleration_rms"] == pytest.approx(0.2095, abs=5e-5)  # (was 0.4417)
    assert "hb body_acceleration_rms" not in uni[("linear", 5.2)]  # (airborne: HB's bilateral tyre does not apply)


def test_chapter4_handling_dampers_invisible_in_steady_cornering(ch4):
    circle = _rows(ch4, "steady-circle")
    assert circle[0]["understeer gradient (deg/g)"] == pytest.approx(circle[1]["understeer gradient (deg/g)"],
                                                                      rel=1e-9)
    step = _rows(ch4, "step-steer")
    assert step[0]["steady lateral acceleration (m/s²)"] == pytest.approx(
        step[1]["steady lateral acceleration (m/s²)"], rel=1e-4)
    assert step[1]["peak roll rate (deg/s)"] <= step[0]["peak roll rate (deg/s)"]
    # the tables show degrees, converted from the SI results (rad would read about 57 times smaller)
    assert 0.05 < circle[0]["understeer gradient (deg/g)"] < 5  # about 0.2 deg/g, not 4e-4 rad/(m/s²)
    assert 0.3 < step[0]["peak roll angle (deg)"] < 10  # about 1 deg of roll in a 2° step steer, not 0.02 rad
    assert 1 < step[0]["peak roll rate (deg/s)"] < 100


@pytest.mark.slow
def test_chapter4_example_full(tmp_path):
    res = run_study(CH4, tmp_path / "out")
    statuses = {s.name: s.status.value for s in res.steps}
    # (the linear car at 10 m/s bounces off the sine road, its wheels airborne a fifth of the time, and its
    # response does not repeat from period to period: that ride is not-settled, honestly)
    assert statuses.pop("stroke") in ("converged", "not-settled")
    assert all(v == "converged" for v in statuses.values()), statuses


HEAD = """version = 1
model = { builder = "full_car" }
[excitation]
type = "sine_road"
speed = 5.0
"""


@pytest.mark.parametrize("body,match", [
    ('[[step]]\nname = "r"\nkind = "ride"\nroad = { type = "iso8608", road_class = "Z" }\nspeeds = [5.0]\n',
     r"step\[0\] \(ride\)\.road\.road_class: "),
    ('[[step]]\nname = "r"\nkind = "ride"\nroad = { type = "rdf" }\nspeeds = [-5.0]\n',
     r"step\[0\] \(ride\)\.speeds: expected positive speeds"),
    ('[[step]]\nname = "r"\nkind = "ride"\nroad = { type = "rdf", file = "nope.rdf" }\nspeeds = [5.0]\n',
     r"step\[0\] \(ride, 'r'\)\.road: .*nope.rdf: no such file"),
    ('[[step]]\nname = "r"\nkind = "ride"\nroad = { type = "rdf" }\nspeeds = [5.0]\n'
     'curve = [{ name = "x", set = { q = 1.0 } }]\n', r"curve\[0\]\.set: "),
    ('[[step]]\nname = "h"\nkind = "handling"\ntest = "steady_circle"\nmodel = { builder = "quarter_car_2dof" }\n',
     "needs the full car"),
    ('[[step]]\nname = "h"\nkind = "handling"\ntest = "steady_circle"\ndamper_law = "1000*v + sin(v)"\n',
     "function calls are not allowed"),
    ('[[step]]\nname = "r"\nkind = "ride"\nmodel = { builder = "quarter_car_1dof" }\nroad = { type = "rdf" }\n'
     'speeds = [5.0]\n', "needs a vehicle model"),
    ('[[step]]\nname = "r"\nkind = "ride"\nroad = { type = "csv", file = "bad.csv" }\nspeeds = [5.0]\n',
     r"step\[0\] \(ride, 'r'\)\.road: bad.csv:4: distance does not increase"),
    ('[[step]]\nname = "r"\nkind = "ride"\nroad = { type = "rdf" }\nspeeds = [5.0]\nbump_stop = 0.0\n',
     r"bump_stop: expected the free stroke to the stops, a length > 0 m"),
    ('[[step]]\nname = "r"\nkind = "ride"\nroad = { type = "iso8608", road_class = "C", period = 20.0 }\n'
     'speeds = [5.0]\n', r"\.road: period: expected at least 1/0.011"),
])
def test_bad_vehicle_steps(monkeypatch, capsys, tmp_path, body, match):
    p = tmp_path / "study.toml"
    p.write_text(HEAD + body)
    (tmp_path / "bad.csv").write_text("distance,left\n0,0\n2,0\n1,0\n3,0\n")
    code, _, err = run_cli(monkeypatch, capsys, "run", str(p), "--out", str(tmp_path / "o"))
    assert code == 2 and err.count("\n") == 1 and re.search(match, err), err


def test_a_ride_on_a_measured_profile_reruns_when_the_file_changes(tmp_path):
    import numpy as np

    x = np.arange(0.0, 200.0, 0.1)
    prof = tmp_path / "road.csv"

    def write(amplitude):
        z = amplitude * np.sin(2 * np.pi * x / 7.0) * np.minimum(x / 10.0, 1.0)
        prof.write_text("distance [m], left [mm]\n" + "".join(f"{a:.3f}, {b:.6f}\n" for a, b in zip(x, z)))

    study = tmp_path / "s.toml"
    study.write_text("""version = 1
model = { builder = "quarter_car_2dof", damping = 3000.0 }

[[step]]
name = "measured"
kind = "ride"
road = { type = "csv", file = "road.csv" }
speeds = [10.0]
duration = 15.0
""")
    write(5.0)
    first = run_study(study, tmp_path / "o")
    again = run_study(study, tmp_path / "o")
    write(10.0)
    changed = run_study(study, tmp_path / "o")
    assert first.computed == ["measured"] and again.computed == [] and changed.computed == ["measured"]
    rms = [_rows(r, "measured")[0]["body_acceleration_rms"] for r in (first, changed)]
    assert rms[1] == pytest.approx(2 * rms[0], rel=1e-6)  # a linear car: twice the road, twice the response
    manifest = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert any(i["file"].endswith("road.csv") for i in manifest["inputs"])


def test_vehicle_commands_run_only_their_steps(monkeypatch, capsys, tmp_path):
    p = tmp_path / "v.toml"
    p.write_text(HEAD + """
[[step]]
name = "d"
kind = "design"
model = { builder = "quarter_car_2dof", damper = "1000*v + 1641*v**3" }
space = { b = [0.0, 3000.0] }
output = "body_acceleration"
starts = 2

[[step]]
name = "unused"
kind = "steady_state"

[[step]]
name = "circle"
kind = "handling"
test = "steady_circle"
damper_law = "1000*v + 500*v**3"
speeds = [3.0]
curve = [{ name = "designed", use = "d" }]
""")
    code, out, err = run_cli(monkeypatch, capsys, "vehicle", "handling", str(p), "--out", str(tmp_path / "o"),
                             "--json")
    assert code == 0, err
    data = json.loads(out)
    assert [s["name"] for s in data["steps"]] == ["d", "circle"]  # the design it uses, not the unused step
    code, _, err = run_cli(monkeypatch, capsys, "vehicle", "ride", str(p), "--out", str(tmp_path / "o"))
    assert code == 2 and "no step of kind ride" in err


PARETO = """version = 1
model = { builder = "quarter_car_2dof", damper = "1000*v + 1641*v**3" }

[[step]]
name = "front"
kind = "pareto"
space = { cs = [1500.0, 9000.0], b = [0.0, 6000.0] }
objectives = ["body_acceleration_Wk_rms", { metric = "dynamic_tyre_load_ratio_zr", over = "mean" }]
roads = [{ road = { type = "iso8608", road_class = "C", period = 40.0, band = [0.05, 2.83], length = 600.0 }, speeds = [10.0, 20.0] },
         { road = { type = "bump", height = 0.04, length = 0.5, start = 1.0 }, speeds = [8.0] }]
limits = { stroke_working_space_ratio = 1.0 }
bump_stop = 0.03
constraint = [{ kind = "monotone", law = "cs*v + b*v**3", range = [-1.0, 1.0] }]
references = [{ name = "linear", set = { cs = 1500.0, b = 0.0 } }]
laws = [{ name = "damper", law = "cs*v + b*v**3" }]
samples = 20
verify = 6
"""


def test_a_pareto_step_writes_the_verified_front_and_its_figures(tmp_path):
    p = tmp_path / "pareto.toml"
    p.write_text(PARETO)
    res = run_study(p, tmp_path / "o")
    step = res.steps[0]
    assert step.status.value == "converged" and "verified non-dominated designs" in step.message
    front = step.summary["front"]
    assert len(front) >= 3 and all(r["feasible"] and r["stroke_working_space_ratio"] <= 1.0 for r in front)
    assert front[0]["DOP853 difference"] < 1e-4
    folder = tmp_path / "o" / "steps" / "front"
    for f in ("front.csv", "front.png", "law_0.png", "references.csv", "surrogates.csv", "verified.csv"):
        assert (folder / f).is_file(), f
    assert step.summary["references"]["linear"]["against the front"].startswith("dominated by")
    assert run_study(p, tmp_path / "o").computed == []  # cached


@pytest.mark.parametrize("edit,match", [
    (('"body_acceleration_Wk_rms", ', ""), r"objectives: expected at least 2"),
    (('"body_acceleration_Wk_rms"', '"comfort"'), r"objectives: 'comfort' is not a ride metric of this model"),
    (("space = { cs = [1500.0, 9000.0], b = [0.0, 6000.0] }", "space = {}"), r"space"),
    (("space = { cs = [1500.0, 9000.0]", "space = { cz = [1500.0, 9000.0]"), r"space: unknown parameter 'cz'"),
    (("stroke_working_space_ratio = 1.0", "travel = 1.0"), r"limits: 'travel' is not a ride metric"),
    (("speeds = [8.0]", "speeds = [-8.0]"), r"roads\[1\]\.speeds: expected positive speeds"),
    (("bump_stop = 0.03", "bump_stop = 0.0"), r"bump_stop: expected the free stroke"),
    (("samples = 20", "samples = 2"), r"samples: expected a whole number in \[4, 4096\]"),
])
def test_bad_pareto_steps_are_one_line_errors(monkeypatch, capsys, tmp_path, edit, match):
    p = tmp_path / "pareto.toml"
    assert edit[0] in PARETO
    p.write_text(PARETO.replace(edit[0], edit[1], 1))
    code, _, err = run_cli(monkeypatch, capsys, "run", str(p), "--out", str(tmp_path / "o"))
    assert code == 2 and err.count("\n") == 1 and re.search(match, err), err


BEYOND = EXAMPLES / "beyond_thesis_ride.toml"


def test_the_study_beyond_the_thesis_runs_reduced(tmp_path):
    """The chapter-5 study with fewer designs and one speed (the full file runs in the slow suite): a verified
    front on which the thesis's dampers are placed."""
    text = BEYOND.read_text()
    for old, new in (("speeds = [15.0, 25.0]", "speeds = [25.0]"), ("samples = 48", "samples = 16"),
                     ("verify = 12", "verify = 4\ndop853 = 0"), ("duration = 40.0", "duration = 25.0")):
        assert old in text
        text = text.replace(old, new)
    p = tmp_path / "beyond.toml"
    p.write_text(text)
    res = run_study(p, tmp_path / "o")
    step = res.steps[0]
    assert step.status.value == "converged" and step.summary["front"]
    from ofrf.report.html import render_report
    from ofrf.studies.reproduce import _beyond

    (section,) = _beyond(res)  # the section of `ofrf reproduce thesis` beyond the thesis
    html = render_report("beyond", [section])
    assert "Beyond the thesis" in html and "thesis fitted damper (eq. 3.7)" in html and "<img" in html
    refs = step.summary["references"]
    assert set(refs) == {"thesis linear, 1000 N·s/m", "thesis fitted damper (eq. 3.7)", "thesis chapter-3 OFRF design"}
    assert refs["thesis fitted damper (eq. 3.7)"]["a"] == 1882.0  # a term the space does not vary, set
    assert (tmp_path / "o" / "steps" / "pareto" / "front_0_2.png").is_file()


@pytest.mark.slow
def test_the_study_beyond_the_thesis_full(tmp_path):
    step = run_study(BEYOND, tmp_path / "o").steps[0]
    assert step.status.value == "converged" and len(step.summary["front"]) >= 5
    assert all(r["against the front"].startswith("dominated by") for r in step.summary["references"].values())
