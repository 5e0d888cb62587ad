"""The Fiala tyre (Adams ``.tir``, ``PROPERTY_FILE_FORMAT = 'FIALA'``): vertical properties and lateral force.

Lateral force of the Fiala model at slip angle ``α`` and vertical load ``Fz`` (pure side slip):

- friction falls with slip, ``μ = UMAX − (UMAX − UMIN)·|tan α|`` (not below UMIN);
- below the critical slip angle ``α* = atan(3 μ Fz / Cα)``: ``H = 1 − Cα |tan α| / (3 μ Fz)``,
  ``Fy = μ Fz (1 − H³) sign α``;
- beyond it the tyre slides: ``Fy = μ Fz sign α``.

For small ``α`` this is ``Cα tan α``: the cornering stiffness ``Cα`` (CALPHA) does not depend on the load,
while the saturation ``μ Fz`` does (the load sensitivity of the Fiala tyre). The sign here is the
vehicle-dynamics one (a positive slip angle gives a positive cornering force); Adams's SAE axes give the
opposite sign.

Examples
--------
>>> t = FialaTyre(calpha=800.0 * 180 / 3.141592653589793)
>>> round(float(t.lateral_force(0.001, 4000.0)), 2)   # ≈ Cα·α = 45.84 N for small α
45.66
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ModelError

__all__ = ["THESIS_TYRE", "FialaTyre", "read_tir", "TIR_DIMENSION", "TIR_PARAMETER"]

THESIS_TYRE = Path(__file__).resolve().parent.parent / "data" / "thesis_fiala.tir"
"""The thesis's Fiala tyre file (appendix E), shipped."""


@dataclass(frozen=True, kw_only=True)
class FialaTyre:
    """Fiala tyre properties in SI units.

    Parameters
    ----------
    unloaded_radius, width
        m.
    aspect_ratio
        Section height / width.
    vertical_stiffness
        N/m.
    vertical_damping
        N·s/m.
    rolling_resistance
        Rolling-resistance coefficient, as in the file (dimensionless).
    cslip
        Longitudinal slip stiffness, N (per unit slip).
    calpha
        Cornering stiffness, N/rad.
    cgamma
        Camber stiffness, N/rad.
    umin, umax
        Friction coefficients at full and at zero slip.
    """

    unloaded_radius: float = 0.3099
    width: float = 0.235
    aspect_ratio: float = 0.45
    vertical_stiffness: float = 310e3
    vertical_damping: float = 3100.0
    rolling_resistance: float = 0.0
    cslip: float = 1000.0
    calpha: float = 800.0 * 180 / math.pi
    cgamma: float = 0.0
    umin: float = 0.9
    umax: float = 1.0

    def __post_init__(self) -> None:
        for f in ("unloaded_radius", "width", "vertical_stiffness", "calpha", "umax"):
            v = getattr(self, f)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ModelError(f"tyre.{f}: expected a positive number, got {v!r}")
        if not 0 < self.umin <= self.umax:
            raise ModelError(f"tyre: expected 0 < UMIN ≤ UMAX, got UMIN = {self.umin}, UMAX = {self.umax}")

    def friction(self, alpha: Any) -> np.ndarray:
        """Friction coefficient at slip angle ``alpha`` (rad).

        Parameters
        ----------
        alpha
            Slip angle, rad, any shape.
        """
        s = np.abs(np.tan(np.asarray(alpha, dtype=float)))
        return np.maximum(self.umax - (self.umax - self.umin) * s, self.umin)

    def lateral_force(self, alpha: Any, fz: Any) -> np.ndarray:
        """Cornering force, N (0 where the wheel carries no load).

        Parameters
        ----------
        alpha
            Slip angle, rad.
        fz
            Vertical load, N (broadcast with ``alpha``).
        """
        a = np.asarray(alpha, dtype=float)
        fz = np.maximum(np.asarray(fz, dtype=float), 0.0)
        mu = self.friction(a)
        ta = np.abs(np.tan(a))
        with np.errstate(divide="ignore", invalid="ignore"):
            H = 1.0 - self.calpha * ta / (3.0 * mu * fz)
        sliding = ~(H > 0)
        f = np.where(sliding, mu * fz, mu * fz * (1.0 - np.clip(H, 0.0, 1.0) ** 3))
        return np.where(fz > 0, np.sign(a) * f, 0.0)

    def critical_slip_angle(self, fz: Any) -> np.ndarray:
        """Slip angle where the contact patch starts to slide fully, rad (``atan(3 μ Fz / Cα)``, μ there).

        Parameters
        ----------
        fz
            Vertical load, N.
        """
        fz = np.asarray(fz, dtype=float)
        a = np.arctan(3 * self.umax * fz / self.calpha)
        for _ in range(50):  # μ depends on α: fixed point
            a = np.arctan(3 * self.friction(a) * fz / self.calpha)
        return a

    def to_dict(self) -> dict[str, float]:
        """Properties, SI units."""
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


