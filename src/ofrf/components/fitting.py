"""From a published figure to a damper: axis calibration, least-squares polynomial fits, shape checks.

Examples
--------
>>> import numpy as np
>>> v = np.linspace(-0.5, 0.5, 41)
>>> rep = fit_damper(v, 900 * v + 2000 * v**2 + 1500 * v**3, order=3, window=(-0.5, 0.5))
>>> [round(c, 6) for c in rep.coefficients]
[900.0, 2000.0, 1500.0]
>>> rep.shape_ok
True
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._arrays import as_int
from .._input import numbered_lines, parse_number, read_text
from ..errors import DataFileError, OfrfError
from .damper import PolynomialDamper
from .realisability import Check, dissipative, monotone

__all__ = ["AxisCalibration", "THESIS_CALIBRATION", "EBERHARD_CURVE", "read_curve", "fit_damper", "FitReport",
           "compare_orders"]


@dataclass(frozen=True)
class AxisCalibration:
    """Affine pixel → physical maps from two reference points per axis.

    Parameters
    ----------
    x_pixels, x_values
        Two pixel abscissae and their velocities (m/s).
    y_pixels, y_values
        Two pixel ordinates and their forces (N).
    """

    x_pixels: tuple[float, float]
    x_values: tuple[float, float]
    y_pixels: tuple[float, float]
    y_values: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("x_pixels", "y_pixels"):
            a, b = getattr(self, name)
            if a == b:
                raise OfrfError(f"calibration {name}: the two reference pixels must differ")

    def velocity(self, x_px: Any) -> np.ndarray:
        """Velocity (m/s) of pixel abscissae.

        Parameters
        ----------
        x_px
            Pixel abscissae (scalar or array); the result has the same shape.
        """
        (p0, p1), (v0, v1) = self.x_pixels, self.x_values
        return v0 + (np.asarray(x_px, dtype=float) - p0) * (v1 - v0) / (p1 - p0)

    def force(self, y_px: Any) -> np.ndarray:
        """Force (N) of pixel ordinates.

        Parameters
        ----------
        y_px
            Pixel ordinates (scalar or array); the result has the same shape.
        """
        (p0, p1), (f0, f1) = self.y_pixels, self.y_values
        return f0 + (np.asarray(y_px, dtype=float) - p0) * (f1 - f0) / (p1 - p0)


#: The digitised comfort-optimal damper curve of Eberhard, Piram & Bestle (1999), shipped with the package.
EBERHARD_CURVE = Path(__file__).resolve().parent.parent / "data" / "eberhard1999_comfort_damper.csv"

#: The thesis's transforms v = (x_px − 108)/103.25 − 2, F = (308 − y_px)/303·3895 (method.md §6).
THESIS_CALIBRATION = AxisCalibration((108.0, 211.25), (-2.0, -1.0), (308.0, 5.0), (0.0, 3895.0))


def read_curve(path: str | Path, *, calibration: AxisCalibration | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a digitised curve (CSV; ``#`` comments).

    Columns ``velocity_m_s, force_N`` are used directly; with ``calibration``
    the pixel columns ``x_px, y_px`` are converted instead.

    Read strictly: a regular UTF-8 file of at most 16 MiB, the header row first, plain ASCII numbers in the
    two columns used (``float`` would also take ``1_0`` as 10 or fullwidth digits), finite values after the
    calibration, and one force per velocity — a velocity given twice with different forces is an error
    naming both lines (the same point twice is kept).

    Parameters
    ----------
    path
        CSV file with a header row.
    calibration
        Pixel → physical axis maps; ``None`` reads ``velocity_m_s, force_N`` (m/s, N) directly.

    Returns
    -------
    velocity, force : numpy.ndarray
        Sorted by velocity, shape ``(M,)``.

    Raises
    ------
    DataFileError
        Missing, unreadable, too large or non-UTF-8 file, a missing or repeated column, a malformed line or
        value, or conflicting points; one line with the file and the line (never the file's content).
    """
    text, name = read_text(path, what="damper curve (CSV)")
    need = ("x_px", "y_px") if calibration is not None else ("velocity_m_s", "force_N")
    header_line, values, lines = _curve_rows(text, name, need)
    if not header_line:
        raise DataFileError(f"{name}: no data (expected a header row with {need[0]}, {need[1]})")
    if not values:
        raise DataFileError(f"{name}: no data rows after the header row (line {header_line})")
    a = np.array(values)
    if calibration is None:
        v, f = a[:, 0], a[:, 1]
    else:
        with np.errstate(over="ignore", invalid="ignore"):
            v, f = calibration.velocity(a[:, 0]), calibration.force(a[:, 1])
    bad = ~(np.isfinite(v) & np.isfinite(f))
    if bad.any():
        raise DataFileError(f"{name}:{lines[int(np.argmax(bad))]}: value out of range after the pixel calibration")
    order = np.argsort(v, kind="stable")
    v, f = v[order], f[order]
    _one_force_per_velocity(v, f, np.asarray(lines)[order], name)
    return v, f


