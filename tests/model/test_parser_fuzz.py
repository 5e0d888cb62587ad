"""Property-based fuzzing of the expression parser and the model-file reader.

Property: for any text (or file) the call returns a value or raises an :class:`~ofrf.errors.OfrfError`
whose message is one line — never another exception — within a time bound. The default suite runs 500
derandomised examples per test; the ``slow`` copies run 10 000.
"""

from __future__ import annotations

import copy
import datetime
import tomllib
from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ofrf.components.damper import PolynomialDamper
from ofrf.model.expr import MAX_DEGREE, parse_expression
from ofrf.files import load_model, model_from_dict, model_to_dict

from ..conftest import EXAMPLES
from ..helpers import value_or_ofrf_error as _value_or_error

MODEL_FILES = ("m2_quarter_car.toml", "duffing.toml", "m1_nondimensional.toml")
MODEL_TEXTS = [(EXAMPLES / name).read_text(encoding="utf-8") for name in MODEL_FILES]
MODEL_DATA = [tomllib.loads(t) for t in MODEL_TEXTS]

HARD_LIMIT_S = 5.0  # a hang fails the example instead of the suite (the deadline only measures)

FAST = settings(max_examples=500, derandomize=True, deadline=timedelta(seconds=2), database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SLOW = settings(max_examples=10_000, derandomize=True, deadline=timedelta(seconds=2), database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def value_or_ofrf_error(call):
    """``call()``'s value, or ``None`` for a one-line OfrfError (see :func:`tests.helpers.value_or_ofrf_error`)."""
    return _value_or_error(call, HARD_LIMIT_S)


# warm the lazy imports so that the first example is not charged for them
PolynomialDamper.parse("v + x**2")
model_from_dict(copy.deepcopy(MODEL_DATA[0]))


# -- expressions -----------------------------------------------------------------------------------
TOKENS = [
    "v", "x", "a", "b", "k3", "xi_1", "_", "e", "E", "sin", "__import__", "lambda",
    "0", "1", "2", "3", "10", ".", "0.5", "1.", ".5", "1e3", "1e-3", "1e300", "1e999", "999999", str(MAX_DEGREE),
    str(MAX_DEGREE + 1), "1_0",
    "+", "-", "*", "/", "**", "^", "(", ")", "((", "))", "**-", "-(", "[", "]", ",", ";", ":", "'", '"', "=",
    " ", "  ", "\t", "\n", "\r", "\x00", "\u00a0", "\u2028", "\u3000",
    "\uff11", "\u0661", "\u096a", "\uff0b", "\u2212", "é", "π", "\U0001d400", "\ufeff",
]
SEEDS = [
    "937.2*v + 1882*v**2 + 1641*v**3",
    "3*a*b**2 - a",
    "-(a + b)*c",
    "(v + x + 1)**12",
    "2**-1 + 2**3**2",
    "1e-3*v - x/2 + v*x**2",
    "+".join(["v"] * 40),
    "a/b/c/d",
    "(v*x)**8 + (v - x)**5",
]

token_text = st.lists(st.sampled_from(TOKENS), max_size=80).map("".join)
char_text = st.text(alphabet=st.sampled_from(sorted(set("vxab_0123456789.eE+-*/() \t^"))), max_size=200)
any_text = st.text(max_size=120)


@st.composite
def mutated_expression(draw):
    """A valid expression with insertions, deletions, repeats and replacements."""
    text = draw(st.sampled_from(SEEDS))
    for _ in range(draw(st.integers(1, 4))):
        n = len(text)
        i = draw(st.integers(0, n))
        j = draw(st.integers(i, min(n, i + 12)))
        kind = draw(st.sampled_from(["insert", "delete", "repeat", "replace", "wrap"]))
        if kind == "insert":
            text = text[:i] + draw(st.sampled_from(TOKENS)) + text[i:]
        elif kind == "delete":
            text = text[:i] + text[j:]
        elif kind == "repeat":
            text = text[:i] + text[i:j] * draw(st.integers(2, 200)) + text[j:]
        elif kind == "replace":
            text = text[:i] + draw(token_text) + text[j:]
        else:
            k = draw(st.integers(1, 150))
            text = text[:i] + "(" * k + text[i:j] + ")" * k + text[j:]
    return text


expressions = st.one_of(token_text, char_text, any_text, mutated_expression())


def check_expression_text(text: str) -> None:
    e = value_or_ofrf_error(lambda: parse_expression(text))
    if e is not None:
        values = {name: 0.7 for name in e.symbols()}
        value_or_ofrf_error(lambda: e.evaluate(values))
        printed = str(e)
        assert "\n" not in printed
        again = value_or_ofrf_error(lambda: parse_expression(printed))
        if again is not None:
            assert again.symbols() == e.symbols()
        if e.symbols() <= {"v", "x"}:
            d = value_or_ofrf_error(lambda: PolynomialDamper.parse(text))
            if d is not None:
                assert d.degree <= MAX_DEGREE
                assert all(np.isfinite(c) for c in d.coefficients.values())
    else:
        value_or_ofrf_error(lambda: PolynomialDamper.parse(text))


@FAST
@given(expressions)
def test_fuzz_expressions(text):
    check_expression_text(text)


@pytest.mark.slow
@SLOW
@given(expressions)
def test_fuzz_expressions_slow(text):
    check_expression_text(text)


# -- model files ---------------------------------------------------------------------------------
NASTY_TOML_VALUES = [
    "true", "false", "0", "-1", "2", "64", "65", "1000000", "1" + "0" * 400, "-" + "1" + "0" * 400, "1e308",
    "1e999", "inf", "-inf", "nan", "-0.0", "1_0", '""', '"1_0"', '"\uff11641"', '"\u0661\u0662"', '" 12 "',
    '"v**1e300"', '"a**999999"', '"(a + b + 1)**60"', '"' + "+".join(["a"] * 999) + '"', '"' + "(" * 150 + "a"
    + ")" * 150 + '"', '"' + "-" * 1500 + 'a"', '"a\\nb"', '"a\\u2028b"', '"x"', '"m"', '"-m"', '"k"',
    "[]", "[[]]", "[[1, 2]]", '[["m"]]', "[1]", "{}", "{ value = true }", "{ value = 1e999 }", "{ x = 1000000 }",
    '{ x = "-m" }', "{ x = 2.5 }", "{ x = true }", "1979-05-27", "07:32:00", "1979-05-27T07:32:00Z",
    "[" * 200 + "]" * 200, '{ coordinate = "x", kind = "velocity", lo = 0, hi = "inf" }',
    '{ coordinate = "x", kind = "velocity", lo = true, hi = 1 }', '"inf"', '"-inf"',
]
NASTY_KEYS = ["value", "x", "q", "y", "k", "m", "unit", "dampng", '"da\\nmping"', '"\u00e9"', '"1x"', '"a b"',
              "version", "terms", "window", "acts_on", "coefficient", "velocity", "displacement", '""']
NASTY_LINES = ["[terms]", "[[terms]]", '[[terms]]\ncoefficient = "a"', "[[inputs]]", "[parameters]",
               "[outputs.y]\nterms = { \"*\" = 1 }", "[excitation]\ntype = \"multitone\"", "version = 2",
               "dofs = []", 'dofs = ["x", "x"]', "[matrices]\nmass = 1", "\x00", "= 1", "a = ", "[[[",
               "x = " + "{a=" * 300 + "1" + "}" * 300, "[" + ".".join(["x"] * 500) + "]"]


def _split_assignment(line: str) -> tuple[str, str] | None:
    if "=" not in line or line.lstrip().startswith(("#", "[")):
        return None
    key, _, value = line.partition("=")
    return key, value


@st.composite
def mutated_model_text(draw):
    lines = draw(st.sampled_from(MODEL_TEXTS)).splitlines()
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        kind = draw(st.sampled_from(["value", "value", "value", "key", "delete", "duplicate", "swap", "insert",
                                     "truncate", "char"]))
        if kind in ("value", "key"):
            parts = _split_assignment(lines[i])
            if parts is None:
                continue
            key, value = parts
            if kind == "value":
                lines[i] = f"{key}= {draw(st.sampled_from(NASTY_TOML_VALUES))}"
            else:
                lines[i] = f"{draw(st.sampled_from(NASTY_KEYS))} ={value}"
        elif kind == "delete":
            del lines[i]
        elif kind == "duplicate":
            lines.insert(i, lines[i])
        elif kind == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif kind == "insert":
            lines.insert(i, draw(st.sampled_from(NASTY_LINES)))
        elif kind == "truncate":
            lines[i] = lines[i][: draw(st.integers(0, len(lines[i])))]
        else:
            line = lines[i]
            k = draw(st.integers(0, len(line)))
            lines[i] = line[:k] + draw(st.characters()) + line[k + 1:]
    return "\n".join(lines) + "\n"


def _deep(depth: int):
    out: object = 1
    for _ in range(depth):
        out = [out]
    return out


NASTY_DATA = [
    True, False, 0, -1, 2, 2.5, 64, 65, 10**6, 10**400, -(10**400), 1e308, float("inf"), float("-inf"), float("nan"),
    np.float64(3.0), np.int64(2), np.bool_(True), "", "1_0", "\uff11641", "\u0661\u0662", "v**1e300", "a**999999",
    "(a + b + 1)**60", "+".join(["a"] * 999), "(" * 150 + "a" + ")" * 150, "-" * 1500 + "a", "a\nb", "x", "m",
    "-m", "inf", [], [[]], [[1, 2]], [["m"]], [1], {}, {"value": True}, {"value": "1_0"}, {"x": 10**6},
    {"x": "-m"}, {"x": True}, {"\n": 1}, datetime.date(1979, 5, 27), _deep(50), _deep(3000), None, object(),
    {"coordinate": "x", "kind": "velocity", "lo": 0, "hi": "inf"}, {"coordinate": 1, "kind": "x", "lo": "a"},
]


def _fresh(i: int):
    """A new copy of ``NASTY_DATA[i]`` (the examples mutate what they draw; the pool must not change)."""
    value = NASTY_DATA[i]
    if isinstance(value, list) and len(value) == 1 and isinstance(value[0], list):
        depth, inner = 0, value
        while isinstance(inner, list) and inner:
            depth, inner = depth + 1, inner[0]
        if depth > 2:
            return _deep(depth)  # copy.deepcopy recurses
    return copy.deepcopy(value) if isinstance(value, (list, dict)) else value


nasty_data = st.integers(0, len(NASTY_DATA) - 1).map(_fresh)
NASTY_DATA_KEYS = ["value", "x", "q", "y", "m", "k", "dampng", "da\nmping", "é", "1x", "", "version", "window",
                   "acts_on", 0, None]


@st.composite
def mutated_model_data(draw):
    data = copy.deepcopy(draw(st.sampled_from(MODEL_DATA)))
    for _ in range(draw(st.integers(1, 3))):
        node, parent, key = data, None, None
        while isinstance(node, (dict, list)) and node and draw(st.booleans()):
            keys = list(node) if isinstance(node, dict) else list(range(len(node)))
            k = draw(st.sampled_from(keys))
            parent, key, node = node, k, node[k]
        container = node if isinstance(node, (dict, list)) and draw(st.booleans()) else parent
        if container is None:
            container = data
        kind = draw(st.sampled_from(["set", "set", "delete", "rename", "add"]))
        if isinstance(container, list):
            if not container:
                container.append(draw(nasty_data))
                continue
            i = draw(st.integers(0, len(container) - 1))
            if kind == "delete":
                del container[i]
            else:
                container[i] = draw(nasty_data)
        else:
            if not container or kind == "add":
                container[draw(st.sampled_from(NASTY_DATA_KEYS))] = draw(nasty_data)
                continue
            k = draw(st.sampled_from(list(container)))
            if kind == "delete":
                del container[k]
            elif kind == "rename":
                container[draw(st.sampled_from(NASTY_DATA_KEYS))] = container.pop(k)
            else:
                container[k] = draw(nasty_data)
    return data


def check_model_result(result) -> None:
    if result is None:
        return
    system, _ = result
    assert all(np.isfinite(v) for v in system.parameter_values.values())
    assert all(t.degree <= MAX_DEGREE for t in system.terms)
    # what was read is written back and read again (or refused in one line)
    value_or_ofrf_error(lambda: model_from_dict(model_to_dict(system)))


@pytest.fixture(scope="module")
def model_path(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz") / "model.toml"


def check_model_text(path, text: str) -> None:
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    check_model_result(value_or_ofrf_error(lambda: load_model(path)))


@FAST
@given(text=mutated_model_text())
def test_fuzz_model_files(model_path, text):
    check_model_text(model_path, text)


@pytest.mark.slow
@SLOW
@given(text=mutated_model_text())
def test_fuzz_model_files_slow(model_path, text):
    check_model_text(model_path, text)


@FAST
@given(data=mutated_model_data())
def test_fuzz_model_data(data):
    check_model_result(value_or_ofrf_error(lambda: model_from_dict(data, source="fuzz.toml")))


@pytest.mark.slow
@SLOW
@given(data=mutated_model_data())
def test_fuzz_model_data_slow(data):
    check_model_result(value_or_ofrf_error(lambda: model_from_dict(data, source="fuzz.toml")))
