"""Strict .rdf and .tir reading: repeated keys, unsupported keys, ranges, plain numbers, file limits, no echo.

Each bad input gives one :class:`~ofrf.errors.OfrfError` line naming the file, the line and the key, never the
file's content; none of these inputs is read as a (silently different) number.
"""

from __future__ import annotations

import math
import os

import pytest

from ofrf.errors import OfrfError
from ofrf.vehicle.roads import THESIS_ROAD, read_rdf
from ofrf.vehicle.tyre import THESIS_TYRE, read_tir

from ..conftest import run_cli
from ..helpers import assert_fifo_refused

RDF = THESIS_ROAD.read_text()
TIR = THESIS_TYRE.read_text()
SECRET = "root:x:0:0:root:/root:/bin/bash"


def _line_of(text: str, fragment: str) -> int:
    return next(n for n, ln in enumerate(text.splitlines(), 1) if fragment in ln)


def _write(tmp_path, name: str, text: str | bytes):
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return p


def _edit(base: str, old: str, new: str) -> str:
    assert old in base
    return base.replace(old, new, 1)


def _one_line_error(read, path, match: str) -> str:
    with pytest.raises(OfrfError, match=match) as info:
        read(path)
    msg = str(info.value)
    assert "\n" not in msg and "\r" not in msg
    return msg


# ---------------------------------------------------------------------------------------------- case 1: .rdf
def test_rdf_duplicate_key_names_file_line_and_key(tmp_path):
    text = RDF + " AMPLITUDE      = 70\n"  # today the last value silently wins (70 mm)
    p = _write(tmp_path, "road.rdf", text)
    first = _line_of(text, "AMPLITUDE")
    last = len(text.splitlines())
    _one_line_error(read_rdf, p, rf"^road\.rdf:{last}: \[PARAMETERS\] AMPLITUDE: given twice \(first on line {first}\)$")


def test_rdf_duplicate_section_is_an_error(tmp_path):
    p = _write(tmp_path, "road.rdf", RDF + "[PARAMETERS]\n OFFSET = 5\n")
    _one_line_error(read_rdf, p, r"road\.rdf:\d+: \[PARAMETERS\] given twice \(first on line \d+\)")


@pytest.mark.parametrize("old,new,match", [
    ("ROTATION_ANGLE_XY_PLANE = 180", "ROTATION_ANGLE_XY_PLANE = 90", "only 180 degrees is supported"),
    ("ROTATION_ANGLE_XY_PLANE = 180", "ROTATION_ANGLE_XY_PLANE = 0", "only 180 degrees is supported"),
    ("ROTATION_ANGLE_XY_PLANE = 180", "ROTATION_ANGLE_XY_PLANE = 179", "only 180 degrees is supported"),
    ("METHOD         = '2D'", "METHOD         = '3D'", r"\[MODEL\] METHOD: only the '2D' method is supported"),
])
def test_rdf_unsupported_values_are_reported(tmp_path, old, new, match):
    text = _edit(RDF, old, new)
    p = _write(tmp_path, "road.rdf", text)
    _one_line_error(read_rdf, p, rf"road\.rdf:{_line_of(text, new)}: .*{match}")


@pytest.mark.parametrize("edits", [
    [("ROTATION_ANGLE_XY_PLANE = 180", "ROTATION_ANGLE_XY_PLANE = -180")],
    [("ROTATION_ANGLE_XY_PLANE = 180", "ROTATION_ANGLE_XY_PLANE = 540")],
    [("ROTATION_ANGLE_XY_PLANE = 180", "ROTATION_ANGLE_XY_PLANE = 3.14159265"),
     ("ANGLE          = 'degree'", "ANGLE          = 'radian'")],
    [("ROTATION_ANGLE_XY_PLANE = 180\n", "")],
    [("METHOD         = '2D'", "METHOD         = '2d'")],
    [("AMPLITUDE      = 50", "AMPLITUDE      = 50  $ mm, an Adams-style trailing comment")],
])
def test_rdf_values_meaning_the_default_are_accepted(tmp_path, edits):
    text = RDF
    for old, new in edits:
        text = _edit(text, old, new)
    road = read_rdf(_write(tmp_path, "road.rdf", text))
    assert (road.amplitude, road.wavelength, road.start, road.mu) == (0.05, 2.5, 1.0, 1.0)


@pytest.mark.parametrize("old,new,key,rule", [
    ("MU                      = 1.0", "MU                      = -3", "MU", "must be > 0"),
    ("MU                      = 1.0", "MU                      = 0", "MU", "must be > 0"),
    ("AMPLITUDE      = 50", "AMPLITUDE      = -50", "AMPLITUDE", "must be ≥ 0"),
    ("WAVE_LENGTH    = 2500", "WAVE_LENGTH    = -2500", "WAVE_LENGTH", "must be > 0"),
    ("MU                      = 1.0", "MU                      = '1.0'", "MU", "expected a number, got a quoted string"),
    ("START          = 1000", "STRAT          = 1000", "STRAT", "unknown key for a sine road"),
])
def test_rdf_sign_and_range_violations_name_the_key(tmp_path, old, new, key, rule):
    text = _edit(RDF, old, new)
    p = _write(tmp_path, "road.rdf", text)
    msg = _one_line_error(read_rdf, p, rf"^road\.rdf:{_line_of(text, new)}: \[PARAMETERS\] {key}: {rule}")
    value = new.partition("=")[2].strip()
    assert len(value) < 2 or value not in msg


