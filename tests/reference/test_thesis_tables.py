"""Published numbers of the thesis, with our exact values pinned.

The printed values, their tolerances, our pinned values and the verdicts are read from the package data
file ``ofrf/data/thesis_reference.toml`` (one source of truth; the documentation's verification page,
docs/verification.md, is generated from it). Every test here recomputes ours, checks it against the pin
and checks that the verdict follows from the tolerance.

Published values come from a Simulink run read with an FFT window that is not an integer number of
periods (leakage): they sit 0.1–0.7 % above the exact harmonic amplitude at 7.6 rad/s. Our values are
exact harmonics (harmonic balance; the time domain confirms them to ~1e-9 in
tests/solve/test_hb_vs_time.py and below).
"""

from __future__ import annotations

import ast
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ofrf.components import THESIS_CALIBRATION, PolynomialDamper, dissipative, fit_damper, monotone, read_curve
from ofrf.components import EBERHARD_CURVE as CURVE
from ofrf.excitation import BaseSine, Sine
from ofrf.model import quarter_car_1dof, sdof_nondimensional
from ofrf.solve import steady_state
from ofrf.solve.transmissibility import transmissibility

from ..conftest import EXAMPLES
from .reference_data import ENTRIES, VERDICTS, assert_verdict, entries, entry, within_tolerance

PIN = 1e-8  # how closely a recomputed value must equal its pin in thesis_reference.toml


# --- thesis table 2.1 (M1, Ω = 1, Y = 0.2) --------------------------------------------------------------
@pytest.mark.parametrize("e", entries("table 2.1"), ids=lambda e: e["id"])
def test_table_2_1(e):
    x = e["inputs"]
    system = sdof_nondimensional(form="ab", xi=x["xi"], a=x["a"], b=x["b"])
    res = steady_state(system, Sine(x["Y"], x["Omega"]))
    assert res.all_converged, res.message
    amp = float(res.amplitude("transmitted_force")[0])
    assert amp == pytest.approx(e["ours"], rel=PIN)
    assert_verdict(e, amp)
    if x["a"] == 0.0:  # the linear rows: the closed form Y sqrt(1 + ξ²)/ξ
        assert amp == pytest.approx(x["Y"] * np.sqrt(1 + x["xi"] ** 2) / x["xi"], rel=1e-12)


def test_thesis_optimum_is_not_the_optimum():
    """The thesis's (3.89, −0.77) is not the least amplitude of its box: our verified optimum (with a stable
    response over Ω ∈ [0.1, 10], tests/studies/) is lower by far more than the tolerance."""
    e = entry("2.optimum")
    x = e["inputs"]
    res = steady_state(sdof_nondimensional(form="ab", xi=x["xi"]), Sine(x["Y"], x["Omega"]),
                       values={"a": x["a"], "b": x["b"]})
    assert res.all_converged, res.message  # converged means stable: Floquet multipliers inside the circle
    amp = float(res.amplitude("transmitted_force")[0])
    assert amp == pytest.approx(e["ours"], rel=PIN)
    assert amp < e["printed"] * (1 - e["tolerance"])  # better than the thesis's point, beyond the tolerance
    assert_verdict(e, amp)


@pytest.mark.parametrize("e", entries("eqs 2.45-2.47"), ids=lambda e: e["id"])
def test_printed_optimum_coefficients(e):
    """The coefficients of the (a, b) form at the thesis optimum, evaluated from the model's own terms."""
    terms = {t.name: t for t in sdof_nondimensional(form="ab").terms}
    name = {"eq2.45-v2x": "stiffness_v2x", "eq2.45-vx2": "damping_vx2"}[e["id"]]
    value = float(terms[name].coefficient.evaluate(e["inputs"]))
    a, b = e["inputs"]["a"], e["inputs"]["b"]
    assert value == pytest.approx({"stiffness_v2x": 3 * a * b, "damping_vx2": 3 * a * b**2}[name], rel=1e-15)
    assert value == pytest.approx(e["ours"], rel=PIN)
    assert_verdict(e, value)


