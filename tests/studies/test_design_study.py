"""Design study files: validation errors, a reduced chapter-2 run, and the full example (slow)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ofrf.errors import ModelError
from ofrf.studies.design_study import load_design_study, run_design_study

from ..conftest import EXAMPLES

SMALL = """
version = 1
name = "reduced chapter 2"
model = { builder = "sdof_nondimensional", form = "ab", xi = 0.01 }

[excitation]
type = "sine"
amplitude = 0.2
frequency = 1.0

[design]
space = { a = [1.0, 10.0], b = [-0.6, 0.0] }
band = [0.2, 5.0, 8]
starts = 8
seed = 3

[[reference]]
name = "thesis optimum"
set = { a = 3.89, b = -0.77 }
published = 0.251
tolerance = 0.01

[[reference]]
name = "linear, xi = 0.25"
set = { xi = 0.25, a = 0.0, b = 0.0 }
published = 0.825
tolerance = 0.001

[transmissibility]
frequencies = [0.1, 10.0, 40]
curves = ["thesis optimum", "linear, xi = 0.25", "optimum"]

[surfaces]
points = 11
damping = ["damping_v3", "stiffness_v2x", "damping_vx2"]
spring = ["stiffness_x3"]
designs = ["optimum"]
"""


def _png_not_blank(path) -> bool:
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    return img.ndim == 3 and float(np.std(img[..., :3])) > 0.01


def test_reduced_study_runs_and_writes_everything(tmp_path):
    f = tmp_path / "study.toml"
    f.write_text(SMALL)
    out = tmp_path / "out"
    s = run_design_study(f, out)
    for name in ("summary.md", "design.json", "references.csv", "transmissibility.csv", "transmissibility.png",
                 "areas.csv", "surfaces.png", "fits.json"):
        assert (out / name).exists(), name
    assert _png_not_blank(out / "transmissibility.png") and _png_not_blank(out / "surfaces.png")
    d = s["design"]
    assert d["status"] == "converged" and d["hb_amplitude"] < 0.251
    assert abs(d["time_amplitude"] - d["hb_amplitude"]) < 1e-4 * d["hb_amplitude"]
    refs = {r["name"]: r for r in s["references"]}
    assert refs["thesis optimum"]["hb"] == pytest.approx(0.250426311659, rel=1e-8)
    assert refs["thesis optimum"]["verdict"] == "reproduced"
    assert refs["linear, xi = 0.25"]["hb"] == pytest.approx(0.824621125124, rel=1e-9)
    areas = {a["curve"]: a for a in s["transmissibility"]["areas"]}
    # the thesis's ranking: nonlinear optimum below linear ξ = 0.25
    assert areas["thesis optimum"]["area_log"] < areas["linear, xi = 0.25"]["area_log"]
    assert json.loads((out / "design.json").read_text())["design"]["x"] == d["x"]


@pytest.mark.parametrize(
    "edit, message",
    [
        (("space = { a = [1.0, 10.0], b = [-0.6, 0.0] }", "space = { a = [10.0, 1.0] }"),
         r"design.space.a: expected \[lo, hi\] with lo < hi"),
        (("starts = 8", "startz = 8"), "design.startz: unknown key"),
        (("version = 1", "version = 2"), "version: expected version = 1"),
        (('builder = "sdof_nondimensional"', 'builder = "os.system"'), "model.builder: expected one of"),
        (('curves = ["thesis optimum", "linear, xi = 0.25", "optimum"]', 'curves = ["nope"]'), "unknown curve"),
        (("set = { a = 3.89, b = -0.77 }", "set = { zz = 1.0 }"), "unknown parameter 'zz'"),
        (("band = [0.2, 5.0, 8]", "band = [5.0, 0.2, 8]"), "design.band"),
    ],
)
def test_bad_study_files_give_one_line_errors(tmp_path, edit, message):
    f = tmp_path / "bad.toml"
    f.write_text(SMALL.replace(*edit))
    with pytest.raises(ModelError, match=message) as info:
        run_design_study(f, tmp_path / "out")
    assert "\n" not in str(info.value) and str(info.value).startswith("bad.toml")


def test_example_file_validates():
    study, system, exc = load_design_study(EXAMPLES / "thesis_chapter2.toml")
    assert study.design.space == {"a": [0.0, 10.0], "b": [-1.0, 0.0]}
    assert system.parameter("xi").value == 0.01 and float(exc.amplitude) == 0.2


def test_thesis_chapter2_example(tmp_path):
    """The full study: optimum better than the thesis's 0.251 and stable over the band; table 2.1 reproduced."""
    s = run_design_study(EXAMPLES / "thesis_chapter2.toml", tmp_path)
    d = s["design"]
    # the optimum over the box with the band requirement, on the worst stable orbit (the time domain from rest
    # confirms it to 1e-6 below); the thesis's own point gives 0.2504
    assert d["status"] == "converged" and d["hb_amplitude"] == pytest.approx(0.2017009, rel=1e-5)
    assert d["x"]["a"] == pytest.approx(9.0222, abs=2e-3) and d["x"]["b"] == pytest.approx(-0.7212, abs=2e-3)
    assert all(r["verdict"] == "reproduced" for r in s["references"] if r["published"] is not None)
    point = s["design_point_only"]
    assert point["hb_amplitude"] < d["hb_amplitude"]  # better at Ω = 1 ...
    # ... on a stable orbit that HB's own (symmetric, unstable) orbit there is not: what the thesis missed
    assert point["x"] == {"a": 10.0, "b": -1.0} and point["hb_amplitude"] == pytest.approx(0.129879, abs=1e-6)
    assert "own orbit at this point is unstable" in point["note"]
    areas = {a["curve"]: a for a in s["transmissibility"]["areas"]}
    assert areas["optimum at the design frequency only"]["unsolved_up"] > 0  # ... but fails off resonance
    assert areas["thesis optimum"]["area_log"] < areas["linear, xi = 0.25"]["area_log"] < \
        areas["linear, xi = 0.01"]["area_log"]