def _curve_rows(text: str, name: str, need: tuple[str, str]) -> tuple[int, list[tuple[float, float]], list[int]]:
    """The header line and the ``need`` columns of every data row of a curve file.

    Parameters
    ----------
    text
        The file's text.
    name
        File name for the messages.
    need
        The two column names read (abscissa, ordinate).

    Returns
    -------
    header_line : int
        Line of the header row (0 when the file has no data line).
    values : list of (float, float)
        The two numbers of every data row, in file order.
    lines : list of int
        The file line of every data row.

    Raises
    ------
    DataFileError
        A missing or repeated column, a missing or malformed value, or malformed CSV.
    """
    numbers: list[int] = []

    def data_lines() -> Any:
        for n, ln in numbered_lines(text):
            if ln.strip() and not ln.lstrip().startswith("#"):
                numbers.append(n)
                yield ln

    header_line = 0
    cols = (0, 0)
    values: list[tuple[float, float]] = []
    lines: list[int] = []
    try:
        for fields in csv.reader(data_lines()):
            n = numbers[-1]
            if not header_line:
                header_line = n
                cols = _curve_columns(fields, need, f"{name}:{n}")
                continue
            pair = []
            for col, k in zip(need, cols):
                if k >= len(fields):
                    raise DataFileError(f"{name}:{n}: no value in column '{col}'")
                pair.append(parse_number(fields[k], f"{name}:{n}: column '{col}'"))
            values.append((pair[0], pair[1]))
            lines.append(n)
    except csv.Error:
        raise DataFileError(f"{name}:{numbers[-1] if numbers else 1}: malformed CSV (an unclosed quote or a field "
                            f"longer than {csv.field_size_limit()} characters)") from None
    return header_line, values, lines


def _curve_columns(fields: list[str], need: tuple[str, str], where: str) -> tuple[int, int]:
    """Indices of the ``need`` columns in a header row; ``where`` (``file:line``) starts the messages."""
    header = [h.strip() for h in fields]
    for col in need:
        if col not in header:
            raise DataFileError(f"{where}: column '{col}' missing from the header row (the curve "
                                f"needs columns {need[0]} and {need[1]})")
        if header.count(col) > 1:
            raise DataFileError(f"{where}: column '{col}' appears twice in the header row")
    return header.index(need[0]), header.index(need[1])


def _one_force_per_velocity(v: np.ndarray, f: np.ndarray, lines: Any, name: str) -> None:
    """Refuse a velocity given twice with different forces (identical repeated points pass).

    Parameters
    ----------
    v, f
        Velocities sorted ascending and their forces, shape ``(M,)``.
    lines
        File line of each point, shape ``(M,)``.
    name
        File name for the message.

    Raises
    ------
    DataFileError
        Naming the two lines.
    """
    conflict = (v[1:] == v[:-1]) & (f[1:] != f[:-1])
    if conflict.any():
        k = int(np.argmax(conflict))
        a, b = sorted((int(lines[k]), int(lines[k + 1])))
        raise DataFileError(f"{name}:{b}: the same velocity as on line {a} with a different force (a curve has "
                            "one force per velocity: average or remove one of them)")


