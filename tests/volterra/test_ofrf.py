"""Analytic OFRF and parametric characteristics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ofrf.errors import ModelError
from ofrf.excitation import BaseSine, Sine
from ofrf.model import quarter_car_1dof, sdof_nondimensional
from ofrf.solve import steady_state
from ofrf.surrogate import Surrogate
from ofrf.volterra import OFRF, AnalyticOFRF, analytic_ofrf, parametric_characteristics

HB = {"method": "hb", "tol": 1e-13, "harmonic_tol": 1e-14}


@pytest.fixture(scope="module")
def m1_ofrf():
    m1 = sdof_nondimensional(xi=0.2, form="ab", a=0.001, b=-0.5)
    return m1, analytic_ofrf(m1, Sine(0.2, 1.0), params=["a", "b"], order=7)


def test_m1_ab_order7_term_structure(m1_ofrf):
    _, o = m1_ofrf
    by_order: dict[int, list[str]] = {}
    for t in o.terms:
        by_order.setdefault(t.order, []).append(t.text(o.params))
    assert sorted(by_order) == [1, 3, 5, 7]
    assert by_order[1] == ["1"]
    assert by_order[3] == ["a", "a*b", "a*b^2", "a*b^3"]
    assert by_order[5] == ["a^2"] + ["a^2*b" + (f"^{j}" if j > 1 else "") for j in range(1, 7)]
    assert len(by_order[7]) == 10 and all(s.startswith("a^3") for s in by_order[7])
    # the order-3 force kernel of a(y' + b y)^3 is a Π(s_i + b) H1y(ω_i); at (jΩ, jΩ, -jΩ), Ω = 1,
    # Π(s_i + b) = b^3 + j b^2 + b + j: the coefficients of a b^k are in the ratios j : 1 : j : 1
    c3 = [t.coefficient for t in o.terms if t.order == 3]
    assert abs(c3[1] / c3[0] - (-1j)) < 1e-12
    assert abs(c3[2] / c3[1] - 1j) < 1e-12
    assert abs(c3[3] / c3[2] - (-1j)) < 1e-12
    pc = parametric_characteristics(sdof_nondimensional(form="ab"), order=7, harmonic=1)
    assert [tuple(t.monomial) for t in o.terms if t.order == 7] == list(pc.by_order[7])


@pytest.mark.parametrize("a, b", [(0.001, -0.5), (0.0005, -0.9), (0.002, 0.0)])
def test_m1_ab_ofrf_matches_hb_at_small_parameters(m1_ofrf, a, b):
    m1, o = m1_ofrf
    assert str(o.check(a=a, b=b).status[0]) == "converged"
    hb = steady_state(m1.with_values(a=a, b=b), Sine(0.2, 1.0), **HB)
    want = hb.harmonics("transmitted_force")[0, 1]
    assert abs(o(a=a, b=b) - want) < 1e-6 * abs(want)
    assert abs(o.amplitude(a=a, b=b) - hb.amplitude("transmitted_force")[0]) < 1e-6 * abs(2 * want)


def test_vectorised_call_and_gradient(m1_ofrf):
    _, o = m1_ofrf
    a = np.linspace(0, 0.002, 5)[:, None]
    b = np.linspace(-1, 0, 4)[None, :]
    F = o(a=a, b=b)
    assert F.shape == (5, 4)
    assert F[2, 1] == pytest.approx(o(a=a[2, 0], b=b[0, 1]), rel=1e-14)
    g = o.gradient(a=a, b=b)
    h = 1e-7
    fd_a = (o(a=a + h, b=b) - o(a=a - h, b=b)) / (2 * h)
    fd_b = (o(a=a, b=b + h) - o(a=a, b=b - h)) / (2 * h)
    # NaN exactly where the series does not converge (value and gradient alike)
    ok = np.asarray(o.check(a=a, b=b).status, dtype=object).reshape(F.shape) == "converged"
    assert ok.sum() >= 15 and np.array_equal(np.isfinite(F), ok) and np.array_equal(np.isfinite(g["a"]), ok)
    assert np.nanmax(np.abs(g["a"] - fd_a)) < 1e-6 * np.nanmax(np.abs(g["a"]))
    assert np.nanmax(np.abs(g["b"] - fd_b)) < 1e-5 * np.nanmax(np.abs(g["b"])) + 1e-12


def test_divergence_is_flagged_and_never_silent():
    qc = quarter_car_1dof(a=1882.0, b=1641.0)
    o = analytic_ofrf(qc, BaseSine(0.05, 7.6), params=["a", "b"], order=9)
    assert str(o.status) == "diverging" and "diverges" in o.message
    weak = analytic_ofrf(qc, BaseSine(0.002, 7.6), params=["a", "b"], order=11)
    assert str(weak.status) == "converged"
    # the same polynomial checked at a larger damper: the diagnostic follows the parameters
    assert str(weak.check(a=40 * 1882.0, b=40 * 1641.0).status[0]) == "diverging"


def test_m2_ofrf_against_hb():
    qc = quarter_car_1dof(a=1882.0, b=1641.0)
    exc = BaseSine(0.002, 7.6)
    o = analytic_ofrf(qc, exc, params=["a", "b"], order=11, output="transmitted_force")
    for a, b in [(1882.0, 1641.0), (500.0, 3000.0), (0.0, 0.0)]:
        hb = steady_state(qc.with_values(a=a, b=b), exc, **HB)
        want = hb.harmonics("transmitted_force")[0, 1]
        assert abs(o(a=a, b=b) - want) < 1e-6 * abs(want)
    mean = analytic_ofrf(qc, exc, params=["a", "b"], order=10, output="relative_displacement", harmonic=0)
    hb = steady_state(qc, exc, **HB)
    assert abs(mean().real - hb.mean("relative_displacement")[0]) < 1e-6 * abs(hb.mean("relative_displacement")[0])
    assert all(t.monomial[0] % 2 == 1 for t in mean.terms)  # the mean is odd in a (the even part of the damper)


def test_table_latex_json(m1_ofrf):
    _, o = m1_ofrf
    table = o.to_table()
    assert table.splitlines()[0].startswith("| order | monomial")
    assert len(table.splitlines()) == 2 + len(o.terms)
    tex = o.to_latex()
    assert tex.startswith(r"F(j\omega) = (") and r"a b^{3}" in tex
    d = json.loads(o.to_json())
    assert d["params"] == ["a", "b"] and len(d["terms"]) == len(o.terms) and d["status"] == "converged"


def test_analytic_ofrf_is_a_surrogate_and_reads_back_with_its_convergence_check():
    """The JSON of an analytic OFRF gives an AnalyticOFRF again: NaN where the series diverges, like the original."""
    qc = quarter_car_1dof(a=1882.0, b=1641.0)
    o = analytic_ofrf(qc, BaseSine(0.002, 7.6), params=["a", "b"], order=11)
    assert isinstance(o, OFRF) and isinstance(o, Surrogate)
    back = OFRF.from_dict(json.loads(o.to_json()))
    assert type(back) is AnalyticOFRF and back.terms == o.terms
    a, b = np.array([1882.0, 40 * 1882.0]), np.array([1641.0, 40 * 1641.0])
    F, G = o(a=a, b=b), back(a=a, b=b)
    assert np.isfinite(F[0]) and F[0] == G[0] and np.isnan(F[1]) and np.isnan(G[1])
    assert str(back.check(a=a[1], b=b[1]).status[0]) == "diverging"
    with pytest.raises(ModelError, match="AnalyticOFRF"):  # the base class cannot pose as an analytic OFRF
        OFRF(**{k: getattr(o, k) for k in ("params", "terms", "output", "harmonic", "frequency", "source",
                                           "defaults", "status", "message")})


def test_characteristics_m1_xi_form():
    pc = parametric_characteristics(sdof_nondimensional(), order=7)
    for k in range(4):
        monos = pc.by_order[2 * k + 1]
        assert all(sum(m) == k for m in monos)
        assert len(monos) == {0: 1, 1: 4, 2: 10, 3: 20}[k]  # all degree-k monomials of 4 parameters
        assert pc.by_order.get(2 * k + 2, ()) == ()
    assert len(pc.all()) == 35


def test_characteristics_m2():
    pc = parametric_characteristics(quarter_car_1dof(), order=5, params=["a", "b"])
    assert pc.strings(2) == ["a"] and pc.strings(3) == ["b", "a^2"] and pc.strings(4) == ["a*b", "a^3"]
    assert pc.to_dict()["by_order"]["5"] == ["b^2", "a^2*b", "a^4"]


def test_errors(m1_ofrf):
    _, o = m1_ofrf
    with pytest.raises(ModelError, match="unknown OFRF parameter"):
        o(c=1.0)
    with pytest.raises(ModelError, match="finite"):
        o(a=np.inf)
    qc = quarter_car_1dof(a=1.0)
    with pytest.raises(ModelError, match="one excitation point"):
        analytic_ofrf(qc, BaseSine(0.01, [5.0, 6.0]), order=3)
    with pytest.raises(ModelError, match="occurs in"):
        analytic_ofrf(qc, BaseSine(0.01, 5.0), params=["k"], order=3)


def test_singular_combination_frequency_makes_the_ofrf_ill_conditioned():
    from ofrf.model import Input, Output, Parameter, PolynomialSystem, Term

    free = PolynomialSystem(dofs=("y",), mass=1.0, damping=0.2, stiffness=0.0, inputs=(Input("u", forcing={"y": 1}),),
                            terms=(Term("g", velocity={"y": 2}),), outputs=(Output("y", displacement={"y": 1}),),
                            parameters=(Parameter("g", 1.0),))
    o = analytic_ofrf(free, Sine(0.05, 1.0), order=5, harmonic=0)
    assert str(o.status) == "ill-conditioned"


def test_default_params_leave_out_parameters_of_the_linear_part():
    from ofrf.model import Input, Output, Parameter, PolynomialSystem, Term

    s = PolynomialSystem(dofs=("y",), mass=1.0, damping="c", stiffness=1.0, inputs=(Input("u", forcing={"y": 1}),),
                         terms=(Term("c*g", velocity={"y": 3}),), outputs=(Output("y", displacement={"y": 1}),),
                         parameters=(Parameter("c", 0.2), Parameter("g", 0.01)))
    o = analytic_ofrf(s, Sine(0.05, 1.0), order=5)
    assert o.params == ("g",)
    assert parametric_characteristics(s, order=3).params == ("g",)


@pytest.mark.parametrize("harmonic", [1.5, "x", None, -1])
def test_bad_harmonic_is_a_clear_error(harmonic):
    with pytest.raises(ModelError, match="harmonic"):
        analytic_ofrf(quarter_car_1dof(a=1.0), BaseSine(0.01, 7.6), order=3, harmonic=harmonic)
    if harmonic is not None:  # None means every order for the characteristics
        with pytest.raises(ModelError, match="harmonic"):
            parametric_characteristics(quarter_car_1dof(a=1.0), order=3, harmonic=harmonic)


def test_cost_guard():
    from ofrf.excitation import Multitone
    from ofrf.volterra import output_spectrum

    with pytest.raises(ModelError, match="too costly"):
        output_spectrum(sdof_nondimensional(), Sine(0.01, 1.0), order=40, params=["xi1", "xi2", "xi3", "xi4"])
    with pytest.raises(ModelError, match="too costly"):
        output_spectrum(quarter_car_1dof(a=1.0), Multitone([0.01] * 3, [1.0, 2.0, 3.0]), order=17)
