"""No number without a valid status: NaN (JSON null) for every point that is not a periodic solution,
`unchecked` where stability was not checked, a truncation check at fixed H, one exit-code rule."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ofrf import _json
from ofrf.excitation import BaseSine, Sine
from ofrf.model import quarter_car_1dof, sdof_nondimensional
from ofrf.solve import steady_state
from ofrf.solve.sweep import sweep
from ofrf.status import Status, exit_code, valid_mask, worst_status
from ofrf.volterra import analytic_ofrf

from ..conftest import EXAMPLES, run_cli

M2 = str(EXAMPLES / "m2_quarter_car.toml")
EXACT = 1526.8597733  # M2 with the fitted damper at Yb = 0.05 m, 7.6 rad/s (auto H; pinned in the thesis tables)


def _amp(ds, name="transmitted_force"):
    return 2 * np.abs(ds[name].sel(harmonic=1))


def test_failed_and_unstable_points_of_a_sweep():
    """HB: a failed point holds NaN in every output and dof harmonic (not its last iterate); an unstable
    orbit keeps its numbers (it is a periodic solution) but its status says unstable; reductions skip NaN."""
    m2 = quarter_car_1dof()
    ds = sweep(m2, BaseSine(0.05, 7.6), {"a": [0.0, 4000.0, 1e6], "b": [0.0]}, max_iter=8,
               continuation="none", time_seed=False, neighbour_seed=False)
    st = [str(s) for s in ds["status"].values.ravel()]
    assert st == ["converged", "unstable", "failed"]
    amp = _amp(ds).values.ravel()
    assert np.isfinite(amp[:2]).all() and np.isnan(amp[2])
    assert np.isnan(ds["dof_harmonics"].values[2]).all()
    assert float(_amp(ds).min()) == pytest.approx(min(amp[:2]))  # (xarray skips NaN)
    assert int(np.nanargmin(_amp(ds).values.ravel())) in (0, 1)


def test_a_diverging_time_domain_point_has_no_numbers_and_json_null(monkeypatch, capsys, tmp_path):
    """A softening oscillator driven hard escapes from rest: its amplitude, RMS and peak are NaN, not the
    0.0 of an aborted integration that a minimum over the sweep would pick; JSON says null; exit 1."""
    m1 = sdof_nondimensional(form="ab")
    r = steady_state(m1, Sine(5.0, 1.0), values={"a": [1.0, 9.0], "b": [-1.0, 0.0]}, method="time")
    assert [s.value for s in r.status] == ["diverging", "converged"]
    for f in (r.amplitude, r.rms, r.peak, r.mean):
        v = f()
        assert np.isnan(v[0]) and np.isfinite(v[1])
    assert np.nanmin(r.amplitude()) == r.amplitude()[1]
    data = json.loads(_json.dumps(r.summary(0)))  # strict JSON (no NaN token)
    assert data["status"] == "diverging" and data["rms"] is None and data["peak"] is None
    assert all(h["amplitude"] is None for h in data["harmonics"])
    ds = r.to_xarray()
    assert np.isnan(ds["dof_harmonics"].values[0]).all() and np.isfinite(ds["dof_harmonics"].values[1]).all()
    # the CLI: the same point, exit 1 (the rule every command follows), null amplitude
    model = tmp_path / "m1.toml"
    model.write_text((EXAMPLES / "m1_nondimensional.toml").read_text())
    code, out, _ = run_cli(monkeypatch, capsys, "response", str(model), "--set", "a=1", "--set", "b=-1",
                           "--amplitude", "5", "--method", "time", "--json")
    assert code == 1
    data = json.loads(out)
    assert data["status"] == "diverging" and data["harmonics"][0]["amplitude"] is None


def test_fixed_harmonics_are_checked_for_truncation():
    """H = 1 on M2 is 3.3 % off (1577.1 N against 1526.86 N): failed, with the estimate; "auto" is exact."""
    vals = {"a": 1882.0, "b": 1641.0}
    one = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), values=vals, harmonics=1)
    assert one.status[0] is Status.FAILED
    assert "H=1 is too few harmonics" in one.message[0] and "estimated at 0.083" in one.message[0]
    assert np.isnan(one.amplitude("transmitted_force")[0])
    seven = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), values=vals, harmonics=7)
    assert seven.status[0] is Status.CONVERGED  # neglected harmonics 8e-6 of the largest
    assert abs(seven.amplitude("transmitted_force")[0] - EXACT) < 1e-5 * EXACT
    auto = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), values=vals)
    assert auto.status[0] is Status.CONVERGED
    assert auto.amplitude("transmitted_force")[0] == pytest.approx(EXACT, rel=1e-9)
    # the check can be switched off on purpose, and a linear model never needs it
    off = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), values=vals, harmonics=1, truncation_tol=np.inf)
    assert off.status[0] is Status.CONVERGED
    assert off.amplitude("transmitted_force")[0] == pytest.approx(1577.0978, rel=1e-6)
    lin = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), harmonics=1)
    assert lin.status[0] is Status.CONVERGED


def test_stability_not_checked_is_unchecked_never_converged():
    """An orbit HB calls unstable (the time domain diverges from it) is not 'converged' when the check is off."""
    r = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), values={"a": [4000.0, 0.0], "b": [0.0, 0.0]},
                     stability=False)
    assert [s.value for s in r.status] == ["unchecked", "unchecked"]
    assert np.isfinite(r.amplitude()).all()  # periodic solutions: their numbers stay
    assert exit_code(r.status) == 1
    checked = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), values={"a": 4000.0, "b": 0.0})
    assert checked.status[0] is Status.UNSTABLE


def test_a_diverging_volterra_series_gives_nan_not_its_partial_sum(monkeypatch, capsys):
    """At Yb = 0.05 m the series of M2 diverges: the truncated sum (hundreds of kN) is not an answer."""
    qc = quarter_car_1dof(a=1882.0, b=1641.0)
    o = analytic_ofrf(qc, BaseSine(0.05, 7.6), params=["a", "b"], order=9)
    assert o.status is Status.DIVERGING
    assert np.isnan(o.amplitude()) and np.isnan(o())
    assert abs(complex(sum(t.coefficient * 1882.0 ** t.monomial[0] * 1641.0 ** t.monomial[1]
                           for t in o.terms))) > 1e4  # (the polynomial is still there, in its terms)
    weak = analytic_ofrf(qc, BaseSine(0.002, 7.6), params=["a", "b"], order=11)
    assert weak.status is Status.CONVERGED and np.isfinite(weak.amplitude())
    assert np.isnan(weak.amplitude(a=40 * 1882.0, b=40 * 1641.0))  # where the same series diverges
    code, out, _ = run_cli(monkeypatch, capsys, "ofrf", M2, "--analytic", "--order", "9", "--json")
    assert code == 1
    data = json.loads(out)
    assert data["status"] == "diverging" and data["amplitude"] is None


def test_status_algebra():
    assert worst_status([]) is Status.CONVERGED
    assert worst_status(["converged", "unchecked"]) is Status.UNCHECKED
    assert worst_status(["unstable", "unchecked"]) is Status.UNSTABLE
    assert worst_status(["diverging", "failed", "not-periodic"]) is Status.FAILED
    assert [s.valid for s in Status] == [s in (Status.CONVERGED, Status.UNSTABLE, Status.UNCHECKED)
                                         for s in Status]
    assert valid_mask(np.array([Status.FAILED, Status.UNSTABLE], dtype=object)).tolist() == [False, True]
    assert [exit_code([s]) for s in Status] == [0 if s is Status.CONVERGED else 1 for s in Status]


def test_strict_json():
    text = _json.dumps({"x": [np.nan, np.inf, -np.inf, 1.0], "s": Status.FAILED, "z": 1 + 2j,
                        "a": np.array([[1, 2]]), "f": np.float32(0.5)})
    assert json.loads(text) == {"x": [None, None, None, 1.0], "s": "failed", "z": {"re": 1.0, "im": 2.0},
                                "a": [[1, 2]], "f": 0.5}
    assert "NaN" not in text and "Infinity" not in text


def test_cli_fixed_harmonics_fail_with_the_estimate_auto_is_exact(monkeypatch, capsys):
    code, out, _ = run_cli(monkeypatch, capsys, "response", M2, "--solver", "harmonics=1", "--json")
    data = json.loads(out)
    assert code == 1 and data["status"] == "failed" and "estimated at 0.083" in data["message"]
    assert data["harmonics"][0]["amplitude"] is None
    code, out, _ = run_cli(monkeypatch, capsys, "response", M2, "--solver", "harmonics=auto", "--json")
    data = json.loads(out)
    assert code == 0 and data["harmonics"][0]["amplitude"] == pytest.approx(EXACT, rel=1e-9)
    code, out, _ = run_cli(monkeypatch, capsys, "response", M2, "--solver", "stability=false", "--json")
    assert code == 1 and json.loads(out)["status"] == "unchecked"
    code, _, err = run_cli(monkeypatch, capsys, "response", M2, "--solver", "nope=1")
    assert code == 2 and "unknown option 'nope'" in err and err.count("\n") == 1


def test_a_time_domain_sweep_with_diverging_points():
    """A Dataset from the time domain: the diverging points hold NaN; min() over the grid skips them."""
    m1 = sdof_nondimensional(form="ab")
    ds = sweep(m1, Sine(5.0, 1.0), {"a": [1.0, 9.0], "b": [-1.0, 0.0]}, method="time")
    st = ds["status"].values
    assert "diverging" in st.ravel() and "converged" in st.ravel()
    amp = _amp(ds).values
    assert np.array_equal(np.isnan(amp), st != "converged")
    assert float(_amp(ds).min()) == pytest.approx(np.nanmin(amp))
