"""Designs of experiments over a box of parameters.

Examples
--------
>>> pts = design_points({"a": (0.0, 10.0), "b": (-1.0, 0.0)}, 8, kind="sobol", seed=1)
>>> sorted(pts), pts["a"].shape
(['a', 'b'], (8,))
>>> bool(pts["a"].min() >= 0 and pts["b"].max() <= 0)
True
>>> design_points({"a": (0.0, 1.0)}, 3, kind="grid")["a"].tolist()
[0.0, 0.5, 1.0]
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from typing import Literal

import numpy as np

from .._arrays import as_int
from ..errors import OfrfError
from ..surrogate import box_text

__all__ = ["Box", "check_space", "design_points", "box_text", "DESIGNS"]

Box = dict[str, tuple[float, float]]
DESIGNS = ("sobol", "lhs", "grid", "random")
# a grid's points per axis are ceil(n^(1/d)); this slack keeps an exact power whose root rounds up
# (n = 3125, d = 5: 5.000000000000001) from getting one point more per axis
_ROOT_SLACK = 1e-9
# a grid has at least both edges of every axis
_MIN_GRID_AXIS = 2


def check_space(space: Mapping[str, tuple[float, float]], what: str = "space") -> Box:
    """Validate ``name → (lo, hi)`` with finite ``lo < hi``; returns a plain dict of floats.

    Parameters
    ----------
    space
        Parameter name → ``(lo, hi)`` in the parameter's unit; at least one entry.
    what
        Name used in error messages (e.g. the key of a study file).

    Raises
    ------
    OfrfError
        For an empty or malformed space, or bounds that are not finite with ``lo < hi``.
    """
    if not isinstance(space, Mapping) or not space:
        raise OfrfError(f"{what}: expected a table name = [lo, hi] with at least one parameter")
    out: Box = {}
    for name, rng in space.items():
        try:
            lo, hi = (float(x) for x in rng)
        except (TypeError, ValueError):
            raise OfrfError(f"{what}.{name}: expected [lo, hi], got {rng!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
            raise OfrfError(f"{what}.{name}: expected [lo, hi] with finite lo < hi, got [{lo:g}, {hi:g}]")
        out[str(name)] = (lo, hi)
    return out


def design_points(space: Mapping[str, tuple[float, float]], n: int, *,
                  kind: Literal["sobol", "lhs", "grid", "random"] = "sobol", seed: int = 0) -> dict[str, np.ndarray]:
    """Points filling a box.

    Parameters
    ----------
    space
        Parameter → ``(lo, hi)``.
    n
        Number of points (``grid``: at least ``n``, the same count per axis).
    kind
        ``"sobol"`` (scrambled Sobol sequence), ``"lhs"`` (Latin hypercube),
        ``"grid"`` (tensor grid including the box edges) or ``"random"``.
    seed
        Seed of the random scrambling / sampling (reproducible).

    Returns
    -------
    dict
        Parameter → array ``(M,)``.
    """
    box = check_space(space)
    n = as_int(n, "points", minimum=1)
    if kind not in DESIGNS:
        raise OfrfError(f"design must be one of {', '.join(DESIGNS)}, got {kind!r}")
    d = len(box)
    lo = np.array([v[0] for v in box.values()])
    hi = np.array([v[1] for v in box.values()])
    if kind == "grid":
        per = max(_MIN_GRID_AXIS, math.ceil(n ** (1.0 / d) - _ROOT_SLACK))
        axes = np.meshgrid(*[np.linspace(0.0, 1.0, per)] * d, indexing="ij")
        unit = np.stack([a.ravel() for a in axes], axis=1)
    elif kind == "random":
        unit = np.random.default_rng(seed).random((int(n), d))
    else:
        from scipy.stats import qmc

        sampler = qmc.Sobol(d, scramble=True, seed=seed) if kind == "sobol" else qmc.LatinHypercube(d, seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Sobol balance warning for n not a power of 2
            unit = sampler.random(int(n))
    pts = lo + unit * (hi - lo)
    return {name: pts[:, i].copy() for i, name in enumerate(box)}
