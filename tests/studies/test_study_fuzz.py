"""Property-based fuzzing of the study-file reader (``load_study``: parse, validate, build every step's model).

Property: a mutated study file loads or raises an :class:`~ofrf.errors.OfrfError` whose message is one
line — never another exception — within a time bound. The default suite runs 500 derandomised examples;
the ``slow`` copy runs 10 000.
"""

from __future__ import annotations

import re
from datetime import timedelta

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ofrf.studies.study import load_study

from ..conftest import EXAMPLES
from ..helpers import value_or_ofrf_error

STUDIES = ("study_components.toml", "study_continuation.toml", "study_design.toml", "study_gfrf.toml",
           "study_steady_state.toml", "study_sweep.toml", "study_transmissibility.toml", "thesis_chapter4.toml")


def _absolute(text: str) -> str:
    """Model file names made absolute, so that a copy elsewhere still finds them."""
    return re.sub(r'(model\s*=\s*")([^"/]+\.toml)"', lambda m: f'{m.group(1)}{(EXAMPLES / m.group(2)).as_posix()}"',
                  text)


TEXTS = [_absolute((EXAMPLES / name).read_text(encoding="utf-8")) for name in STUDIES]
NASTY = st.sampled_from(["", "0", "-1", "1e999", "1_0", "\uff11", "true", "[]", "{}", '"x"', "nan", "inf",
                         "[0, 1, 1000000000]", '"' + "v**" * 700 + '1"', "{ values = [] }", "-0.0", "1e-320",
                         '"../../etc/passwd"', '"/dev/zero"', "[[1]]", '"\\u0000"'])


@st.composite
def mutated(draw):
    lines = draw(st.sampled_from(TEXTS)).split("\n")
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, max(len(lines) - 1, 0)))
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "value", "text", "key"]))
        if not lines:
            break
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "value" and "=" in lines[i]:
            key = lines[i].split("=", 1)[0]
            lines[i] = f"{key}= {draw(NASTY)}"
        elif op == "key" and "=" in lines[i]:
            lines[i] = draw(st.text(alphabet="abcxyz_-.", min_size=1, max_size=8)) + " =" + lines[i].split("=", 1)[1]
        else:
            lines.insert(i, draw(st.text(max_size=40)))
    return "\n".join(lines)


def _check(tmp_path_factory, text: str) -> None:
    path = tmp_path_factory.mktemp("fuzz") / "study.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    value_or_ofrf_error(lambda: load_study(path))


_FAST = settings(max_examples=500, derandomize=True, deadline=timedelta(seconds=3), database=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                        HealthCheck.function_scoped_fixture])
_SLOW = settings(_FAST, max_examples=10_000)


@_FAST
@given(text=mutated())
def test_fuzz_study_files(tmp_path_factory, text):
    _check(tmp_path_factory, text)


@pytest.mark.slow
@_SLOW
@given(text=mutated())
def test_fuzz_study_files_long(tmp_path_factory, text):
    _check(tmp_path_factory, text)