TIR_DIMENSION = ("UNLOADED_RADIUS", "WIDTH", "ASPECT_RATIO", "RIM_RADIUS", "RIM_WIDTH")
"""``[DIMENSION]`` keys :func:`read_tir` accepts (the rim's are graphics only and are ignored)."""
TIR_PARAMETER = ("VERTICAL_STIFFNESS", "VERTICAL_DAMPING", "ROLLING_RESISTANCE", "CSLIP", "CALPHA", "CGAMMA",
                 "UMIN", "UMAX", "RELAX_LENGTH_X", "RELAX_LENGTH_Y", "RLENX", "RLENY", "MGAMMA", "CSPIN",
                 "ROLLING_RADIUS_FACTOR", "LOW_SPEED_THRESHOLD", "DAMP_X", "DAMP_Y")
"""``[PARAMETER]`` keys :func:`read_tir` accepts; those after ``UMAX`` (relaxation lengths, transient and
numerical settings) do not enter the steady-state Fiala forces and are read (as numbers) but ignored."""


def read_tir(path: str | Path) -> FialaTyre:
    """A Fiala tyre property file (Adams ``.tir``) in SI units.

    ``[UNITS]`` is honoured: lengths (``UNLOADED_RADIUS``, ``WIDTH``; stiffness per length, damping per
    length), forces, time (damping) and angles — with ``ANGLE = 'degree'``, ``CALPHA`` and ``CGAMMA`` are per
    degree.

    Read strictly: a regular UTF-8 file of at most 1 MiB, each section and key once, plain ASCII numbers,
    only the keys of :data:`TIR_DIMENSION` and :data:`TIR_PARAMETER` in ``[DIMENSION]`` and ``[PARAMETER]``
    (a misspelt optional key would silently give its default), and in range: ``UNLOADED_RADIUS``, ``WIDTH``,
    ``VERTICAL_STIFFNESS``, ``CSLIP``, ``CALPHA``, ``UMIN``, ``UMAX`` > 0 with ``UMIN ≤ UMAX``;
    ``ASPECT_RATIO``, ``VERTICAL_DAMPING``, ``ROLLING_RESISTANCE`` ≥ 0; ``CGAMMA`` of either sign (its sign
    is a convention of the axes; the Fiala forces do not use it).

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    FialaTyre
        The properties in SI units.

    Raises
    ------
    DataFileError
        Missing or unreadable file, not a Fiala file, malformed line, a section or key given twice, unknown key
        or unit, a missing field, or a value that is not a plain number or is out of range; one line with the
        file, line and key (never the file's content). A :class:`~ofrf.errors.ModelError`.
    """
    from ..errors import DataFileError
    from ._property_file import ANGLE_UNITS, FORCE_UNITS, LENGTH_UNITS, TIME_UNITS, read_property_file

    f = read_property_file(path, "tyre property file")
    f.check_units()
    f.require_section("MODEL")
    if f.string("MODEL", "PROPERTY_FILE_FORMAT").strip().upper() != "FIALA":
        raise DataFileError(f"{f.where('MODEL', 'PROPERTY_FILE_FORMAT')}: only 'FIALA' is supported")
    f.require_section("DIMENSION")
    f.require_section("PARAMETER")
    f.check_keys("DIMENSION", TIR_DIMENSION, "a Fiala tyre")
    f.check_keys("PARAMETER", TIR_PARAMETER, "a Fiala tyre")
    for key in TIR_PARAMETER[TIR_PARAMETER.index("UMAX") + 1:]:
        if f.has("PARAMETER", key):
            f.number("PARAMETER", key)  # ignored, but a number
    m = f.unit("LENGTH", LENGTH_UNITS, "mm")
    n = f.unit("FORCE", FORCE_UNITS, "newton")
    rad = f.unit("ANGLE", ANGLE_UNITS, "degree")
    s = f.unit("TIME", TIME_UNITS, "sec")
    d, p = "DIMENSION", "PARAMETER"
    umin = f.number(p, "UMIN", minimum=0.0, exclusive=True)
    umax = f.number(p, "UMAX", minimum=0.0, exclusive=True)
    if umin > umax:
        raise DataFileError(f"{f.where(p, 'UMIN')}: expected UMIN ≤ UMAX (UMAX on line "
                            f"{f.sections[p]['UMAX'].line})")
    return FialaTyre(
        unloaded_radius=f.number(d, "UNLOADED_RADIUS", scale=m, minimum=0.0, exclusive=True),
        width=f.number(d, "WIDTH", scale=m, minimum=0.0, exclusive=True),
        aspect_ratio=f.number(d, "ASPECT_RATIO", 0.0, minimum=0.0),
        vertical_stiffness=f.number(p, "VERTICAL_STIFFNESS", scale=n / m, minimum=0.0, exclusive=True),
        vertical_damping=f.number(p, "VERTICAL_DAMPING", 0.0, scale=n * s / m, minimum=0.0),
        rolling_resistance=f.number(p, "ROLLING_RESISTANCE", 0.0, minimum=0.0),
        cslip=f.number(p, "CSLIP", scale=n, minimum=0.0, exclusive=True),
        calpha=f.number(p, "CALPHA", scale=n / rad, minimum=0.0, exclusive=True),
        cgamma=f.number(p, "CGAMMA", 0.0, scale=n / rad),
        umin=umin,
        umax=umax,
    )
