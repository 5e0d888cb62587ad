"""Output spectrum of the Volterra series against harmonic balance (weakly nonlinear) and the divergence check."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.errors import ExcitationError, ModelError
from ofrf.excitation import BaseSine, Multitone, Sine
from ofrf.model import quarter_car_1dof, sdof_nondimensional
from ofrf.solve import steady_state
from ofrf.volterra import output_spectrum

from ..helpers import two_dof_system

HB = {"method": "hb", "tol": 1e-13, "harmonic_tol": 1e-14}


def _rel(a, b):
    return abs(a - b) / abs(b)


@pytest.mark.parametrize("Yb, order", [(0.002, 11), (0.005, 17)])
def test_m2_fitted_damper_weak_input_matches_hb(Yb, order):
    """M2 with the thesis's fitted damper (a, b) = (1882, 1641) at ω = 7.6 rad/s: fundamental, third harmonic, mean."""
    qc = quarter_car_1dof(a=1882.0, b=1641.0)
    exc = BaseSine(Yb, 7.6)
    spec = output_spectrum(qc, exc, order=order, tol=1e-8)
    assert str(spec.status[0]) == "converged", spec.message[0]
    hb = steady_state(qc, exc, **HB)
    for out in ("transmitted_force", "relative_displacement", "body_acceleration"):
        F, G = spec.harmonics(out)[0], hb.harmonics(out)[0]
        assert _rel(F[1], G[1]) < 1e-6, out
        assert _rel(F[3], G[3]) < 1e-6, out
        assert _rel(F[2], G[2]) < 1e-6, out
    # the mean exists for the displacement (quadratic damper term), not for the force (it balances m x'')
    x0, x0_hb = spec.mean("relative_displacement")[0], hb.mean("relative_displacement")[0]
    assert abs(x0) > 1e-6 and _rel(x0, x0_hb) < 1e-6
    assert abs(spec.mean("transmitted_force")[0]) < 1e-12 * spec.amplitude("transmitted_force")[0]


def test_m2_large_input_is_reported_diverging_while_hb_converges():
    qc = quarter_car_1dof(a=1882.0, b=1641.0)
    exc = BaseSine(0.05, 7.6)
    hb = steady_state(qc, exc, method="hb")
    assert str(hb.status[0]) == "converged"
    for order in (9, 15):
        spec = output_spectrum(qc, exc, order=order)
        assert str(spec.status[0]) == "diverging"
        conv = spec.convergence["transmitted_force"]
        assert conv.rate[0] > 1.0 and conv.amplitude_limit[0] < 1.0
        assert "diverges" in spec.message[0]


def test_m1_small_cubic_coefficients_match_hb():
    m1 = sdof_nondimensional(xi=0.2, xi1=0.004, xi2=-0.003, xi3=0.002, xi4=0.005)
    for Omega in (0.5, 1.0, 2.0):
        exc = Sine(0.2, Omega)
        spec = output_spectrum(m1, exc, order=13, tol=1e-8)
        assert str(spec.status[0]) == "converged", spec.message[0]
        hb = steady_state(m1, exc, **HB)
        F, G = spec.harmonics("transmitted_force")[0], hb.harmonics("transmitted_force")[0]
        assert _rel(F[1], G[1]) < 1e-6
        assert _rel(F[3], G[3]) < 1e-6
        assert np.all(F[0::2] == 0)  # odd system: no mean, no even harmonics


def test_thesis_settings_converge_only_for_tiny_nonlinearity():
    """M1 at ξ = 0.01, Y = 0.2, Ω = 1 (resonance): tiny a converges to HB, the thesis optimum diverges."""
    exc = Sine(0.2, 1.0)
    small = sdof_nondimensional(form="ab", a=1e-7, b=-0.5)
    spec = output_spectrum(small, exc, order=9, tol=1e-8)
    hb = steady_state(small, exc, **HB)
    assert str(spec.status[0]) == "converged"
    assert _rel(spec.harmonics("transmitted_force")[0, 1], hb.harmonics("transmitted_force")[0, 1]) < 1e-6
    optimum = sdof_nondimensional(form="ab", a=3.89, b=-0.77)
    assert str(output_spectrum(optimum, exc, order=9).status[0]) == "diverging"


def test_multitone_intermodulation_matches_hb():
    """Two tones 7 and 10 rad/s (fundamental 1 rad/s): every harmonic, the intermodulation ones included."""
    two = two_dof_system()
    exc = Multitone([0.002, 0.001], [7.0, 10.0], phases=[0.3, -1.0])
    spec = output_spectrum(two, exc, order=9, tol=1e-8)
    assert str(spec.status[0]) == "converged", spec.message[0]
    hb = steady_state(two, exc, method="hb", harmonics=40, tol=1e-13)
    F, G = spec.harmonics("suspension_force")[0], hb.harmonics("suspension_force")[0]
    scale = np.abs(G).max()
    for h in (0, 3, 4, 7, 10, 14, 17, 20, 24):
        assert abs(F[h] - G[h]) < 1e-6 * scale, h
    assert abs(F[3]) > 1e-4 * scale  # 10 - 7: a genuine intermodulation product


def test_linear_system_is_exact_at_order_one():
    lin = quarter_car_1dof()
    spec = output_spectrum(lin, BaseSine(0.05, [5.0, 7.6, 10.0]), order=5)
    hb = steady_state(lin, BaseSine(0.05, [5.0, 7.6, 10.0]), **HB)
    assert all(str(s) == "converged" for s in spec.status)
    assert np.max(np.abs(spec.harmonics("transmitted_force")[:, 1] - hb.harmonics("transmitted_force")[:, 1])) < 1e-9
    assert "linear" in spec.message[0] and spec.convergence["transmitted_force"].truncation_error[0] == 0


