"""The design step kinds and the thesis's chapters 2 and 3 as ordinary study files run by ``ofrf run``:
validation errors, a reduced chapter-2 study, and the two chapters in full (pinned numbers)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ofrf.errors import ModelError
from ofrf.studies import load_study, run_study

from ..conftest import EXAMPLES

SMALL = """
version = 1
name = "reduced chapter 2"
model = { builder = "sdof_nondimensional", form = "ab", xi = 0.01 }

[excitation]
type = "sine"
amplitude = 0.2
frequency = 1.0

[designs]
"thesis optimum" = { a = 3.89, b = -0.77 }
"linear, xi = 0.25" = { xi = 0.25, a = 0.0, b = 0.0 }

[[step]]
name = "optimum"
kind = "design"
space = { a = [1.0, 10.0], b = [-0.6, 0.0] }
band = [0.2, 5.0, 8]
starts = 8
seed = 3

[[step]]
name = "points"
kind = "points"
designs = ["thesis optimum", "linear, xi = 0.25", "optimum"]
published = { "thesis optimum" = 0.251, "linear, xi = 0.25" = 0.825 }
tolerance = { "thesis optimum" = 0.01, "linear, xi = 0.25" = 0.001 }

[[step]]
name = "transmissibility"
kind = "transmissibility"
frequencies = [0.1, 10.0, 40]
curve = ["thesis optimum", "linear, xi = 0.25", "optimum"]

