"""Tests aimed at specific wrong code that once passed the whole suite: each fails on its mutant.

- the Floquet threshold ``|μ| > 1 + tol`` written as ``|μ| > 1 − tol`` (needs a marginal orbit);
- a verdict ``diff <= tol`` instead of ``abs(diff) <= tol`` (needs a value below ours beyond tolerance);
- the ride's comfort RMS computed with the wrong weighting (Wd for Wk);
- the dynamic tyre load taken about the window mean instead of the static load.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ofrf.excitation import Sine
from ofrf.model import Input, Output, PolynomialSystem
from ofrf.status import Status


def _linear(c: float) -> PolynomialSystem:
    return PolynomialSystem(dofs=("q",), mass=1.0, damping=c, stiffness=1.0,
                            inputs=(Input("u", kind="force", forcing={"q": 1.0}),),
                            outputs=(Output("q", displacement={"q": 1}),))


@pytest.mark.parametrize("margin, expected", [(-5e-7, Status.CONVERGED), (5e-7, Status.CONVERGED),
                                              (2e-6, Status.UNSTABLE)])
def test_marginal_floquet_multipliers_are_judged_against_one_plus_tol(margin, expected):
    """q'' + c q' + q = sin(0.5 t): the multipliers are exp((−c/2 ± j√(1−c²/4)) T) in closed form, |μ| =
    exp(−cT/2). With stability_tol = 1e-6: |μ| = 1 − 5e-7 and 1 + 5e-7 are within the tolerance of the
    unit circle (converged), 1 + 2e-6 is not (unstable)."""
    from ofrf.solve import steady_state

    w = 0.5
    T = 2 * math.pi / w
    c = -2.0 * math.log1p(margin) / T
    r = steady_state(_linear(c), Sine(1.0, w), harmonics=1, floquet_steps=1024, stability_tol=1e-6)
    mu = float(np.abs(r.floquet_multipliers[0]).max())
    assert mu == pytest.approx(1.0 + margin, abs=2e-8)  # the closed form, to RK4's error at 1024 steps
    assert r.status[0] is expected


@pytest.mark.parametrize("margin, stable", [(-5e-7, True), (5e-7, True), (2e-6, False)])
def test_marginal_multipliers_along_a_branch(margin, stable):
    """The same oscillators continued in the forcing amplitude (a linear system: the multipliers do not
    depend on it): every point of the branch is judged against 1 + stability_tol."""
    from ofrf.solve.continuation import continue_branch

    w = 0.5
    c = -2.0 * math.log1p(margin) / (2 * math.pi / w)
    br = continue_branch(_linear(c), Sine(1.0, w), "amplitude", (0.5, 1.5), start=1.0, harmonics=1,
                         floquet_steps=1024, stability_tol=1e-6, special_points=False)
    mu = np.abs(br.floquet_multipliers).max(axis=1)
    assert len(br) > 2 and np.allclose(mu, 1.0 + margin, atol=2e-8)
    assert bool(br.stable.all()) is stable and bool(br.stable.any()) is stable


def test_a_published_value_below_ours_beyond_tolerance_is_not_reproduced(tmp_path):
    from ofrf.excitation import BaseSine
    from ofrf.model import quarter_car_1dof
    from ofrf.studies import RunContext, Writer
    from ofrf.studies.kinds import PublishedStep

    ours = 1526.8597733  # M2 with the fitted damper (HB, auto H)
    step = PublishedStep(kind="published", name="p", output="transmitted_force", table=[
        {"table": "t", "amplitude": 0.05, "frequency": 7.6, "values": {"d": v}, "tolerance": 0.01}
        for v in (ours * 0.98, ours * 1.02, ours * 0.995)])
    ctx = RunContext(system=quarter_car_1dof(), excitation=BaseSine(0.05, 7.6), base=tmp_path,
                     designs={"d": {"a": 1882.0, "b": 1641.0}})
    rows = step.run(ctx, Writer(tmp_path)).summary["rows"]
    assert [r["verdict"] for r in rows] == ["differs beyond tolerance", "differs beyond tolerance", "reproduced"]
    assert rows[0]["diff"] == pytest.approx(-0.02, rel=1e-6)


def _ride(a: np.ndarray, force: np.ndarray, fs: float, static: float):
    from ofrf.vehicle.ride import RideResult

    t = np.arange(a.size) / fs
    return RideResult(t=t, outputs={"body_acceleration": a}, tyre_force={"zr": force}, airborne={"zr": 0.0},
                      static_load={"zr": static}, window=(0.0, float(t[-1])), contact="unilateral",
                      status=Status.CONVERGED, message="")


def test_ride_metrics_weighting_and_dynamic_tyre_load():
    """A 4 Hz unit sine of body acceleration: Wk-weighted RMS = 0.967/√2 (ISO 2631-1 table 3 gives
    Wk(4 Hz) = 0.967; Wd(4 Hz) = 0.512 would give 0.362). A tyre force 3000 + 100 + 500 sin(2π 2t) N about a
    static load of 3000 N: the dynamic load RMS is √(100² + 500²/2) = 367.4 N, not 353.6 N (about the mean)."""
    fs = 1000.0
    t = np.arange(int(40 * fs) + 1) / fs  # (the window [0, 40] s: whole periods of both signals)
    a = np.sin(2 * np.pi * 4.0 * t)
    force = 3000.0 + 100.0 + 500.0 * np.sin(2 * np.pi * 2.0 * t)
    m = _ride(a, force, fs, 3000.0).metrics()
    assert m["body_acceleration_rms"] == pytest.approx(1 / math.sqrt(2), rel=1e-6)
    assert m["body_acceleration_Wk_rms"] == pytest.approx(0.967 / math.sqrt(2), rel=0.01)
    assert m["dynamic_tyre_load_ratio_zr"] == pytest.approx(math.sqrt(100**2 + 500**2 / 2) / 3000.0, rel=1e-4)


def test_force_and_power_limits_fail_when_exceeded():
    """F = 937.2 v on |v| ≤ 0.5 m/s: |F| ≤ 468.6 N and |F v| ≤ 234.3 W, at v = ±0.5 (exact)."""
    from ofrf.components import PolynomialDamper
    from ofrf.components.realisability import force_limit, power_limit

    d = PolynomialDamper.parse("937.2*v")
    over = force_limit(d, (-0.5, 0.5), 400.0)
    assert not over.ok and over.margin == pytest.approx(400.0 - 468.6, rel=1e-12) and abs(over.worst[0]) == 0.5
    assert force_limit(d, (-0.5, 0.5), 500.0).ok
    p_over = power_limit(d, (-0.5, 0.5), 200.0)
    assert not p_over.ok and p_over.margin == pytest.approx(200.0 - 234.3, rel=1e-12)
    assert power_limit(d, (-0.5, 0.5), 250.0).ok
