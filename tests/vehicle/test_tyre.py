"""TeimOrbit parsing, the Fiala tyre file and force law, and the road/tyre inspection commands."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ofrf.errors import OfrfError
from ofrf.vehicle.roads import THESIS_ROAD
from ofrf.vehicle.teim import parse_teim, read_teim
from ofrf.vehicle.tyre import THESIS_TYRE, FialaTyre, read_tir

from ..conftest import run_cli

TIR = THESIS_TYRE
RDF = THESIS_ROAD


def test_thesis_tyre_in_si_units():
    t = read_tir(TIR)
    assert t.unloaded_radius == pytest.approx(0.3099) and t.width == pytest.approx(0.235)
    assert t.vertical_stiffness == pytest.approx(310e3)  # 310 N/mm = thesis table 4.2's kt
    assert t.vertical_damping == pytest.approx(3100.0)
    assert t.calpha == pytest.approx(800.0 * 180 / math.pi)  # CALPHA per degree with ANGLE = 'degree'
    assert (t.umin, t.umax, t.cslip) == (0.9, 1.0, 1000.0)


@pytest.mark.parametrize("edit,match", [
    (("ANGLE          = 'degree'", "ANGLE          = 'radian'"), None),
    ((" CALPHA               = 800.0\n", ""), r"\[PARAMETER\] CALPHA: required field is missing"),
    (("CALPHA               = 800.0", "CALPHA               = eight"),
     r"thesis_fiala.tir:\d+: \[PARAMETER\] CALPHA: expected a number"),
    (("LENGTH         = 'mm'", "LENGTH         = 'parsec'"), r"\[UNITS\] LENGTH: unknown unit \(known: "),
    (("PROPERTY_FILE_FORMAT = 'FIALA'", "PROPERTY_FILE_FORMAT = 'PAC2002'"), "only 'FIALA'"),
    (("UMIN                 = 0.9", "UMIN                 = 1.2"), "UMIN ≤ UMAX"),
    (("[PARAMETER]", "PARAMETER]"), r"expected KEY = value"),
])
def test_tyre_file_units_and_errors(tmp_path, edit, match):
    text = TIR.read_text()
    assert edit[0] in text
    p = tmp_path / "thesis_fiala.tir"
    p.write_text(text.replace(edit[0], edit[1]))
    if match is None:
        assert read_tir(p).calpha == pytest.approx(800.0)  # radians: taken as given
        return
    with pytest.raises(OfrfError, match=match) as info:
        read_tir(p)
    value = edit[1].partition("=")[2].strip()
    assert not value or value not in str(info.value)  # the file's content is never repeated


def test_teim_parser_basics():
    f = parse_teim("$ c\n[A]\n X = 1.5\n S = 'txt'\n(T)\n{a b}\n 1 2\n 3 4\n", source="f.x")
    assert f.number("A", "x") == 1.5 and f.string("a", "S") == "txt"
    with pytest.raises(OfrfError, match="f.x:2: .*expected a number or a quoted string"):
        parse_teim("[A]\n X = 1.5 mm\n", source="f.x")
    with pytest.raises(OfrfError, match="before the first"):
        parse_teim("X = 1\n", source="f.x")
    with pytest.raises(OfrfError, match=r"missing section \[B\]"):
        f.number("B", "X")
    with pytest.raises(OfrfError, match=r"f.x:5: \[A\] table: not a plain decimal number"):
        parse_teim("[A]\n X = 1\n(T)\n{a b}\n 1 two\n", source="f.x")


def test_teim_is_the_strict_property_file_parser(tmp_path):
    """One TeimOrbit parser: the public names of :mod:`ofrf.vehicle.teim` are the strict reader's, so a key
    given twice is an error (not last-one-wins), a non-ASCII or non-finite number is refused, the file must be
    UTF-8 (no Latin-1 fallback) and small, and no message repeats the file's content."""
    from ofrf.vehicle import _property_file as strict
    from ofrf.vehicle import teim

    assert teim.parse_teim is strict.parse_property_text and teim.read_teim is strict.read_property_file
    assert teim.TeimFile is strict.PropertyFile and teim.LENGTH_UNITS is strict.LENGTH_UNITS
    for text, match in (("[A]\n X = 1\n X = 2\n", "f.x:3: \\[A\\] X: given twice \\(first on line 2\\)"),
                        ("[A]\n X = 1\n[A]\n", "given twice"),
                        ("[A]\n X = \u0661\n", "not a plain decimal number"),
                        ("[A]\n X = nan\n", "not a plain decimal number"),
                        ("[A]\n X = 'secret value\n", "unterminated")):
        with pytest.raises(OfrfError, match=match) as info:
            parse_teim(text, source="f.x")
        assert "secret" not in str(info.value) and "\u0661" not in str(info.value) and "\n" not in str(info.value)
    latin = tmp_path / "road.rdf"
    latin.write_bytes("[A]\n S = 'caf\u00e9'\n".encode("latin-1"))
    with pytest.raises(OfrfError, match="UTF-8"):
        read_teim(latin)
    big = tmp_path / "big.rdf"
    big.write_text("[A]\n" + "$" * strict.PROPERTY_FILE_LIMIT + "\n")
    with pytest.raises(OfrfError, match="MiB"):
        read_teim(big)


def test_fiala_lateral_force():
    t = FialaTyre()
    fz = 4000.0
    small = 1e-4
    assert float(t.lateral_force(small, fz)) == pytest.approx(t.calpha * math.tan(small), rel=1e-3)
    a = np.radians(np.linspace(-30, 30, 601))
    fy = t.lateral_force(a, fz)
    np.testing.assert_allclose(fy, -t.lateral_force(-a, fz))  # odd
    crit = float(t.critical_slip_angle(fz))
    beyond = a > crit
    np.testing.assert_allclose(fy[beyond], t.friction(a[beyond]) * fz)  # sliding: μ Fz
    assert np.all(np.abs(fy) <= t.umax * fz + 1e-9)
    # continuity at the critical angle
    eps = 1e-7
    assert float(t.lateral_force(crit - eps, fz)) == pytest.approx(float(t.lateral_force(crit + eps, fz)), rel=1e-5)
    # load sensitivity: in the nonlinear range the force per unit load falls with the load
    al = math.radians(6.0)
    ratio = [float(t.lateral_force(al, f)) / f for f in (2000.0, 4000.0, 8000.0)]
    assert ratio[0] > ratio[1] > ratio[2]
    assert float(t.lateral_force(0.1, -100.0)) == 0.0  # no load, no force


cli = run_cli


def test_road_and_tyre_show(monkeypatch, capsys):
    code, out, _ = cli(monkeypatch, capsys, "road", "show", str(RDF), "--json")
    d = json.loads(out)
    assert code == 0 and d["amplitude_m"] == 0.05 and d["frequency_hz_at"]["5 m/s"] == pytest.approx(2.0)
    code, out, _ = cli(monkeypatch, capsys, "tyre", "show", str(TIR), "--json")
    d = json.loads(out)
    assert code == 0 and d["properties_si"]["calpha"] == pytest.approx(800 * 180 / math.pi)
    code, out, _ = cli(monkeypatch, capsys, "tyre", "show", str(TIR))
    assert code == 0 and "800 N/deg" in out
    code, _, err = cli(monkeypatch, capsys, "tyre", "show", str(RDF))
    assert code == 2 and err.count("\n") == 1 and "PROPERTY_FILE_FORMAT" in err
    code, out, _ = cli(monkeypatch, capsys, "--help")
    assert "Vehicles:" in out and "road" in out