def test_table_2_2_ranking():
    """Table 2.2's areas cannot be recomputed, but their order can: nonlinear optimum < linear ξ = 0.25 <
    linear ξ = 0.01 (areas of the transmissibility over log Ω ∈ [0.1, 10])."""
    assert entry("2.2-ranking")["verdict"] == "reproduced" and entry("2.2-areas")["verdict"] == "not reproducible"
    w = np.geomspace(0.1, 10.0, 60)
    area = {}
    for name, (xi, a, b) in {"optimum": (0.01, 3.89, -0.77), "0.25": (0.25, 0.0, 0.0),
                             "0.01": (0.01, 0.0, 0.0)}.items():
        curve = transmissibility(sdof_nondimensional(form="ab", xi=xi, a=a, b=b), Sine(0.2, 1.0), w)
        area[name] = curve.area(axis="log")
    assert area["optimum"] < area["0.25"] < area["0.01"], area


# --- thesis tables 3.1, 3.2, 3.4–3.7 (M2, transmitted-force amplitude, N) -----------------------------
DAMPERS = ("linear", "fitted", "designed")
TABLES = ("3.1", "3.2", "3.4", "3.5", "3.6", "3.7")


@pytest.mark.parametrize("table", TABLES)
def test_chapter3_tables(table):
    rows = [entry(f"{table}-{d}") for d in DAMPERS]
    Yb, w = rows[0]["inputs"]["Yb"], rows[0]["inputs"]["omega"]
    assert all(r["inputs"]["Yb"] == Yb and r["inputs"]["omega"] == w for r in rows)
    values = {k: np.array([r["inputs"][k] for r in rows]) for k in "cab"}
    res = steady_state(quarter_car_1dof(), BaseSine(Yb, w), values=values)
    assert res.all_converged, res.message
    amp = res.amplitude("transmitted_force")
    np.testing.assert_allclose(amp, [r["ours"] for r in rows], rtol=PIN)
    for r, a in zip(rows, amp):  # published within 1 % of the exact harmonic with the physical m·Yb·ω²
        assert_verdict(r, float(a))
    # the time domain (exact-period projection) gives the same numbers
    td = steady_state(quarter_car_1dof(), BaseSine(Yb, w), values=values, method="time", steps_per_period=256,
                      tol=1e-11)
    np.testing.assert_allclose(td.amplitude("transmitted_force"), [r["ours"] for r in rows], rtol=1e-7)


def test_chapter3_forcing_convention():
    """The thesis prints the forcing as m·Yb·ω0² = 840.6 N, but its own table 3.2 (ω = 6 rad/s) is only
    consistent with the physical m·Yb·ω²: with m·Yb·ω0² the linear damper would give 1753 N, not 1087.5 N.
    At 7.6 rad/s (≈ ω0) the two conventions differ by 0.37 %, which closes part of the leakage gap."""
    lin = quarter_car_1dof()
    m, k = lin.parameter("m").value, lin.parameter("k").value
    force = entry("3.forcing")
    Yb, w = force["inputs"]["Yb"], force["inputs"]["omega"]
    assert m * Yb * w**2 == pytest.approx(force["ours"], rel=1e-15)
    assert_verdict(force, m * Yb * w**2)
    assert m * Yb * 7.614**2 == pytest.approx(force["printed"], abs=1e-4)  # ω0 = sqrt(k/m) rounded to 7.614
    assert m * Yb * (k / m) == pytest.approx(k * Yb, rel=1e-15)
    for key in ("3.2-convention", "3.1-convention"):
        e = entry(key)
        x = e["inputs"]
        amp = float(steady_state(lin, BaseSine(x["Yb"], x["omega"], convention=x["convention"]))
                    .amplitude("transmitted_force")[0])
        assert amp == pytest.approx(e["ours"], rel=PIN)
        assert_verdict(e, amp)
    assert abs(entry("3.2-convention")["ours"] - 1087.5) / 1087.5 > 0.5


def test_equation_3_7():
    """Cubic without constant term on [−0.51, 0.51] m/s, from the exact pixel conversion of the digitised
    Eberhard et al. curve: each coefficient within 1 % of eq. 3.7."""
    rows = [entry(k) for k in ("eq3.7-v", "eq3.7-v2", "eq3.7-v3")]
    x = rows[0]["inputs"]
    v, f = read_curve(CURVE, calibration=THESIS_CALIBRATION if x["pixels"] else None)
    rep = fit_damper(v, f, order=x["order"], window=tuple(x["window"]))
    assert rep.points == 32 and rep.shape_ok
    for r, got in zip(rows, rep.coefficients):
        assert float(got) == pytest.approx(r["ours"], rel=PIN)
        assert_verdict(r, float(got))