def test_thesis_chapter3_example(tmp_path):
    """Thesis ch. 3: eq. 3.7, tables 3.1, 3.2, 3.4–3.7, the realisability verdicts and our realisable optimum."""
    s = run_design_study(EXAMPLES / "thesis_chapter3.toml", tmp_path)
    fits = {r["order"]: r for r in s["damper_fit"]}
    assert fits[3]["shape"] == "ok" and "negative slope" in fits[5]["shape"] and "negative slope" in fits[2]["shape"]
    assert fits[3]["law"].startswith("937.24") and fits[4]["inflections_m_s"] == "-0.246"
    pub = s["published"]
    assert len(pub) == 18 and all(r["verdict"] == "reproduced" for r in pub)
    real = {r["design"]: r for r in s["realisability"]}
    assert not real["rejected (4000, 4000)"]["dissipative"]
    assert real["OFRF-designed"]["dissipative"] and not real["OFRF-designed"]["monotone"]
    assert real["OFRF-designed"]["worst_slope_at_v"] == pytest.approx(-0.3167, abs=1e-4)
    assert real["optimum"]["dissipative"] and real["optimum"]["monotone"]
    d = s["design"]
    assert d["status"] == "converged" and d["stability"] == "converged"
    assert 1270.43 < d["hb_amplitude"] < 1526.86  # between the thesis's non-monotone pick and the fitted damper
    assert all(r["winner among realisable"] == "optimum" for r in s["grid"])
    assert {r["winner"] for r in s["grid"]} == {"optimum", "OFRF-designed"}
    m = s["realisability_map"]
    assert m["points"] == 41 * 41 and m["dissipative_and_monotone"] > 0 and m["neither"] > 0
    assert m["monotone_only"] == 0  # with b ≥ 0 and F(0) = 0, monotone implies dissipative
    for name in ("amplitude_sweep.png", "time_histories.png", "transmissibility.png", "realisability_map.png"):
        assert _png_not_blank(tmp_path / name), name
