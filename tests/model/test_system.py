"""PolynomialSystem construction, validation and numeric evaluation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ofrf.errors import ModelError
from ofrf.model import (
    Input,
    Output,
    Parameter,
    PolynomialSystem,
    Term,
    quarter_car_1dof,
    sdof_nondimensional,
)


def duffing(**kw):
    base = dict(
        dofs=("y",), mass=1, damping=0.1, stiffness=1,
        inputs=(Input("u", forcing={"y": 1}),),
        terms=(Term("k3", displacement={"y": 3}),),
        outputs=(Output("y", displacement={"y": 1}),),
        parameters=(Parameter("k3", 0.5),),
    )
    base.update(kw)
    return PolynomialSystem(**base)


def test_with_values_is_a_new_frozen_system(m2):
    s2 = m2.with_values(a=1882.0, b=1641.0)
    assert s2 is not m2
    assert m2.parameter_values["a"] == 0.0
    assert s2.parameter_values["a"] == 1882.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        s2.dofs = ("z",)  # type: ignore[misc]


def test_with_values_errors(m2):
    with pytest.raises(ModelError, match=r"unknown parameter 'q' \(parameters: m, k, c, a, b\)"):
        m2.with_values(q=1.0)
    with pytest.raises(ModelError, match="value must be a number"):
        m2.with_values(a="abc")
    with pytest.raises(ModelError, match="mass of dof x must be positive, got -290"):
        m2.with_values(m=-290.0)


@pytest.mark.parametrize(
    "kw, fragment",
    [
        (lambda: dict(terms=(Term("k3", displacement={"y": 1}),)), "total degree 1 is not nonlinear"),
        (lambda: dict(terms=(Term("k3", displacement={"z": 3}),)), "unknown coordinate 'z'"),
        (lambda: dict(terms=(Term("2*q", displacement={"y": 3}),)), "unknown parameter 'q'"),
        (lambda: dict(terms=(Term("k3", displacement={"y": -1, "x": 2}),)), "non-negative integer"),
        (lambda: dict(terms=(Term("k3", displacement={"y": 2.5}),)), "non-negative integer"),
        (lambda: dict(mass=-1), "mass of dof y must be positive"),
        (lambda: dict(mass=[[1, 0]]), "expected an 1x1 matrix"),
        (lambda: dict(damping="cos(1)"), "function calls are not allowed"),
        (lambda: dict(outputs=(Output("y", displacement={"q": 1}),)), "unknown dof 'q'"),
        (lambda: dict(outputs=(Output("y", terms={"spring": 1}),)), "unknown term 'spring'"),
        (lambda: dict(inputs=()), "at least one input"),
        (lambda: dict(inputs=(Input("u"),)), "forces no dof"),
        (lambda: dict(inputs=(Input("u", kind="road", forcing={"y": 1}),)), "kind must be one of"),
        (lambda: dict(dofs=("y", "y")), "duplicate name 'y'"),
        (lambda: dict(parameters=(Parameter("k3", float("nan")),)), "must be finite"),
        (lambda: dict(parameters=(Parameter("3x", 1.0),)), "invalid name"),
    ],
)
def test_validation_messages(kw, fragment):
    with pytest.raises(ModelError) as info:
        duffing(**kw())
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_mass_matrix_checks():
    kw = dict(
        dofs=("a", "b"), damping=[[0, 0], [0, 0]], stiffness=[[1, 0], [0, 1]],
        inputs=(Input("u", forcing={"a": 1}),),
    )
    with pytest.raises(ModelError, match="symmetric"):
        PolynomialSystem(mass=[[1, 0.5], [0, 1]], **kw)
    with pytest.raises(ModelError, match="positive definite"):
        PolynomialSystem(mass=[[1, 2], [2, 1]], **kw)


def test_acts_on_defaults_and_relative_coordinates(two_dof):
    # a force along the relative coordinate acts +1 on zs and -1 on zu
    damper = two_dof.terms[0]
    assert dict((k, float(v.evaluate({}))) for k, v in damper.acts_on) == {"zs": 1.0, "zu": -1.0}
    num = two_dof.numeric()
    np.testing.assert_array_equal(num.W[0], [[1, 0], [0, 1], [1, -1]])
    np.testing.assert_array_equal(num.acts[0, 0], [1, -1])
    with pytest.raises(ModelError, match="acts_on is required"):
        PolynomialSystem(
            dofs=("p", "q"), mass=[[1, 0], [0, 1]], damping=[[0, 0], [0, 0]], stiffness=[[1, 0], [0, 1]],
            inputs=(Input("u", forcing={"p": 1}),),
            terms=(Term(1.0, displacement={"p": 1, "q": 1}),),
        )


def test_numeric_batch_shapes(two_dof):
    num = two_dof.numeric({"a": np.linspace(0, 1, 5), "ks": 1.0e4})
    assert num.size == 5
    assert num.M.shape == (5, 2, 2)
    assert num.forcing.shape == (5, 3, 2, 1)
    assert num.coef.shape == (5, 3)
    np.testing.assert_allclose(num.coef[:, 0], np.linspace(0, 1, 5))
    np.testing.assert_allclose(num.K[:, 0, 0], 1.0e4)
    np.testing.assert_allclose(num.K[:, 1, 1], 1.0e4 + 190000.0)
    np.testing.assert_allclose(num.out_u[:, 2, 0, 0], 190000.0)
    with pytest.raises(ModelError, match="parameter b: 3 values where other parameters have 5"):
        two_dof.numeric({"a": np.zeros(5), "b": np.zeros(3)})
    with pytest.raises(ModelError, match="scalar or a 1-D array"):
        two_dof.numeric({"a": np.zeros((2, 2))})


def test_output_weights_are_one_row_unless_an_output_expression_varies_across_the_batch():
    """M2's transmitted force is k x + c x' + F_d: a batch over the damper's a, b shares one row of output
    weights; a batch over c needs a row per point (and a batch whose c values are all equal does not).
    The output harmonics of a point are the same either way, exactly (the same arithmetic)."""
    from ofrf.excitation import BaseSine
    from ofrf.solve import steady_state

    qc = quarter_car_1dof()
    assert qc.output_parameters == ("k", "c")
    a = np.array([0.0, 1882.0, 1000.0])
    shared = qc.numeric({"a": a, "c": np.full(3, 937.2)})
    per_point = qc.numeric({"a": a, "c": np.array([937.2, 937.2, 1200.0])})
    assert shared.out_q.shape == (1, 5, 1) and shared.out_terms.shape == (1, 5, 2) and shared.coef.shape == (3, 2)
    assert per_point.out_dq.shape == (3, 5, 1) and per_point.out_u.shape == (3, 5, 3, 1)
    np.testing.assert_array_equal(per_point.out_dq[:, 0, 0], [937.2, 937.2, 1200.0])
    assert per_point.take(np.array([2])).out_dq.shape == (1, 5, 1) and shared.take(np.array([0, 2])).size == 2
    exc = BaseSine(0.05, 7.6)
    for method, opts in (("hb", {"harmonics": 7}), ("time", {})):  # (HB: the same truncation for both batches)
        r1 = steady_state(qc, exc, values={"a": a, "c": np.full(3, 937.2)}, method=method, **opts)
        r2 = steady_state(qc, exc, values={"a": a, "c": np.array([937.2, 937.2, 1200.0])}, method=method, **opts)
        for out in qc.output_names:
            np.testing.assert_array_equal(r1.harmonics(out)[:2], r2.harmonics(out)[:2])
        assert r1.converged.all() and r2.converged.all()
        assert abs(r2.harmonics("damper_force")[2, 1]) != abs(r1.harmonics("damper_force")[2, 1])


def test_m1_forms_agree():
    a, b = 2.0, -0.6
    ab = sdof_nondimensional(form="ab", a=a, b=b).numeric()
    xi = sdof_nondimensional(xi1=a, xi2=3 * a * b, xi3=3 * a * b**2, xi4=a * b**3).numeric()
    np.testing.assert_allclose(ab.coef, xi.coef, rtol=1e-15)
    np.testing.assert_array_equal(ab.pd, xi.pd)
    np.testing.assert_array_equal(ab.pv, xi.pv)
    with pytest.raises(ModelError):
        sdof_nondimensional(form="ab", xi1=1.0)
    with pytest.raises(ModelError):
        sdof_nondimensional(a=1.0)


def test_quarter_car_extra_terms_and_natural_frequency():
    qc = quarter_car_1dof(a=1.0, extra_terms={"e": (2, 1, 100.0)})
    assert [t.monomial_str() for t in qc.terms] == ["x'^2", "x'^3", "x'^2*x"]
    assert qc.nonlinear_parameters == ("a", "b", "e")
    assert qc.natural_frequencies()[0] == pytest.approx(np.sqrt(16812 / 290), rel=1e-14)
    with pytest.raises(ModelError, match="extra_terms.e"):
        quarter_car_1dof(extra_terms={"e": (2, 1)})


def test_linear_part_drops_terms(m2):
    lin = m2.with_values(a=5.0).linear()
    assert lin.terms == ()
    assert lin.max_degree == 1
    assert all(o.terms == () for o in lin.outputs)
