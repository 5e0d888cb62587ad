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