@dataclass(frozen=True, kw_only=True)
class FitReport:
    """A least-squares polynomial fit of a damper curve and its problems.

    Attributes
    ----------
    damper
        The fitted law.
    coefficients
        Coefficients of ``v^k`` (k from 0 with an intercept, else from 1).
    order, intercept, window, points
        Fit settings and the number of points in the window.
    rms, max_abs
        Residuals on the window, N.
    inflections
        Velocities (m/s) inside the window where ``∂²F/∂v² = 0``.
    checks
        Dissipativity and monotonicity on the window.
    sensitivity
        Relative change of each coefficient when each window edge moves by
        ``±edge_step`` (the largest over the four moves).
    problems
        One line per shape problem (negative slope, energy injection).
    """

    damper: PolynomialDamper
    coefficients: list[float]
    order: int
    intercept: bool
    window: tuple[float, float]
    points: int
    rms: float
    max_abs: float
    inflections: list[float]
    checks: list[Check]
    sensitivity: list[float] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def shape_ok(self) -> bool:
        """No negative slope and no energy injection inside the window."""
        return not self.problems

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"law": self.damper.text(), "coefficients": self.coefficients, "order": self.order,
                "intercept": self.intercept, "window": list(self.window), "points": self.points, "rms": self.rms,
                "max_abs": self.max_abs, "inflections": self.inflections,
                "checks": [c.to_dict() for c in self.checks], "window_sensitivity": self.sensitivity,
                "problems": self.problems, "shape_ok": self.shape_ok}


_OVERFLOW = ("the fit overflows double precision: the forces or velocities are too large in magnitude "
             "(rescale the data)")


def _lstsq(v: np.ndarray, f: np.ndarray, order: int, intercept: bool) -> np.ndarray:
    k0 = 0 if intercept else 1
    with np.errstate(over="ignore", invalid="ignore"):
        A = np.stack([v**k for k in range(k0, order + 1)], axis=1)
    if A.shape[0] < A.shape[1]:
        raise OfrfError(f"{A.shape[0]} points in the window for {A.shape[1]} coefficients")
    if not np.all(np.isfinite(A)):
        raise OfrfError(f"fit_damper: v^{order} overflows double precision: the velocities are too large in "
                        "magnitude for this order (rescale the data)")
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            c, _, rank, _ = np.linalg.lstsq(A, f, rcond=None)
    except np.linalg.LinAlgError:
        raise OfrfError(f"fit_damper: {_OVERFLOW}") from None
    if not np.all(np.isfinite(c)):
        raise OfrfError(f"fit_damper: {_OVERFLOW}")
    if rank < A.shape[1]:
        raise OfrfError(f"fit_damper: the {A.shape[0]} points in the window determine only {rank} of the "
                        f"{A.shape[1]} coefficients (too few distinct velocities for order {order})")
    return c


def _real_points(x: Any, what: str) -> np.ndarray:
    a = np.asarray(x)
    if a.dtype == bool or a.dtype.kind not in "iuf":
        raise OfrfError(f"fit_damper: {what}: expected real numbers")
    a = a.astype(float).reshape(-1)
    bad = ~np.isfinite(a)
    if bad.any():
        raise OfrfError(f"fit_damper: {what}: point {int(np.argmax(bad))} is not finite")
    return a


