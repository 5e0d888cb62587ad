"""``ofrf gfrf`` and ``ofrf ofrf``: results equal the library's, exit codes, one-line errors."""

from __future__ import annotations

import json

import pytest

from ofrf.excitation import BaseSine
from ofrf.model import quarter_car_1dof
from ofrf.volterra import OFRF, analytic_ofrf, gfrf

from .test_cli import M1, M2, run


def test_gfrf_json_matches_library(monkeypatch, capsys):
    code, out, _ = run(monkeypatch, capsys, "gfrf", M2, "--order", "3", "--at", "7.6,7.6,-7.6", "--params", "a,b",
                       "--json")
    assert code == 0
    data = json.loads(out)
    want = gfrf(quarter_car_1dof(a=1882.0, b=1641.0), [7.6, 7.6, -7.6], params=["a", "b"])
    assert data["value"]["re"] == pytest.approx(want.value[0].real, rel=1e-12)
    assert data["value"]["im"] == pytest.approx(want.value[0].imag, rel=1e-12)
    assert [t["monomial"] for t in data["terms"]] == want.monomials()
    assert data["status"] == "converged" and data["order"] == 3


def test_gfrf_table_and_set(monkeypatch, capsys):
    code, out, _ = run(monkeypatch, capsys, "gfrf", M2, "--at", "5,-3", "--set", "a=100", "--output", "damper_force")
    assert code == 0 and "H2(j5, j-3) of damper_force" in out


def test_ofrf_json_and_convergence(monkeypatch, capsys):
    code, out, _ = run(monkeypatch, capsys, "ofrf", M2, "--analytic", "--order", "11", "--params", "a,b",
                       "--amplitude", "0.002", "--json")
    assert code == 0
    data = json.loads(out)
    lib = analytic_ofrf(quarter_car_1dof(a=1882.0, b=1641.0), BaseSine(0.002, 7.6), params=["a", "b"], order=11)
    assert data["amplitude"] == pytest.approx(float(lib.amplitude()), rel=1e-12)
    assert data["status"] == "converged" and data["convergence"]["truncation_error"] < 1e-6
    assert len(data["terms"]) == len(lib.terms)


def test_ofrf_diverging_series_exits_1_with_report(monkeypatch, capsys):
    code, out, _ = run(monkeypatch, capsys, "ofrf", M2, "--analytic", "--order", "9", "--params", "a,b")
    assert code == 1
    assert "diverging" in out and "per-order" in out and "terms" in out


@pytest.mark.parametrize(
    "args, message",
    [
        (["gfrf", M2, "--order", "5", "--at", "7.6,7.6,-7.6"], "--order 5 needs 5 frequencies"),
        (["gfrf", M2, "--at", "7.6,x"], "--at 'x': not a plain decimal number"),
        (["gfrf", M2, "--at", "1,,2"], "without empty items"),
        (["gfrf", M2, "--at", "1", "--params", ""], "--params: expected comma-separated"),
        (["gfrf", M2, "--at", "7.6", "--params", "k"], "parameter 'k' occurs in"),
        (["gfrf", M2, "--at", "7.6", "--output", "nope"], "unknown output"),
        (["ofrf", M2, "--order", "5"], "give --analytic"),
        (["ofrf", M2, "--analytic", "--order", "0"], "order must be an integer"),
        (["ofrf", M1, "--analytic", "--params", "zz"], "unknown parameter 'zz'"),
        (["ofrf", M1, "--analytic", "--harmonic", "9", "--order", "3"], "harmonic 9 outside"),
    ],
)
def test_bad_input_one_line_errors(monkeypatch, capsys, args, message):
    code, _, err = run(monkeypatch, capsys, *args)
    assert code == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_fit_ofrf_writes_json_that_reloads(monkeypatch, capsys, tmp_path):
    out = tmp_path / "ofrf.json"
    code, stdout, _ = run(monkeypatch, capsys, "fit-ofrf", M2, "--space", "a=0:4000", "--space", "b=0:4000",
                          "--amplitude", "0.002", "--tol", "1e-4", "--out", str(out), "--json")
    assert code == 0
    data = json.loads(stdout)
    assert data["status"] == "converged" and data["validation"]["max_rel_error"] <= 1e-4
    back = OFRF.from_dict(json.loads(out.read_text()))
    lib = analytic_ofrf(quarter_car_1dof(a=1882.0, b=1641.0), BaseSine(0.002, 7.6), params=["a", "b"], order=11)
    assert abs(back(a=1882.0, b=1641.0) - lib()) < 1e-4 * abs(lib())


