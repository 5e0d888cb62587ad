"""Property-based fuzzing of the .rdf and .tir readers (mutated shipped files, random bytes and text).

A value or a one-line :class:`~ofrf.errors.OfrfError`, never another exception, within 2 s per input; 500
inputs each in the default run, 10 000 with ``-m slow``.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given

from ofrf.vehicle.roads import THESIS_ROAD, SineRoad, read_rdf
from ofrf.vehicle.tyre import THESIS_TYRE, FialaTyre, read_tir

from .fuzz_inputs import check_reader, file_inputs, fuzz_settings

RDF = THESIS_ROAD.read_bytes()
TIR = THESIS_TYRE.read_bytes()


def _sane_road(road: SineRoad) -> None:
    assert isinstance(road, SineRoad)
    assert all(math.isfinite(x) for x in (road.amplitude, road.wavelength, road.start, road.offset, road.mu))
    assert road.amplitude >= 0 and road.wavelength > 0 and road.mu > 0


def _sane_tyre(tyre: FialaTyre) -> None:
    assert isinstance(tyre, FialaTyre)
    d = tyre.to_dict()
    assert all(math.isfinite(x) for x in d.values())
    assert min(d["unloaded_radius"], d["width"], d["vertical_stiffness"], d["cslip"], d["calpha"], d["umin"]) > 0
    assert min(d["vertical_damping"], d["rolling_resistance"], d["aspect_ratio"]) >= 0 and d["umin"] <= d["umax"]


def _rdf_test(examples: int):
    @fuzz_settings(examples)
    @given(data=file_inputs(RDF))
    def test(tmp_path_factory, data):
        check_reader(read_rdf, tmp_path_factory.getbasetemp() / "fuzz.rdf", data, _sane_road)

    return test


def _tir_test(examples: int):
    @fuzz_settings(examples)
    @given(data=file_inputs(TIR))
    def test(tmp_path_factory, data):
        check_reader(read_tir, tmp_path_factory.getbasetemp() / "fuzz.tir", data, _sane_tyre)

    return test


test_rdf_reader_fuzz = _rdf_test(500)
test_tir_reader_fuzz = _tir_test(500)
test_rdf_reader_fuzz_long = pytest.mark.slow(_rdf_test(10_000))
test_tir_reader_fuzz_long = pytest.mark.slow(_tir_test(10_000))