def test_rdf_unit_kind_typo_is_not_a_silent_default(tmp_path):
    text = _edit(RDF, " LENGTH         = 'mm'", " LENGHT         = 'm'")  # would leave mm in force
    p = _write(tmp_path, "road.rdf", text)
    _one_line_error(read_rdf, p, rf"road\.rdf:{_line_of(text, 'LENGHT')}: \[UNITS\] LENGHT: unknown key")


def test_rdf_value_overflowing_in_si_units(tmp_path):
    text = _edit(_edit(RDF, "LENGTH         = 'mm'", "LENGTH         = 'km'"), "AMPLITUDE      = 50",
                 "AMPLITUDE      = 1e306")
    _one_line_error(read_rdf, _write(tmp_path, "road.rdf", text),
                    r"\[PARAMETERS\] AMPLITUDE: too large in magnitude once converted to SI units")


# ---------------------------------------------------------------------------------------------- case 2: .tir
@pytest.mark.parametrize("old,new,key,rule", [
    ("VERTICAL_DAMPING     = 3.1", "VERTICAL_DAMPING     = -3.1", "VERTICAL_DAMPING", "must be ≥ 0"),
    ("CSLIP                = 1000.0", "CSLIP                = -1000.0", "CSLIP", "must be > 0"),
    ("CSLIP                = 1000.0", "CSLIP                = 0", "CSLIP", "must be > 0"),
    ("VERTICAL_STIFFNESS   = 310.0", "VERTICAL_STIFFNESS   = -310.0", "VERTICAL_STIFFNESS", "must be > 0"),
    ("CALPHA               = 800.0", "CALPHA               = -800.0", "CALPHA", "must be > 0"),
    ("ROLLING_RESISTANCE   = 0.0", "ROLLING_RESISTANCE   = -0.01", "ROLLING_RESISTANCE", "must be ≥ 0"),
    ("UMIN                 = 0.9", "UMIN                 = -0.9", "UMIN", "must be > 0"),
    ("UMAX                 = 1.0", "UMAX                 = 0", "UMAX", "must be > 0"),
    ("UNLOADED_RADIUS      = 309.9", "UNLOADED_RADIUS      = -309.9", "UNLOADED_RADIUS", "must be > 0"),
    ("WIDTH                = 235.0", "WIDTH                = 0.0", "WIDTH", "must be > 0"),
    ("ASPECT_RATIO         = 0.45", "ASPECT_RATIO         = -0.45", "ASPECT_RATIO", "must be ≥ 0"),
    ("UMIN                 = 0.9", "UMIN                 = 1.5", "UMIN", r"expected UMIN ≤ UMAX \(UMAX on line \d+\)"),
    ("VERTICAL_DAMPING     = 3.1", "VERTICAL_DAMPNG      = 3.1", "VERTICAL_DAMPNG", "unknown key for a Fiala tyre"),
])
def test_tir_sign_and_range_violations_name_the_key(tmp_path, old, new, key, rule):
    text = _edit(TIR, old, new)
    p = _write(tmp_path, "tyre.tir", text)
    section = "DIMENSION" if key in ("UNLOADED_RADIUS", "WIDTH", "ASPECT_RATIO") else "PARAMETER"
    msg = _one_line_error(read_tir, p, rf"^tyre\.tir:{_line_of(text, new)}: \[{section}\] {key}: {rule}")
    value = new.partition("=")[2].strip()
    assert len(value) < 2 or value not in msg


def test_tir_duplicate_key_is_an_error(tmp_path):
    text = _edit(TIR, " UMAX                 = 1.0", " CSLIP                = 5.0\n UMAX                 = 1.0")
    p = _write(tmp_path, "tyre.tir", text)
    _one_line_error(read_tir, p, rf"tyre\.tir:\d+: \[PARAMETER\] CSLIP: given twice \(first on line "
                                 rf"{_line_of(TIR, 'CSLIP')}\)")


def test_tir_time_unit_and_ignored_transient_keys(tmp_path):
    text = _edit(TIR, " UMAX", " RELAX_LENGTH_X       = 100.0  $ transient only\n UMAX")
    assert read_tir(_write(tmp_path, "a.tir", text)).vertical_damping == pytest.approx(3100.0)
    ms = _edit(TIR, "TIME           = 'sec'", "TIME           = 'millisecond'")  # 3.1 N·ms/mm = 3.1 N·s/m
    assert read_tir(_write(tmp_path, "b.tir", ms)).vertical_damping == pytest.approx(3.1)
    bad = _edit(TIR, " UMAX", " RELAX_LENGTH_X       = 'long'\n UMAX")
    _one_line_error(read_tir, _write(tmp_path, "c.tir", bad), r"RELAX_LENGTH_X: expected a number")


