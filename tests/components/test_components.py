"""Damper laws, fits to the digitised Eberhard et al. curve (thesis eq. 3.7), realisability, export/import."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ofrf.components import EBERHARD_CURVE as CURVE
from ofrf.components import (
    THESIS_CALIBRATION,
    PolynomialDamper,
    check_all,
    compare_orders,
    dissipative,
    fit_damper,
    monotone,
    read_curve,
    read_spline,
    write_csv,
    write_spline,
)
from ofrf.components.io import read_csv
from ofrf.errors import OfrfError

EQ_3_7 = (937.2, 1882.0, 1641.0)  # thesis eq. 3.7


def test_pixel_calibration_matches_the_tabulated_values():
    v, f = read_curve(CURVE)
    vp, fp = read_curve(CURVE, calibration=THESIS_CALIBRATION)
    assert np.max(np.abs(v - vp)) < 5e-4 and np.max(np.abs(f - fp)) < 5e-4  # the table rounds to 3 decimals


@pytest.mark.parametrize("pixels", [False, True])
def test_equation_3_7_reproduced(pixels):
    """Cubic without constant term on [-0.51, 0.51] m/s: each coefficient within 1 % (reference-results.md).

    From the exact pixel conversion: 937.24, 1882.16, 1641.24 (≤ 0.015 %); from the table's rounded values:
    938.17, 1881.93, 1635.99 (0.3 %).
    """
    v, f = read_curve(CURVE, calibration=THESIS_CALIBRATION if pixels else None)
    rep = fit_damper(v, f, order=3, window=(-0.51, 0.51))
    for got, want in zip(rep.coefficients, EQ_3_7):
        assert abs(got / want - 1) < (2e-4 if pixels else 0.005)
    assert rep.points == 32 and rep.shape_ok
    # the window edge matters: the cubic coefficient moves by ~20 % for a 0.01 m/s change of an edge
    assert 0.1 < rep.sensitivity[2] < 0.3
    narrow = fit_damper(v, f, order=3, window=(-0.50, 0.50))  # drops the -0.508 m/s point
    assert abs(narrow.coefficients[2] / EQ_3_7[2] - 1) > 0.03


def test_order_selection_checks_shape_not_only_residual():
    v, f = read_curve(CURVE, calibration=THESIS_CALIBRATION)
    reps = {r.order: r for r in compare_orders(v, f, (2, 3, 4, 5), window=(-0.51, 0.51))}
    assert reps[5].rms < reps[4].rms < reps[3].rms < reps[2].rms  # residual alone would pick order 5
    assert not reps[2].shape_ok and not reps[5].shape_ok  # negative slope near -0.5 m/s
    assert reps[3].shape_ok
    assert any("negative slope" in p for p in reps[5].problems)
    # inflection points inside the window are reported: cubic at -0.38 m/s, quartic at -0.25 m/s
    assert reps[3].inflections == pytest.approx([-0.382], abs=2e-3)
    assert reps[4].inflections == pytest.approx([-0.246], abs=2e-3)
    assert max(reps[4].sensitivity) > 2 * max(reps[3].sensitivity)  # and the quartic is far less robust


def test_thesis_design_rejection_and_pick():
    """(4000, 4000): F_d > 0 on [-0.5, -0.375] m/s (the thesis says [-0.5, -0.4]); (3800, 4000) is dissipative
    but not monotone: negative slope on [-0.466, -0.168] m/s, worst at -0.317 m/s."""
    bad = dissipative(PolynomialDamper.cubic(937.2, 4000.0, 4000.0), (-0.5, 0.5))
    assert not bad.ok and bad.violations[0] == pytest.approx((-0.5, -0.3747), abs=1e-4)
    pick = PolynomialDamper.cubic(937.2, 3800.0, 4000.0)
    d, m = dissipative(pick, (-0.5, 0.5)), monotone(pick, (-0.5, 0.5))
    assert d.ok and d.margin == pytest.approx(34.7, abs=1e-6)
    assert not m.ok and m.worst[0] == pytest.approx(-19 / 60) and m.margin == pytest.approx(937.2 - 3800**2 / 12000)
    assert m.violations[0] == pytest.approx((-0.46559, -0.16774), abs=1e-5)
    fitted = PolynomialDamper.cubic(*EQ_3_7)
    assert all(c.ok for c in check_all(fitted, (-0.5, 0.5)))


def test_parse_and_terms():
    d = PolynomialDamper.parse("937.2*v + 3800*v**2 + 4000*v**3 + 50*v**2*x - 2*(v - x)**2")
    assert d.coefficients[(2, 1)] == 50.0 and d.coefficients[(1, 1)] == 4.0 and d.coefficients[(0, 2)] == -2.0
    assert d.linear_damping() == 937.2 and set(d.nonlinear_terms()) == {(2, 0), (3, 0), (2, 1), (1, 1), (0, 2)}
    v, x = 0.3, -0.02
    h = 1e-6
    assert d.dforce_dv(v, x) == pytest.approx((d.force(v + h, x) - d.force(v - h, x)) / (2 * h), rel=1e-7)
    assert d.dforce_dx(v, x) == pytest.approx((d.force(v, x + h) - d.force(v, x - h)) / (2 * h), rel=1e-6)
    with pytest.raises(OfrfError, match="unknown symbol 'y'"):
        PolynomialDamper.parse("3*y")
    with pytest.raises(OfrfError, match="function calls"):
        PolynomialDamper.parse("exp(v)")


@settings(max_examples=20, deadline=None)
@given(coefs=st.lists(st.floats(-5000, 5000, allow_nan=False), min_size=1, max_size=4))
def test_export_import_round_trips_exactly(tmp_path_factory, coefs):
    d = PolynomialDamper({(k + 1, 0): c for k, c in enumerate(coefs)})
    t = tmp_path_factory.mktemp("io")
    v0, f0 = read_csv(write_csv(d, t / "d.csv", (-0.5, 0.5), points=21))
    v1, f1 = read_spline(write_spline(d, t / "d.spl", (-0.5, 0.5), points=21))
    vv = np.linspace(-0.5, 0.5, 21)
    assert np.array_equal(v0, vv) and np.array_equal(f0, d.force(vv))
    assert np.allclose(v1, vv, rtol=0, atol=1e-15) and np.array_equal(f1, d.force(vv))


def test_bad_files(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("velocity_m_s,force_N\n0.1,abc\n")
    with pytest.raises(OfrfError, match="bad.csv:2: column 'force_N': not a plain decimal number"):
        read_curve(p)
    p.write_text("v,F\n0.1,2\n")
    with pytest.raises(OfrfError, match="column 'velocity_m_s' missing"):
        read_curve(p)
    q = tmp_path / "bad.spl"
    q.write_text("[SPLINE]\n{ velocity force }\n1 2 3\n")
    with pytest.raises(OfrfError, match="bad.spl:3: expected two numbers"):
        read_spline(q)


def test_m2_design_with_dissipative_and_monotone_constraints():
    """Our constrained optimum on (a, b) ∈ [0, 4000]² at Yb = 0.05 m, ω = 7.6 rad/s: realisable, verified, stable.

    Monotonicity of c v + a v² + b v³ needs a² ≤ 3 b c, so the optimum sits on that boundary at b = 4000.
    """
    from ofrf.design import optimize
    from ofrf.excitation import BaseSine
    from ofrf.model import quarter_car_1dof

    def law(a, b):
        return PolynomialDamper.cubic(937.2, a, b)

    cons = {"dissipative": lambda a, b: dissipative(law(a, b), (-0.5, 0.5)).margin,
            "monotone": lambda a, b: monotone(law(a, b), (-0.5, 0.5)).margin}
    res = optimize(quarter_car_1dof(), BaseSine(0.05, 7.6), {"a": (0.0, 4000.0), "b": (0.0, 4000.0)},
                   constraints=cons, seed=0)
    assert str(res.status) == "converged", res.message
    a, b = res.x["a"], res.x["b"]
    assert b == pytest.approx(4000.0, rel=1e-6) and a == pytest.approx(np.sqrt(3 * 937.2 * b), rel=1e-4)
    assert res.margins["dissipative"] > 0 and res.margins["monotone"] > -1e-6
    assert res.solver_disagreement < 1e-4
    # between the thesis's (non-monotone) pick, 1270.43 N, and the fitted damper, 1526.86 N
    assert 1270.43 < res.hb_amplitude < 1526.86


def test_non_polynomial_characteristics():
    from ofrf.components import AsymmetricDamper, PiecewiseLinearDamper, ProgressiveSpring, TableDamper, check_curve

    pl = PiecewiseLinearDamper(knees=(-0.1, 0.1), slopes=(800.0, 3000.0, 1000.0))
    v = np.linspace(-0.5, 0.5, 101)
    assert np.allclose(pl.force(v), np.where(np.abs(v) <= 0.1, 3000 * v,
                                             np.where(v > 0, 300 + 1000 * (v - 0.1), -300 + 800 * (v + 0.1))))
    assert check_curve(pl, (-0.5, 0.5))["monotone"]["ok"]
    digressive_wrong = PiecewiseLinearDamper(knees=(-0.1, 0.1), slopes=(800.0, 3000.0, -100.0))
    c = check_curve(digressive_wrong, (-0.5, 0.5))
    assert not c["monotone"]["ok"] and c["monotone"]["worst"] > 0.1
    asym = AsymmetricDamper(PolynomialDamper.cubic(1500.0, 0.0, 500.0), PolynomialDamper.cubic(600.0, 0.0, 100.0))
    assert float(asym.force(0.2)) == pytest.approx(1500 * 0.2 + 500 * 0.008)
    assert float(asym.force(-0.2)) == pytest.approx(-600 * 0.2 - 100 * 0.008)
    spring = ProgressiveSpring(16812.0, 1e5, gap=0.05, bump_stiffness=2e5, bump_power=2)
    x = np.array([0.03, 0.08, -0.08])
    want = 16812 * x + 1e5 * x**3 + np.sign(x) * 2e5 * np.maximum(np.abs(x) - 0.05, 0) ** 2
    assert np.allclose(spring.force(x), want)
    h = 1e-7
    fd = float((spring.force(0.08 + h) - spring.force(0.08 - h)) / (2 * h))
    assert float(spring.dforce(0.08)) == pytest.approx(fd, rel=1e-6)
    t = TableDamper([-1.0, 0.0, 1.0], [-500.0, 0.0, 900.0], extrapolate="error")
    with pytest.raises(OfrfError, match="outside the table"):
        t.force(1.5)
    with pytest.raises(OfrfError, match="strictly ascending"):
        TableDamper([0.0, 0.0], [1.0, 2.0])


def test_table_damper_from_polynomial_samples_reproduces_its_steady_state():
    """A lookup table sampled from the fitted law, taken to the solvers through its cubic fit (error stated),
    gives the same transmitted force as the law itself."""
    from ofrf.components import TableDamper, quarter_car_with
    from ofrf.excitation import BaseSine
    from ofrf.solve import steady_state

    law = PolynomialDamper.cubic(*EQ_3_7)
    vv = np.linspace(-1.0, 1.0, 201)
    table = TableDamper(vv, law.force(vv))
    rep = table.to_polynomial(3, (-1.0, 1.0))
    assert rep.rms < 1e-3 * float(np.abs(law.force(vv)).max())
    exc = BaseSine(0.05, 7.6)
    a = steady_state(quarter_car_with(law), exc).amplitude("transmitted_force")[0]
    b = steady_state(quarter_car_with(rep.damper), exc).amplitude("transmitted_force")[0]
    assert a == pytest.approx(1526.859773, rel=1e-8)  # table 3.1's fitted damper, pinned
    assert abs(b - a) < 1e-5 * a


def test_quarter_car_with_extra_terms_matches_the_builder():
    from ofrf.components import quarter_car_with
    from ofrf.excitation import BaseSine
    from ofrf.model import quarter_car_1dof
    from ofrf.solve import steady_state

    d = PolynomialDamper.parse("937.2*v + 1882*v**2 + 1641*v**3 + 300*v**2*x")
    exc = BaseSine(0.03, 7.6)
    got = steady_state(quarter_car_with(d), exc).amplitude("transmitted_force")[0]
    want = steady_state(quarter_car_1dof(a=1882.0, b=1641.0, extra_terms={"e": (2, 1, 300.0)}), exc)
    assert got == pytest.approx(want.amplitude("transmitted_force")[0], rel=1e-12)


def _pieces_eval(curve, z):
    out = np.full(z.shape, np.nan)
    for lo, hi, P in curve.pieces():
        m = (z >= lo) & (z < hi)
        out[m] = P(z[m])
    return out


def test_pieces_reproduce_every_characteristic():
    from ofrf.components import AsymmetricDamper, PiecewiseLinearDamper, ProgressiveSpring, TableDamper

    z = np.linspace(-1.5, 1.5, 3001)
    vv = np.linspace(-1.0, 1.0, 41)
    curves = [
        AsymmetricDamper(PolynomialDamper.cubic(1500.0, 0.0, 500.0), PolynomialDamper.cubic(600.0, 0.0, 100.0)),
        PiecewiseLinearDamper(knees=(-0.3, -0.1, 0.1, 0.4), slopes=(500.0, 800.0, 3000.0, 1000.0, 400.0)),
        TableDamper(vv, PolynomialDamper.cubic(*EQ_3_7).force(vv) + 30 * np.sin(5 * vv)),
        TableDamper(vv, PolynomialDamper.cubic(*EQ_3_7).force(vv), extrapolate="constant"),
        ProgressiveSpring(16812.0, 1e5, gap=0.05, bump_stiffness=2e5, bump_power=2),
    ]
    for c in curves:
        f = c.force(z)
        assert np.max(np.abs(_pieces_eval(c, z) - f)) < 1e-9 * np.max(np.abs(f)), type(c).__name__


def test_table_damper_enters_the_solvers_exactly():
    """A lookup table sampled from the fitted law (201 points) gives the law's steady state (to the PCHIP
    interpolation error), by harmonic balance and by the time domain."""
    from ofrf.components import TableDamper, quarter_car_with
    from ofrf.excitation import BaseSine
    from ofrf.solve import steady_state

    law = PolynomialDamper.cubic(*EQ_3_7)
    vv = np.linspace(-1.0, 1.0, 201)
    qt = quarter_car_with(TableDamper(vv, law.force(vv)))
    exc = BaseSine(0.05, 7.6)
    hb = steady_state(qt, exc)
    td = steady_state(qt, exc, method="time", tol=1e-10, steps_per_period=256)
    want = 1526.859773  # the polynomial law's steady state (table 3.1), pinned elsewhere
    assert str(hb.status[0]) == "converged" and str(td.status[0]) == "converged"
    assert abs(hb.amplitude("transmitted_force")[0] / want - 1) < 1e-6
    assert abs(td.amplitude("transmitted_force")[0] / hb.amplitude("transmitted_force")[0] - 1) < 1e-6


@pytest.mark.parametrize("kind", ["knee", "asymmetric"])
def test_non_smooth_dampers_hb_against_time_domain(kind):
    from ofrf.components import AsymmetricDamper, PiecewiseLinearDamper, quarter_car_with
    from ofrf.excitation import BaseSine
    from ofrf.solve import steady_state

    curve = (PiecewiseLinearDamper(knees=(-0.1, 0.1), slopes=(800.0, 3000.0, 1000.0)) if kind == "knee" else
             AsymmetricDamper(PolynomialDamper.cubic(1500.0, 0.0, 500.0), PolynomialDamper.cubic(600.0, 0.0, 100.0)))
    q = quarter_car_with(curve)
    exc = BaseSine(0.05, 7.6)
    hb = steady_state(q, exc, harmonic_tol=1e-7)  # kinks: harmonics decay slowly, the default 1e-9 needs H > 64
    td = steady_state(q, exc, method="time", tol=1e-10, steps_per_period=512)
    assert str(hb.status[0]) == "converged" and str(td.status[0]) == "converged"
    a, b = hb.amplitude("transmitted_force")[0], td.amplitude("transmitted_force")[0]
    assert abs(a / b - 1) < 1e-5


def test_windowed_terms_are_validated_and_refused_by_the_volterra_engine():
    from ofrf.components import PiecewiseLinearDamper, quarter_car_with
    from ofrf.errors import ModelError
    from ofrf.model import Term
    from ofrf.volterra import gfrf

    with pytest.raises(ModelError, match="kind must be"):
        Term(1.0, velocity={"x": 1}, window=("x", "speed", 0.0, 1.0))
    with pytest.raises(ModelError, match="lo < hi"):
        Term(1.0, velocity={"x": 1}, window=("x", "velocity", 1.0, 0.0))
    q = quarter_car_with(PiecewiseLinearDamper(knees=(-0.1, 0.1), slopes=(800.0, 3000.0, 1000.0)))
    with pytest.raises(ModelError, match="piecewise"):
        gfrf(q, [7.6, 7.6, -7.6])


def test_windowed_model_saves_and_loads(tmp_path):
    from ofrf.components import TableDamper, quarter_car_with
    from ofrf.excitation import BaseSine
    from ofrf.files import load_model, save_model
    from ofrf.solve import steady_state

    vv = np.linspace(-1.0, 1.0, 11)
    q = quarter_car_with(TableDamper(vv, PolynomialDamper.cubic(*EQ_3_7).force(vv)))
    path = save_model(q, tmp_path / "table.toml", excitation=BaseSine(0.03, 7.6))
    back, exc = load_model(path)
    assert [t.window for t in back.terms] == [t.window for t in q.terms]
    # (a table's kinks make the harmonics decay slowly: 1e-9 is out of reach within 64 harmonics, and a
    # failed point holds no numbers)
    ra, rb = steady_state(q, exc, harmonic_tol=1e-7), steady_state(back, exc, harmonic_tol=1e-7)
    assert ra.status[0].value == rb.status[0].value == "converged"
    a = ra.amplitude("transmitted_force")[0]
    assert rb.amplitude("transmitted_force")[0] == pytest.approx(a, rel=1e-12)
    text = path.read_text()
    assert 'lo = "-inf"' in text
    bad = text.replace('lo = "-inf"', 'lo = "minus infinity"', 1)
    (tmp_path / "bad.toml").write_text(bad)
    with pytest.raises(OfrfError, match="window"):
        load_model(tmp_path / "bad.toml")
