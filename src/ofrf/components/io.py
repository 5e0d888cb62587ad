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

from ..errors import OfrfError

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

    Parameters
    ----------
    path
        Spline file as written by :func:`write_spline`.

    Returns
    -------
    velocity, force : numpy.ndarray
        m/s and N, in file order, shape ``(M,)``.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise OfrfError(f"{p}: no such file") from None
    rows, started = [], False
    for n, ln in enumerate(text.splitlines(), 1):
        s = ln.strip()
        if not s or s.startswith(("$", "!")):
            continue
        if s.startswith("{"):
            started = True
            continue
        if not started:
            continue
        try:
            a, b = (float(x) for x in s.split())
        except ValueError:
            raise OfrfError(f"{p.name}: line {n}: expected 'velocity force', got {s!r}") from None
        rows.append((a / 1000.0, b))
    if not rows:
        raise OfrfError(f"{p.name}: no data rows after the '{{ velocity force }}' header")
    a = np.array(rows)
    return a[:, 0], a[:, 1]
