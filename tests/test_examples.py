"""Every file in examples/ runs in the test suite: model files load, study files run.

The ``study_*.toml`` files run here with ``ofrf run``'s library entry point, and the result of each is
checked against what its comments promise. Model files and the thesis's studies are run by
tests/files/test_model_file.py and tests/studies/test_thesis_studies.py; this file checks that no example is left out.
"""

from __future__ import annotations

import json
import tomllib

import pytest

from ofrf.studies.runner import run_study

from .conftest import EXAMPLES, render_in_browser

STUDIES = sorted(p.name for p in EXAMPLES.glob("study_*.toml"))
ELSEWHERE = {  # file → the test that runs it
    "m1_nondimensional.toml": "tests/files/test_model_file.py::test_examples_match_builders",
    "m2_quarter_car.toml": "tests/files/test_model_file.py::test_examples_match_builders",
    "duffing.toml": "tests/solve/test_continuation.py::test_cli_continue",
    "thesis_chapter2.toml": "tests/studies/test_thesis_studies.py::test_thesis_chapter2_example",
    "thesis_chapter3.toml": "tests/studies/test_thesis_studies.py::test_thesis_chapter3_example",
    "thesis_chapter4.toml": "tests/studies/test_vehicle_study.py (reduced settings; the full file in the slow suite)",
    "beyond_thesis_ride.toml": "tests/studies/test_vehicle_study.py (reduced settings; the full file in the slow suite)",
}
# the other kinds (ride, handling; points, published, grid, amplitude_sweep, histories, surfaces, damper_fit,
# realisability, realisability_map) are run by the thesis's studies
KINDS = {"steady_state", "sweep", "gfrf", "ofrf", "design", "transmissibility", "continuation"}


def test_every_example_is_run_somewhere():
    files = {p.name for p in EXAMPLES.iterdir() if p.is_file()}
    assert files == set(STUDIES) | set(ELSEWHERE), files ^ (set(STUDIES) | set(ELSEWHERE))


def test_every_step_kind_is_run_by_an_example():
    from ofrf.studies import step_kinds

    files = [EXAMPLES / f for f in STUDIES] + [EXAMPLES / f"thesis_chapter{i}.toml" for i in (2, 3, 4)]
    files.append(EXAMPLES / "beyond_thesis_ride.toml")
    used = {s["kind"] for f in files for s in tomllib.loads(f.read_text())["step"]}
    assert used == set(step_kinds()), set(step_kinds()) ^ used


def test_the_study_examples_cover_every_analysis():
    kinds = {s["kind"] for f in STUDIES for s in tomllib.loads((EXAMPLES / f).read_text())["step"]}
    assert kinds == KINDS
    methods = {s.get("method", "analytic") for f in STUDIES for s in tomllib.loads((EXAMPLES / f).read_text())["step"]
               if s["kind"] == "ofrf"}
    assert methods == {"analytic", "fit"}


# what each example must show (step name → expected status)
EXPECTED = {
    "study_steady_state.toml": {"harmonic-balance": "converged", "time-domain": "converged",
                                "non-dissipative": "unstable"},
    "study_sweep.toml": {"ab-grid": "unstable", "amplitude": "converged"},
    "study_gfrf.toml": {"H1": "converged", "H2-mean": "converged", "H3": "converged"},
    "study_ofrf.toml": {"analytic": "converged", "fitted-weak": "converged", "fitted-strong": "converged",
                        "analytic-strong": "diverging"},
    "study_design.toml": {"optimum": "converged", "optimum-time-domain": "converged", "over-frequency": "converged"},
    "study_transmissibility.toml": {"curves": "converged", "linear-xi-0.25": "converged"},
    "study_components.toml": {"response": "converged", "over-frequency": "converged"},
    "study_continuation.toml": {"duffing-frequency": "converged", "m1-symmetry-breaking": "converged"},
}


def test_expectations_cover_every_study():
    assert set(EXPECTED) == set(STUDIES)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("examples")
    return {f: run_study(EXAMPLES / f, base / f.removesuffix(".toml")) for f in STUDIES}


@pytest.mark.parametrize("name", STUDIES)
def test_study_example_runs(runs, name):
    res = runs[name]
    assert {s.name: s.status.value for s in res.steps} == EXPECTED[name]
    assert res.report is not None and res.report.exists()
    man = json.loads((res.out / "manifest.json").read_text())
    assert man["state"] == "complete"


def test_examples_agree_with_each_other(runs):
    """Independent paths inside the examples: HB vs time domain, analytic vs fitted OFRF."""
    ss = runs["study_steady_state.toml"].out / "steps"
    hb = json.loads((ss / "harmonic-balance/result.json").read_text())["outputs"]["transmitted_force"]
    td = json.loads((ss / "time-domain/result.json").read_text())["outputs"]["transmitted_force"]
    assert hb["harmonics"][0]["amplitude"] == pytest.approx(1526.86, abs=0.01)  # thesis table 3.1 (our HB value)
    for k in range(3):
        assert td["harmonics"][k]["amplitude"] == pytest.approx(hb["harmonics"][k]["amplitude"], rel=1e-4)
    from ofrf.volterra import OFRF

    of = runs["study_ofrf.toml"].out / "steps"
    analytic = OFRF.from_dict(json.loads((of / "analytic/ofrf.json").read_text()))
    from ofrf.ofrf_fit import PiecewiseOFRF

    data = json.loads((of / "fitted-weak/ofrf.json").read_text())
    fitted = PiecewiseOFRF.from_dict(data) if "pieces" in data else OFRF.from_dict(data)
    for a, b in ((0.0, 0.0), (1882.0, 1641.0), (4000.0, 4000.0), (500.0, 3000.0)):
        assert complex(fitted(a=a, b=b)) == pytest.approx(complex(analytic(a=a, b=b)), rel=2e-4)
    # the continuation example: two folds on the Duffing curve; a branch point on M1's, switched onto
    cont = runs["study_continuation.toml"].steps
    kinds = [p["kind"] for p in cont[0].summary["branches"]["branch"]["special_points"]]
    assert kinds == ["fold", "fold"]
    m1 = cont[1].summary["branches"]
    assert [p["kind"] for p in m1["branch"]["special_points"]] == ["branch-point"]
    assert {"bifurcated-1a", "bifurcated-1b"} <= set(m1)
    assert all(m1[h]["stable"][-1] for h in ("bifurcated-1a", "bifurcated-1b"))
    des = runs["study_design.toml"].steps
    td_amp = des[1].summary["outputs"]["transmitted_force"]["harmonics"][0]["amplitude"]
    assert td_amp == pytest.approx(des[0].summary["hb_amplitude"], rel=1e-4)


def test_example_report_renders_in_a_browser(runs, tmp_path):
    res = runs["study_design.toml"]
    shot = tmp_path / "shot.png"
    dom = render_in_browser(res.report, shot)
    assert "M2: realisable damper design" in dom
    assert dom.count("<section") >= 4 and dom.count("<table") >= 4
    assert dom.count('src="data:image/png;base64,') >= 2  # figures embedded, nothing fetched
    import matplotlib.image as mpimg
    import numpy as np

    img = mpimg.imread(shot)
    assert img.shape[0] >= 2000 and float(np.std(img[..., :3])) > 0.02  # not blank
    assert float(np.mean(img[..., :3] < 0.5)) > 0.005  # some dark pixels: text and lines were drawn
