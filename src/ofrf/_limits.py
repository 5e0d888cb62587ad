"""Cost guards: every batch entry point checks its size before it allocates anything.

A grid of ``10^10`` points, or a frequency band of ``10^8`` values, is
refused at once with its estimate instead of running out of memory
minutes later. The limits are generous defaults for one workstation and
can be raised per call (``max_points=``, ``max_memory=``; on the command
line ``--max-points``, ``--max-memory``).

Examples
--------
>>> check_cost("sweep", 100, 1000)
>>> check_cost("sweep", 10**10, 1000)
Traceback (most recent call last):
...
ofrf.errors.SolverOptionError: sweep: 10000000000 points (about 9.09 TiB) exceeds max_points=1000000; raise max_points (--max-points) to allow it
"""

from __future__ import annotations

import math
import re
from typing import Any

from .errors import SolverOptionError

__all__ = ["MAX_MEMORY", "MAX_POINTS", "check_cost", "format_bytes", "parse_bytes"]

#: points per batch call (sweep grid, transmissibility band, study grid)
MAX_POINTS = 1_000_000
#: estimated memory of a batch call's results and work arrays, bytes (4 GiB)
MAX_MEMORY = 4 * 2**30

_UNITS = {"": 1, "b": 1, "k": 2**10, "kb": 10**3, "kib": 2**10, "m": 2**20, "mb": 10**6, "mib": 2**20,
          "g": 2**30, "gb": 10**9, "gib": 2**30, "t": 2**40, "tb": 10**12, "tib": 2**40}


def format_bytes(n: float) -> str:
    """``n`` bytes as a short text (``"74.5 GiB"``).

    Parameters
    ----------
    n
        A number of bytes.

    >>> format_bytes(80e9)
    '74.5 GiB'
    """
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def parse_bytes(text: Any, what: str = "max_memory") -> int:
    """A memory size: a number of bytes, or text such as ``"8GiB"``, ``"500 MB"``.

    Parameters
    ----------
    text
        The size.
    what
        The option's name, for the error message.

    >>> parse_bytes("8GiB"), parse_bytes(1024)
    (8589934592, 1024)
    """
    if isinstance(text, bool):
        raise SolverOptionError(f"{what}: expected a size such as 8GiB, got {text!r}")
    if isinstance(text, (int, float)):
        value = float(text)
    else:
        m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]+)?)\s*([A-Za-z]*)\s*", str(text), flags=re.ASCII)
        if m is None or m.group(2).lower() not in _UNITS:
            raise SolverOptionError(f"{what}: expected a size such as 8GiB or 500MB, got {str(text)[:40]!r}")
        value = float(m.group(1)) * _UNITS[m.group(2).lower()]
    if not math.isfinite(value) or value <= 0:
        raise SolverOptionError(f"{what}: expected a positive size, got {text!r}")
    return int(value)


def _limit(v: Any, default: int, what: str) -> int:
    if v is None:
        return default
    if what == "max_memory":
        return parse_bytes(v)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 1 or not math.isfinite(v):
        raise SolverOptionError(f"{what}: expected a positive whole number, got {v!r}")
    return int(v)


def check_cost(what: str, points: int, bytes_per_point: float, *, max_points: Any = None,
               max_memory: Any = None) -> None:
    """Refuse a batch of ``points`` whose count or estimated memory exceeds the limits.

    Parameters
    ----------
    what
        Where (``"sweep"``, ``"transmissibility"`` …), the message's first word.
    points
        Points the call would compute (computed from the axis sizes, never by building them).
    bytes_per_point
        Estimated memory per point (results and work arrays).
    max_points, max_memory
        Overrides of :data:`MAX_POINTS` and :data:`MAX_MEMORY` (bytes, or text such as ``"16GiB"``).

    Raises
    ------
    SolverOptionError
        One line with the estimate and the option that allows it.
    """
    mp = _limit(max_points, MAX_POINTS, "max_points")
    mm = _limit(max_memory, MAX_MEMORY, "max_memory")
    need = float(points) * float(bytes_per_point)
    if points > mp:
        raise SolverOptionError(f"{what}: {points} points (about {format_bytes(need)}) exceeds max_points={mp}; "
                                "raise max_points (--max-points) to allow it")
    if need > mm:
        raise SolverOptionError(f"{what}: {points} points need about {format_bytes(need)}, more than "
                                f"max_memory={format_bytes(mm)}; raise max_memory (--max-memory) to allow it")
