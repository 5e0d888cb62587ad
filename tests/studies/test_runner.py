"""``ofrf run``: study files, validation errors, the content-hash cache, interruption and resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ofrf.studies.runner import run_study
from ofrf.studies.study import load_study

from ..conftest import EXAMPLES, run_cli

M2 = (EXAMPLES / "m2_quarter_car.toml").as_posix()

HEAD = f"""version = 1
name = "test"
model = "{M2}"
set = {{ a = 1882.0, b = 1641.0 }}

[excitation]
type = "base_sine"
amplitude = 0.05
frequency = 7.6
"""


def write(tmp_path: Path, body: str, head: str = HEAD, name: str = "study.toml") -> Path:
    p = tmp_path / name
    p.write_text(head + body, encoding="utf-8")
    return p


cli = run_cli


def hashes(out: Path) -> dict[str, dict[str, str]]:
    """File → SHA-256 of every result file (from each step's cache record)."""
    return {p.parent.name: json.loads(p.read_text())["files"] for p in sorted((out / "steps").glob("*/step.json"))}


# ---------------------------------------------------------------------------
# validation: one line naming the file and the key path, exit code 2
# ---------------------------------------------------------------------------
BAD = [
    ("wrong type", HEAD + '[[step]]\nname = "h"\nkind = "gfrf"\nat = [7.6]\norder = "three"\n',
     "study.toml: step[0] (gfrf).order: "),
    ("unknown key", HEAD + '[[step]]\nname = "h"\nkind = "gfrf"\nat = [7.6]\nfrobnicate = 1\n',
     "study.toml: step[0] (gfrf).frobnicate: unknown key"),
    ("inverted range", HEAD + '[[step]]\nname = "d"\nkind = "design"\nspace = { b = [10, 0] }\n',
     "study.toml: step[0] (design).space.b: expected [lo, hi] with lo < hi, got [10.0, 0.0]"),
    ("missing model", 'version = 1\n[[step]]\nname = "h"\nkind = "gfrf"\nat = [7.6]\n',
     "study.toml: model: required key is missing"),
    ("function call", HEAD.replace('b = 1641.0', 'b = "sqrt(2)"') + '[[step]]\nname = "h"\nkind = "gfrf"\nat = [7.6]\n',
     "study.toml: set.b: invalid expression 'sqrt(2)': function calls are not allowed"),
    ("function call in a damper law",
     'version = 1\nmodel = { builder = "quarter_car_1dof", damper = "900*v + sin(v)" }\n'
     '[[step]]\nname = "h"\nkind = "gfrf"\nat = [7.6]\n',
     "study.toml: model.damper: invalid expression '900*v + sin(v)': function calls are not allowed"),
    ("unknown kind", HEAD + '[[step]]\nname = "x"\nkind = "optimise"\n',
     "study.toml: step[0].kind: expected one of 'steady_state', 'sweep'"),
    ("unknown parameter", HEAD + '[[step]]\nname = "g"\nkind = "sweep"\ngrid = { q = [0, 1, 3] }\n',
     "study.toml: step[0] (sweep, 'g').grid: "),
    ("unknown output", HEAD + '[[step]]\nname = "r"\nkind = "steady_state"\noutputs = ["torque"]\n',
     "study.toml: step[0] (steady_state, 'r').outputs: "),
    ("unknown solver option", HEAD + '[[step]]\nname = "r"\nkind = "steady_state"\nsolver = { speed = 2 }\n',
     "study.toml: step[0] (steady_state, 'r').solver: unknown option 'speed'"),
    ("use of a non-design step", HEAD + '[[step]]\nname = "r"\nkind = "steady_state"\n'
     '[[step]]\nname = "t"\nkind = "steady_state"\nuse = "r"\n',
     "study.toml: step[1] (steady_state, 't').use: 'r' is neither one of the study's designs nor an earlier design step"),
    ("duplicate step", HEAD + '[[step]]\nname = "r"\nkind = "steady_state"\n'
     '[[step]]\nname = "r"\nkind = "gfrf"\nat = [1.0]\n', "another step is already called 'r'"),
    ("bad step name", HEAD + '[[step]]\nname = "../x"\nkind = "steady_state"\n', "step[0] (steady_state).name: "),
    ("no steps", HEAD, "study.toml: step: required key is missing"),
    ("wrong version", HEAD.replace("version = 1", "version = 2"), "study.toml: version: expected 1, got 2"),
    ("invalid TOML", "version = 1\nmodel = [\n", "study.toml: invalid TOML"),
    ("frequencies", HEAD + '[[step]]\nname = "t"\nkind = "transmissibility"\nfrequencies = [10, 1, 5]\n',
     "study.toml: step[0] (transmissibility).frequencies: expected [start, stop, count] with 0 < start < stop"),
    # sized from their counts, refused before any array is built (a 7.45 GiB axis or a 2.6 GB band before)
    ("marks on a line", HEAD + '[[step]]\nname = "g"\nkind = "sweep"\ngrid = { a = [0, 4000, 3] }\n'
     'marks = ["x"]\n',
     "study.toml: step[0] (sweep, 'g').marks: designs are marked on a map of two grid axes; this grid has 1"),
    ("unknown mark", HEAD + '[[step]]\nname = "g"\nkind = "sweep"\ngrid = { a = [0, 4000, 3], b = [0, 4000, 3] }'
     '\nmarks = ["nowhere"]\n', "marks[0].use: unknown design 'nowhere'"),
    ("huge grid", HEAD + '[[step]]\nname = "g"\nkind = "sweep"\ngrid = { a = [0, 4000, 1000000000] }\n',
     "study.toml: step[0] (sweep).grid: the grid has 1000000000 points; at most 1000000 per step"),
    ("huge band", HEAD + '[[step]]\nname = "t"\nkind = "transmissibility"\nfrequencies = [2, 40, 1e8]\n',
     "study.toml: step[0] (transmissibility).frequencies: 100000000 frequencies; at most 1000000"),
]


@pytest.mark.parametrize("what,text,expected", BAD, ids=[b[0] for b in BAD])
def test_bad_study_files_one_line_exit_2(monkeypatch, capsys, tmp_path, what, text, expected):
    p = tmp_path / "study.toml"
    p.write_text(text, encoding="utf-8")
    code, out, err = cli(monkeypatch, capsys, "run", str(p), "--out", str(tmp_path / "out"))
    assert code == 2, (what, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("error: ") and expected in lines[0], lines[0]
    assert not (tmp_path / "out" / "steps").exists()  # nothing computed


# ---------------------------------------------------------------------------
# results: each kind against the library called directly
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("model, expected", [
    ('{ builder = "sdof" }', "model.builder: expected one of 'sdof_nondimensional', "),
    ('{ type = "nope" }', "model.builder: required key is missing"),
    ('{ builder = "sdof_nondimensional", xi = "x" }', "model.xi: expected a number"),
])
def test_model_table_errors_name_the_key_not_the_parser(tmp_path, model, expected):
    """Errors in a builder table point at the table's key; the parser's own names (tagged-union[...]) never
    appear."""
    from ofrf.errors import OfrfError

    p = tmp_path / "s.toml"
    p.write_text(f'version = 1\nmodel = {model}\n[[step]]\nname = "s"\nkind = "steady_state"\n')
    with pytest.raises(OfrfError) as info:
        load_study(p)
    msg = str(info.value)
    assert expected in msg and "tagged-union" not in msg and "Spec" not in msg and "\n" not in msg


def test_a_map_marks_designs_and_shades_unstable_orbits(tmp_path):
    """A two-axis sweep with ``marks``: the designs (a named one and an earlier design step's optimum, which
    the sweep then depends on) are drawn where their values put them; the unstable orbits are counted."""
    from ofrf.studies import load_study

    p = write(tmp_path, """
[designs]
soft = { a = 500.0, b = 800.0 }

[[step]]
name = "best"
kind = "design"
space = { a = [0.0, 4000.0], b = [0.0, 4000.0] }
output = "transmitted_force"
seed = 1

[[step]]
name = "map"
kind = "sweep"
grid = { a = [0, 4000, 5], b = [0, 4000, 4] }
output = "transmitted_force"
marks = ["soft", "best"]
""")
    study = load_study(p)
    assert study.steps[1].uses == ("best",)  # (its cache key holds the design step's)
    res = run_study(p, tmp_path / "out")
    rec = res.steps[1]
    assert rec.summary["points"] == 20 and (rec.folder / "sweep.png").stat().st_size > 0
    assert sum(rec.summary["status_counts"].values()) == 20


def test_steps_match_the_library(tmp_path):
    from ofrf import BaseSine, quarter_car_1dof, steady_state
    from ofrf.volterra import gfrf

    p = write(tmp_path, """
[[step]]
name = "hb"
kind = "steady_state"

[[step]]
name = "td"
kind = "steady_state"
method = "time"
outputs = ["transmitted_force"]

[[step]]
name = "h3"
kind = "gfrf"
at = [7.6, 7.6, -7.6]
params = ["a", "b"]

[[step]]
name = "grid"
kind = "sweep"
grid = { b = { values = [0.0, 1641.0, 4000.0] } }
""")
    res = run_study(p, tmp_path / "out")
    assert [s.status.value for s in res.steps] == ["converged"] * 4
    car = quarter_car_1dof(a=1882.0, b=1641.0)
    direct = steady_state(car, BaseSine(0.05, 7.6)).amplitude("transmitted_force")[0]
    hb = json.loads((tmp_path / "out/steps/hb/result.json").read_text())
    td = json.loads((tmp_path / "out/steps/td/result.json").read_text())
    amp_hb = hb["outputs"]["transmitted_force"]["harmonics"][0]["amplitude"]
    amp_td = td["outputs"]["transmitted_force"]["harmonics"][0]["amplitude"]
    assert amp_hb == pytest.approx(direct, rel=1e-12)
    assert amp_td == pytest.approx(amp_hb, rel=1e-5)  # the independent path
    h3 = gfrf(car, [7.6, 7.6, -7.6])
    g = json.loads((tmp_path / "out/steps/h3/result.json").read_text())
    assert complex(g["value"]["re"], g["value"]["im"]) == pytest.approx(complex(h3.value[0]), rel=1e-12)
    from ofrf.solve.sweep import read_netcdf

    ds = read_netcdf(tmp_path / "out/steps/grid/sweep.nc")
    amp = 2 * np.abs(ds["transmitted_force"].isel(harmonic=1).values)
    assert amp[1] == pytest.approx(direct, rel=1e-9)
    man = json.loads((tmp_path / "out/manifest.json").read_text())
    assert man["state"] == "complete" and man["status"] == "converged"
    assert {"ofrf", "numpy", "scipy", "numba", "python"} <= set(man["versions"])
    assert man["study"]["sha256"] and len(man["steps"]) == 4
    assert all(s["seconds"] >= 0 and s["key"] for s in man["steps"])
    html = (tmp_path / "out/report.html").read_text()
    assert html.count("<section") >= 5 and "data:image/png;base64," in html and "http" not in html.split("<body>")[1]


#: a design step and a steady state at its optimum (``use``)
DESIGN_USE = """
[[step]]
name = "best"
kind = "design"
space = { b = [0, 4000] }
starts = 4

[[step]]
name = "at-best"
kind = "steady_state"
use = "best"
outputs = ["transmitted_force"]
"""


def test_design_use_and_failure_propagation(tmp_path):
    p = write(tmp_path, DESIGN_USE + 'method = "time"\n')
    res = run_study(p, tmp_path / "out")
    best, at = res.steps
    assert best.status.value == "converged"
    x = best.summary["x"]["b"]
    td = json.loads((tmp_path / "out/steps/at-best/result.json").read_text())
    assert td["outputs"]["transmitted_force"]["parameters"]["b"] == pytest.approx(x)
    amp = td["outputs"]["transmitted_force"]["harmonics"][0]["amplitude"]
    assert amp == pytest.approx(best.summary["hb_amplitude"], rel=1e-5)


# ---------------------------------------------------------------------------
# the cache
# ---------------------------------------------------------------------------
CHAIN = """
[[step]]
name = "one"
kind = "steady_state"
outputs = ["transmitted_force"]

[[step]]
name = "two"
kind = "gfrf"
at = [7.6, -7.6]
output = "relative_displacement"
params = ["a"]

[[step]]
name = "three"
kind = "sweep"
grid = { b = [0, 4000, 5] }
"""


def test_rerun_reuses_and_changes_recompute_only_what_changed(tmp_path):
    p = write(tmp_path, CHAIN)
    out = tmp_path / "out"
    first = run_study(p, out)
    assert first.computed == ["one", "two", "three"]
    before = hashes(out)
    again = run_study(p, out)
    assert again.computed == [] and all(s.cached for s in again.steps)
    assert hashes(out) == before
    # a changed option recomputes that step only
    p.write_text(p.read_text().replace("grid = { b = [0, 4000, 5] }", "grid = { b = [0, 4000, 6] }"))
    assert run_study(p, out).computed == ["three"]
    # a changed model parameter recomputes every step that depends on it (all of them here)
    p.write_text(p.read_text().replace("a = 1882.0", "a = 1800.0"))
    assert run_study(p, out).computed == ["one", "two", "three"]
    # a damaged result file is not trusted
    f = out / "steps" / "two" / "value.csv"
    f.write_text(f.read_text() + "tampered\n")
    assert run_study(p, out).computed == ["two"]
    # --force recomputes everything and writes the same bytes
    h = hashes(out)
    assert run_study(p, out, force=True).computed == ["one", "two", "three"]
    assert hashes(out) == h


def test_an_edited_cache_record_is_recomputed_not_trusted(tmp_path):
    """A design step's record edited by hand (its optimum moved, its status changed) is recomputed, and says
    so; the step that uses the design computes at the true optimum, not at the edited one."""
    p = write(tmp_path, DESIGN_USE)
    out = tmp_path / "out"
    first = run_study(p, out)
    x = first.steps[0].summary["x"]["b"]
    rec_path = out / "steps" / "best" / "step.json"
    for edit in ("summary", "status"):
        rec = json.loads(rec_path.read_text())
        if edit == "summary":
            rec["summary"]["x"]["b"] = 123.0
        else:
            rec["status"] = "failed"
        rec_path.write_text(json.dumps(rec, indent=2))
        again = run_study(p, out)
        assert "best" in again.computed
        assert any("modified after it was written" in w for w in again.steps[0].warnings)
        assert again.steps[0].summary["x"]["b"] == pytest.approx(x, rel=1e-12)
        at = json.loads((out / "steps" / "at-best" / "result.json").read_text())
        assert at["outputs"]["transmitted_force"]["parameters"]["b"] == pytest.approx(x, rel=1e-12)
    assert run_study(p, out).computed == []  # a record it wrote itself is trusted


def test_output_folder_problems_are_one_line_errors(tmp_path, monkeypatch):
    from ofrf.errors import OfrfError
    from ofrf.studies import runner

    p = write(tmp_path, CHAIN)
    out = tmp_path / "out"
    out.mkdir()
    (out / ".lock").mkdir()  # a folder where the lock file goes
    with pytest.raises(OfrfError, match="cannot create its lock file") as info:
        run_study(p, out)
    assert "\n" not in str(info.value)

    def full(path, data):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(runner, "_write_json_atomic", full)
    with pytest.raises(OfrfError, match=r"cannot write \(manifest.json\): No space left on device") as info:
        run_study(p, tmp_path / "full")
    assert "\n" not in str(info.value)


def test_a_step_name_too_long_for_a_folder_is_refused(tmp_path):
    from ofrf.errors import OfrfError

    p = write(tmp_path, f'''
[[step]]
name = "{"x" * 300}"
kind = "steady_state"
''')
    with pytest.raises(OfrfError, match="at most 64 characters") as info:
        load_study(p)
    assert "\n" not in str(info.value)


def test_failed_step_is_not_cached_and_the_run_goes_on(tmp_path, monkeypatch):
    from ofrf.studies.kinds import GfrfStep

    p = write(tmp_path, CHAIN)

    def boom(*a, **k):
        raise RuntimeError("simulated\nfailure")

    monkeypatch.setattr(GfrfStep, "run", boom)
    res = run_study(p, tmp_path / "out")
    assert [s.status.value for s in res.steps] == ["converged", "failed", "converged"]
    assert res.steps[1].message == "RuntimeError: simulated failure"
    assert not (tmp_path / "out/steps/two").exists()
    man = json.loads((tmp_path / "out/manifest.json").read_text())
    assert man["steps"][1]["status"] == "failed" and man["state"] == "complete"
    monkeypatch.undo()
    assert run_study(p, tmp_path / "out").computed == ["two"]


def test_stale_temporary_folders_are_removed(tmp_path):
    p = write(tmp_path, CHAIN)
    out = tmp_path / "out"
    (out / "steps" / ".tmp-one-999-abc").mkdir(parents=True)
    (out / "steps" / ".tmp-one-999-abc" / "step.json").write_text("{}")
    run_study(p, out)
    assert not any(x.name.startswith(".") for x in (out / "steps").iterdir())


# ---------------------------------------------------------------------------
# interruption: SIGINT and SIGKILL mid-run, then resume
# ---------------------------------------------------------------------------
SLOW = """
[[step]]
name = "fast"
kind = "steady_state"
outputs = ["transmitted_force"]

[[step]]
name = "slow"
kind = "sweep"
grid = { a = [0, 4000, 40], b = [0, 4000, 40] }

[[step]]
name = "last"
kind = "gfrf"
at = [7.6, 7.6, -7.6]
params = ["b"]
"""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=["SIGINT", "SIGTERM", "SIGKILL"])
def test_interrupted_run_resumes_with_identical_results(tmp_path, sig):
    p = write(tmp_path, SLOW)
    ref = tmp_path / "ref"
    run_study(p, ref)  # uninterrupted (also compiles the kernels for the child process)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "ofrf", "run", str(p), "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            # a child inherits an ignored SIGINT (e.g. from a background job); restore the default
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # wait until the slow step is being computed
        if (out / "steps" / "fast" / "step.json").exists() and any((out / "steps").glob(".tmp-slow-*")):
            break
        if proc.poll() is not None:
            break
        time.sleep(0.005)
    else:  # pragma: no cover
        proc.kill()
        pytest.fail("the slow step never started")
    assert proc.poll() is None, "the run finished before it could be interrupted; make the slow step slower"
    proc.send_signal(sig)
    outp, err = proc.communicate(timeout=60)
    caught = sig != signal.SIGKILL  # (SIGTERM ends the run as Ctrl-C does)
    assert proc.returncode == (130 if caught else -signal.SIGKILL), (outp, err)
    if caught:
        assert b"interrupted: finished steps are kept" in err
    assert not (out / "steps" / "slow").exists()  # nothing half-written is published
    man = json.loads((out / "manifest.json").read_text())
    assert man["state"] == ("interrupted" if caught else "running")
    assert [s["name"] for s in man["steps"]] == ["fast"]
    res = run_study(p, out)
    assert res.computed == ["slow", "last"]
    assert [s.name for s in res.steps if s.cached] == ["fast"]
    assert hashes(out) == hashes(ref)  # identical results, byte for byte
    assert json.loads((out / "manifest.json").read_text())["state"] == "complete"


def test_cli_run_json_and_exit_codes(monkeypatch, capsys, tmp_path):
    p = write(tmp_path, CHAIN)
    code, out, err = cli(monkeypatch, capsys, "run", str(p), "--out", str(tmp_path / "o"), "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["computed"] == ["one", "two", "three"] and data["status"] == "converged"
    code, out, _ = cli(monkeypatch, capsys, "run", str(p), "--out", str(tmp_path / "o"))
    assert code == 0 and "3 of 3 steps cached" in out
    # a diverging analytic OFRF is a failure status: exit code 1, results still written
    q = write(tmp_path, """
[[step]]
name = "series"
kind = "ofrf"
params = ["b"]
order = 9
""", name="diverging.toml")
    code, out, _ = cli(monkeypatch, capsys, "run", str(q), "--out", str(tmp_path / "d"))
    assert code == 1 and "diverging" in out
    assert (tmp_path / "d" / "steps" / "series" / "ofrf.json").exists()
    # every result file a step writes is strict JSON: a number without a valid answer is null, never NaN
    # (step.json is the runner's own cache record)

    def no_constants(name):
        raise AssertionError(f"{name} in a result file")

    files = [f for f in (tmp_path / "d" / "steps" / "series").glob("*.json") if f.name != "step.json"]
    assert {f.name for f in files} == {"result.json", "ofrf.json"}
    for f in files:
        json.loads(f.read_text(), parse_constant=no_constants)
    # the output folder must be a folder
    (tmp_path / "file").write_text("x")
    code, _, err = cli(monkeypatch, capsys, "run", str(p), "--out", str(tmp_path / "file"))
    assert code == 2 and "is not a folder" in err


def test_load_study_resolves_relative_model_paths(tmp_path):
    s = load_study(EXAMPLES / "study_steady_state.toml")
    assert s.system.parameter("a").value == 1882.0
    assert [st.spec.name for st in s.steps] == ["harmonic-balance", "time-domain", "non-dissipative"]
    assert s.steps[2].system.parameter("a").value == 4000.0


def test_sigint_inside_compiled_code_counts_as_an_interrupt():
    """numba code hit by SIGINT returns a SystemError whose context is the KeyboardInterrupt."""
    from ofrf.errors import caused_by_interrupt as _interrupted

    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set") from None
    except SystemError as exc:
        assert not _interrupted(exc)  # `from None` hides the context …
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set")  # noqa: B904
    except SystemError as exc:
        assert _interrupted(exc)  # … the real one keeps it
    assert not _interrupted(ValueError("x"))


def test_numeric_warnings_stay_off_stderr():
    """A computation that warns (an overflow in a point that then fails) reports through its statuses: the
    command's stderr holds no warning text, so an error stays one line. (In a subprocess: pytest would
    capture the warning itself.)"""
    code = (
        "import sys, warnings\n"
        "import ofrf.solve\n"
        "real = ofrf.solve.steady_state\n"
        "def noisy(*a, **k):\n"
        "    warnings.warn('overflow encountered in multiply', RuntimeWarning)\n"
        "    return real(*a, **k)\n"
        "ofrf.solve.steady_state = noisy\n"
        f"sys.argv = ['ofrf', 'response', {M2!r}, '--json']\n"
        "from ofrf.cli import main\n"
        "main()\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and json.loads(proc.stdout)["status"] == "converged", proc.stderr
    assert proc.stderr == ""
