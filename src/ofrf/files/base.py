"""The shared pieces of every file reader: one strict pydantic base, one validation-error formatter.

Every file ofrf reads (model files, study files, design study files) is validated by pydantic models
derived from :class:`StrictModel` (unknown keys are errors), and a failed validation is reported as one
line by :func:`format_validation_error`: ``file: key.path: what was expected, got what was found``.
"""

from __future__ import annotations

import re
import reprlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from ..model.expr import short_text

__all__ = ["StrictModel", "FieldError", "format_validation_error", "brief", "one_line"]

_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = 40
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 4

# a key written bare in TOML; any other is quoted in a message
_BARE_KEY_RE = re.compile(r"[A-Za-z0-9_-]+")
# names pydantic gives the members of a union in an error's location (never keys of the file)
_MEMBER_RE = re.compile(r"(?:str|int|float|bool|bytes|none|any|(?:[a-z_-]+)\[.*\])", re.DOTALL)
# message prefixes pydantic adds to an exception raised in a validator
_PREFIXES = ("Value error, ", "Assertion failed, ")


class StrictModel(BaseModel):
    """Base of every file schema: a key the schema does not know is an error (``extra="forbid"``).

    Subclasses add settings to ``model_config`` (pydantic merges them), e.g. ``frozen=True``.
    """

    model_config = ConfigDict(extra="forbid")


class FieldError(ValueError):
    """A validation error below the validated value, raised by a field's validator.

    Parameters
    ----------
    path
        Where below the field, appended to the field's key path: ``"[0][1]"`` (list items) or ``".x"``
        (a key of a table).
    what
        The message.
    """

    def __init__(self, path: str, what: str) -> None:
        super().__init__(what)
        self.path = path


def brief(value: Any) -> str:
    """A short one-line ``repr`` of a value from a file (it may be huge or deeply nested).

    Booleans are named (``"a boolean"``): a ``True`` where a number belongs reads better so.

    Parameters
    ----------
    value
        The value as read from the file.
    """
    if isinstance(value, (bool, np.bool_)):
        return "a boolean"
    return short_text(_REPR.repr(value))


def one_line(msg: str) -> str:
    """``msg`` with control characters escaped (names and keys from a file may hold line breaks).

    Parameters
    ----------
    msg
        A message that may quote names and keys of a file.
    """
    return "".join(ch if ch.isprintable() else ascii(ch)[1:-1] for ch in msg)


def _key(part: str) -> str:
    """A key as written in a key path: bare if TOML allows, else quoted and escaped."""
    return part if _BARE_KEY_RE.fullmatch(part) else f"'{short_text(part)}'"


def _is_tag(node: Any, part: str) -> bool:
    """Whether ``part`` is the tag a discriminated union chose for the table ``node`` (one of its values)."""
    return isinstance(node, dict) and part not in node and any(v == part for v in node.values() if isinstance(v, str))


def _location(loc: Sequence[Any], data: Any, keyed: bool) -> str:
    """The key path of an error location, as the file writes it.

    Union member names and discriminator tags, which pydantic puts in the location, are left out; with the
    input ``data``, a list item whose table chose a tag is named by it (``step[0] (sweep)``). ``keyed``:
    the last part is a key of the file even where it looks like a member name (an unknown or missing key).
    """
    out = ""
    node = data
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(part, int):
            out += f"[{part}]"
            node = node[part] if isinstance(node, list) and -len(node) <= part < len(node) else None
            nxt = None if last else loc[i + 1]
            if isinstance(nxt, str) and _is_tag(node, nxt):
                out += f" ({short_text(nxt)})"
            continue
        part = str(part)
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif not (last and keyed) and (_is_tag(node, part) or _MEMBER_RE.fullmatch(part)):
            continue  # a tag or a union member: the parser's, not the file's
        else:
            node = None
        out += ("." if out else "") + _key(part)
    return out


def _field(err: Mapping[str, Any]) -> tuple[Any, ...]:
    """The location of the value an error is about: its location up to the first union member named."""
    loc = tuple(err["loc"])
    for i, part in enumerate(loc):
        if isinstance(part, str) and _MEMBER_RE.fullmatch(part):
            return loc[:i]
    return loc


def _rank(err: Mapping[str, Any]) -> int:
    """Which of the errors about one value to report (lowest first): a wrong value (inside a table); a
    discriminator tag that matches no member of a union; "should be a string" from another member of a
    union (``model`` is a file name or a builder table)."""
    etype = err["type"]
    if etype.startswith("union_tag"):
        return 1
    return 2 if etype.endswith("_type") else 0


def _pick(errors: Sequence[Mapping[str, Any]]) -> Mapping[str, Any]:
    """The error to report: the first unknown key, else the best (:func:`_rank`) about the first value."""
    extra = next((e for e in errors if e["type"] == "extra_forbidden"), None)
    if extra is not None:
        return extra
    first = _field(errors[0])
    return min((e for e in errors if _field(e) == first), key=_rank)


def _what(err: Mapping[str, Any]) -> str:
    """The message of one error, without its location."""
    etype = err["type"]
    if etype == "extra_forbidden":
        return "unknown key"
    if etype in ("missing", "union_tag_not_found"):
        return "required key is missing"
    if etype == "union_tag_invalid":
        ctx = err.get("ctx") or {}
        return f"expected one of {ctx.get('expected_tags', '')}, got {brief(ctx.get('tag', ''))}"
    msg = str(err["msg"])
    for prefix in _PREFIXES:
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    if "input" in err and etype not in ("value_error", "assertion_error"):
        msg += f", got {brief(err['input'])}"
    return msg


def format_validation_error(exc: ValidationError, source: str, data: Any = None) -> str:
    """One line for a failed pydantic validation of a file: ``source: key.path: what``.

    Of several errors, one is reported: an unknown key before anything else (a misspelt key also makes a
    required one missing), else one about the first wrong value in the schema's order; of the errors a
    union gives for it, a wrong value inside a member's table before a discriminator that matches no
    member, and both before a type error from another member (``model`` is a file name or a builder
    table). The key path is written as in the file (``matrices.damping[0][1]``): keys
    that are not bare TOML keys quoted, union member names left out; the key of a union's discriminator
    is named (``step[0].kind``). Values are shown abbreviated and control characters escaped.

    Parameters
    ----------
    exc
        The pydantic validation error.
    source
        Name of the file or data being read, put first in the line.
    data
        The validated input (the parsed file), if at hand: then discriminator tags are left out of the
        path, a list item that chose one is named by it (``step[0] (sweep).order``), and keys of the file
        are never taken for union member names.

    Returns
    -------
    str
        The message, one line.

    Examples
    --------
    >>> class Point(StrictModel):
    ...     x: float
    >>> try:
    ...     Point.model_validate({"x": 1.0, "y": 2.0})
    ... except ValidationError as exc:
    ...     print(format_validation_error(exc, "p.toml"))
    p.toml: y: unknown key
    """
    errors = exc.errors()
    err = _pick(errors)
    etype = err["type"]
    loc = _location(tuple(err["loc"]), data, keyed=etype in ("missing", "extra_forbidden"))
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, FieldError):
        loc += cause.path if cause.path.startswith("[") else f".{short_text(cause.path[1:])}"
    if etype in ("union_tag_invalid", "union_tag_not_found"):
        key = str((err.get("ctx") or {}).get("discriminator", "kind")).strip("'")
        loc += ("." if loc else "") + _key(key)
    return one_line(f"{source}: {loc or '(top level)'}: {_what(err)}")
