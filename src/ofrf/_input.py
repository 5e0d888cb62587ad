"""Strict reading of user data files: bounded reads of regular files, UTF-8 text, plain ASCII numbers.

The road (``.rdf``), tyre (``.tir``) and damper-curve (CSV, spline) readers share these helpers so that a bad
file gives one :class:`~ofrf.errors.DataFileError` line naming the file (and the reader adds the line and
the key), never a traceback, a hang or a silently different number:

- :func:`read_text` opens only regular files (a FIFO or ``/dev/zero`` is refused without blocking), reads
  at most ``limit + 1`` bytes and decodes UTF-8 (a leading byte-order mark is dropped);
- :func:`parse_number` accepts ``[+-]digits[.digits][e[+-]digits]`` (or ``.digits``) in ASCII only and a
  finite result: Python's ``float`` also takes ``"1_0"`` (= 10), fullwidth or Arabic-Indic digits,
  ``"nan"`` and ``"inf"``, all refused here;
- :func:`numbered_lines` splits text at ``\\n``, ``\\r\\n`` or ``\\r`` only (``str.splitlines`` also
  splits at form feeds and Unicode separators, which would shift the line numbers of the messages).

Messages never repeat the file's content: only the file name, line numbers and names known to the reader.

Examples
--------
>>> parse_number("-1.5e3", "f.csv:2")
-1500.0
>>> parse_number("1_0", "f.csv:2")
Traceback (most recent call last):
...
ofrf.errors.DataFileError: f.csv:2: not a plain decimal number: ASCII digits ...
"""

from __future__ import annotations

import math
import os
import re
import stat
from collections.abc import Iterator
from pathlib import Path

from .errors import DataFileError

__all__ = ["DEFAULT_LIMIT", "NumberSyntaxError", "display_name", "read_text", "numbered_lines", "number_or_reason",
           "parse_number"]

DEFAULT_LIMIT = 16 * 1024 * 1024
"""Largest file the readers accept, bytes (16 MiB)."""

_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
_NONZERO_MANTISSA = re.compile(r"[1-9]", re.ASCII)
_ASCII_BLANKS = " \t\r\n\f\v"


class NumberSyntaxError(ValueError):
    """A token is not a plain finite ASCII decimal number; ``str(exc)`` is the reason (without the token)."""


def display_name(path: str | Path, *, full: bool = False) -> str:
    """A file name safe for a one-line message (control characters and line breaks shown as ``?``).

    Parameters
    ----------
    path
        The file.
    full
        Whole path instead of the last component.
    """
    p = Path(path)
    text = str(p) if full or not p.name else p.name
    return "".join(c if c.isprintable() else "?" for c in text)


def read_text(path: str | Path, *, limit: int = DEFAULT_LIMIT, what: str = "file") -> tuple[str, str]:
    """The UTF-8 text of a regular file of at most ``limit`` bytes, and its name for messages.

    The file is opened without blocking (a FIFO with no writer is refused, not waited for), checked to be a
    regular file on the open descriptor, and read up to ``limit + 1`` bytes, so a device such as
    ``/dev/zero`` or a growing file never makes it read or allocate more.

    Parameters
    ----------
    path
        The file.
    limit
        Largest accepted size, bytes.
    what
        What the file is, for messages (``"road file"``).

    Returns
    -------
    text, name : str
        The decoded text (a leading byte-order mark removed) and the file's name as messages show it.

    Raises
    ------
    DataFileError
        Missing, a folder, not a regular file, unreadable, larger than ``limit``, not UTF-8 or containing NUL
        bytes (binary); one line naming the file (and the line of a decoding error).
    """
    full = display_name(path, full=True)
    name = display_name(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(os.fspath(path), flags)
    except FileNotFoundError:
        raise DataFileError(f"{full}: no such file") from None
    except IsADirectoryError:
        raise DataFileError(f"{full}: is a folder, expected a {what}") from None
    except (OSError, ValueError, TypeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else type(exc).__name__
        raise DataFileError(f"{full}: cannot open the {what} ({reason})") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise DataFileError(f"{full}: is a folder, expected a {what}")
        if not stat.S_ISREG(info.st_mode):
            raise DataFileError(f"{full}: not a regular file (a device, pipe or socket), expected a {what}")
        if info.st_size > limit:
            raise DataFileError(f"{full}: {info.st_size} bytes, larger than the {_size(limit)} a {what} may have")
        chunks: list[bytes] = []
        left = limit + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        data = b"".join(chunks)
    except OSError as exc:
        raise DataFileError(f"{full}: cannot read the {what} ({exc.strerror or type(exc).__name__})") from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise DataFileError(f"{full}: larger than the {_size(limit)} a {what} may have")
    if b"\0" in data:
        line = data.count(b"\n", 0, data.index(b"\0")) + 1
        raise DataFileError(f"{name}:{line}: NUL byte: a binary file, expected a {what} (UTF-8 text)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        offset = exc.start + (3 if data.startswith(b"\xef\xbb\xbf") else 0)
        line = data.count(b"\n", 0, offset) + 1
        raise DataFileError(f"{name}:{line}: not UTF-8 text (byte {offset + 1}); save the {what} as UTF-8") from None
    return text, name


def _size(limit: int) -> str:
    return f"{limit / 2**20:g} MiB" if limit >= 2**20 else f"{limit} bytes"


def numbered_lines(text: str) -> Iterator[tuple[int, str]]:
    """``(line number from 1, line)`` of ``text``, split at ``\\n``, ``\\r\\n`` and ``\\r`` only.

    Parameters
    ----------
    text
        File contents.
    """
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    if lines and not lines[-1]:
        lines.pop()  # the text ends with a line break
    return enumerate(lines, start=1)


def number_or_reason(token: str) -> float:
    """``token`` as a float if it is a plain finite ASCII decimal number.

    Parameters
    ----------
    token
        The text (ASCII blanks around it are ignored).

    Raises
    ------
    NumberSyntaxError
        With the reason (empty, not a plain decimal number, overflows, underflows to zero); the token itself
        is not in the message.
    """
    t = token.strip(_ASCII_BLANKS)
    if not t:
        raise NumberSyntaxError("empty value, expected a number")
    if _NUMBER.fullmatch(t) is None:
        raise NumberSyntaxError("not a plain decimal number: ASCII digits with an optional sign, decimal point "
                                "and exponent")
    x = float(t)
    if not math.isfinite(x):
        raise NumberSyntaxError("number too large in magnitude (overflows double precision)")
    if x == 0.0 and _NONZERO_MANTISSA.search(t.partition("e")[0].partition("E")[0]):
        raise NumberSyntaxError("number too small in magnitude (underflows to zero)")
    return x


def parse_number(token: str, where: str) -> float:
    """``token`` as a float, or a :class:`~ofrf.errors.DataFileError` ``"where: reason"``.

    Parameters
    ----------
    token
        The text of the number.
    where
        Start of the message: file, line and key (``"road.rdf:20: [PARAMETERS] MU"``).

    Raises
    ------
    DataFileError
        The token is not a plain finite ASCII decimal number (see :func:`number_or_reason`).
    """
    try:
        return number_or_reason(token)
    except NumberSyntaxError as exc:
        raise DataFileError(f"{where}: {exc}") from None