def test_chapter3_design_claims():
    """(4000, 4000) injects energy on [−0.5, −0.3747] m/s (the thesis: [−0.5, −0.4]); (3800, 4000) is
    dissipative but not monotone, so not a damper one can build."""
    e = entry("3.rejected")
    x = e["inputs"]
    bad = dissipative(PolynomialDamper.cubic(x["c"], x["a"], x["b"]), tuple(x["range"]))
    assert not bad.ok and bad.violations[0][0] == pytest.approx(x["range"][0], abs=1e-12)
    edge = float(bad.violations[0][1])
    # F·v < 0 where c + a v + b v² < 0: between the roots of that quadratic
    root = (-x["a"] + math.sqrt(x["a"] ** 2 - 4 * x["b"] * x["c"])) / (2 * x["b"])
    assert edge == pytest.approx(root, rel=1e-9)
    assert edge == pytest.approx(e["ours"], rel=PIN)
    assert_verdict(e, edge)

    e = entry("3.pick")
    x = e["inputs"]
    pick = PolynomialDamper.cubic(x["c"], x["a"], x["b"])
    assert dissipative(pick, tuple(x["range"])).ok
    slope = monotone(pick, tuple(x["range"]))
    assert not slope.ok and slope.margin == pytest.approx(x["c"] - x["a"] ** 2 / (3 * x["b"]), rel=1e-12)
    assert slope.margin == pytest.approx(e["ours"], rel=PIN)
    assert e["verdict"] == "source error"  # the thesis calls it realisable: its slope is negative


# --- the data file itself ----------------------------------------------------------------------------------
def _test_names() -> set[str]:
    """``path::function`` of every test function in tests/reference/."""
    here = Path(__file__).parent
    names = set()
    for path in here.glob("test_*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names |= {f"tests/reference/{path.name}::{n.name}" for n in tree.body
                  if isinstance(n, ast.FunctionDef) and n.name.startswith("test_")}
    return names


def test_entries_are_consistent():
    """Unique ids, a known verdict with a one-line reason, a test that exists; wherever a printed value, a
    tolerance and our value are all given, the verdict is *reproduced* exactly when ours is within it."""
    ids = [e["id"] for e in ENTRIES]
    assert len(ids) == len(set(ids)) and len(ids) >= 30
    tests = _test_names()
    for e in ENTRIES:
        assert e["verdict"] in VERDICTS, e["id"]
        assert e["evidence"].strip() and "\n" not in e["evidence"], e["id"]
        assert e["test"] in tests, f"{e['id']}: no test {e['test']}"
        if all(k in e for k in ("printed", "tolerance", "ours")):
            assert (e["verdict"] == "reproduced") == within_tolerance(e, e["ours"]), e["id"]
        elif e["verdict"] == "reproduced":  # a claim reproduced without numbers needs its own test
            assert e["test"] != "tests/reference/test_thesis_tables.py::test_entries_are_consistent", e["id"]
    counts = {v: sum(e["verdict"] == v for e in ENTRIES) for v in VERDICTS}
    assert counts["reproduced"] >= 25 and counts["source error"] >= 5 and counts["not reproducible"] >= 3


def _numbers(node) -> list[float]:
    """Every number in a parsed TOML document."""
    if isinstance(node, dict):
        return [x for v in node.values() for x in _numbers(v)]
    if isinstance(node, list):
        return [x for v in node for x in _numbers(v)]
    return [float(node)] if isinstance(node, int | float) and not isinstance(node, bool) else []


@pytest.mark.parametrize("chapter, sources", [
    ("thesis_chapter2.toml", ("table 2.1",)),
    ("thesis_chapter3.toml", tuple(f"table {t}" for t in TABLES)),
])
def test_printed_values_match_the_study_files(chapter, sources):
    """The thesis studies in examples/ compare against the same printed values as this file."""
    with open(EXAMPLES / chapter, "rb") as fh:
        numbers = _numbers(tomllib.load(fh))
    for e in ENTRIES:
        if e["source"] in sources and "convention" not in e["id"]:
            assert any(n == e["printed"] for n in numbers), f"{chapter} lacks {e['id']} = {e['printed']}"
