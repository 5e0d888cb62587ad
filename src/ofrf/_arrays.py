"""Validation of numeric batch inputs (shared by parameters and excitations)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import OfrfError

__all__ = ["as_batch_array", "as_int"]


def as_batch_array(value: Any, what: str, error: type[OfrfError] = OfrfError) -> np.ndarray:
    """A scalar or 1-D sequence of finite numbers as a 1-D float array.

    Parameters
    ----------
    value
        Number or 1-D array-like.
    what
        Name used in the error message (``"amplitude"``, ``"parameter a"``).
    error
        Exception class to raise.

    Raises
    ------
    OfrfError
        (of class ``error``) for booleans, non-numbers, more than one
        dimension, an empty array or non-finite values.
    """
    if isinstance(value, bool):
        raise error(f"{what} must be a number, got {value!r}")
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{what} must be a number or a 1-D array of numbers, got {value!r}") from None
    if a.ndim > 1:
        raise error(f"{what} must be a scalar or a 1-D array, got shape {a.shape}")
    a = a.reshape(-1)
    if a.size == 0:
        raise error(f"{what} is empty")
    if not np.all(np.isfinite(a)):
        raise error(f"{what} must be finite")
    return a


def as_int(value: Any, what: str, error: type[OfrfError] = OfrfError, *, minimum: int | None = None,
           maximum: int | None = None) -> int:
    """An integer option (``True``/``1.5``/``"x"`` rejected; ``3.0`` accepted) within optional bounds.

    Parameters
    ----------
    value
        Value to check: an integer, or a float with an integral value.
    what
        Name used in the error message (``"harmonics"``, ``"order"``).
    error
        Exception class to raise.
    minimum, maximum
        Inclusive bounds; ``None`` for no bound.

    Returns
    -------
    int
        The value as a Python ``int``.

    Raises
    ------
    OfrfError
        (of class ``error``) for booleans, non-integers and values outside the bounds.
    """
    if minimum is not None and maximum is not None:
        rule = f"an integer in {minimum}…{maximum}"
    elif minimum is not None:
        rule = f"an integer ≥ {minimum}"
    else:
        rule = "an integer"
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, (float, np.floating)) and float(value).is_integer():
            value = int(value)
        else:
            raise error(f"{what} must be {rule}, got {value!r}")
    v = int(value)
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        raise error(f"{what} must be {rule}, got {v}")
    return v
