"""Strict damper data: CSV and spline reading, fits that would overflow, realisability inputs.

Each bad input gives one :class:`~ofrf.errors.OfrfError` line (files: naming the file and the line, never its
content), never a traceback, a hang or a NaN/∞ reported as a result.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from ofrf.components import EBERHARD_CURVE, PolynomialDamper, check_all, dissipative, fit_damper, read_curve
from ofrf.components import force_limit, monotone, power_limit, read_spline
from ofrf.components.io import read_csv
from ofrf.errors import OfrfError

from ..conftest import run_cli
from ..helpers import assert_fifo_refused

CSV = EBERHARD_CURVE.read_text()
HEADER = "velocity_m_s,force_N\n"
SECRET = "root:x:0:0:root:/root:/bin/bash"
EQ_3_7 = PolynomialDamper.cubic(937.2, 1882.0, 1641.0)


def _write(tmp_path, name: str, data: str | bytes):
    p = tmp_path / name
    if isinstance(data, bytes):
        p.write_bytes(data)
    else:
        p.write_text(data, encoding="utf-8")
    return p


def _one_line_error(call, *args, match: str, **kwargs) -> str:
    with pytest.raises(OfrfError, match=match) as info:
        call(*args, **kwargs)
    msg = str(info.value)
    assert "\n" not in msg and "\r" not in msg
    return msg


# ------------------------------------------------------------------------------------- case 3: numbers
@pytest.mark.parametrize("token", ["１641", "١٢", "1_0", "1_000.5", "True", "false", "nan", "inf", "-inf", "1e999",
                                   "0x1p3", "", "1e-400", "½"])
@pytest.mark.parametrize("column", ["velocity_m_s", "force_N"])
def test_csv_numbers_are_plain_ascii(tmp_path, token, column):
    row = f"{token},10.0" if column == "velocity_m_s" else f"0.3,{token}"
    p = _write(tmp_path, "curve.csv", HEADER + "0.1,100\n0.2,210\n" + row + "\n")
    msg = _one_line_error(read_curve, p, match=rf"^curve\.csv:4: column '{column}': ")
    assert not token or token not in msg


def test_csv_pixel_columns_are_strict_too(tmp_path):
    from ofrf.components import THESIS_CALIBRATION

    text = CSV.replace("113,389,", "1_13,389,", 1)
    line = next(n for n, ln in enumerate(text.splitlines(), 1) if ln.startswith("1_13"))
    _one_line_error(read_curve, _write(tmp_path, "px.csv", text), calibration=THESIS_CALIBRATION,
                    match=rf"px\.csv:{line}: column 'x_px': not a plain decimal number")


def test_csv_header_and_row_shape(tmp_path):
    _one_line_error(read_curve, _write(tmp_path, "a.csv", "velocity_m_s,force_N,force_N\n0.1,1,2\n"),
                    match=r"a\.csv:1: column 'force_N' appears twice")
    _one_line_error(read_curve, _write(tmp_path, "b.csv", HEADER + "0.1\n"),
                    match=r"b\.csv:2: no value in column 'force_N'")
    _one_line_error(read_curve, _write(tmp_path, "c.csv", "# only a comment\n"), match=r"c\.csv: no data")
    _one_line_error(read_curve, _write(tmp_path, "d.csv", HEADER), match=r"d\.csv: no data rows")
    _one_line_error(read_curve, _write(tmp_path, "e.csv", HEADER + '0.1,"' + "9" * 200_000 + '"\n'),
                    match=r"e\.csv:2: malformed CSV")


# ------------------------------------------------------------------------------- case 4: the file itself
@pytest.mark.parametrize("read", [read_curve, read_spline])
def test_non_utf8_and_binary_files(tmp_path, read):
    latin1 = _write(tmp_path, "latin1.csv", CSV.replace("digitised", "digitis\xe9d", 1).encode("latin-1"))
    _one_line_error(read, latin1, match=r"^latin1\.csv:2: not UTF-8 text \(byte \d+\)")
    _one_line_error(read, _write(tmp_path, "bin.csv", bytes(range(256)) * 4), match=r"bin\.csv:1: NUL byte")
    _one_line_error(read, tmp_path, match="is a folder")
    _one_line_error(read, tmp_path / "nope.csv", match=r"nope\.csv: no such file")


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    p = _write(tmp_path, "bom.csv", b"\xef\xbb\xbf" + (HEADER + "0.1,100\n0.2,200\n").encode())
    v, f = read_curve(p)
    assert list(v) == [0.1, 0.2] and list(f) == [100.0, 200.0]


@pytest.mark.parametrize("read", [read_curve, read_spline])
def test_large_files_are_refused(tmp_path, read):
    p = tmp_path / "big.csv"
    with p.open("w") as fh:
        fh.write(HEADER)
        fh.write(("# " + "-" * 1021 + "\n") * (17 * 1024))  # 17 MiB of comments
    _one_line_error(read, p, match=r"big\.csv: \d+ bytes, larger than the 16 MiB")


@pytest.mark.parametrize("read", [read_curve, read_spline])
def test_devices_and_fifos_are_refused_without_blocking(tmp_path, read):
    if os.path.exists("/dev/zero"):
        _one_line_error(read, "/dev/zero", match="not a regular file")
    if not hasattr(os, "mkfifo"):
        return
    assert_fifo_refused(read, tmp_path / "curve.fifo")


def test_messages_never_repeat_the_file_content(tmp_path):
    variants = [SECRET + "\n", SECRET.replace(":", ",") + "\n0.1,2\n", HEADER + SECRET + "\n",
                HEADER + "0.1," + SECRET + "\n", "velocity_m_s," + SECRET + "\n0.1,2\n"]
    for i, text in enumerate(variants):
        for read in (read_curve, read_spline):
            with pytest.raises(OfrfError) as info:
                read(_write(tmp_path, f"f{i}.csv", text.replace("velocity_m_s,force_N\n", "{ velocity force }\n")
                            if read is read_spline else text))
            msg = str(info.value)
            assert "root" not in msg and "bash" not in msg and "\n" not in msg


# --------------------------------------------------------------------------- case 5: damper fitting
def test_fit_of_huge_forces_is_refused_not_infinite(tmp_path, monkeypatch, capsys):
    v = np.linspace(-0.5, 0.5, 21)
    f = 1e300 * np.sign(v) * np.abs(v) ** 0.5
    _one_line_error(fit_damper, v, f, match="overflows double precision")
    p = _write(tmp_path, "huge.csv", HEADER + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(v, f)))
    code, out, err = run_cli(monkeypatch, capsys, "fit-damper", str(p), "--json")
    assert code == 2 and out == "" and err.count("\n") == 1 and "overflows" in err


def test_fit_report_is_always_finite_json():
    v = np.linspace(-0.5, 0.5, 41)
    rep = fit_damper(v, 1e100 * v + 3e99 * v**3, order=3, window=(-0.5, 0.5))  # large but representable
    assert rep.coefficients == pytest.approx([1e100, 0.0, 3e99], abs=1e87)
    json.dumps(rep.to_dict(), allow_nan=False)


@pytest.mark.parametrize("v,f,match", [
    ([0.1, 0.2, np.nan, 0.4], [1.0, 2.0, 3.0, 4.0], r"velocity: point 2 is not finite"),
    ([0.1, 0.2, 0.3, 0.4], [1.0, np.inf, 3.0, 4.0], r"force: point 1 is not finite"),
    ([True, False, True, False], [1.0, 2.0, 3.0, 4.0], "velocity: expected real numbers"),
    (["0.1", "0.2", "0.3", "0.4"], [1.0, 2.0, 3.0, 4.0], "velocity: expected real numbers"),
    ([0.1, 0.1, 0.1, 0.1, 0.1], [1.0, 1.0, 1.0, 1.0, 1.0], r"determine only 1 of the 3 coefficients"),
    ([1e200, 2e200, 3e200, 4e200], [1.0, 2.0, 3.0, 4.0], r"v\^3 overflows"),
])
def test_fit_inputs_are_checked(v, f, match):
    _one_line_error(fit_damper, v, f, window=(-np.inf, np.inf), match=match)


def test_conflicting_duplicate_velocity_names_both_lines(tmp_path):
    text = HEADER + "-0.1,-100\n0.1,100\n0.2,300\n0.1,200\n0.3,500\n"
    _one_line_error(read_curve, _write(tmp_path, "dup.csv", text),
                    match=r"^dup\.csv:5: the same velocity as on line 3 with a different force")
    same = HEADER + "-0.1,-100\n0.1,100\n0.2,300\n0.1,100\n0.3,500\n"  # the same point twice: kept
    v, f = read_curve(_write(tmp_path, "same.csv", same))
    assert list(v) == [-0.1, 0.1, 0.1, 0.2, 0.3] and list(f) == [-100.0, 100.0, 100.0, 300.0, 500.0]
    spl = "[SPLINE]\n{ velocity force }\n100 5\n200 9\n100 6\n"
    _one_line_error(read_spline, _write(tmp_path, "dup.spl", spl),
                    match=r"dup\.spl:5: the same velocity as on line 3 with a different force")


def test_shipped_curve_and_round_trips_still_read(tmp_path):
    v, f = read_curve(EBERHARD_CURVE)
    assert v.size == 103 and np.all(np.diff(v) > 0)
    rep = fit_damper(v, f, order=3, window=(-0.51, 0.51))
    assert rep.shape_ok and abs(rep.coefficients[0] / 937.2 - 1) < 0.005
    from ofrf.components import write_csv, write_spline

    d = PolynomialDamper.cubic(1e-5, -2.5e-7, 1e16)
    v0, f0 = read_csv(write_csv(d, tmp_path / "d.csv", (-0.5, 0.5), points=11))
    v1, f1 = read_spline(write_spline(d, tmp_path / "d.spl", (-0.5, 0.5), points=11))
    assert np.array_equal(f0, d.force(v0)) and np.array_equal(f1, d.force(np.linspace(-0.5, 0.5, 11)))


# ------------------------------------------------------------------------ case 6: realisability inputs
@pytest.mark.parametrize("kwargs,match", [
    ({"x": float("nan")}, r"x \(displacement\): expected a finite number"),
    ({"x": float("inf")}, r"x \(displacement\): expected a finite number"),
    ({"x": True}, r"x \(displacement\): expected a real number, got a bool"),
    ({"force_max": float("nan")}, "force_max: expected a finite number"),
    ({"force_max": -5.0}, "force_max: expected a positive number, got -5"),
    ({"force_max": 0.0}, "force_max: expected a positive number"),
    ({"force_max": float("inf")}, "force_max: expected a finite number"),
    ({"power_max": float("nan")}, "power_max: expected a finite number"),
    ({"power_max": -1.0}, "power_max: expected a positive number"),
])
def test_check_all_rejects_nan_and_negative_settings(kwargs, match):
    law = PolynomialDamper.parse("937.2*v + 1882*v**2 + 1641*v**3 + 50*v*x**2")
    _one_line_error(check_all, law, (-0.5, 0.5), match=match, **kwargs)


def test_single_checks_reject_bad_inputs_too():
    _one_line_error(force_limit, EQ_3_7, (-0.5, 0.5), float("nan"), match="force limit: expected a finite number")
    _one_line_error(power_limit, EQ_3_7, (-0.5, 0.5), -3.0, match="power limit: expected a positive number")
    _one_line_error(dissipative, EQ_3_7, (-0.5, 0.5), x=float("nan"), match="x: expected a finite number")
    _one_line_error(monotone, EQ_3_7, (-0.5, float("nan")), match="velocity range")
    _one_line_error(dissipative, PolynomialDamper.parse("900*v*x**2"), (-1, 1), x=1e200,
                    match=r"the law at x = 1e\+200 m overflows")
    _one_line_error(force_limit, PolynomialDamper.parse("1e300*v**3"), (-1e3, 1e3), 5.0, match="overflows")


@pytest.mark.parametrize("law,rng,ok,margin", [
    ("10 + 900*v", (0.0, 1.0), True, 910.0),     # F/v = 10/v + 900 ≥ 910 on (0, 1]
    ("-10 + 900*v", (-1.0, 0.0), True, 910.0),
    ("-10 + 900*v", (0.0, 1.0), False, -np.inf),  # F·v < 0 just above 0: F/v → −∞
    ("10 + 900*v", (-1.0, 0.0), False, -np.inf),
])
def test_dissipative_margin_is_never_nan_at_a_range_end(law, rng, ok, margin):
    c = dissipative(PolynomialDamper.parse(law), rng)
    assert c.ok is ok and c.margin == pytest.approx(margin)
    if not ok:
        assert len(c.violations) == 1 and 0.0 in c.violations[0] and c.violations[0] != rng


@pytest.mark.parametrize("args,match", [
    (["--force-max", "-5"], "force_max: expected a positive number"),
    # (NaN is refused by the option parser already; the library refuses it too, see above)
    (["--force-max", "nan"], "Invalid value for '--force-max': 'nan': not a plain decimal number"),
    (["--x", "nan"], "Invalid value for '--x': 'nan': not a plain decimal number"),
])
def test_cli_check_damper_refuses_nan_and_negative(monkeypatch, capsys, args, match):
    code, out, err = run_cli(monkeypatch, capsys, "check-damper", "937.2*v + 1882*v**2 + 1641*v**3", *args)
    assert code == 2 and out == "" and err.count("\n") == 1 and match in err
