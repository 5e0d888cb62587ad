"""Field types of study files: numbers (or constant expressions), ranges, bands, curves."""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, BeforeValidator, ConfigDict

from .._limits import MAX_POINTS
from ..errors import OfrfError
from ..files import StrictModel

__all__ = ["Curve", "CurveSpec", "SpecModel", "Number", "Range", "check_band", "check_box", "check_frequencies"]


class SpecModel(StrictModel):
    """A table of a study file: unknown keys refused, immutable once validated."""

    model_config = ConfigDict(frozen=True)


def _constant(v: Any) -> Any:
    """A number, or a constant expression string read by the whitelisted parser (never evaluated as code)."""
    if isinstance(v, bool):
        raise ValueError(f"expected a number, got {v!r}")
    if isinstance(v, int | float):
        if not math.isfinite(float(v)):
            raise ValueError(f"expected a finite number, got {v!r}")
        return float(v)
    if isinstance(v, str):
        from ..model.expr import parse_expression

        try:
            e = parse_expression(v)
        except OfrfError as exc:
            raise ValueError(str(exc)) from None
        if not e.is_constant:
            raise ValueError(f"expected a number or a constant expression, got {v!r} (it names "
                             f"{', '.join(sorted(e.symbols()))})")
        out = float(np.asarray(e.evaluate({})).reshape(-1)[0])
        if not math.isfinite(out):
            raise ValueError(f"expression {v!r} is not finite")
        return out
    raise ValueError(f"expected a number, got {v!r}")


Number = Annotated[float, BeforeValidator(_constant)]
"""A finite number, or a constant expression such as ``"1641/2"`` (parsed, never evaluated as code)."""


def _range(r: list[float]) -> list[float]:
    if len(r) != 2 or not r[0] < r[1]:
        raise ValueError(f"expected [lo, hi] with lo < hi, got {r}")
    return r


Range = Annotated[list[float], AfterValidator(_range)]
"""``[lo, hi]`` with ``lo < hi`` (an error names the key holding it)."""


def check_box(v: dict[str, list[float]]) -> dict[str, list[float]]:
    """A parameter box: at least one ``name = [lo, hi]``.

    Parameters
    ----------
    v
        Parameter name → ``[lo, hi]``.
    """
    if not v:
        raise ValueError("expected at least one parameter = [lo, hi]")
    return v


def check_band(v: list[float] | None) -> list[float] | None:
    """``[start, stop, count]`` of log-spaced frequencies, or ``None``.

    Parameters
    ----------
    v
        The band, or ``None``.
    """
    if v is not None and (len(v) != 3 or not 0 < v[0] < v[1] or v[2] < 1 or v[2] != int(v[2])):
        raise ValueError(f"expected [start, stop, count] with 0 < start < stop and an integer count, got {v}")
    if v is not None and v[2] > MAX_POINTS:
        raise ValueError(f"{int(v[2])} frequencies; at most {MAX_POINTS} per step")
    return v


def check_frequencies(v: list[float]) -> list[float]:
    """``[start, stop, count]`` with ``0 < start < stop`` and an integer ``count ≥ 2``.

    Parameters
    ----------
    v
        The frequencies (rad/s).
    """
    if len(v) != 3 or not 0 < v[0] < v[1] or v[2] < 2 or v[2] != int(v[2]):
        raise ValueError(f"expected [start, stop, count] with 0 < start < stop and an integer count ≥ 2, got {v}")
    if v[2] > MAX_POINTS:
        raise ValueError(f"{int(v[2])} frequencies; at most {MAX_POINTS} per step")
    return v


class CurveSpec(SpecModel):
    """A named parameter set of a step: ``set`` values on top of a named design (``use``)."""

    name: str
    set: dict[str, Number] = {}
    use: str | None = None


def _curve(v: Any) -> Any:
    return {"name": v, "use": v} if isinstance(v, str) else v


Curve = Annotated[CurveSpec, BeforeValidator(_curve)]
"""A curve: a design's name (``"linear"``) or a table ``{name, set, use}``."""
