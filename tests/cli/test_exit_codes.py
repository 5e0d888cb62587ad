"""One exit-code rule for every command (:func:`ofrf.status.exit_code`): 0 every computed point converged, 1 some
point did not (results still written), 2 bad input (one line on stderr, no traceback).

The commands come from the typer application itself: a new command without its cases here fails
:func:`test_every_command_has_its_cases`. Each case is a function ``(monkeypatch, tmp_path) -> argv`` that sets
up what it needs. Real, small computations where they run in about a second; a tiny fake of the library call
where the real one takes minutes (``reproduce``), tens of seconds (``design``, ``vehicle``) or cannot be brought
to fail from the command line (``demo``): the command's own exit-code computation is what is tested then.
"""

from __future__ import annotations

import types
from pathlib import Path
from typing import Any, Callable

import pytest

from ofrf.status import Status

from ..conftest import EXAMPLES, ROOT, run_cli

M2 = str(EXAMPLES / "m2_quarter_car.toml")
DUFFING = str(EXAMPLES / "duffing.toml")
CURVE = str(ROOT / "src" / "ofrf" / "data" / "eberhard1999_comfort_damper.csv")
ROAD = str(ROOT / "src" / "ofrf" / "data" / "thesis_sine_road.rdf")
TYRE = str(ROOT / "src" / "ofrf" / "data" / "thesis_fiala.tir")

Case = Callable[[pytest.MonkeyPatch, Path], list[str]]


def _commands() -> set[str]:
    """Every runnable command of ``ofrf``, sub-commands as ``"group name"``."""
    import typer.main

    from ofrf.cli import app

    def walk(group: Any, prefix: str) -> set[str]:
        out: set[str] = set()
        for name, cmd in group.commands.items():
            path = f"{prefix}{name}"
            out |= walk(cmd, path + " ") if hasattr(cmd, "commands") else {path}
        return out

    return walk(typer.main.get_command(app), "")


def _args(*argv: str) -> Case:
    return lambda monkeypatch, tmp_path: list(argv)


# --- fakes of library calls too slow for this file ------------------------------------------------------------
class _FakeStep:
    def __init__(self, name: str, kind: str, status: str) -> None:
        self.name, self.kind, self.status = name, kind, Status(status)
        self.message, self.cached, self.seconds, self.warnings = "fake step", False, 0.0, ()

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "kind": self.kind, "status": self.status.value}


def _fake_run_study(monkeypatch: pytest.MonkeyPatch, kind: str, status: str, kinds: Any = None) -> None:
    """``ofrf.studies.runner.run_study`` replaced by one that 'runs' a design step and a ``kind`` step (and checks
    that it was asked for the steps of ``kinds``)."""
    import ofrf.studies.runner

    def run_study(study: Any, out: Any, **options: Any) -> Any:
        assert options.get("kinds") == kinds
        Path(out).mkdir(parents=True, exist_ok=True)
        steps = (_FakeStep("d", "design", "converged"), _FakeStep("v", kind, status))
        from ofrf.status import worst_status

        return types.SimpleNamespace(steps=steps, out=Path(out), report=None, computed=["d", "v"],
                                     status=worst_status(s.status for s in steps))

    monkeypatch.setattr(ofrf.studies.runner, "run_study", run_study)


