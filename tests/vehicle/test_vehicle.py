"""Vehicle ride models against hand-written closed forms; ISO 2631-1 weightings against the standard's table."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf import Sine, steady_state
from ofrf.errors import OfrfError
from ofrf.vehicle import (
    VehicleGeometry,
    crest_factor,
    full_car,
    half_car,
    modal_frequencies,
    quarter_car_2dof,
    vdv,
    weight_signal,
    weighted_rms,
    weighting_response,
)

MS, MU, KS, CS, KT = 502.5, 29.2, 129.8e3, 1000.0, 310e3


def test_quarter_car_modal_frequencies_closed_form():
    # det(K - w² M) = 0 for M = diag(ms, mu), K = [[ks, -ks], [-ks, ks + kt]]: a quadratic in w²
    a, b, c = MS * MU, -(MS * (KS + KT) + MU * KS), KS * KT
    w2 = np.sort(np.roots([a, b, c]).real)
    exact = np.sqrt(w2) / (2 * np.pi)
    f = modal_frequencies(quarter_car_2dof())
    np.testing.assert_allclose(f, exact, rtol=1e-12)
    assert f[0] == pytest.approx(2.1, abs=0.06) and f[1] == pytest.approx(19.6, abs=0.1)  # issue's ≈ values


def test_quarter_car_linear_transmissibility_equals_closed_form():
    w = np.array([2.0, 13.5, 40.0, 123.0, 300.0])
    qc = quarter_car_2dof()
    res = steady_state(qc, Sine(0.01, w, input="zr"))
    for i, wi in enumerate(w):
        s = 1j * wi
        Z = np.array([[MS * s**2 + CS * s + KS, -CS * s - KS], [-CS * s - KS, MU * s**2 + CS * s + KS + KT]])
        zs, zu = np.linalg.solve(Z, np.array([0.0, KT]))  # per unit road amplitude
        zr = 1.0
        expect = {"body_acceleration": s**2 * zs, "stroke": zs - zu, "tyre_force": KT * (zr - zu),
                  "suspension_force": (KS + CS * s) * (zs - zu)}
        for name, h in expect.items():
            # Sine: u = A sin(wt) = A/(2j) e^{jwt} + c.c. → harmonic 1 = H · A/(2j)
            got = res.output_harmonics[name][i, 1]
            assert abs(got / (h * 0.01 / 2j) - 1) < 1e-9, (name, wi)


def _full_car_matrices(g, ms=2010.0, iyy=2280.0, ixx=1060.0, arb=(0.0, 0.0)):
    """Independent assembly of the 7-dof matrices from the equations of motion."""
    n = 7
    M = np.diag([ms, iyy, ixx, MU, MU, MU, MU])
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    pos = {"fl": (g.cg_to_front, g.track_front / 2), "fr": (g.cg_to_front, -g.track_front / 2),
           "rl": (-g.cg_to_rear, g.track_rear / 2), "rr": (-g.cg_to_rear, -g.track_rear / 2)}
    G = {}
    for i, (c, (x, y)) in enumerate(pos.items()):
        v = np.zeros(n)
        v[:3] = [1.0, x, y]
        v[3 + i] = -1.0
        G[c] = v
        K += KS * np.outer(v, v)
        C += CS * np.outer(v, v)
        K[3 + i, 3 + i] += KT
    for (left, right), k in zip((("fl", "fr"), ("rl", "rr")), arb):
        h = G[left] - G[right]
        K += k * np.outer(h, h)
    return M, C, K, G


@pytest.mark.parametrize("arb", [(0.0, 0.0), (25e3, 12e3)])
def test_full_car_linear_transmissibility_equals_closed_form(arb):
    g = VehicleGeometry(wheelbase=2.9, cg_to_front=1.3, track_front=1.6, track_rear=1.58)
    car = full_car(geometry=g, anti_roll=arb)
    M, C, K, G = _full_car_matrices(g, arb=arb)
    np.testing.assert_allclose(car.numeric().K[0], K, rtol=1e-12, atol=1e-6)
    w = np.array([3.0, 13.5, 18.0, 60.0, 123.0])
    res = steady_state(car, Sine(0.01, w, input="zr_fl"))
    for i, wi in enumerate(w):
        s = 1j * wi
        f = np.zeros(7, dtype=complex)
        f[3] = KT  # the road under the front-left wheel
        q = np.linalg.solve(M * s**2 + C * s + K, f)
        expect = {"body_acceleration": s**2 * q[0], "pitch_acceleration": s**2 * q[1],
                  "roll_acceleration": s**2 * q[2], "stroke_fl": G["fl"] @ q, "stroke_rr": G["rr"] @ q,
                  "tyre_force_fl": KT * (1.0 - q[3]), "tyre_force_rr": -KT * q[6],
                  "body_acceleration_fr": s**2 * (q[0] + q[1] * 1.3 - q[2] * 0.8)}
        for name, h in expect.items():
            got = res.output_harmonics[name][i, 1]
            assert abs(got - h * 0.01 / 2j) <= 1e-9 * abs(h * 0.01 / 2j), (name, wi)
    ev = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real)) / (2 * np.pi)
    np.testing.assert_allclose(modal_frequencies(car), ev, rtol=1e-9)


def test_half_car_and_shared_damper_parameters():
    hc = half_car()
    f = modal_frequencies(hc)
    assert len(f) == 4 and f[0] == pytest.approx(2.14, abs=0.02)
    fc = full_car(damper="1000*v + 1882*v**2 + 1641*v**3")
    names = [p.name for p in fc.parameters]
    assert {"a", "b", "cs_f", "cs_r"} <= set(names)  # one law on all corners: one (a, b)
    assert sorted({t.name for t in fc.terms}) == ["damper_fl", "damper_fr", "damper_rl", "damper_rr"]
    split = full_car(damper="1000*v + 1882*v**2", damper_rear="800*v + 100*v**3")
    assert {"a_f", "b_r"} <= {p.name for p in split.parameters}
    assert split.parameter("cs_r").value == 800.0


def test_nonlinear_quarter_car_hb_equals_time_domain():
    qc = quarter_car_2dof(damper="1000*v + 1882*v**2 + 1641*v**3")
    exc = Sine(0.01, 13.5, input="zr")
    hb = steady_state(qc, exc)
    td = steady_state(qc, exc, method="time", tol=1e-10, steps_per_period=512)
    assert hb.status[0].value == "converged" and td.status[0].value == "converged"
    for name in ("body_acceleration", "stroke", "tyre_force"):
        assert td.amplitude(name)[0] == pytest.approx(hb.amplitude(name)[0], rel=1e-5)


@pytest.mark.parametrize("bad,match", [
    (lambda: VehicleGeometry(wheelbase=2.0, cg_to_front=2.5), "cg_to_front"),
    (lambda: VehicleGeometry(track_front=-1.0), "geometry.track_front"),
    (lambda: quarter_car_2dof(damper="5 + 1000*v"), "constant force"),
    (lambda: quarter_car_2dof(damper="1000*v + 500*x"), "spring"),
    (lambda: full_car(stiffness=(1e5, 2e5, 3e5)), "stiffness"),
    (lambda: quarter_car_2dof(sprung_mass=0.0), "sprung_mass"),
])
def test_bad_vehicle_input(bad, match):
    with pytest.raises(OfrfError, match=match):
        bad()


# ---------------------------------------------------------------------------
# ISO 2631-1 / BS 6841 weightings and metrics
# ---------------------------------------------------------------------------
WK_TABLE = {1.0: 0.482, 4.0: 0.967, 6.3: 1.054, 12.5: 0.902, 80.0: 0.132}   # ISO 2631-1 table 3 (issue list)
WD_TABLE = {0.5: 0.853, 1.0: 1.011, 2.0: 0.890, 4.0: 0.512}               # ISO 2631-1 table 3


@pytest.mark.parametrize("name,table", [("Wk", WK_TABLE), ("Wd", WD_TABLE)])
def test_weightings_match_the_standard(name, table):
    for f, v in table.items():
        assert abs(abs(weighting_response(name, f)) / v - 1) < 0.005, (name, f)


def test_weighted_rms_vdv_crest_of_sines_closed_form():
    """Whole periods of a sine, weighted in the frequency domain over the record as one period (``fft``)."""
    fs, T = 1000.0, 8.0
    t = np.arange(int(fs * T)) / fs
    A, f = 2.0, 4.0
    a = A * np.sin(2 * np.pi * f * t)
    w = abs(weighting_response("Wk", f))
    assert weighted_rms(a, fs, "Wk", method="fft") == pytest.approx(w * A / np.sqrt(2), rel=1e-9)
    # VDV = (∫ (wA sin)^4 dt)^(1/4) = w A (3T/8)^(1/4) over whole periods
    assert vdv(a, fs, "Wk", method="fft") == pytest.approx(w * A * (3 * T / 8) ** 0.25, rel=1e-9)
    assert vdv(a, fs, None) == pytest.approx(A * (3 * T / 8) ** 0.25, rel=1e-9)
    assert vdv(np.tile(a, 2), fs, None) == pytest.approx(A * (3 * 2 * T / 8) ** 0.25, rel=1e-9)  # grows as T^¼
    assert crest_factor(a, fs, "Wk", method="fft") == pytest.approx(np.sqrt(2), rel=1e-4)  # peak between samples: ≤ 1e-4
    batch = np.stack([a, 0.5 * a])
    np.testing.assert_allclose(weighted_rms(batch, fs, "Wd", method="fft"), abs(weighting_response("Wd", f)) * A / np.sqrt(2)
                               * np.array([1.0, 0.5]), rtol=1e-9)
    with pytest.raises(OfrfError, match="unknown weighting"):
        weighted_rms(a, fs, "Wz")
    with pytest.raises(OfrfError, match="NaN"):
        vdv(np.array([1.0, np.nan, 2.0]), fs)
    with pytest.raises(OfrfError, match="fs"):
        vdv(a, -1.0)
    with pytest.raises(OfrfError, match="method"):
        vdv(a, fs, method="iir")
    with pytest.raises(OfrfError, match="method='padded'"):
        vdv(a, 500.0, method="filter")


@pytest.mark.parametrize("fs,top,tol", [(1000.0, 10.0, 3.4e-4), (1000.0, 20.0, 1.4e-3), (2000.0, 20.0, 4.5e-4)])
def test_the_time_domain_weighting_filters_follow_the_analogue_response(fs, top, tol):
    from scipy.signal import sosfreqz

    from ofrf.vehicle import WEIGHTINGS

    f = np.geomspace(0.1, top, 200)
    for name in WEIGHTINGS:
        _, h = sosfreqz(WEIGHTINGS[name].sos(fs), worN=f, fs=fs)
        exact = weighting_response(name, f)
        assert np.abs(h / exact - 1).max() < tol, name  # complex: magnitude and phase


def test_a_record_that_is_not_periodic_is_weighted_without_wrap_around():
    """A 4-Hz sine from rest for 20 s; the last 29.2 periods are the window. Weighting the whole record from
    rest (causal filter, or zero-padded linear filtering) and then cutting the window gives the steady
    weighted sine's VDV; weighting the window alone by FFT, as if it were one period, does not."""
    fs, f, A = 1000.0, 4.0, 2.0
    t = np.arange(int(20 * fs)) / fs
    a = A * np.sin(2 * np.pi * f * t)
    win = t >= 20 - 7.3
    W = weighting_response("Wk", f)
    steady = np.abs(W) * A * np.sin(2 * np.pi * f * t[win] + np.angle(W))
    exact = vdv(steady, fs, None)
    filt, padded = (vdv(weight_signal(a, fs, "Wk", method=m)[win], fs, None) for m in ("filter", "padded"))
    assert filt == pytest.approx(exact, rel=5e-4)
    assert padded == pytest.approx(exact, rel=1e-6)
    circular = vdv(a[win], fs, "Wk", method="fft")
    assert abs(circular / exact - 1) > 1e-3  # the wrap-around error
    assert crest_factor(weight_signal(a, fs, "Wk")[win], fs, None) == pytest.approx(crest_factor(steady, fs, None),
                                                                                    rel=5e-4)
    assert weight_signal(a, 200.0, "Wk").shape == a.shape  # auto: padded below 1 kHz
