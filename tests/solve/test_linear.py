"""Linear systems against closed forms (method.md §2)."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.excitation import BaseSine, Multitone, Sine
from ofrf.model import quarter_car_1dof, sdof_nondimensional
from ofrf.solve import steady_state

from ..conftest import rel_err


def m1_transfer(xi, w):
    """Transmitted force over forcing for linear M1: (1 + jξΩ)/(1 − Ω² + jξΩ)."""
    s = 1j * w
    return (1 + xi * s) / (s**2 + xi * s + 1)


def m2_linear(m, k, c, Yb, w):
    """Complex fundamental coefficients (two-sided) of x, F and body acceleration for linear M2."""
    Xb = Yb / 2j
    X = m * w**2 * Xb / (k - m * w**2 + 1j * c * w)
    F = (k + 1j * c * w) * X
    acc = -(w**2) * (X + Xb)
    return X, F, acc


@pytest.mark.parametrize("xi", [0.01, 0.25])
def test_m1_resonance_closed_form(xi):
    res = steady_state(sdof_nondimensional(xi=xi), Sine(0.2, 1.0))
    assert res.all_converged
    exact = 0.2 * np.sqrt(1 + xi**2) / xi
    assert res.amplitude("transmitted_force")[0] == pytest.approx(exact, rel=1e-12)


def test_m1_frequency_batch_closed_form():
    xi, Y = 0.1, 0.2
    w = np.geomspace(0.1, 10, 41)
    res = steady_state(sdof_nondimensional(xi=xi), Sine(Y, w))
    F1 = res.harmonics("transmitted_force")[:, 1]
    assert rel_err(F1, m1_transfer(xi, w) * Y / 2j) < 1e-12
    # F = u - y'' (method.md §1)
    acc = res.harmonics("acceleration")[:, 1]
    assert rel_err(F1, Y / 2j - acc) < 1e-12
    # nothing at other harmonics
    assert np.abs(res.harmonics("transmitted_force")[:, 2:]).max() < 1e-12 * np.abs(F1).max()


@pytest.mark.parametrize("method", ["hb", "time"])
def test_m2_closed_form(method):
    m, k, c = 290.0, 16812.0, 937.2
    w = np.array([4.0, 6.0, 7.6, 10.0])
    opts = {} if method == "hb" else {"steps_per_period": 1024, "tol": 1e-12}
    res = steady_state(quarter_car_1dof(), BaseSine(0.05, w), method=method, **opts)
    assert res.all_converged, res.message
    X, F, acc = m2_linear(m, k, c, 0.05, w)
    tol = 1e-12 if method == "hb" else 1e-9
    assert rel_err(res.harmonics("relative_displacement")[:, 1], X) < tol
    assert rel_err(res.harmonics("transmitted_force")[:, 1], F) < tol
    assert rel_err(res.harmonics("body_acceleration")[:, 1], acc) < tol
    # Newton's second law on the body: m x2'' = -F
    assert rel_err(m * res.harmonics("body_acceleration")[:, 1], -res.harmonics("transmitted_force")[:, 1]) < tol


def test_thesis_forcing_convention():
    m, k = 290.0, 16812.0
    w0 = np.sqrt(k / m)
    phys = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6))
    thes = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6, convention="thesis"))
    ratio = thes.amplitude("transmitted_force")[0] / phys.amplitude("transmitted_force")[0]
    assert ratio == pytest.approx((w0 / 7.6) ** 2, rel=1e-12)
    # m·Yb·ω0² is exactly k·Yb = 840.6 N; the thesis prints 840.6084 N, which is m·Yb·7.614²
    # (ω0 rounded to 7.614 rad/s before squaring): a 1e-5 relative difference, not ours to copy
    assert m * 0.05 * w0**2 == pytest.approx(k * 0.05, rel=1e-15)
    assert m * 0.05 * 7.614**2 == pytest.approx(840.6084, abs=1e-4)


def test_m1_time_domain_from_rest_and_from_linear():
    # ξ = 0.25: the transient decays by e^{-πξ} per period; from rest
    res = steady_state(sdof_nondimensional(xi=0.25), Sine(0.2, 1.0), method="time", steps_per_period=1024,
                       tol=1e-12)
    assert res.all_converged
    assert res.amplitude("transmitted_force")[0] == pytest.approx(0.2 * np.sqrt(1 + 0.25**2) / 0.25, rel=1e-9)
    # ξ = 0.01 would need ~1000 periods from rest; start on the linear orbit instead
    res = steady_state(sdof_nondimensional(xi=0.01), Sine(0.2, 1.0), method="time", steps_per_period=1024,
                       tol=1e-12, start="linear")
    assert res.all_converged
    assert res.amplitude("transmitted_force")[0] == pytest.approx(0.2 * np.sqrt(1 + 0.01**2) / 0.01, rel=1e-9)


@pytest.mark.parametrize("freqs, multiples", [([1.0, 3.0], [1, 3]), ([0.6, 1.0], [3, 5])])
def test_multitone_superposition(freqs, multiples):
    xi = 0.2
    exc = Multitone([0.2, 0.1], freqs, phases=[0.3, -1.0])
    base, mult = exc.fundamental_and_multiples()
    assert list(mult) == multiples
    res = steady_state(sdof_nondimensional(xi=xi), exc)
    assert res.all_converged
    F = res.harmonics("transmitted_force")[0]
    for amp, f, ph, k in zip([0.2, 0.1], freqs, [0.3, -1.0], multiples):
        assert abs(F[k] - m1_transfer(xi, f) * amp * np.exp(1j * ph) / 2j) < 1e-12
    td = steady_state(sdof_nondimensional(xi=xi), exc, method="time", steps_per_period=4096, tol=1e-12)
    Ft = td.harmonics("transmitted_force")[0]
    assert rel_err(Ft[: F.size], F) < 1e-9


def test_time_history_and_rms_peak():
    res = steady_state(sdof_nondimensional(xi=0.25), Sine(0.2, 1.0))
    t, y = res.time_history("transmitted_force", points=512)
    assert t.shape == y.shape == (1, 512)
    A = res.amplitude("transmitted_force")[0]
    phi = res.phase("transmitted_force")[0]
    np.testing.assert_allclose(y[0], A * np.cos(t[0] + phi), atol=1e-12 * A)
    assert res.rms("transmitted_force")[0] == pytest.approx(A / np.sqrt(2), rel=1e-12)
    assert res.peak("transmitted_force")[0] == pytest.approx(A, rel=1e-4)
