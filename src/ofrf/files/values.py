"""Numbers in files: finite, not booleans, text only in ASCII decimal notation."""

from __future__ import annotations

import math
import re
from typing import Annotated, Any

import numpy as np
from pydantic import BeforeValidator

from .base import brief

__all__ = ["finite_float", "Float"]

# a number written as text: ASCII digits only (float() would also read "１641", "١٢" and "1_0")
_DECIMAL_RE = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


def finite_float(v: Any) -> float:
    """A finite float from a file value: a number (not a boolean) or ASCII decimal text.

    Parameters
    ----------
    v
        The value as parsed from the file.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        Saying what was found instead (pydantic adds the key path).
    """
    if isinstance(v, (bool, np.bool_)):
        raise ValueError("expected a number, got a boolean")
    if isinstance(v, str):
        if not _DECIMAL_RE.fullmatch(v):
            raise ValueError(f"expected a number, got the text {brief(v)} (write numbers with ASCII digits, "
                             "no '_' or spaces)")
        out = float(v)
    elif isinstance(v, (int, float, np.integer, np.floating)):
        try:
            out = float(v)
        except OverflowError:
            raise ValueError(f"expected a finite number, got an integer of {len(str(abs(int(v))))} digits") from None
    else:
        raise ValueError(f"expected a number, got {type(v).__name__} {brief(v)}")
    if not math.isfinite(out):
        raise ValueError(f"expected a finite number, got {brief(v)}")
    return out


Float = Annotated[float, BeforeValidator(finite_float)]
"""A pydantic field type: a finite float read by :func:`finite_float`."""
