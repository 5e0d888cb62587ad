"""Strict JSON for everything ofrf writes: NaN and ±inf become ``null``, never the invalid ``NaN`` token.

A number that is not a valid answer is NaN inside ofrf; in JSON it is
``null``. Numpy scalars and arrays, statuses, complex numbers and paths are
turned into plain JSON values.

Examples
--------
>>> import numpy as np
>>> dumps({"a": np.float64("nan"), "b": [1.5, float("inf")], "c": np.arange(2)}, indent=None)
'{"a": null, "b": [1.5, null], "c": [0, 1]}'
"""

from __future__ import annotations

import json
import math
from enum import Enum
from pathlib import PurePath
from typing import Any

__all__ = ["dumps", "plain"]


def plain(v: Any) -> Any:
    """``v`` as plain JSON data (dicts, lists, str, int, float, bool, None); non-finite floats → ``None``.

    Parameters
    ----------
    v
        Any value: containers are converted item by item; unknown objects become their ``str``.
    """
    import numpy as np  # (here: importing the command-line interface loads no numpy)

    if v is None or isinstance(v, (bool, str)):
        return v
    if isinstance(v, Enum):
        return plain(v.value)
    if isinstance(v, int):
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, np.generic):
        return plain(v.item())
    if isinstance(v, complex):
        return {"re": plain(v.real), "im": plain(v.imag)}
    if isinstance(v, dict):
        return {str(k.value if isinstance(k, Enum) else k): plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return plain(v.tolist())
    if isinstance(v, PurePath):
        return str(v)
    return str(v)


def dumps(obj: Any, *, indent: int | None = 2, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`plain` ``(obj)``, refusing any NaN that got past it.

    Parameters
    ----------
    obj
        What to write.
    indent
        Indentation (``None``: one line).
    **kwargs
        Further options of :func:`json.dumps` (``sort_keys``, ``separators``).
    """
    return json.dumps(plain(obj), indent=indent, allow_nan=False, **kwargs)
