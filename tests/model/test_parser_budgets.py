"""Budgets of the expression parser and the model-file reader: no text hangs, exhausts memory or tracebacks.

Every case here once hung, asked for terabytes, raised a ``RecursionError``/``OverflowError`` or read a
wrong number. Each must now give a one-line :class:`~ofrf.errors.OfrfError` within a couple of seconds
(or, for valid text, the right value).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ofrf.errors import ExpressionError, ModelError, OfrfError
from ofrf.model import quarter_car_1dof
from ofrf.model.expr import (
    MAX_DEGREE,
    MAX_DEPTH,
    MAX_EXPANSION_COST,
    Symbol,
    check_expression,
    parse_expression,
)
from ofrf.files import load_model, model_from_dict
from ofrf.model.system import Term

from ..conftest import EXAMPLES, run_cli
from ..helpers import time_limit

M2_TEXT = (EXAMPLES / "m2_quarter_car.toml").read_text()


def one_line_error(call, exc_type=OfrfError, seconds: float = 2.0) -> str:
    """Run ``call()``; it must raise ``exc_type`` with a one-line message within ``seconds``."""
    with time_limit(seconds):
        with pytest.raises(exc_type) as info:
            call()
    msg = str(info.value)
    assert msg and len(msg.splitlines()) == 1, repr(msg)
    return msg


def damper(text):
    from ofrf.components.damper import PolynomialDamper

    return PolynomialDamper.parse(text)


def write_model(tmp_path: Path, text: str, name: str = "model.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# -- 1. huge, non-integer and negative exponents -------------------------------------------------
@pytest.mark.parametrize("law", ["v**1e300", "v**999999", "937.2*v + v**65", "x**1e300", "(v*x)**40",
                                 "v**(1e308*10)", "v**(0*(1e308*10))", "v**-1e300"])
def test_huge_exponent_refused_before_expanding(law):
    msg = one_line_error(lambda: damper(law))
    assert f"maximum degree {MAX_DEGREE}" in msg or "not finite" in msg, msg


@pytest.mark.parametrize("law", ["v**2.5", "v**-1", "v**(1/2)"])
def test_non_integer_or_negative_exponent_in_a_law(law):
    msg = one_line_error(lambda: damper(law), ModelError)
    assert "non-negative integer" in msg


def test_maximum_degree_is_accepted():
    d = damper(f"v**{MAX_DEGREE} + x*v**{MAX_DEGREE - 1}")
    assert d.degree == MAX_DEGREE
    assert float(d.force(1.0, 1.0)) == 2.0


def test_name_in_an_exponent_of_a_name_is_refused():
    # the exponent's value would only be known when expanding: refused at parse time
    msg = one_line_error(lambda: parse_expression("v**n"), ExpressionError)
    assert "exponent" in msg and str(MAX_DEGREE) in msg
    # a constant base may have a name in its exponent (no expansion loop)
    assert float(parse_expression("10**n").evaluate({"n": 2.0})) == 100.0
    assert float(parse_expression("k**0.5").evaluate({"k": 4.0})) == 2.0


def test_huge_exponent_in_check_damper(monkeypatch, capsys):
    with time_limit(5.0):
        code, _, err = run_cli(monkeypatch, capsys, "check-damper", "v**1e300")
    assert code == 2 and f"maximum degree {MAX_DEGREE}" in err and len(err.strip().splitlines()) == 1
    with time_limit(5.0):
        code, _, err = run_cli(monkeypatch, capsys, "check-damper", "v**999999")
    assert code == 2 and f"maximum degree {MAX_DEGREE}" in err


def test_huge_exponent_in_a_study_damper_law():
    from ofrf.studies.models import damper_from_spec

    msg = one_line_error(lambda: damper_from_spec("v**1e300", Path("."), "damper"))
    assert f"maximum degree {MAX_DEGREE}" in msg


def test_huge_exponent_in_a_design_constraint_law(tmp_path):
    from ofrf.studies import load_study
    from ofrf.studies.laws import damper_law

    msg = one_line_error(lambda: damper_law("937.2*v + a*v**1e300", {"a": 1.0}, "study.toml: design"))
    assert msg.startswith("study.toml: design: ") and f"maximum degree {MAX_DEGREE}" in msg
    write_model(tmp_path, M2_TEXT, "m2.toml")
    study = (EXAMPLES / "study_design.toml").read_text().replace('model = "m2_quarter_car.toml"',
                                                                 'model = "m2.toml"')
    study = study.replace('law = "937.2*v + a*v**2 + b*v**3"', 'law = "937.2*v + a*v**2 + b*v**1e300"')
    path = write_model(tmp_path, study, "study.toml")
    msg = one_line_error(lambda: load_study(path), seconds=10.0)
    assert f"maximum degree {MAX_DEGREE}" in msg


# -- 2. term degree in model files and the API -----------------------------------------------------
def test_huge_term_power_in_a_model_file(tmp_path):
    path = write_model(tmp_path, M2_TEXT.replace("velocity = { x = 2 }", "velocity = { x = 1000000 }"))
    msg = one_line_error(lambda: load_model(path))
    assert msg.startswith("model.toml: terms[0].velocity.x: ") and f"maximum degree {MAX_DEGREE}" in msg


def test_total_term_degree_in_a_model_file(tmp_path):
    path = write_model(tmp_path, M2_TEXT.replace("velocity = { x = 2 }", "velocity = { x = 40 }\n"
                                                 "displacement = { x = 40 }"))
    msg = one_line_error(lambda: load_model(path))
    assert "total degree 80" in msg and f"maximum degree {MAX_DEGREE}" in msg


@pytest.mark.parametrize("power", [10**6, 10**400, float("inf"), float("nan"), 1e300],
                         ids=["1e6", "10**400", "inf", "nan", "1e300"])
def test_huge_term_power_in_the_api(power):
    msg = one_line_error(lambda: Term("a", velocity={"x": power}), ModelError)
    assert "term term.velocity.x" in msg


def test_huge_term_power_in_a_builder():
    msg = one_line_error(lambda: quarter_car_1dof(extra_terms={"e": (10**6, 0, 1.0)}), ModelError)
    assert "extra_terms.e" in msg and f"maximum degree {MAX_DEGREE}" in msg
    msg = one_line_error(lambda: quarter_car_1dof(extra_terms={"e": (40, 40, 1.0)}), ModelError)
    assert "total degree 80" in msg


def test_term_coefficient_built_in_the_api_is_checked():
    v = Symbol("a")
    one_line_error(lambda: Term(v**1e300, velocity={"x": 2}), ModelError)
    deep = v
    for _ in range(3000):
        deep = deep + 1.0  # a left-deep tree deeper than any walker may recurse
    msg = one_line_error(lambda: Term(deep, velocity={"x": 2}), ModelError)
    assert "nested too deeply" in msg


# -- 3. depth and expansion cost ----------------------------------------------------------------
NESTED = {
    "power chain": "v**" * 600 + "1",
    "parentheses": "(" * 900 + "v" + ")" * 900,
    "minus chain": "-" * 1500 + "v",
    "plus chain": "+" * 1500 + "v",
    "powers of numbers": "2**" * 600 + "1",
    "nested calls": "f(" * 600 + "v" + ")" * 600,
}


@pytest.mark.parametrize("text", NESTED.values(), ids=NESTED.keys())
def test_deep_text_gives_an_expression_error(text):
    assert len(text) < 2000
    msg = one_line_error(lambda: parse_expression(text), ExpressionError)
    assert "nested too deeply" in msg or "function calls" in msg
    assert len(msg) < 300  # the text is abbreviated in the message
    one_line_error(lambda: damper(text), OfrfError)


@pytest.mark.parametrize("text", NESTED.values(), ids=NESTED.keys())
def test_deep_text_in_a_model_coefficient(tmp_path, text):
    path = write_model(tmp_path, M2_TEXT.replace('coefficient = "a"', f'coefficient = "{text}"'))
    msg = one_line_error(lambda: load_model(path), ModelError)
    assert msg.startswith("model.toml: terms[0].coefficient: ")


def test_deep_text_in_check_damper(monkeypatch, capsys):
    for text in NESTED.values():
        with time_limit(5.0):
            code, _, err = run_cli(monkeypatch, capsys, "check-damper", text)
        assert code == 2 and len(err.strip().splitlines()) == 1, err


def test_long_flat_sum_and_product_work():
    e = parse_expression("+".join(["v"] * 999))
    assert float(e.evaluate({"v": 2.0})) == pytest.approx(1998.0)
    assert damper("+".join(["v"] * 999)).coefficients == {(1, 0): pytest.approx(999.0)}
    mixed = "-".join(["v"] * 500) + "+" + "+".join(["x"] * 400)
    assert damper(mixed).coefficients == {(1, 0): pytest.approx(-498.0), (0, 1): pytest.approx(400.0)}
    e = parse_expression("*".join(["a"] * 60) + "/" + "/".join(["2"] * 60))
    assert float(e.evaluate({"a": 2.0})) == pytest.approx(1.0)
    e = parse_expression("a" + "-a" * 998)
    assert float(e.evaluate({"a": 1.0})) == pytest.approx(-997.0)
    assert parse_expression("/".join(["a"] * 700)).evaluate({"a": 1.0}) == 1.0
    # short chains keep their left-to-right form
    assert str(parse_expression("a - b - c + d")) == "a - b - c + d"


def test_long_flat_sum_in_a_model_coefficient(tmp_path):
    path = write_model(tmp_path, M2_TEXT.replace('coefficient = "a"', 'coefficient = "' + "+".join(["a"] * 600) + '"'))
    system, _ = load_model(path)
    from ofrf.volterra.polynomial import expr_polynomial

    poly = expr_polynomial(system.terms[0].coefficient, ("a",), {}, 1)
    assert {m: float(c[0]) for m, c in poly.items()} == {(1,): 600.0}


@pytest.mark.parametrize("law", ["(v+x+1)**60", "(v+x+1)**30*(v+x+1)**30", "(1+v+x)**25*(1+v+x)**25"])
def test_expansion_cost_refused_quickly(law):
    msg = one_line_error(lambda: damper(law), ExpressionError, seconds=1.0)
    assert "monomial products" in msg and f"{MAX_EXPANSION_COST}" in msg


def test_moderate_expansion_is_exact():
    with time_limit(5.0):  # (a hang guard, not a timing check)
        d = damper("(v + x + 1)**12")
    assert d.coefficients[(6, 6)] == pytest.approx(924.0)  # 12!/(6! 6! 0!)
    assert float(d.force(0.5, -0.25)) == pytest.approx(1.25**12)


def test_check_expression_on_api_expressions():
    a = Symbol("a")
    assert check_expression(3 * a**2 + 1) is not None
    with pytest.raises(ExpressionError, match="maximum degree"):
        check_expression(a**100)
    e = a
    for _ in range(MAX_DEPTH + 5):
        e = -e
    with pytest.raises(ExpressionError, match="nested too deeply"):
        check_expression(e)
    shared = a + 1
    for _ in range(200):  # a DAG of 200 nodes whose tree has 2**200: measured once per node
        shared = shared * shared
    with time_limit(1.0):
        with pytest.raises(ExpressionError):
            check_expression(shared)


# -- 4. booleans and non-ASCII numbers in model files -------------------------------------------------
@pytest.mark.parametrize(
    "old, new, where",
    [
        ("k = { value = 16812.0", "k = { value = true", "parameters.k.value"),
        ('k = { value = 16812.0, unit = "N/m", description = "spring stiffness" }', "k = true", "parameters.k"),
        ("amplitude = 0.05", "amplitude = true", "excitation.amplitude"),
        ("frequency = 7.6", "frequency = false", "excitation.frequency"),
        ('convention = "physical"', 'convention = "physical"\nphase = true', "excitation.phase"),
        ("version = 1", "version = true", "version"),
    ],
)
def test_booleans_are_not_numbers(tmp_path, old, new, where):
    assert old in M2_TEXT
    path = write_model(tmp_path, M2_TEXT.replace(old, new))
    msg = one_line_error(lambda: load_model(path), ModelError)
    assert msg.startswith(f"model.toml: {where}: "), msg
    assert "boolean" in msg, msg


@pytest.mark.parametrize("text", ["\uff11641", "\u0661\u0662", "1_0", "1_000.5", " 12", "0x10", "1e5_0"])
def test_numbers_as_text_are_ascii_decimals(tmp_path, text):
    path = write_model(tmp_path, M2_TEXT.replace("k = { value = 16812.0", f'k = {{ value = "{text}"'))
    msg = one_line_error(lambda: load_model(path), ModelError)
    assert msg.startswith("model.toml: parameters.k.value: expected a number"), msg
    path = write_model(tmp_path, M2_TEXT.replace("amplitude = 0.05", f'amplitude = "{text}"'))
    msg = one_line_error(lambda: load_model(path), ModelError)
    assert msg.startswith("model.toml: excitation.amplitude: expected a number"), msg


def test_numbers_as_ascii_text_still_read(tmp_path):
    path = write_model(tmp_path, M2_TEXT.replace("k = { value = 16812.0", 'k = { value = "16812.0"'))
    system, _ = load_model(path)
    assert system.parameter_values["k"] == 16812.0


@pytest.mark.parametrize("text", ["\uff11641*v", "\u0661*v", "1_0*v", "v\u00a0+ 1", "v\uff0b1"])
def test_expressions_are_ascii(text):
    msg = one_line_error(lambda: parse_expression(text), ExpressionError)
    assert "unexpected" in msg


# -- 5. other tracebacks, hangs and wrong numbers -------------------------------------------------------
@pytest.mark.parametrize(
    "old, new, fragment",
    [
        ('coefficient = "a"', "coefficient = 1" + "0" * 400, "terms[0].coefficient: "),
        ("velocity = { x = 2 }", "velocity = { x = 1" + "0" * 400 + " }", "terms[0].velocity.x: "),
        ("k = { value = 16812.0", "k = { value = 1" + "0" * 400, "parameters.k.value: "),
        ("amplitude = 0.05", "amplitude = 1" + "0" * 400, "excitation.amplitude: "),
        ("amplitude = 0.05", "amplitude = nan", "excitation.amplitude: "),
        ("frequency = 7.6", "frequency = inf", "excitation.frequency: "),
        ('name = "damper"\ncoefficient = "a"',
         'name = "damper"\ncoefficient = "a"\nwindow = { coordinate = "x", kind = "velocity", lo = 1'
         + "0" * 400 + ', hi = "inf" }', "terms[0].window.lo: "),
        ('name = "damper"\ncoefficient = "a"',
         'name = "damper"\ncoefficient = "a"\nwindow = { coordinate = "x", kind = "velocity", lo = true, hi = 1 }',
         "terms[0].window.lo: "),
        ('name = "damper"\ncoefficient = "a"',
         'name = "damper"\ncoefficient = "a"\nwindow = { coordinate = { a = 1 }, kind = "velocity", lo = 0, '
         'hi = 1 }', "terms[0].window.coordinate: "),
        ('name = "damper"\ncoefficient = "a"',
         'name = "damper"\ncoefficient = "a"\nwindow = { coordinate = "x", kind = "speed", lo = 0, hi = 1 }',
         "terms[0].window.kind: "),
        ("version = 1", "version = 1.0", "version: "),
        ('coefficient = "a"', 'coefficient = "a\\n*"', "terms[0].coefficient: "),
        ('coefficient = "a"', 'coefficient = "v**1e300"', "terms[0].coefficient: "),
        ("[matrices]", '[matrices]\n"da\\nmping" = 1', "matrices.'da\\nmping': unknown key"),
        ('forcing_acceleration = { x = "-m" }', 'forcing_acceleration = { "x\\u2028y" = "-m" }', "unknown dof"),
        ("[excitation]", "x = " + "[" * 3000 + "]" * 3000 + "\n[excitation]", "nested too deeply"),
        ("[excitation]", "x = " + "{a=" * 3000 + "1" + "}" * 3000 + "\n[excitation]", "nested too deeply"),
        ("[excitation]", "[" + ".".join(["x"] * 3000) + "]\n[excitation]", "x: unknown key"),
    ],
)
def test_other_bad_files_give_one_line(tmp_path, old, new, fragment):
    assert old in M2_TEXT
    path = write_model(tmp_path, M2_TEXT.replace(old, new, 1))
    msg = one_line_error(lambda: load_model(path), ModelError)
    assert msg.startswith("model.toml: ") and fragment in msg, msg
    assert len(msg) < 400, msg


def test_excitation_messages_name_the_table(tmp_path):
    head = M2_TEXT.split("[excitation]")[0]
    path = write_model(tmp_path, head + '[excitation]\ntype = "multitone"\namplitudes = [1.0]\n'
                       'frequencies = [1.0, 2.0]\n')
    msg = one_line_error(lambda: load_model(path), ModelError)
    assert msg.startswith("model.toml: excitation: 1 amplitudes"), msg
    path = write_model(tmp_path, head + '[excitation]\ntype = "multitone"\namplitudes = [true]\nfrequencies = [1.0]\n')
    msg = one_line_error(lambda: load_model(path), ModelError)
    assert msg.startswith("model.toml: excitation.amplitudes[0]: expected a number, got a boolean"), msg
    path = write_model(tmp_path, head + '[excitation]\ntype = "sine"\namplitude = 1.0\n')
    msg = one_line_error(lambda: load_model(path), ModelError)
    assert msg.startswith("model.toml: excitation.frequency: required"), msg


def test_unreadable_paths(tmp_path):
    one_line_error(lambda: load_model("bad\0name.toml"), ModelError)
    one_line_error(lambda: load_model(tmp_path), ModelError)
    big = tmp_path / "big.toml"
    with big.open("wb") as fh:
        fh.truncate(64 * 2**20)
    msg = one_line_error(lambda: load_model(big), ModelError)
    assert "larger than" in msg


def test_model_from_dict_odd_data():
    import tomllib

    data = tomllib.loads(M2_TEXT)
    data["parameters"]["k"] = {"value": np.float64(2.0)}
    assert model_from_dict(data)[0].parameter_values["k"] == 2.0
    data["version"] = np.int64(1)
    model_from_dict(data)
    data["parameters"]["k"] = {"value": 10**400}
    msg = one_line_error(lambda: model_from_dict(data), ModelError)
    assert msg.startswith("model: parameters.k.value: ") and len(msg) < 200
    deep: object = 1
    for _ in range(5000):
        deep = [deep]
    data["parameters"]["k"] = deep
    msg = one_line_error(lambda: model_from_dict(data), ModelError)
    assert msg.startswith("model: parameters.k") and len(msg) < 300


@pytest.mark.parametrize("value", [10**400, -(10**400)], ids=["10**400", "-10**400"])
def test_huge_integers_in_the_api(value):
    from ofrf.model.expr import as_expr

    one_line_error(lambda: as_expr(value), ExpressionError)


def test_numbers_out_of_range_in_text():
    msg = one_line_error(lambda: parse_expression("1e999*v"), ExpressionError)
    assert "1e999" in msg and "position 0" in msg
    assert float(parse_expression("1e-999 + 1").evaluate({})) == 1.0


def test_messages_escape_control_characters():
    msg = one_line_error(lambda: parse_expression("a\n+"), ExpressionError)
    assert "\\n" in msg
    msg = one_line_error(lambda: parse_expression("a\u2028b"), ExpressionError)
    assert "\\u2028" in msg
    msg = one_line_error(lambda: damper("q\n+v"), OfrfError)
    assert "\\n" in msg