def fit_damper(v: Any, force: Any, *, order: int = 3, window: Sequence[float] = (-0.51, 0.51),
               intercept: bool = False, edge_step: float = 0.01) -> FitReport:
    """Least-squares polynomial fit ``F = Σ c_k v^k`` over a velocity window, with shape checks.

    Every number of the report is finite: data whose magnitude makes the fit overflow double precision (a
    power ``v^k``, a coefficient or a squared residual beyond ~10³⁰⁸, as forces of ~10¹⁵⁴ N and more give)
    are refused, as are non-finite points and a window whose points do not determine all coefficients.

    Parameters
    ----------
    v, force
        Curve points, m/s and N (finite real numbers).
    order
        Polynomial order (1…9).
    window
        Velocity window ``(lo, hi)``, m/s; points with ``lo ≤ v ≤ hi`` are fitted.
    intercept
        Fit a constant term (default: ``F(0) = 0``).
    edge_step
        Window-edge move (m/s, finite, ≥ 0) for the coefficient sensitivity.

    Returns
    -------
    FitReport

    Raises
    ------
    OfrfError
        For non-finite or non-numeric points, a bad window or edge step, too few distinct velocities in the
        window, or a fit that overflows (one line).
    """
    v = _real_points(v, "velocity")
    f = _real_points(force, "force")
    if v.size != f.size or v.size == 0:
        raise OfrfError("velocity and force need the same, non-zero number of points")
    order = as_int(order, "order", minimum=1, maximum=9)
    lo, hi = (float(w) for w in window)
    if not lo < hi:
        raise OfrfError(f"window: expected lo < hi, got ({lo:g}, {hi:g})")
    edge_step = float(edge_step)
    if not (np.isfinite(edge_step) and edge_step >= 0):
        raise OfrfError(f"edge_step: expected a finite step ≥ 0 m/s, got {edge_step:g}")
    m = (v >= lo) & (v <= hi)
    c = _lstsq(v[m], f[m], int(order), intercept)
    k0 = 0 if intercept else 1
    damper = PolynomialDamper({(k0 + i, 0): float(ci) for i, ci in enumerate(c)})
    P = np.polynomial.Polynomial(np.r_[np.zeros(k0), c])
    with np.errstate(over="ignore", invalid="ignore"):
        res = P(v[m]) - f[m]
        rms = float(np.sqrt(np.mean(res**2)))
        max_abs = float(np.abs(res).max())
    if not (np.isfinite(rms) and np.isfinite(max_abs)):
        raise OfrfError(f"fit_damper: {_OVERFLOW}")
    infl = sorted(float(r.real) for r in P.deriv(2).roots() if abs(r.imag) < 1e-12 and lo < r.real < hi)
    span = (max(lo, float(v[m].min())), min(hi, float(v[m].max())))
    checks = [dissipative(damper, span), monotone(damper, span)]
    problems = [ch.detail for ch in checks if not ch.ok]
    sens = np.zeros(c.size)
    for dlo, dhi in ((-edge_step, 0), (edge_step, 0), (0, -edge_step), (0, edge_step)):
        mm = (v >= lo + dlo) & (v <= hi + dhi)
        try:
            c2 = _lstsq(v[mm], f[mm], int(order), intercept)
        except OfrfError:
            continue
        with np.errstate(over="ignore", invalid="ignore"):
            sens = np.maximum(sens, np.abs(c2 - c) / np.maximum(np.abs(c), 1e-300))
    if not np.all(np.isfinite(sens)):
        raise OfrfError("fit_damper: the window-edge sensitivity overflows (a coefficient is zero or the data are "
                        "too large in magnitude)")
    return FitReport(damper=damper, coefficients=[float(x) for x in c], order=int(order), intercept=bool(intercept),
                     window=(lo, hi), points=int(m.sum()), rms=rms, max_abs=max_abs, inflections=infl,
                     checks=checks, sensitivity=[float(x) for x in sens], problems=problems)


def compare_orders(v: Any, force: Any, orders: Sequence[int] = (1, 2, 3, 4, 5), **options: Any) -> list[FitReport]:
    """:func:`fit_damper` for several orders (for order selection: residual *and* shape).

    Parameters
    ----------
    v, force
        Curve points, m/s and N, shape ``(M,)``.
    orders
        Polynomial orders to fit (each 1…9).
    **options
        Further keyword arguments of :func:`fit_damper` (``window``, ``intercept``, ``edge_step``).

    Returns
    -------
    list of FitReport
        One report per order, in the order of ``orders``.
    """
    return [fit_damper(v, force, order=o, **options) for o in orders]
