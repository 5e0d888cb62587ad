"""Fourier helpers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ofrf.solve.harmonics import (
    aliasing_free_samples,
    complex_to_real,
    project,
    real_to_complex,
    sample_phases,
    synthesize,
)


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, (2, 3, 9), elements=st.floats(-10, 10)))
def test_real_complex_round_trip(x):
    np.testing.assert_allclose(complex_to_real(real_to_complex(x)), x, rtol=0, atol=1e-12)


def test_synthesize_project_exact():
    rng = np.random.default_rng(0)
    Q = rng.normal(size=(2, 3, 6)) + 1j * rng.normal(size=(2, 3, 6))
    Q[..., 0] = Q[..., 0].real
    N = 32
    theta = sample_phases(N)
    y = synthesize(Q, theta, np.array([1.0, 2.0]), 0)
    np.testing.assert_allclose(project(y, 5, axis=1), Q, atol=1e-13)
    # derivative factors jkω
    dy = synthesize(Q, theta, np.array([1.0, 2.0]), 1)
    k = np.arange(6)
    expect = Q * (1j * k[None, :] * np.array([1.0, 2.0])[:, None])[:, None, :]
    np.testing.assert_allclose(project(dy, 5, axis=1), expect, atol=1e-12)
    with pytest.raises(ValueError):
        project(y, 16, axis=1)


def test_aliasing_free_sample_count():
    # a cubic of a 5-harmonic signal has content up to 15: N = 21 keeps k ≤ 5 exact
    assert aliasing_free_samples(5, 3) == 21
    Q = np.zeros((1, 1, 6), dtype=complex)
    Q[0, 0, 5] = 0.5
    Q[0, 0, 1] = 0.3
    for N, exact in ((21, True), (16, False)):
        y = synthesize(Q, sample_phases(N), np.array([1.0]), 0)
        got = project(y**3, 5, axis=1)
        yf = synthesize(Q, sample_phases(256), np.array([1.0]), 0)
        ref = project(yf**3, 5, axis=1)
        assert np.allclose(got, ref, atol=1e-14) == exact
