"""Command-line interface: results, exit codes, one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ..conftest import EXAMPLES, run_cli

M2 = str(EXAMPLES / "m2_quarter_car.toml")
M1 = str(EXAMPLES / "m1_nondimensional.toml")


run = run_cli


def test_version_and_help(monkeypatch, capsys):
    code, out, _ = run(monkeypatch, capsys, "--version")
    assert code == 0 and out.startswith("ofrf ")
    code, out, _ = run(monkeypatch, capsys, "--help")
    assert code == 0
    for cmd in ("response", "sweep", "demo"):
        assert cmd in out


def test_response_json_matches_library(monkeypatch, capsys):
    code, out, _ = run(monkeypatch, capsys, "response", M2, "--set", "a=3800", "--set", "b=4000", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["status"] == "converged"
    assert data["harmonics"][0]["amplitude"] == pytest.approx(1270.431928, rel=1e-8)
    assert data["parameters"]["a"] == 3800.0
    assert data["unit"] == "N"
    assert data["peak"] >= data["harmonics"][0]["amplitude"] * 0.9


def test_response_table_and_overrides(monkeypatch, capsys):
    code, out, _ = run(monkeypatch, capsys, "response", M2, "--amplitude", "0.01", "--frequency", "6",
                       "--method", "time", "--output", "body_acceleration")
    assert code == 0
    assert "body_acceleration" in out and "converged" in out
    code, out, _ = run(monkeypatch, capsys, "response", M1, "--json", "--convention", "physical")
    assert code == 0
    assert json.loads(out)["harmonics"][0]["amplitude"] == pytest.approx(0.250426311659, rel=1e-8)


def test_response_unstable_point_reports_status(monkeypatch, capsys):
    code, out, _ = run(monkeypatch, capsys, "response", M2, "--set", "a=4000", "--set", "b=0", "--json")
    assert code == 1  # not a steady state the system settles to: the one exit-code rule
    data = json.loads(out)
    assert data["status"] == "unstable"
    assert data["harmonics"][0]["amplitude"] > 0  # an unstable orbit is still a periodic solution: its numbers stay


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["response", M2, "--set", "q=1"], "unknown parameter 'q'"),
        (["response", M2, "--set", "a=abc"], "--set a=abc: not a plain decimal number"),
        # Python's float() reads these as 10, 5.0, 1 and NaN: wrong numbers, not answers
        (["response", M2, "--set", "a=1_0"], "--set a=1_0: not a plain decimal number"),
        (["response", M2, "--amplitude", "0_05"], "Invalid value for '--amplitude': '0_05': not a plain decimal"),
        (["response", M2, "--set", "a=\uff11"], "not a plain decimal number"),
        (["response", M2, "--frequency", "nan"], "Invalid value for '--frequency'"),
        (["response", M2, "--harmonics", "1_0"], "Invalid value for '--harmonics': '1_0' is not a whole number"),
        (["check-damper", "937.2*v", "--x", "nan"], "Invalid value for '--x'"),
        (["check-damper", "937.2*v", "--force-max", "-5"], "force_max: expected a positive number, got -5"),
        (["check-damper", "937.2*v", "--range", "1_0:2"], "--range '1_0': not a plain decimal number"),
        (["fit-damper", "src/ofrf/data/eberhard1999_comfort_damper.csv", "--compare", "2.5"],
         "--compare: '2.5' is not a whole number"),
        (["sweep", M2, "--grid", "a=0:4000:100000", "--grid", "b=0:4000:100000", "--out", "x.nc"],
         "sweep: 10000000000 points (about "),
        (["sweep", M2, "--grid", "a=0:4000:1000000000", "--out", "x.nc"], "1000000000 values exceeds max_points"),
        (["sweep", M2, "--grid", "a=0:1:2", "--out", "/tmp"], "--out /tmp: expected a file name ending in .nc"),
        (["sweep", M2, "--grid", "a=0:1:2", "--out", "{tmp}/dir.nc"], "is a folder"),
        (["response", M2, "--set", "a"], "expected name=value"),
        (["response", M2, "--set", "m=-290"], "mass of dof x must be positive"),
        (["response", M2, "--output", "speed"], "unknown output 'speed'"),
        (["response", M2, "--method", "magic"], "--method must be one of hb, time"),
        (["response", M2, "--frequency", "-1"], "frequency must be positive"),
        (["response", M1, "--convention", "thesis"], "--convention applies to base-displacement"),
        (["response", "missing.toml"], "no such file"),
        (["sweep", M2, "--grid", "a=0:1", "--out", "x.nc"], "expected name=start:stop:count"),
        (["sweep", M2, "--grid", "zz=0:1:2", "--out", "x.nc"], "unknown parameter 'zz'"),
        (["sweep", M2, "--grid", "a=0:1:2", "--out", "/nonexistent/dir/x.nc"], "does not exist"),
    ],
)
def test_bad_input_one_line_exit_2(monkeypatch, capsys, tmp_path, args, fragment):
    (tmp_path / "dir.nc").mkdir()  # (an existing folder named like an output file)
    code, out, err = run(monkeypatch, capsys, *[a.replace("{tmp}", str(tmp_path)) for a in args])
    assert code == 2
    assert fragment in err, err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    "edit, fragment",
    [
        (lambda t: t.replace("[matrices]", "[matrices]\ndampng = 1"), "matrices.dampng: unknown key"),
        (lambda t: t.replace('coefficient = "a"', 'coefficient = "exp(a)"'), "function calls are not allowed"),
        (lambda t: t.replace("m = { value = 290.0", "m = { value = -1.0"), "mass of dof x must be positive"),
    ],
)
def test_bad_model_file(monkeypatch, capsys, tmp_path, edit, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(edit(open(M2).read()))
    code, _, err = run(monkeypatch, capsys, "response", str(path))
    assert code == 2
    assert err.startswith("error: bad.toml: ") and fragment in err
    assert err.count("\n") == 1


def test_unknown_option_is_usage_error(monkeypatch, capsys):
    code, _, err = run(monkeypatch, capsys, "response", M2, "--nonsense")
    assert code == 2
    assert "No such option" in err


def test_sweep_writes_dataset(monkeypatch, capsys, tmp_path):
    out_path = tmp_path / "sweep.nc"
    code, out, err = run(monkeypatch, capsys, "sweep", M2, "--grid", "a=0:4000:3", "--grid", "b=0:4000:3",
                         "--out", str(out_path))
    assert code == 1, err  # one point is unstable: not every point converged
    assert "9 points" in out and "unstable 1" in out
    from ofrf.solve.sweep import read_netcdf

    ds = read_netcdf(out_path)
    assert ds["status"].shape == (3, 3)
    assert ds["status"].sel(a=4000.0, b=0.0).item() == "unstable"
    amp = 2 * np.abs(ds["transmitted_force"].sel(a=0.0, b=0.0, harmonic=1).item())
    assert amp == pytest.approx(2146.844332, rel=1e-8)
    code, out, _ = run(monkeypatch, capsys, "sweep", M2, "--grid", "frequency=6,7.6", "--out", str(out_path),
                       "--json")
    assert code == 0
    assert json.loads(out)["statuses"] == {"converged": 2}


def test_sweep_failed_points_exit_1(monkeypatch, capsys, tmp_path):
    # a model whose strongly nonlinear points cannot be solved with the allowed harmonics
    text = open(M2).read()
    path = tmp_path / "m.toml"
    path.write_text(text)
    out_path = tmp_path / "s.nc"
    code, out, _ = run(monkeypatch, capsys, "sweep", str(path), "--grid", "a=0,40000", "--grid", "b=0,-40000",
                       "--amplitude", "0.2", "--out", str(out_path), "--json")
    data = json.loads(out)
    bad = sum(v for k, v in data["statuses"].items() if k in ("failed", "ill-conditioned"))
    assert (code == 1) == (bad > 0)
    assert out_path.exists()


def test_demo(monkeypatch, capsys):
    code, out, _ = run(monkeypatch, capsys, "demo", "--json")
    assert code == 0
    rows = json.loads(out)
    assert [r["damper"] for r in rows] == ["linear", "fitted", "OFRF-designed"]
    for r in rows:
        assert abs(r["diff_physical_pct"]) < 1.0
        assert r["time_domain"] == pytest.approx(r["physical"], rel=1e-5)


def test_compile_command_readies_every_kernel_group(monkeypatch, capsys):
    """``ofrf compile`` compiles (here: loads from the cache) each kernel group; in one process with
    ``--processes 1``, in spawned workers otherwise (the path ``make test`` takes first)."""
    from ofrf.solve.precompile import GROUPS, _compile_group, precompile

    code, out, _ = run(monkeypatch, capsys, "compile", "--processes", "1")
    assert code == 0 and "kernels ready" in out
    for group in (*GROUPS, "rides"):  # (the ride kernel: a group ofrf.vehicle adds)
        assert f"{group}: " in out
    assert set(precompile(processes=2)) == set(GROUPS)
    with pytest.raises(ValueError, match="unknown kernel group 'gpu'"):
        _compile_group("gpu")
    code, _, err = run(monkeypatch, capsys, "compile", "--processes", "0")
    assert code == 2 and "processes" in err