[[step]]
name = "surfaces"
kind = "surfaces"
points = 11
damping = ["damping_v3", "stiffness_v2x", "damping_vx2"]
spring = ["stiffness_x3"]
designs = ["optimum"]
"""


def _png_not_blank(path) -> bool:
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    return img.ndim == 3 and float(np.std(img[..., :3])) > 0.01


def _steps(res):
    return {s.name: s for s in res.steps}


def test_reduced_study_runs_and_writes_everything(tmp_path):
    f = tmp_path / "study.toml"
    f.write_text(SMALL)
    out = tmp_path / "out"
    steps = _steps(run_study(f, out))
    for step, names in (("optimum", ("design.json", "optimum.csv", "history.md")),
                        ("points", ("points.csv", "points.md")),
                        ("transmissibility", ("transmissibility.csv", "transmissibility.png", "curves.csv")),
                        ("surfaces", ("surfaces.png", "surfaces.csv"))):
        for name in names:
            assert (out / "steps" / step / name).exists(), (step, name)
    assert _png_not_blank(out / "steps/transmissibility/transmissibility.png")
    assert _png_not_blank(out / "steps/surfaces/surfaces.png")
    d = steps["optimum"].summary
    assert steps["optimum"].status.value == "converged" and d["hb_amplitude"] < 0.251
    assert abs(d["time_amplitude"] - d["hb_amplitude"]) < 1e-4 * d["hb_amplitude"]
    refs = {r["design"]: r for r in steps["points"].summary["rows"]}
    assert refs["thesis optimum"]["hb"] == pytest.approx(0.250426311659, rel=1e-8)
    assert refs["thesis optimum"]["verdict"] == "reproduced"
    assert refs["linear, xi = 0.25"]["hb"] == pytest.approx(0.824621125124, rel=1e-9)
    # the independent check: the time domain agrees with harmonic balance at every reference point
    assert all(abs(r["time_domain"] - r["hb"]) < 1e-6 * r["hb"] for r in refs.values())
    assert refs["optimum"]["a"] == d["x"]["a"] and "verdict" not in refs["optimum"]
    areas = {a["curve"]: a for a in steps["transmissibility"].summary["curves"]}
    # the thesis's ranking: nonlinear optimum below linear ξ = 0.25
    assert areas["thesis optimum"]["area (log axis)"] < areas["linear, xi = 0.25"]["area (log axis)"]
    assert json.loads((out / "steps/optimum/design.json").read_text())["x"] == d["x"]


@pytest.mark.parametrize(
    "edit, message",
    [
        (("space = { a = [1.0, 10.0], b = [-0.6, 0.0] }", "space = { a = [10.0, 1.0] }"),
         r"step\[0\] \(design\).space.a: expected \[lo, hi\] with lo < hi"),
        (("starts = 8", "startz = 8"), r"step\[0\] \(design\).startz: unknown key"),
        (("version = 1", "version = 2"), "version: expected 1"),
        (('builder = "sdof_nondimensional"', 'builder = "os.system"'), "model.builder: expected one of"),
        (('curve = ["thesis optimum", "linear, xi = 0.25", "optimum"]', 'curve = ["nope"]'), r"curve\[0\].use: 'nope' is neither one of the study's designs"),
        (('"thesis optimum" = { a = 3.89, b = -0.77 }', '"thesis optimum" = { zz = 1.0 }'),
         "designs.thesis optimum: unknown parameter 'zz'"),
        (("band = [0.2, 5.0, 8]", "band = [5.0, 0.2, 8]"), r"step\[0\] \(design\).band"),
        (('designs = ["optimum"]', 'designs = ["optimum", "later"]'), "unknown design 'later'"),
        (('published = { "thesis optimum" = 0.251,', 'published = { "other" = 0.251,'),
         "published: 'other' is not one of this step's designs"),
        (('damping = ["damping_v3",', 'damping = ["nope",'), "damping: unknown term 'nope'"),
    ],
)
def test_bad_study_files_give_one_line_errors(tmp_path, edit, message):
    f = tmp_path / "bad.toml"
    assert edit[0] in SMALL
    f.write_text(SMALL.replace(*edit))
    with pytest.raises(ModelError, match=message) as info:
        load_study(f)
    assert "\n" not in str(info.value) and str(info.value).startswith("bad.toml")


def test_a_design_used_before_its_step_is_refused(tmp_path):
    text = SMALL.replace('designs = ["thesis optimum", "linear, xi = 0.25", "optimum"]',
                         'designs = ["thesis optimum", "linear, xi = 0.25", "surfaces"]')
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ModelError, match="unknown design 'surfaces'"):
        load_study(f)


def test_the_old_design_study_layout_gets_a_pointer(tmp_path):
    f = tmp_path / "old.toml"
    f.write_text('version = 1\nmodel = "m.toml"\n[design]\nspace = { a = [0, 1] }\n')
    with pytest.raises(ModelError, match='old.toml: design: .*kind = "design"'):
        load_study(f)


def test_example_files_validate():
    ch2 = load_study(EXAMPLES / "thesis_chapter2.toml")
    assert ch2.step("optimum").spec.space == {"a": [0.0, 10.0], "b": [-1.0, 0.0]}
    assert ch2.system.parameter("xi").value == 0.01 and float(ch2.excitation.amplitude) == 0.2
    assert ch2.step("transmissibility").uses == ("optimum", "optimum-at-resonance")
    ch3 = load_study(EXAMPLES / "thesis_chapter3.toml")
    assert [t.table for t in ch3.step("published").spec.table] == ["3.1", "3.2", "3.4", "3.5", "3.6", "3.7"]


def test_thesis_chapter2_example(tmp_path):
    """The full study: optimum better than the thesis's 0.251 and stable over the band; table 2.1 reproduced.

    The numbers are those of the chapter-2 design study before it became an ordinary study file."""
    res = run_study(EXAMPLES / "thesis_chapter2.toml", tmp_path)
    steps = _steps(res)
    d = steps["optimum"].summary
    # the optimum over the box with the band requirement, on the worst stable orbit (the time domain from rest
    # confirms it to 1e-6 below); the thesis's own point gives 0.2504
    assert steps["optimum"].status.value == "converged" and d["hb_amplitude"] == pytest.approx(0.2017009, rel=1e-5)
    assert d["x"]["a"] == pytest.approx(9.0222, abs=2e-3) and d["x"]["b"] == pytest.approx(-0.7212, abs=2e-3)
    assert abs(d["time_amplitude"] - d["hb_amplitude"]) < 1e-6 * d["hb_amplitude"]
    rows = steps["table-2.1"].summary["rows"]
    assert len(rows) == 3 and all(r["verdict"] == "reproduced" for r in rows)
    point = steps["optimum-at-resonance"].summary
    assert point["hb_amplitude"] < d["hb_amplitude"]  # better at Ω = 1 ...
    # ... on a stable orbit that HB's own (symmetric, unstable) orbit there is not: what the thesis missed
    assert point["x"] == {"a": 10.0, "b": -1.0} and point["hb_amplitude"] == pytest.approx(0.129879, abs=1e-6)
    assert point["hb_own_orbit"]["status"] == "unstable"
    assert any("own orbit at the optimum is unstable" in w for w in steps["optimum-at-resonance"].warnings)
    areas = {a["curve"]: a for a in steps["transmissibility"].summary["curves"]}
    assert areas["optimum-at-resonance"]["unsolved points (up sweep)"] == 38  # ... but fails off resonance,
    assert areas["optimum"]["unsolved points (up sweep)"] == 4  # (where the down sweep finds the orbit)
    assert steps["transmissibility"].status.value == "failed"  # and the step says so
    assert any("optimum-at-resonance: no periodic solution" in w for w in steps["transmissibility"].warnings)
    assert areas["thesis optimum"]["area (log axis)"] < areas["linear, xi = 0.25"]["area (log axis)"] < \
        areas["linear, xi = 0.01"]["area (log axis)"]
    fit = steps["ofrf-xi1-xi2"]
    assert fit.status.value == "converged"
    assert fit.summary["validation"]["max_rel_error"] == pytest.approx(0.006093686757855568, rel=1e-9)
    assert areas["thesis optimum"]["area (log axis)"] == pytest.approx(1.4933556549721148, rel=1e-9)


def test_thesis_chapter3_example(tmp_path):
    """Thesis ch. 3: eq. 3.7, tables 3.1, 3.2, 3.4–3.7, the realisability verdicts and our realisable optimum."""
    steps = _steps(run_study(EXAMPLES / "thesis_chapter3.toml", tmp_path))
    fits = {r["order"]: r for r in steps["damper-fit"].summary["rows"]}
    assert fits[3]["shape"] == "ok" and "negative slope" in fits[5]["shape"] and "negative slope" in fits[2]["shape"]
    assert fits[3]["law"].startswith("937.24") and fits[4]["inflections_m_s"] == "-0.246"
    pub = steps["published"].summary["rows"]
    assert len(pub) == 18 and all(r["verdict"] == "reproduced" for r in pub)
    real = {r["design"]: r for r in steps["realisability"].summary["rows"]}
    assert not real["rejected (4000, 4000)"]["dissipative"]
    assert real["OFRF-designed"]["dissipative"] and not real["OFRF-designed"]["monotone"]
    assert real["OFRF-designed"]["worst_slope_at_v"] == pytest.approx(-0.3167, abs=1e-4)
    assert real["optimum"]["dissipative"] and real["optimum"]["monotone"]
    d = steps["optimum"].summary
    assert steps["optimum"].status.value == "converged" and d["stability"] == "converged"
    assert 1270.43 < d["hb_amplitude"] < 1526.86  # between the thesis's non-monotone pick and the fitted damper
    # the numbers of the chapter-3 design study before it became an ordinary study file
    assert d["x"]["a"] == pytest.approx(3353.565267, rel=1e-6) and d["x"]["b"] == 4000.0
    assert d["hb_amplitude"] == pytest.approx(1301.4063000602, rel=1e-8)
    grid = steps["grid"].summary["rows"]
    assert all(r["winner among realisable"] == "optimum" for r in grid)
    assert {r["winner"] for r in grid} == {"optimum", "OFRF-designed"}
    m = steps["realisability-map"].summary
    assert m["points"] == 41 * 41 and m["dissipative_and_monotone"] > 0 and m["neither"] > 0
    comparisons = {r["design"]: r for r in steps["comparisons"].summary["rows"]}
    assert comparisons["fitted"]["hb"] == pytest.approx(1526.8597733, rel=1e-8)
    assert all(abs(r["time_domain"] - r["hb"]) < 1e-6 * r["hb"] for r in comparisons.values())


def test_the_report_counts_every_verdict_and_prints_differences_in_per_cent():
    from ofrf.studies.reproduce import _with_percent, summary_line, verdict_counts

    rows = [{"thesis": "t", "quantity": "q", "thesis value": 1.0, "ours": 1.0, "difference": d, "verdict": v}
            for d, v in [(0.006145, "reproduced (thesis read a leaky FFT window: +0.5…0.7 %)"),
                         (-4.99963e-05, "reproduced"), (None, "reproduced: (4000, 4000) injects energy"),
                         (0.5, "source error explained: garbled"), (None, "not reproducible (no geometry)"),
                         (0.02, "differs beyond tolerance")]]
    shown = [_with_percent(r) for r in rows]
    assert [r["difference (%)"] for r in shown] == [0.61, -0.005, None, 50.0, None, 2.0]
    assert list(shown[0]) == ["thesis", "quantity", "thesis value", "ours", "difference (%)", "verdict"]
    counts = verdict_counts(shown)
    assert counts == {"reproduced": 3, "source error explained": 1, "not reproducible": 1,
                      "differs beyond tolerance": 1}
    assert summary_line(counts, 6) == ("6 thesis values: 3 reproduced, 1 source errors explained, 0 rankings "
                                       "reproduced, 1 not reproducible, 1 differ beyond tolerance")
