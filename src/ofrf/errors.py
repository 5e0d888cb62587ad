"""Exceptions raised for bad input.

Every error a user can cause (a bad model file, an unknown parameter, an
expression that is not allowed) is an :class:`OfrfError`. Its message is one
line that names what is wrong; the command-line interface prints it and exits
with status 2 instead of showing a traceback.
"""

from __future__ import annotations

__all__ = ["OfrfError", "ExpressionError", "ModelError", "DataFileError", "ExcitationError",
           "SolverOptionError"]


class OfrfError(ValueError):
    """Base class of all input errors of ofrf (a :class:`ValueError`)."""


class ExpressionError(OfrfError):
    """An expression string could not be parsed or evaluated."""


class ModelError(OfrfError):
    """A model definition is inconsistent (shapes, names, values)."""


class DataFileError(ModelError):
    """A data file (road ``.rdf``, tyre ``.tir``, damper curve CSV or spline) cannot be used.

    The file is missing, not a regular file, too large or not UTF-8 text, or an entry is malformed, repeated
    or out of range. The message names the file and, where there is one, the line and the key; it never
    repeats the file's content. A :class:`ModelError`, so code that catches those for the vehicle readers
    keeps working.
    """


class ExcitationError(OfrfError):
    """An excitation does not fit the model or is invalid."""


class SolverOptionError(OfrfError):
    """A solver option is unknown or out of range."""


def caused_by_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` stands for a Ctrl-C: compiled code hit by SIGINT returns a ``SystemError`` whose
    context is the ``KeyboardInterrupt``.

    Examples
    --------
    >>> try:
    ...     try:
    ...         raise KeyboardInterrupt
    ...     except KeyboardInterrupt:
    ...         raise SystemError("error return without exception set")
    ... except SystemError as e:
    ...     caused_by_interrupt(e)
    True
    >>> caused_by_interrupt(ValueError("x"))
    False
    """
    seen = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ if e.__cause__ is not None else (None if e.__suppress_context__ else e.__context__)
    return False
