"""Hypothesis strategies for fuzzing the data-file readers, and the property they must keep.

Inputs start from a valid shipped file whose lines are mutated (deleted, duplicated, swapped, spliced with
random bytes or Unicode, values replaced by awkward numbers, emptied, truncated, a foreign line inserted), or
are random bytes or text altogether. The property: the reader returns a sane value or raises an
:class:`~ofrf.errors.OfrfError` whose message is one non-empty line without the foreign line's content;
any other exception fails the test, and hypothesis's ``deadline`` bounds the time per input.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from ofrf.errors import OfrfError

SECRET = b"root:x:0:0:root:/root:/bin/bash"

AWKWARD_VALUES = ["\uff11641", "\u0661\u0662", "1_0", "5_0", "True", "false", "nan", "inf", "-inf", "-Infinity",
                  "1e308", "1e309", "-1e400", "1e-400", "1e-320", "9" * 400, "0x10", "1,5", "-0", "+.5", "1.",
                  "''", "'", "'mm", "'radian'", "'km'", "'sine'", "'FIALA'", "180", "90", "-3", "0", "", "=",
                  "1 $ comment", "'2D' ! comment", "\u00bd", "\u2028", "1\x0b2"]


def _splice(line: bytes, pos: int, piece: bytes) -> bytes:
    pos = min(pos, len(line))
    return line[:pos] + piece + line[pos:]


def _replace_value(line: bytes, token: bytes, k: int) -> bytes:
    if b"=" in line:
        key, _, _ = line.partition(b"=")
        return key + b"= " + token
    if b"," in line:
        fields = line.split(b",")
        fields[k % len(fields)] = token
        return b",".join(fields)
    parts = line.split()
    if parts:
        parts[k % len(parts)] = token
        return b" ".join(parts)
    return token


@st.composite
def mutated_file(draw: Any, base: bytes) -> bytes:
    """``base`` with 1 to 6 line mutations."""
    lines = base.split(b"\n")
    for _ in range(draw(st.integers(1, 6))):
        if not lines:
            lines = [b""]
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "bytes", "unicode", "value", "number", "empty",
                                   "truncate", "secret"]))
        i = draw(st.integers(0, len(lines) - 1))
        j = draw(st.integers(0, len(lines) - 1))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(j, lines[i])
        elif op == "swap":
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "bytes":
            lines[i] = _splice(lines[i], draw(st.integers(0, 80)), draw(st.binary(min_size=1, max_size=16)))
        elif op == "unicode":
            lines[i] = _splice(lines[i], draw(st.integers(0, 80)), draw(st.text(min_size=1, max_size=16)).encode())
        elif op == "value":
            lines[i] = _replace_value(lines[i], draw(st.sampled_from(AWKWARD_VALUES)).encode(), j)
        elif op == "number":
            x = draw(st.one_of(st.floats(), st.integers(-10**400, 10**400)))
            lines[i] = _replace_value(lines[i], repr(x).encode(), j)
        elif op == "empty":
            lines[i] = b""
        elif op == "truncate":
            lines = lines[:i]
        else:
            lines.insert(i, SECRET)
    return b"\n".join(lines)


def file_inputs(base: bytes) -> st.SearchStrategy[bytes]:
    """Mostly mutations of ``base``; sometimes random bytes, random text or nothing."""
    return st.one_of(mutated_file(base), mutated_file(base), mutated_file(base), st.binary(max_size=512),
                     st.text(max_size=512).map(lambda s: s.encode("utf-8")), st.just(b""))


def fuzz_settings(examples: int) -> settings:
    """Deterministic hypothesis settings: ``examples`` inputs, 2 s per input."""
    return settings(max_examples=examples, derandomize=True, database=None, deadline=2000,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def check_reader(read: Callable[[Path], Any], path: Path, data: bytes, sane: Callable[[Any], None]) -> None:
    """Write ``data`` to ``path`` and read it: a sane value, or one line of :class:`OfrfError`."""
    path.write_bytes(data)
    try:
        result = read(path)
    except OfrfError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg and "\r" not in msg, repr(msg)
        assert "/bin/bash" not in msg and "root:x" not in msg, repr(msg)
        return
    sane(result)