def test_batch_over_frequency_and_thesis_convention():
    qc = quarter_car_1dof(a=1882.0, b=1641.0)
    w = np.array([4.0, 7.6, 10.0])
    for conv in ("physical", "thesis"):
        exc = BaseSine(0.002, w, convention=conv)
        spec = output_spectrum(qc, exc, order=11, tol=1e-8)
        hb = steady_state(qc, exc, **HB)
        got, want = spec.harmonics("transmitted_force")[:, 1], hb.harmonics("transmitted_force")[:, 1]
        assert np.max(np.abs(got - want) / np.abs(want)) < 1e-6


def test_parameter_polynomial_reproduces_values():
    qc = quarter_car_1dof(a=1882.0, b=1641.0)
    exc = BaseSine(0.002, 7.6)
    sym = output_spectrum(qc, exc, order=9, params=["a", "b"])
    num = output_spectrum(qc, exc, order=9)
    assert np.max(np.abs(sym.harmonics("transmitted_force") - num.harmonics("transmitted_force"))) < 1e-9
    assert sym.monomials("transmitted_force", harmonic=1, order=3) == ["b", "a^2"]


def test_errors():
    qc = quarter_car_1dof()
    with pytest.raises(ModelError, match="order"):
        output_spectrum(qc, BaseSine(0.01, 7.6), order=0)
    with pytest.raises(ModelError, match="tol"):
        output_spectrum(qc, BaseSine(0.01, 7.6), order=3, tol=2.0)
    with pytest.raises(ExcitationError, match="zero"):
        output_spectrum(qc, BaseSine(0.0, 7.6), order=3)
    with pytest.raises(ModelError, match="unknown output"):
        output_spectrum(qc, BaseSine(0.01, 7.6), order=3, outputs=["nope"])
    spec = output_spectrum(qc, BaseSine(0.01, 7.6), order=3)
    with pytest.raises(ModelError, match="harmonic"):
        spec.amplitude("transmitted_force", harmonic=7)


def _duffing(k2, k3, k4=0.0):
    from ofrf.model import Input, Output, Parameter, PolynomialSystem, Term

    return PolynomialSystem(
        dofs=("y",), mass=1, damping=0.2, stiffness=1, inputs=(Input("u", forcing={"y": 1}),),
        terms=(Term("k2", displacement={"y": 2}), Term("k3", displacement={"y": 3}),
               Term("k4", displacement={"y": 4})),
        outputs=(Output("y", displacement={"y": 1}),),
        parameters=(Parameter("k2", k2), Parameter("k3", k3), Parameter("k4", k4)))


def _rms_err(spec, hb):
    F, G = spec.harmonics("y")[0], hb.harmonics("y")[0]
    H = min(F.size, G.size)
    return float(np.sqrt(np.sum(np.abs(F[:H] - G[:H]) ** 2) / np.sum(np.abs(G[:H]) ** 2)))


@pytest.mark.parametrize(
    "k, amplitude, omega, order, tol, expected",
    [
        ((0.0, 1.0), 0.3, 0.9, 1, 1e-6, "diverging"),          # below the cubic term's degree
        ((1e-7, 1.0), 0.05, 0.8, 2, 1e-6, "diverging"),        # the quadratic order says nothing about the cubic
        ((0.0, 0.01, 1.0), 0.05, 0.8, 3, 1e-6, "diverging"),   # quartic term first contributes at order 4
        ((0.05, 1.0), 0.05, 1.4, 4, 1e-6, "diverging"),        # even orders decay fast, odd ones do not
        ((0.0, 0.01, 1.0), 0.05, 0.8, 9, 1e-9, "diverging"),   # orders in steps of three: order 10 exceeds 8
        ((0.05, 1.0), 0.05, 1.4, 9, 1e-6, "converged"),        # really converged: the error is far below tol
        ((0.05, 1.0), 0.05, 1.4, 7, 1e-6, "converged"),
    ],
)
def test_converged_is_never_claimed_beyond_the_tolerance(k, amplitude, omega, order, tol, expected):
    """Cases where a naive last-two-orders ratio claims convergence: converged only if really within tol
    (the HB solution is the reference), and the really converged cases are claimed."""
    sysd = _duffing(*k)
    exc = Sine(amplitude, omega)
    spec = output_spectrum(sysd, exc, order=order, tol=tol)
    hb = steady_state(sysd, exc, **HB)
    err = _rms_err(spec, hb)
    assert str(spec.status[0]) == expected, spec.message[0]
    if expected == "converged":
        assert err <= tol, (spec.message[0], err)
    else:
        assert err > 0.1 * tol or "raise the order" in spec.message[0]


def test_truncation_estimate_tracks_the_actual_error():
    sysd = _duffing(0.05, 1.0)
    exc = Sine(0.05, 1.4)
    hb = steady_state(sysd, exc, **HB)
    for order in (5, 7, 9):
        spec = output_spectrum(sysd, exc, order=order, tol=1e-6)
        est = spec.convergence["y"].truncation_error[0]
        err = _rms_err(spec, hb)
        assert str(spec.status[0]) == "converged"
        assert err < 10 * est and est < 1e3 * max(err, 1e-16), (order, est, err)
