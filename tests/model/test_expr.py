"""Whitelisted expression parser."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ofrf.errors import ExpressionError
from ofrf.model.expr import BinaryOp, Negate, Number, Symbol, as_expr, parse_expression


@pytest.mark.parametrize(
    "text, expected",
    [
        ("1 + 2*3", 7.0),
        ("2**3**2", 512.0),  # right associative
        ("-2**2", -4.0),  # unary minus binds looser than **
        ("(-2)**2", 4.0),
        ("2**-1", 0.5),
        ("a*b**3", 2.0 * (-0.5) ** 3),
        ("3*a*b**2", 3 * 2.0 * 0.25),
        ("-(a + b)*c", -(2.0 - 0.5) * 4.0),
        ("a - b - c", 2.0 + 0.5 - 4.0),
        ("a / b / c", 2.0 / -0.5 / 4.0),
        ("1e-3 * c", 4e-3),
        (".5 + 1.", 1.5),
        ("+a", 2.0),
    ],
)
def test_evaluate(text, expected):
    e = parse_expression(text)
    assert float(e.evaluate({"a": 2.0, "b": -0.5, "c": 4.0})) == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("sin(a)", "function calls are not allowed"),
        ("__import__(os)", "function calls are not allowed"),
        ("__import__('os')", "unexpected character"),
        ("a.real", "attributes"),
        ("a^2", "use ** for powers"),
        ("a; b", "unexpected character ';'"),
        ("", "empty"),
        ("(a + b", "missing ')'"),
        ("a +", "unexpected end"),
        ("a b", "unexpected 'b'"),
        ("a[0]", "attributes and indexing"),
        ("lambda: 1", "unexpected character ':'"),
        ("'x'", "unexpected character"),
    ],
)
def test_rejects(text, fragment):
    with pytest.raises(ExpressionError) as info:
        parse_expression(text)
    msg = str(info.value)
    assert fragment in msg
    assert "\n" not in msg


def test_rejects_non_string_and_deep_nesting():
    with pytest.raises(ExpressionError):
        parse_expression(3)  # type: ignore[arg-type]
    with pytest.raises(ExpressionError, match="nested too deeply"):
        parse_expression("(" * 200 + "a" + ")" * 200)
    with pytest.raises(ExpressionError, match="longer than"):
        parse_expression("a+" * 2000 + "a")


def test_missing_symbol_and_non_finite():
    with pytest.raises(ExpressionError, match="no value for parameter 'q'"):
        parse_expression("2*q").evaluate({})
    with pytest.raises(ExpressionError, match="not finite"):
        parse_expression("1/a").evaluate({"a": 0.0})
    with pytest.raises(ExpressionError, match="not finite"):
        parse_expression("a**0.5").evaluate({"a": -1.0})


def test_vectorised_evaluation():
    e = parse_expression("3*a*b")
    out = e.evaluate({"a": np.array([1.0, 2.0]), "b": 2.0})
    np.testing.assert_array_equal(out, [6.0, 12.0])


def test_symbols_and_constants():
    assert parse_expression("3*a*b**2 + a").symbols() == {"a", "b"}
    assert parse_expression("2*3").is_constant
    assert as_expr(2).evaluate({}) == 2.0
    with pytest.raises(ExpressionError):
        as_expr(True)
    with pytest.raises(ExpressionError):
        as_expr([1])


def test_operator_building_and_sympy():
    import sympy

    a, b = Symbol("a"), Symbol("b")
    e = 3 * a * b**2 - a / 2 + (-b)
    sa, sb = sympy.symbols("a b", real=True)
    assert sympy.simplify(e.to_sympy() - (3 * sa * sb**2 - sa / 2 - sb)) == 0
    assert float(e.evaluate({"a": 1.0, "b": 2.0})) == pytest.approx(12 - 0.5 - 2)


# -- printing round trip ------------------------------------------------------
_leaf = st.one_of(
    st.sampled_from([Symbol("a"), Symbol("b"), Symbol("c")]),
    st.floats(min_value=-5, max_value=5, allow_nan=False).map(lambda v: Number(round(v, 3))),
)


def _extend(children):
    return st.one_of(
        st.tuples(st.sampled_from(["+", "-", "*", "/"]), children, children).map(lambda t: BinaryOp(*t)),
        st.tuples(children, st.integers(0, 3)).map(lambda t: BinaryOp("**", t[0], Number(t[1]))),
        children.map(Negate),
    )


@settings(max_examples=300, deadline=None)
@given(st.recursive(_leaf, _extend, max_leaves=12))
def test_print_parse_round_trip(e):
    vals = {"a": 1.3, "b": -0.7, "c": 2.1}
    with np.errstate(all="ignore"):
        v1 = np.asarray(e._eval(vals), dtype=float)
    text = str(e)
    e2 = parse_expression(text)
    with np.errstate(all="ignore"):
        v2 = np.asarray(e2._eval(vals), dtype=float)
    if math.isfinite(float(v1)) and abs(float(v1)) < 1e12:
        assert float(v2) == pytest.approx(float(v1), rel=1e-12, abs=1e-12), text