def _vehicle(kind: str, status: str) -> Case:
    def case(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> list[str]:
        _fake_run_study(monkeypatch, kind, status, kinds=(kind,))
        return ["vehicle", kind, str(tmp_path / "v.toml"), "--out", str(tmp_path / "o"), "--json"]

    return case


def _design(status: str) -> Case:
    """``ofrf design`` (a study's design steps) over a fake study runner (a real design takes tens of seconds;
    tests/cli/test_volterra_cli.py runs one)."""

    def case(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> list[str]:
        _fake_run_study(monkeypatch, "design", status, kinds=("design",))
        return ["design", str(tmp_path / "d.toml"), "--out", str(tmp_path / "o")]

    return case


def _reproduce(status: str) -> Case:
    """``ofrf reproduce thesis`` over a fake of the three chapters' run (the real one takes minutes)."""

    def case(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> list[str]:
        import ofrf.studies.reproduce

        def reproduce_thesis(out: Any) -> dict[str, Any]:
            Path(out).mkdir(parents=True, exist_ok=True)
            return {"report": str(Path(out) / "report.html"), "summary": "1 thesis values: 1 reproduced",
                    "verdicts": {"reproduced": 1}, "rows": 1, "status": status, "seconds": 0.0}

        monkeypatch.setattr(ofrf.studies.reproduce, "reproduce_thesis", reproduce_thesis)
        return ["reproduce", "thesis", "--out", str(tmp_path / "o")]

    return case


def _demo(time_status: str) -> Case:
    """``ofrf demo`` whose table's time-domain checks end ``time_status`` (its real table always converges)."""

    def case(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> list[str]:
        import ofrf.studies.thesis

        rows = [{"damper": "linear", "status": "converged", "time_domain_status": time_status}]
        monkeypatch.setattr(ofrf.studies.thesis, "chapter3_damper_table", lambda: rows)
        return ["demo", "--json"]

    return case


def _compile(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> list[str]:
    """``ofrf compile`` over a fake precompile (the real one: test_cli.py::test_compile_command_...)."""
    import ofrf.solve.precompile

    monkeypatch.setattr(ofrf.solve.precompile, "precompile", lambda processes=None, extra=None: {"hb": 0.0})
    return ["compile", "--processes", "1"]


STUDY = """version = 1
model = {{ builder = "quarter_car_1dof" }}
set = {{ a = {a}, b = {b} }}

[excitation]
type = "base_sine"
amplitude = 0.05
frequency = 7.6

[[step]]
name = "point"
kind = "steady_state"
outputs = ["transmitted_force"]
"""


def _run(a: float, b: float) -> Case:
    def case(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> list[str]:
        study = tmp_path / "s.toml"
        study.write_text(STUDY.format(a=a, b=b))
        return ["run", str(study), "--out", str(tmp_path / "o"), "--no-report", "--json"]

    return case


def _out(name: str, *argv: str) -> Case:
    """``argv`` followed by ``--out TMP/name``."""
    return lambda monkeypatch, tmp_path: [*argv, "--out", str(tmp_path / name)]


# --- the cases -------------------------------------------------------------------------------------------------
#: bad input: exit 2 before anything is computed
BAD: dict[str, Case] = {
    "response": _args("response", M2, "--set", "a=abc"),
    "sweep": _args("sweep", M2, "--grid", "a=0:1", "--out", "x.nc"),
    "continue": _args("continue", DUFFING, "--param", "frequency=1"),
    "gfrf": _args("gfrf", M2, "--at", "7.6,x"),
    "ofrf": _args("ofrf", M2, "--order", "5"),
    "fit-ofrf": _args("fit-ofrf", M2, "--space", "a=0", "--out", "x.json"),
    "design": _args("design", "d.toml"),  # (no --out)
    "fit-damper": _args("fit-damper", CURVE, "--compare", "2.5"),
    "check-damper": _args("check-damper", "937.2*v", "--x", "nan"),
    "reproduce": _args("reproduce", "everything"),
    "demo": _args("demo", "--nonsense"),
    "run": _args("run", "nope.toml", "--out", "o"),
    "vehicle ride": _args("vehicle", "ride", "nope.toml", "--out", "o"),
    "vehicle handling": _args("vehicle", "handling", "nope.toml", "--out", "o"),
    "road show": _args("road", "show", "nope.rdf"),
    "tyre show": _args("tyre", "show", "nope.tir"),
    "compile": _args("compile", "--processes", "0"),
}

#: every computed point converged: exit 0
CONVERGED: dict[str, Case] = {
    "response": _args("response", M2, "--set", "a=3800", "--set", "b=4000", "--json"),
    "sweep": _out("s.nc", "sweep", M2, "--grid", "frequency=6,7.6", "--json"),
    "continue": _args("continue", DUFFING, "--param", "frequency=0.5:0.9", "--harmonics", "3"),
    "gfrf": _args("gfrf", M2, "--at", "7.6"),
    "ofrf": _args("ofrf", M2, "--analytic", "--order", "11", "--params", "a,b", "--amplitude", "0.002"),
    "fit-ofrf": _out("f.json", "fit-ofrf", M2, "--space", "b=0:4000", "--tol", "1e-4", "--amplitude", "0.002"),
    "design": _design("converged"),
    "fit-damper": _args("fit-damper", CURVE, "--order", "3", "--no-intercept", "--pixels"),
    "check-damper": _args("check-damper", "937.2*v + 1882*v**2 + 1641*v**3"),
    "reproduce": _reproduce("converged"),
    "demo": _args("demo", "--json"),
    "run": _run(1882.0, 1641.0),
    "vehicle ride": _vehicle("ride", "converged"),
    "vehicle handling": _vehicle("handling", "converged"),
}

#: some computed point did not converge: exit 1, the results still written
NOT_CONVERGED: dict[str, Case] = {
    # the non-dissipative damper a = 4000, b = 0: HB converges to an orbit that is unstable
    "response": _args("response", M2, "--set", "a=4000", "--set", "b=0", "--json"),
    "sweep": _out("s.nc", "sweep", M2, "--set", "a=4000", "--grid", "b=0,1641", "--json"),
    # the Duffing oscillator driven ever harder at ω = 1 with three harmonics: far past the fold (at a
    # forcing of 37) the corrector fails, the step falling below min_step (measured at a forcing of 6.8e5)
    "continue": _args("continue", DUFFING, "--param", "amplitude=0.1:1e6@1", "--frequency", "1.0",
                      "--harmonics", "3"),
    # the undamped Duffing oscillator at its resonance: L(jω) singular, ill-conditioned
    "gfrf": _args("gfrf", DUFFING, "--at", "1", "--set", "c=0"),
    # M2 at Yb = 0.05 m: the series diverges
    "ofrf": _args("ofrf", M2, "--analytic", "--order", "9", "--params", "a,b"),
    "fit-ofrf": _out("f.json", "fit-ofrf", M2, "--space", "b=0:4000", "--tol", "1e-12", "--budget", "32",
                     "--amplitude", "0.002"),
    "design": _design("unstable"),
    # order 2: a negative slope for v in [-0.51, -0.32] m/s, the law is rejected
    "fit-damper": _args("fit-damper", CURVE, "--order", "2", "--pixels"),
    "check-damper": _args("check-damper", "937.2*v + 4000*v**2 + 4000*v**3"),
    "reproduce": _reproduce("unstable"),
    "demo": _demo("not-periodic"),
    "run": _run(4000.0, 0.0),
    "vehicle ride": _vehicle("ride", "diverging"),
    "vehicle handling": _vehicle("handling", "failed"),
}

#: commands that compute nothing carrying a status: exit 0 on success, 2 on bad input
NO_STATUS = {"road show", "tyre show", "compile"}

SUCCESS: dict[str, Case] = {
    "road show": _args("road", "show", ROAD),
    "tyre show": _args("tyre", "show", TYRE),
    "compile": _compile,
}


def test_every_command_has_its_cases():
    commands = _commands()
    assert {"response", "vehicle ride", "road show", "compile"} <= commands  # (the walk finds sub-commands)
    assert set(BAD) == commands, "every command needs a bad-input case"
    assert commands - set(CONVERGED) == NO_STATUS, "a command that computes statuses needs a converged case"
    assert set(NOT_CONVERGED) == set(CONVERGED)
    assert set(SUCCESS) == NO_STATUS


def _run_case(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture, tmp_path: Path,
              case: Case) -> tuple[int, str, str, list[str]]:
    monkeypatch.chdir(tmp_path)  # (relative output names land in the test's folder)
    argv = case(monkeypatch, tmp_path)
    code, out, err = run_cli(monkeypatch, capsys, *argv)
    return code, out, err, argv


@pytest.mark.parametrize("command", sorted(BAD))
def test_bad_input_exits_2_with_one_line(monkeypatch, capsys, tmp_path, command):
    code, _, err, _ = _run_case(monkeypatch, capsys, tmp_path, BAD[command])
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err


def _assert_written(argv: list[str]) -> None:
    """The ``--out`` of a command that computed is there, converged or not."""
    if "--out" in argv:
        assert Path(argv[argv.index("--out") + 1]).exists()


@pytest.mark.parametrize("command", sorted(CONVERGED))
def test_converged_exits_0(monkeypatch, capsys, tmp_path, command):
    code, out, err, argv = _run_case(monkeypatch, capsys, tmp_path, CONVERGED[command])
    assert code == 0, (out, err)
    assert "Traceback" not in err
    _assert_written(argv)


@pytest.mark.parametrize("command", sorted(NOT_CONVERGED))
def test_not_converged_exits_1_and_writes_results(monkeypatch, capsys, tmp_path, command):
    code, out, err, argv = _run_case(monkeypatch, capsys, tmp_path, NOT_CONVERGED[command])
    assert code == 1, (out, err)
    assert "Traceback" not in err
    _assert_written(argv)


@pytest.mark.parametrize("command", sorted(SUCCESS))
def test_commands_without_statuses_exit_0(monkeypatch, capsys, tmp_path, command):
    code, out, err, _ = _run_case(monkeypatch, capsys, tmp_path, SUCCESS[command])
    assert code == 0, err
    assert out.strip() and not err