def test_design_command_on_a_small_study(monkeypatch, capsys, tmp_path):
    from ..studies.test_thesis_studies import SMALL

    f = tmp_path / "s.toml"
    f.write_text(SMALL)
    code, out, _ = run(monkeypatch, capsys, "design", str(f), "--out", str(tmp_path / "o"))
    # the design steps only: the points, transmissibility and surfaces steps are not run
    assert code == 0 and out.startswith("optimum ") and "transmitted_force 0.22091" in out
    assert (tmp_path / "o/steps/optimum/design.json").exists() and not (tmp_path / "o/steps/points").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["fit-ofrf", M2, "--space", "a=0", "--out", "x.json"], "expected name=lo:hi"),
        (["fit-ofrf", M2, "--space", "a=0:1", "--out", "/nonexistent/x.json"], "does not exist"),
        (["design", "nope.toml", "--out", "o"], "no such file"),
    ],
)
def test_fit_and_design_errors(monkeypatch, capsys, args, message):
    code, _, err = run(monkeypatch, capsys, *args)
    assert code == 2 and message in err and err.count("\n") == 1


@pytest.mark.parametrize("args", [["gfrf", M2, "--at", "1", "--order", "2.5"], ["response"], ["nonsense"]])
def test_usage_errors_are_one_line(monkeypatch, capsys, args):
    code, _, err = run(monkeypatch, capsys, *args)
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1


def test_fit_damper_and_check_damper(monkeypatch, capsys):
    from ofrf.components import EBERHARD_CURVE

    curve = str(EBERHARD_CURVE)
    code, out, _ = run(monkeypatch, capsys, "fit-damper", curve, "--order", "3", "--window", "-0.51:0.51",
                       "--no-intercept", "--pixels", "--json")
    assert code == 0
    c = json.loads(out)["coefficients"]
    assert c == pytest.approx([937.2, 1882.0, 1641.0], rel=1e-3)
    code, out, _ = run(monkeypatch, capsys, "check-damper", "937.2*v + 4000*v**2 + 4000*v**3", "--range",
                       "-0.5:0.5", "--json")
    data = json.loads(out)
    assert code == 1 and not data["ok"] and data["checks"][0]["violations"][0][1] == pytest.approx(-0.3747, abs=1e-4)
    code, out, _ = run(monkeypatch, capsys, "check-damper", "937.2*v + 1882*v**2 + 1641*v**3")
    assert code == 0 and "monotone: ok" in out
    code, _, err = run(monkeypatch, capsys, "check-damper", "937.2*v + exp(v)")
    assert code == 2 and "function calls" in err


def test_reproduce_unknown_target(monkeypatch, capsys):
    code, _, err = run(monkeypatch, capsys, "reproduce", "everything")
    assert code == 2 and "unknown target 'everything'" in err


def test_cli_import_is_light():
    """``import ofrf.cli`` loads no numerical stack (numba, xarray, matplotlib, scipy, numpy, sympy)."""
    import subprocess
    import sys as _sys

    probe = ("import sys, ofrf.cli; heavy = ('numba', 'xarray', 'matplotlib', 'scipy', 'numpy', 'sympy');"
             "print(','.join(m for m in heavy if m in sys.modules))")
    out = subprocess.run([_sys.executable, "-c", probe], check=True, capture_output=True, text=True).stdout.strip()
    assert out == ""
