"""Property-based fuzzing of the damper-curve CSV reader and the fit after it (the ``fit-damper`` path).

Inputs: the shipped Eberhard et al. curve with mutated lines, random bytes and text. A sorted, finite curve or
a one-line :class:`~ofrf.errors.OfrfError`; a curve that reads is then fitted, which gives a finite report or
a one-line error. 500 inputs in the default run, 10 000 with ``-m slow``; 2 s per input.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given

from ofrf.components import EBERHARD_CURVE, THESIS_CALIBRATION, fit_damper, read_curve
from ofrf.errors import OfrfError

from ..vehicle.fuzz_inputs import check_reader, file_inputs, fuzz_settings

CSV = EBERHARD_CURVE.read_bytes()


def _sane_curve(curve: tuple[np.ndarray, np.ndarray]) -> None:
    v, f = curve
    assert v.shape == f.shape and v.size > 0
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(f)) and np.all(np.diff(v) >= 0)
    try:
        rep = fit_damper(v, f, order=3, window=(-0.51, 0.51))
    except OfrfError as exc:
        assert "\n" not in str(exc)
        return
    json.dumps(rep.to_dict(), allow_nan=False, default=float)  # every number finite


def _csv_test(examples: int, pixels: bool):
    @fuzz_settings(examples)
    @given(data=file_inputs(CSV))
    def test(tmp_path_factory, data):
        cal = THESIS_CALIBRATION if pixels else None
        check_reader(lambda p: read_curve(p, calibration=cal), tmp_path_factory.getbasetemp() / "fuzz.csv", data,
                     _sane_curve)

    return test


test_csv_reader_fuzz = _csv_test(500, pixels=False)
test_csv_reader_fuzz_pixels = _csv_test(200, pixels=True)
test_csv_reader_fuzz_long = pytest.mark.slow(_csv_test(10_000, pixels=False))
test_csv_reader_fuzz_pixels_long = pytest.mark.slow(_csv_test(10_000, pixels=True))