# ---------------------------------------------------------------------------------- case 3: strict numbers
BAD_NUMBERS = ["１641", "١٢", "1_0", "5_0", "TRUE", "true", "nan", "inf", "-Infinity", "1e999", "0x10", "1e-400",
               "1,5", "½"]


@pytest.mark.parametrize("token", BAD_NUMBERS)
def test_rdf_and_tir_numbers_are_plain_ascii(tmp_path, token):
    text = _edit(RDF, "AMPLITUDE      = 50", f"AMPLITUDE      = {token}")
    msg = _one_line_error(read_rdf, _write(tmp_path, "road.rdf", text),
                          rf"^road\.rdf:{_line_of(text, 'AMPLITUDE')}: \[PARAMETERS\] AMPLITUDE: ")
    assert token not in msg
    text = _edit(TIR, "CALPHA               = 800.0", f"CALPHA               = {token}")
    msg = _one_line_error(read_tir, _write(tmp_path, "tyre.tir", text),
                          rf"^tyre\.tir:{_line_of(text, 'CALPHA')}: \[PARAMETER\] CALPHA: ")
    assert token not in msg


def test_table_rows_are_strict_too(tmp_path):
    text = _edit(TIR, " 1.0    0.5", " 1.0    0_5")
    _one_line_error(read_tir, _write(tmp_path, "tyre.tir", text), rf"tyre\.tir:{_line_of(text, '0_5')}: \[SHAPE\] table")


# ------------------------------------------------------------------------------- case 4: the file itself
@pytest.mark.parametrize("read", [read_rdf, read_tir])
def test_large_files_are_refused_without_reading_them(tmp_path, read):
    p = tmp_path / "big.tir"
    with p.open("w") as fh:
        fh.write(TIR)
        fh.write(("$" + "-" * 1023 + "\n") * 1100)  # valid comments, 1.1 MiB
    _one_line_error(read, p, r"big\.tir: \d+ bytes, larger than the 1 MiB")


@pytest.mark.parametrize("read", [read_rdf, read_tir])
def test_devices_and_fifos_are_refused_without_blocking(tmp_path, read):
    if os.path.exists("/dev/zero"):
        _one_line_error(read, "/dev/zero", "not a regular file")
    if not hasattr(os, "mkfifo"):
        return
    assert_fifo_refused(read, tmp_path / "road.fifo")


@pytest.mark.parametrize("read", [read_rdf, read_tir])
def test_non_utf8_binary_and_folders(tmp_path, read):
    latin1 = _write(tmp_path, "latin1.rdf", RDF.replace("sine style", "sin\xe9 style").encode("latin-1"))
    _one_line_error(read, latin1, rf"latin1\.rdf:{_line_of(RDF, 'sine style')}: not UTF-8 text")
    binary = _write(tmp_path, "bin.rdf", b"[UNITS]\n\x00\x01\x02" + bytes(range(256)))
    _one_line_error(read, binary, r"bin\.rdf:2: NUL byte: a binary file")
    _one_line_error(read, tmp_path, "is a folder")
    _one_line_error(read, tmp_path / "nope.rdf", "nope.rdf: no such file")


@pytest.mark.parametrize("read,base", [(read_rdf, RDF), (read_tir, TIR)])
def test_messages_never_repeat_the_file_content(tmp_path, read, base):
    variants = [SECRET + "\n", "[MDI_HEADER]\n" + SECRET + "\n", base + SECRET + "\n",
                base.replace("[UNITS]", "[UNITS]\n LENGTH_X = '" + SECRET + "'"),
                base.replace("'mm'", "'" + SECRET + "'"),
                base.replace("= 50\n", "= " + SECRET + "\n").replace("= 800.0\n", "= " + SECRET + "\n")]
    for i, text in enumerate(variants):
        with pytest.raises(OfrfError) as info:
            read(_write(tmp_path, f"f{i}.txt", text))
        assert "root" not in str(info.value) and "bash" not in str(info.value) and "\n" not in str(info.value)


def test_cli_reports_a_bad_file_in_one_line(monkeypatch, capsys, tmp_path):
    p = _write(tmp_path, "road.rdf", _edit(RDF, "MU                      = 1.0", "MU = -3"))
    code, out, err = run_cli(monkeypatch, capsys, "road", "show", str(p))
    assert code == 2 and out == "" and err.count("\n") == 1 and "[PARAMETERS] MU: must be > 0" in err
    code, _, err = run_cli(monkeypatch, capsys, "tyre", "show", "/dev/zero")
    assert code == 2 and err.count("\n") == 1 and "not a regular file" in err


def test_thesis_files_still_read_exactly():
    road = read_rdf(THESIS_ROAD)
    assert (road.amplitude, road.wavelength, road.start, road.offset, road.mu) == (0.05, 2.5, 1.0, 0.0, 1.0)
    t = read_tir(THESIS_TYRE)
    assert t.calpha == pytest.approx(800.0 * 180 / math.pi) and t.vertical_damping == pytest.approx(3100.0)
