"""Option parsing common to the command groups: strict numbers, ``name=value`` lists, output files, the model
and its excitation, and the annotated option types several commands use.

This module imports no other module of :mod:`ofrf.cli` (the command groups import it; the package assembles
the groups). Heavy modules are imported inside the functions so that ``ofrf --help`` starts fast.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Optional

import typer

__all__ = [
    "AmpOpt", "ConvOpt", "FreqOpt", "JsonOpt", "MethodOpt", "ModelArg", "SetOpt", "SolverOpt",
    "check_choice", "check_output_file", "float_list", "load_problem", "number", "parse_assignments",
    "parse_solver_options", "strict_float", "strict_int", "strict_int_option",
]


def number(text: str, what: str) -> float:
    """A plain, finite ASCII decimal number.

    Python's ``float`` would also take ``1_0`` (= 10), ``nan`` or fullwidth digits.

    Parameters
    ----------
    text
        The text to read.
    what
        What the text is (an option and its value), named in the error.

    Returns
    -------
    float
        The number.

    Raises
    ------
    OfrfError
        One line naming ``what`` when ``text`` is not a plain decimal number.
    """
    from .._input import NumberSyntaxError, number_or_reason
    from ..errors import OfrfError

    try:
        return number_or_reason(text)
    except NumberSyntaxError as exc:
        raise OfrfError(f"{what}: {exc}") from None


def strict_float(text: str) -> float:
    """Option parser: :func:`number` (a usage error, exit 2, otherwise).

    Parameters
    ----------
    text
        The option's text (or its default value, passed through).

    Returns
    -------
    float
        The number.
    """
    from ..errors import OfrfError

    if isinstance(text, (int, float)) and not isinstance(text, bool):  # (a default value)
        return float(text)
    try:
        return number(text, repr(text[:40]))
    except OfrfError as exc:
        raise typer.BadParameter(str(exc)) from None


def strict_int(text: str) -> int:
    """Option parser: a whole number in ASCII digits (``int`` would also take ``1_0`` and fullwidth digits).

    Parameters
    ----------
    text
        The option's text (or its default value, passed through).

    Returns
    -------
    int
        The number.
    """
    if isinstance(text, int) and not isinstance(text, bool):  # (a default value)
        return text
    t = text.strip()
    if not t.isascii() or not t.lstrip("+-").isdigit() or len(t) > 18:
        raise typer.BadParameter(f"{text[:40]!r} is not a whole number")
    return int(t)


def strict_int_option(text: str, what: str) -> int:
    """A whole number in ASCII digits from an option's list (``2.5`` or ``1_0`` is an error).

    Parameters
    ----------
    text
        One item of the list.
    what
        The option, named in the error.

    Returns
    -------
    int
        The number.
    """
    from ..errors import OfrfError

    try:
        return strict_int(text)
    except typer.BadParameter:
        raise OfrfError(f"{what}: {text.strip()[:40]!r} is not a whole number") from None


def float_list(text: str, what: str) -> list[float]:
    """Comma-separated plain decimal numbers, without empty items.

    Parameters
    ----------
    text
        The option's text, e.g. ``"7.6,7.6,-7.6"``.
    what
        The option, named in the error.

    Returns
    -------
    list of float
        The numbers, in order.
    """
    from ..errors import OfrfError

    items = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in items):
        raise OfrfError(f"{what}: expected comma-separated numbers without empty items, got {text!r}")
    return [number(t, f"{what} {t[:40]!r}") for t in items]


def parse_assignments(items: list[str] | None, what: str = "--set") -> dict[str, float]:
    """Parse ``name=value`` pairs with numeric values.

    Parameters
    ----------
    items
        The option's values (``None``: none given).
    what
        The option, named in the errors.

    Returns
    -------
    dict
        ``{name: value}``.
    """
    from ..errors import OfrfError

    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise OfrfError(f"{what} {item[:60]!r}: expected name=value")
        out[name] = number(value, f"{what} {item[:60]}")
    return out


def parse_solver_options(items: list[str] | None) -> dict[str, Any]:
    """``--solver key=value`` pairs.

    A value is ``true``/``false``, a whole number, a plain decimal number or a word (e.g. ``harmonics=auto``);
    the method checks the keys and the values.

    Parameters
    ----------
    items
        The option's values (``None``: none given).

    Returns
    -------
    dict
        ``{key: value}`` with each value converted.
    """
    from ..errors import OfrfError

    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise OfrfError(f"--solver {item[:60]!r}: expected key=value")
        if value in ("true", "false"):
            out[key] = value == "true"
        elif value.isascii() and value.lstrip("+-").isdigit() and len(value) <= 18:
            out[key] = int(value)
        elif value.isascii() and value[0].isalpha() and value.replace("_", "").replace("-", "").isalpha():
            out[key] = value
        else:
            out[key] = number(value, f"--solver {item[:60]}")
    return out


def check_choice(value: str | None, allowed: tuple[str, ...], what: str) -> None:
    """Refuse a value outside ``allowed`` (``None``, not given, passes).

    Parameters
    ----------
    value
        The option's value.
    allowed
        The accepted values.
    what
        The option, named in the error.
    """
    from ..errors import OfrfError

    if value is not None and value not in allowed:
        raise OfrfError(f"{what} must be one of {', '.join(allowed)}, got {value!r}")


def check_output_file(path: Path, option: str, suffixes: tuple[str, ...]) -> None:
    """Refuse an output file name before anything is computed.

    Refused: a suffix other than ``suffixes``, an existing folder or other non-regular file, a missing or
    read-only parent folder.

    Parameters
    ----------
    path
        The output file.
    option
        The option that gave it, named in the error.
    suffixes
        Accepted suffixes, e.g. ``(".nc", ".json")``.
    """
    import os

    from ..errors import OfrfError

    if path.suffix not in suffixes:
        raise OfrfError(f"{option} {path}: expected a file name ending in {' or '.join(suffixes)}")
    if path.is_dir():
        raise OfrfError(f"{option} {path}: is a folder; give a file name")
    if path.exists() and not path.is_file():
        raise OfrfError(f"{option} {path}: exists and is not a regular file")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OfrfError(f"{option} {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OfrfError(f"{option} {path}: folder {parent} is not writable")


def load_problem(model: Path, sets: list[str] | None, amplitude: float | None, frequency: float | None,
                 convention: str | None) -> tuple[Any, Any]:
    """The model with its ``--set`` values applied, and the excitation from the flags or the model file.

    Parameters
    ----------
    model
        Model file (TOML).
    sets
        ``--set name=value`` items.
    amplitude, frequency
        ``--amplitude`` (m for a base input) and ``--frequency`` (rad/s); they replace the model file's
        ``[excitation]`` values, or define the excitation where the file has none.
    convention
        ``--convention`` of a base-displacement input (``physical`` or ``thesis``).

    Returns
    -------
    tuple
        ``(system, excitation)``, the excitation checked against the system.
    """
    from ..errors import OfrfError
    from ..excitation import BaseSine, Sine
    from ..files import load_model

    system, exc = load_model(model)
    values = parse_assignments(sets)
    if values:
        system = system.with_values(**values)
    if exc is None:
        if amplitude is None or frequency is None:
            raise OfrfError(
                f"{model.name}: no [excitation] table; give --amplitude and --frequency"
            )
        if len(system.inputs) != 1:
            raise OfrfError(f"{model.name}: the model has several inputs; define [excitation] with input = ...")
        if system.inputs[0].kind == "displacement":
            exc = BaseSine(amplitude, frequency, convention=convention or "physical")
        else:
            if convention not in (None, "physical"):
                raise OfrfError("--convention applies to base-displacement inputs only")
            exc = Sine(amplitude, frequency)
    else:
        changes: dict[str, Any] = {}
        if amplitude is not None:
            changes["amplitude"] = amplitude
        if frequency is not None:
            changes["frequency"] = frequency
        if changes:
            exc = exc.with_fields(**changes)
        if convention is not None:
            if isinstance(exc, BaseSine):
                import dataclasses

                exc = dataclasses.replace(exc, convention=convention)
            elif convention != "physical":
                raise OfrfError("--convention applies to base-displacement inputs only")
    exc.check(system)
    return system, exc


ModelArg = Annotated[Path, typer.Argument(help="Model file (TOML, version 1).", show_default=False)]
SetOpt = Annotated[Optional[list[str]], typer.Option("--set", help="Parameter value, name=value (repeatable).")]
SolverOpt = Annotated[Optional[list[str]], typer.Option(
    "--solver", help="Solver option key=value, e.g. harmonics=7 or stability=false (repeatable).")]
AmpOpt = Annotated[Optional[float], typer.Option("--amplitude", parser=strict_float,
                                                 help="Input amplitude (m for base input).")]
FreqOpt = Annotated[Optional[float], typer.Option("--frequency", parser=strict_float,
                                                  help="Excitation frequency, rad/s.")]
ConvOpt = Annotated[
    Optional[str],
    typer.Option("--convention", help="Base forcing convention: physical (m·Yb·ω²) or thesis (m·Yb·ω0²)."),
]
MethodOpt = Annotated[str, typer.Option("--method", help="hb (harmonic balance) or time (time domain).")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")]
SchedulerOpt = Annotated[Optional[str], typer.Option(
    "--scheduler", help="Run on the dask.distributed scheduler at this address (tcp://host:port).")]
WorkersOpt = Annotated[Optional[int], typer.Option(
    "--workers", parser=strict_int, help="Run on a local Dask cluster of N worker processes.")]


def compute_option(scheduler: str | None, workers: int | None) -> Any:
    """The :class:`ofrf.compute.Compute` of ``--scheduler``/``--workers`` (one-line errors, exit 2)."""
    from ..compute import Compute

    return Compute(scheduler=scheduler, workers=workers)
