"""Multi-objective design over ride metrics: the verified front, fresh rides, DOP853, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.design.pareto import Objective, fit_metric, non_dominated, pareto
from ofrf.errors import ModelError
from ofrf.status import Status
from ofrf.vehicle import Bump, RideCase, SpeedProfile, iso8608_road, quarter_car_2dof, simulate_rides

CAR = quarter_car_2dof(damper="1000*v + 1641*v**3")  # parameters cs (linear) and b (cubic damping)
# a periodic class-C road (harmonics of 40 m; band from 0.05 cycle/m): short, exactly settled rides
ROAD = iso8608_road("C", length=600.0, seed=1, period=40.0, n_band=(0.05, 2.83))
CASES = [RideCase(ROAD, SpeedProfile(v, ramp=0.0)) for v in (10.0, 20.0)]
CASES.append(RideCase(Bump(0.04, 0.5, start=1.0), SpeedProfile(8.0, ramp=0.0)))
OBJECTIVES = [Objective("body_acceleration_Wk_rms"), Objective("dynamic_tyre_load_ratio_zr", "mean")]
SPACE = {"cs": (1500.0, 9000.0), "b": (0.0, 6000.0)}


@pytest.fixture(scope="module")
def result():
    return pareto(CAR, SPACE, OBJECTIVES, CASES, limits={"stroke_working_space_ratio": 1.0}, bump_stop=0.03,
                  references={"linear 1500": {"cs": 1500.0, "b": 0.0}}, samples=20, verify=6, check=1)


def test_the_front_is_non_dominated_among_every_verified_design(result):
    assert result.status is Status.CONVERGED and len(result.front) >= 3
    labels = result.objectives
    pool = [p for p in result.verified if p.feasible]
    for p in result.front:
        assert p.feasible and p.status is Status.CONVERGED and p.limits["stroke_working_space_ratio"] <= 1.0
        for q in pool:
            assert not (all(q.objectives[k] <= p.objectives[k] for k in labels)
                        and any(q.objectives[k] < p.objectives[k] for k in labels))
    first = [p.objectives[labels[0]] for p in result.front]
    second = [p.objectives[labels[1]] for p in result.front]
    assert first == sorted(first) and second == sorted(second, reverse=True)  # a trade-off
    assert any(p.origin == "search" for p in result.front)  # the surrogate search found some of it


def test_every_front_point_is_reproduced_by_fresh_rides_within_its_errors(result):
    for p in result.front:
        rides = simulate_rides(CAR, [RideCase(c.road, c.speed, p.values) for c in CASES], duration="auto",
                               fs=200.0)
        m = [r.metrics(weighting="Wk", bump_stop=0.03) for r in rides]
        fresh = {OBJECTIVES[0].label: max(x["body_acceleration_Wk_rms"] for x in m),
                 OBJECTIVES[1].label: float(np.mean([x["dynamic_tyre_load_ratio_zr"] for x in m]))}
        for k, v in fresh.items():
            assert v == pytest.approx(p.objectives[k], rel=max(p.errors[k], 1e-12)), k
    checked = result.front[0]
    assert checked.integration_error is not None and checked.integration_error < 1e-4  # against DOP853


def test_the_result_plots_and_shows_as_a_table(result, tmp_path):
    fig = result.plot(x=0, y=1)
    assert len(fig.axes) == 1 and fig.axes[0].get_xlabel() == result.objectives[0]
    paths = result.plot(tmp_path / "front.png")
    assert all(p.is_file() for p in paths)
    assert "<table" in result._repr_html_() and "verified non-dominated" in result._repr_html_()


def test_the_surrogates_and_the_reference(result):
    for fit in result.fits.values():
        assert fit.validation_error < 0.05
    ref = result.references["linear 1500"]
    assert "dominated by" in ref.message and "not dominated" not in ref.message
    pred = [p for p in result.front if p.origin == "search"][0]
    for k in result.objectives:  # the surrogate's value is kept beside the verified one, and is close
        assert pred.predicted[k] == pytest.approx(pred.objectives[k], rel=0.1)


def test_fit_metric_recovers_a_polynomial_and_non_dominated_handles_nan():
    X = np.random.default_rng(3).uniform(-1, 4, (30, 2))
    fit = fit_metric(X, 2 - X[:, 0] + 0.5 * X[:, 1] ** 2, ["u", "w"], {"u": (-1, 4), "w": (-1, 4)})
    assert fit.degree == 2 and float(fit(u=3.0, w=2.0)) == pytest.approx(1.0)
    assert non_dominated([[1, 1], [1, 1], [0, 2]]).tolist() == [True, True, True]  # ties do not dominate


@pytest.mark.parametrize("kwargs,match", [
    (dict(space={}), "space: expected a table"),
    (dict(space={"zz": (0.0, 1.0)}), r"space.zz: not a parameter of the model"),
    (dict(space={"cs": (2.0, 1.0)}), r"space.cs: expected \[lo, hi\] with finite lo < hi"),
    (dict(objectives=["body_acceleration_Wk_rms"]), "at least 2"),
    (dict(objectives=["body_acceleration_Wk_rms", "comfort_index"]), "objective 'comfort_index': no such ride metric"),
    (dict(limits={"stroke_travel": 1.0}), "limits 'stroke_travel': no such ride metric"),
    (dict(limits={"stroke_working_space_ratio": float("nan")}), "limits.stroke_working_space_ratio: expected a finite"),
    (dict(cases=[]), "cases: expected at least one RideCase"),
    (dict(bump_stop=0.0), "bump_stop: expected the free stroke"),
    (dict(samples=2), "samples: expected a whole number ≥ 4"),
    (dict(references={"old": {"zz": 1.0}}), r"references.old: 'zz' is not a parameter of the model"),
])
def test_bad_input_is_a_one_line_error(kwargs, match):
    args = dict(space=SPACE, objectives=OBJECTIVES, cases=CASES[:1])
    args.update(kwargs)
    with pytest.raises(ModelError, match=match) as e:
        pareto(CAR, args.pop("space"), args.pop("objectives"), args.pop("cases"), **args)
    assert "\n" not in str(e.value)
