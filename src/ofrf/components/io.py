"""Export and import of damper characteristics: CSV (m/s, N) and Adams-style spline tables (mm/s, N).

Examples
--------
>>> import tempfile, pathlib
>>> from ofrf.components.damper import PolynomialDamper
>>> d = PolynomialDamper.cubic(937.2, 1882.0, 1641.0)
>>> with tempfile.TemporaryDirectory() as t:
...     path = write_spline(d, pathlib.Path(t) / "damper.spl", (-0.5, 0.5), points=11)
...     v, f = read_spline(path)
>>> float(v[0]), round(float(f[-1]), 6)
(-0.5, 1144.225)
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from .._input import numbered_lines, parse_number, read_text
from ..errors import DataFileError, OfrfError

__all__ = ["write_csv", "read_csv", "write_spline", "read_spline"]


def _samples(damper: Any, v_range: Any, points: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = (float(x) for x in v_range)
    if not lo < hi or points < 2:
        raise OfrfError("export: expected a velocity range lo < hi and at least 2 points")
    v = np.linspace(lo, hi, int(points))
    return v, np.asarray(damper.force(v), dtype=float)


def write_csv(damper: Any, path: str | Path, v_range: Any = (-1.0, 1.0), *, points: int = 101) -> Path:
    """Samples ``velocity_m_s, force_N`` as CSV (values written with 17 significant digits).

    Parameters
    ----------
    damper
        Characteristic with ``force(v)`` (N, ``v`` in m/s).
    path
        Output file.
    v_range
        Velocity range ``(lo, hi)`` sampled, m/s.
    points
        Number of equally spaced samples (≥ 2).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    v, f = _samples(damper, v_range, points)
    p = Path(path)
    with p.open("w", newline="", encoding="utf-8") as fh:
        fh.write(f"# damper characteristic {getattr(damper, 'text', lambda: '')()}\n")
        w = csv.writer(fh)
        w.writerow(["velocity_m_s", "force_N"])
        w.writerows([[repr(float(a)), repr(float(b))] for a, b in zip(v, f)])
    return p


def read_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read what :func:`write_csv` writes (or any ``velocity_m_s, force_N`` CSV).

    Parameters
    ----------
    path
        CSV file.

    Returns
    -------
    velocity, force : numpy.ndarray
        m/s and N, sorted by velocity, shape ``(M,)``.

    Raises
    ------
    DataFileError
        As :func:`~ofrf.components.fitting.read_curve` (strict reading, one line naming the file and line).
    """
    from .fitting import read_curve

    return read_curve(path)


def write_spline(damper: Any, path: str | Path, v_range: Any = (-1.0, 1.0), *, points: int = 101,
                 name: str = "damper") -> Path:
    """An Adams-style spline block: ``$SPLINE`` header, then ``velocity (mm/s), force (N)`` rows.

    Parameters
    ----------
    damper
        Characteristic with ``force(v)`` (N, ``v`` in m/s).
    path
        Output file.
    v_range
        Velocity range ``(lo, hi)`` sampled, m/s.
    points
        Number of equally spaced samples (≥ 2).
    name
        Spline name written to the ``NAME`` line.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    v, f = _samples(damper, v_range, points)
    p = Path(path)
    lines = ["$---------------------------------------------------------------SPLINE", "[SPLINE]",
             f"NAME = '{name}'", "UNITS = 'mm/s, N'", "(XY_DATA)", "{ velocity force }"]
    lines += [f"{float(1000.0 * a)!r} {float(b)!r}" for a, b in zip(v, f)]
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p


def read_spline(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a spline table (velocity mm/s → m/s, force N).

    Read strictly, like :func:`~ofrf.components.fitting.read_curve`: a regular UTF-8 file of at most
    16 MiB, two plain ASCII numbers per row after the ``{ … }`` header, and one force per velocity.

    Parameters
    ----------
    path
        Spline file as written by :func:`write_spline`.

    Returns
    -------
    velocity, force : numpy.ndarray
        m/s and N, in file order, shape ``(M,)``.

    Raises
    ------
    DataFileError
        Missing, unreadable, too large or non-UTF-8 file, a malformed row, no rows, or a velocity given twice
        with different forces; one line with the file and the line (never the file's content).
    """
    from .fitting import _one_force_per_velocity

    text, name = read_text(path, what="spline file")
    rows: list[tuple[float, float]] = []
    lines: list[int] = []
    started = False
    for n, ln in numbered_lines(text):
        s = ln.strip()
        if not s or s.startswith(("$", "!")):
            continue
        if s.startswith("{"):
            started = True
            continue
        if not started:
            continue
        parts = s.split()
        if len(parts) != 2:
            raise DataFileError(f"{name}:{n}: expected two numbers 'velocity force', got {len(parts)} fields")
        a = parse_number(parts[0], f"{name}:{n}: velocity")
        b = parse_number(parts[1], f"{name}:{n}: force")
        rows.append((a / 1000.0, b))
        lines.append(n)
    if not rows:
        raise DataFileError(f"{name}: no data rows after the '{{ velocity force }}' header")
    a = np.array(rows)
    order = np.argsort(a[:, 0], kind="stable")
    _one_force_per_velocity(a[order, 0], a[order, 1], np.asarray(lines)[order], name)
    return a[:, 0], a[:, 1]
