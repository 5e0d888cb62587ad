"""Numerical OFRF: against the analytic OFRF, on the thesis box, conditioning, pieces, serialisation, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ofrf.errors import OfrfError
from ofrf.excitation import BaseSine, Sine
from ofrf.model import quarter_car_1dof, sdof_nondimensional
from ofrf.ofrf_fit import PiecewiseOFRF, design_points, fit_ofrf
from ofrf.solve import steady_state
from ofrf.volterra import OFRF, analytic_ofrf


def test_weakly_nonlinear_fit_matches_analytic_coefficients():
    """M2, Yb = 0.002 m: the fitted coefficients of the low orders equal the analytic ones.

    The fit to order 9 absorbs the order ≥ 11 contributions (relative size ~1e-10 of
    the answer over the box), so coefficients agree to ~1e-6 relative for the
    dominant terms and worse for those whose contribution is itself tiny.
    """
    qc = quarter_car_1dof(a=1882.0, b=1641.0)
    exc = BaseSine(0.002, 7.6)
    fit = fit_ofrf(qc, exc, {"a": (0.0, 4000.0), "b": (0.0, 4000.0)}, order=9, max_order=9, tol=1e-8, seed=2)
    assert str(fit.status) == "converged", fit.message
    exact = analytic_ofrf(qc, exc, params=["a", "b"], order=15)
    ex = exact.combined()
    fitted = fit.combined()
    assert set(fitted) <= set(ex)
    box_scale = {m: 4000.0 ** sum(m) for m in fitted}  # contribution size of each term over the box
    total = abs(ex[(0, 0)])
    for m, c in fitted.items():
        contribution_err = abs(c - ex[m]) * box_scale[m] / total
        assert contribution_err < 1e-6, (m, c, ex[m])
    assert abs(fitted[(0, 0)] - ex[(0, 0)]) < 1e-9 * total
    assert abs(fitted[(0, 1)] - ex[(0, 1)]) < 1e-5 * abs(ex[(0, 1)])
    v = fit.validation
    assert v.cond_unscaled > 1e6 * v.cond_scaled  # α-scaling: orders of magnitude better conditioned


def test_thesis_box_is_fitted_with_pieces_and_reports_its_error():
    """M1, ξ = 0.01, Y = 0.2, Ω = 1, a ∈ [0.01, 10], b ∈ [-1, 0]: 1 % on held-out stable points."""
    m1 = sdof_nondimensional(form="ab")
    exc = Sine(0.2, 1.0)
    fit = fit_ofrf(m1, exc, {"a": (0.01, 10.0), "b": (-1.0, 0.0)}, tol=0.01, seed=1)
    v = fit.validation
    assert isinstance(fit, PiecewiseOFRF) and len(fit.pieces) > 1
    assert v.met and v.max_rel_error <= 0.01, fit.message
    # independent check at fresh points (not used for fitting or validation)
    pts = design_points({"a": (0.01, 10.0), "b": (-1.0, 0.0)}, 40, kind="random", seed=99)
    res = steady_state(m1, exc, values=pts)
    ok = res.converged
    want = res.harmonics("transmitted_force")[ok, 1]
    got = fit(a=pts["a"][ok], b=pts["b"][ok])
    assert np.max(np.abs(got - want) / np.abs(want)) < 0.03
    assert v.cond_unscaled > 100 * v.cond_scaled


def test_box_with_the_linear_limit_reports_honestly():
    """Down to a = 0 the response falls from 20 to ~0.8 within a < 0.01 (no polynomial follows that):
    with a small budget the fit states the error it reached instead of claiming success."""
    m1 = sdof_nondimensional(form="ab")
    fit = fit_ofrf(m1, Sine(0.2, 1.0), {"a": (0.0, 10.0), "b": (-1.0, 0.0)}, tol=0.01, budget=400, max_pieces=4,
                   seed=1)
    assert str(fit.status) == "failed"
    assert fit.validation.max_rel_error > 0.01 and not fit.validation.met
    worst = max(fit.pieces, key=lambda o: o.validation.max_rel_error) if isinstance(fit, PiecewiseOFRF) else fit
    assert "> requested 0.01" in worst.message and f"{fit.validation.max_rel_error:.3g}" in fit.message


def test_unstable_points_are_excluded_and_counted():
    qc = quarter_car_1dof()
    fit = fit_ofrf(qc, BaseSine(0.05, 7.6), {"a": (2500.0, 4000.0), "b": (0.0, 1500.0)}, basis=3, tol=0.05,
                   budget=300, max_pieces=2, seed=3)
    v = fit.validation
    assert v.excluded.get("unstable", 0) > 0
    assert v.points_fit + v.points_holdout + sum(v.excluded.values()) <= v.points_solved


def test_a_box_largely_excluded_is_not_converged_and_gives_nan_where_not_validated(tmp_path, monkeypatch, capsys):
    """M2 with b = 0 over a in [0, 4000]: above a ≈ 2000 HB's orbit is unstable (27 of 64 points). The fit
    is good where it was validated, NaN where it was not (HB there: unstable; the time domain diverges),
    and its status says the box is not covered."""
    from .conftest import EXAMPLES, run_cli

    qc = quarter_car_1dof().with_values(b=0.0)
    exc = BaseSine(0.05, 7.6)
    fit = fit_ofrf(qc, exc, {"a": (0.0, 4000.0)})
    assert fit.status.value == "failed" and "excluded" in fit.message and "max_excluded" in fit.message
    a = np.array([0.0, 1000.0, 4000.0])
    amp = fit.amplitude(a=a)
    hb = steady_state(qc, exc, values={"a": a})
    assert [s.value for s in hb.status] == ["converged", "converged", "unstable"]
    assert np.all(np.abs(amp[:2] - hb.amplitude("transmitted_force")[:2]) < 0.01 * amp[:2])
    assert np.isnan(amp[2]) and list(fit.validated(a=a)) == [True, True, False]
    assert all(np.isnan(v[2]) for v in fit.gradient(a=a).values())
    # the validity travels with the JSON
    back = OFRF.from_dict(json.loads(json.dumps(fit.to_dict())))
    assert list(back.validated(a=a)) == [True, True, False]
    # a generous max_excluded accepts the box, still NaN outside the validated region
    loose = fit_ofrf(qc, exc, {"a": (0.0, 4000.0)}, max_excluded=0.5)
    assert loose.status.value == "converged" and np.isnan(loose.amplitude(a=4000.0))
    # the command line: exit 1, the message in the JSON
    code, out, _ = run_cli(monkeypatch, capsys, "fit-ofrf", str(EXAMPLES / "m2_quarter_car.toml"), "--set", "b=0",
                           "--space", "a=0:4000", "--out", str(tmp_path / "f.json"), "--json")
    assert code == 1 and json.loads(out)["status"] == "failed"


def test_explicit_pieces_json_round_trip_and_domain():
    m1 = sdof_nondimensional(xi=0.2, form="ab")
    fit = fit_ofrf(m1, Sine(0.2, 1.0), {"a": (0.0, 0.004), "b": (-1.0, 0.0)}, pieces={"a": [0.002]}, order=5,
                   tol=1e-3, seed=4)
    assert isinstance(fit, PiecewiseOFRF) and len(fit.pieces) == 2
    back = PiecewiseOFRF.from_dict(json.loads(fit.to_json()))
    a = np.linspace(0, 0.004, 7)
    assert np.allclose(back(a=a, b=-0.5), fit(a=a, b=-0.5), rtol=1e-14, atol=0)
    assert back.validation.max_rel_error == fit.validation.max_rel_error
    g = fit.gradient(a=0.001, b=-0.5)
    h = 1e-7
    fd = (fit(a=0.001 + h, b=-0.5) - fit(a=0.001 - h, b=-0.5)) / (2 * h)
    assert abs(g["a"] - fd) < 1e-5 * abs(fd)
    with pytest.raises(OfrfError, match="outside the fitted space"):
        fit(a=0.01, b=-0.5)
    single = fit.pieces[0]
    with pytest.raises(OfrfError, match="outside the fitted range"):
        single(a=0.003)
    assert OFRF.from_dict(json.loads(single.to_json())).validation == single.validation
    assert "| order | monomial" in fit.to_table() and "piece 1" in fit.to_table()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"space": {"a": (1.0, 0.0)}}, "lo < hi"),
        ({"space": {"zz": (0.0, 1.0)}}, "unknown parameter"),
        ({"space": {"c": (0.0, 1.0)}}, "occurs in"),
        ({"space": {"a": (0.0, 1.0)}, "tol": 0.0}, "tol"),
        ({"space": {"a": (0.0, 1.0)}, "design": "halton"}, "design"),
        ({"space": {"a": (0.0, 1.0)}, "basis": "cubic"}, "basis"),
        ({"space": {"a": (0.0, 1.0)}, "pieces": {"a": [2.0]}}, "breakpoints"),
    ],
)
def test_errors(kwargs, message):
    qc = quarter_car_1dof()
    space = kwargs.pop("space")
    with pytest.raises(OfrfError, match=message):
        fit_ofrf(qc, BaseSine(0.01, 7.6), space, **kwargs)


def test_fitted_surrogates_share_one_interface():
    """A piecewise fit and each of its pieces are Surrogates; the views come from one mixin, not copies."""
    from ofrf.surrogate import OFRF as SurrogateOFRF
    from ofrf.surrogate import Surrogate, SurrogateMixin

    m1 = sdof_nondimensional(xi=0.2, form="ab")
    fit = fit_ofrf(m1, Sine(0.2, 1.0), {"a": (0.0, 0.004), "b": (-1.0, 0.0)}, pieces={"a": [0.002]}, order=3,
                   max_order=3, tol=0.5, seed=4)
    assert OFRF is SurrogateOFRF and isinstance(fit, PiecewiseOFRF)
    for s in (fit, *fit.pieces):
        assert isinstance(s, Surrogate) and isinstance(s, SurrogateMixin)
        assert s.amplitude() == pytest.approx(2 * abs(s()), rel=1e-15)  # at the defaults, inside each box
        assert json.loads(s.to_json()) == json.loads(json.dumps(s.to_dict()))
    assert not {"plot", "to_xarray", "amplitude", "to_json"} & set(vars(PiecewiseOFRF))
    ds = fit.to_xarray()
    assert sorted(set(ds["piece"].values.tolist())) == [0, 1] and ds.sizes["term"] == len(fit.terms)
