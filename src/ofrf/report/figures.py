"""Figures (matplotlib, non-interactive backend): one style, axis labels with units.

Every function writes PNG (and SVG when asked) and returns the path(s).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["plot_transmissibility", "plot_surfaces", "plot_lines", "plot_map", "plot_branches", "plot_categories"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 110, "axes.grid": True, "grid.alpha": 0.3, "font.size": 9,
                         "svg.hashsalt": "ofrf"})  # deterministic SVG ids
    return plt


def _save(fig: Any, path: Path, svg: bool) -> list[Path]:
    path.parent.mkdir(parents=True, exist_ok=True)
    out = [path.with_suffix(".png")]
    # no dates or software versions in the files: the same figure is the same bytes
    fig.savefig(out[0], bbox_inches="tight", metadata={"Software": None})
    if svg:
        out.append(path.with_suffix(".svg"))
        fig.savefig(out[1], bbox_inches="tight", metadata={"Date": None, "Creator": None})
    _plt().close(fig)
    return out


def plot_transmissibility(curves: Mapping[str, Any], path: str | Path, *, xlabel: str = "frequency",
                          ylabel: str = "transmissibility", svg: bool = False) -> list[Path]:
    """Transmissibility curves on log–log axes; unstable points marked with crosses.

    Parameters
    ----------
    curves
        Label → :class:`~ofrf.solve.transmissibility.TransmissibilityCurve`.
    path
        Output file (the suffix is replaced by ``.png`` / ``.svg``).
    xlabel, ylabel
        Axis labels (with units).
    svg
        Also write SVG.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for label, c in curves.items():
        c.plot(ax=ax, label=label, xlabel=xlabel, ylabel=ylabel)
    ax.set_title("× unstable orbit; dotted: downward sweep; | on the axis: no periodic solution found (upward)",
                 fontsize=8)
    return _save(fig, Path(path), svg)


def plot_surfaces(surfaces: Mapping[str, Mapping[str, np.ndarray]], path: str | Path, *,
                  velocity_label: str = "velocity", displacement_label: str = "displacement",
                  force_label: str = "force", svg: bool = False) -> list[Path]:
    """Damping-force and spring-force surfaces of one or more designs (filled contours).

    Parameters
    ----------
    surfaces
        Label → ``{"v": (nv,), "x": (nx,), "damping": (nx, nv), "spring": (nx, nv)}``.
    path
        Output file.
    velocity_label, displacement_label, force_label
        Labels (with units) of the velocity and displacement axes and of the force colour bar.
    svg
        Also write SVG.
    """
    plt = _plt()
    n = len(surfaces)
    fig, axes = plt.subplots(n, 2, figsize=(8.0, 3.0 * n), squeeze=False)
    for row, (label, s) in enumerate(surfaces.items()):
        for col, key in enumerate(("damping", "spring")):
            ax = axes[row, col]
            cs = ax.contourf(s["v"], s["x"], s[key], levels=21, cmap="viridis")
            fig.colorbar(cs, ax=ax, label=force_label)
            ax.set_xlabel(velocity_label)
            ax.set_ylabel(displacement_label)
            ax.set_title(f"{label}: {key} force", fontsize=9)
    fig.tight_layout()
    return _save(fig, Path(path), svg)


def plot_lines(lines: Mapping[str, tuple[np.ndarray, np.ndarray]], path: str | Path, *, xlabel: str, ylabel: str,
               title: str = "", logx: bool = False, logy: bool = False, svg: bool = False) -> list[Path]:
    """Several curves ``label → (x, y)`` on one axes (NaN gaps where a point has no solution).

    Parameters
    ----------
    lines
        Label → ``(x, y)``, two arrays of the same shape ``(M,)``.
    path
        Output file (the suffix is replaced by ``.png`` / ``.svg``).
    xlabel, ylabel
        Axis labels (with units).
    title
        Axes title (none when empty).
    logx, logy
        Logarithmic ``x`` and ``y`` axes.
    svg
        Also write SVG.

    Returns
    -------
    list of pathlib.Path
        The PNG file, then the SVG file when asked.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for label, (x, y) in lines.items():
        ax.plot(x, y, label=label, lw=1.4)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    return _save(fig, Path(path), svg)


def plot_map(x: np.ndarray, y: np.ndarray, z: np.ndarray, path: str | Path, *, xlabel: str, ylabel: str,
             zlabel: str, marks: np.ndarray | None = None, shade: np.ndarray | None = None,
             points: Mapping[str, tuple[float, float]] | None = None, title: str = "",
             svg: bool = False) -> list[Path]:
    """A quantity over a 2-D grid (colour map); ``marks`` flags points without a valid value, ``shade`` a
    region drawn grey (e.g. where the periodic orbit found is unstable), ``points`` labelled designs.

    Parameters
    ----------
    x, y
        Axis values, ``(nx,)`` and ``(ny,)``.
    z
        Values, ``(nx, ny)`` (first index along ``x``); NaN where undefined.
    path
        Output file (the suffix is replaced by ``.png`` / ``.svg``).
    xlabel, ylabel, zlabel
        Labels (with units) of the axes and of the colour bar.
    marks
        Boolean ``(nx, ny)``: points drawn as small crosses (e.g. not converged).
    shade
        Boolean ``(nx, ny)``: points drawn grey, labelled "periodic orbit unstable".
    points
        Label → ``(x, y)``: designs drawn as triangles with their labels.
    title
        Axes title (none when empty).
    svg
        Also write SVG.

    Returns
    -------
    list of pathlib.Path
        The PNG file, then the SVG file when asked.
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    zz = np.ma.masked_invalid(np.asarray(z, dtype=float))
    if zz.count():
        from matplotlib.colors import LogNorm

        lo, hi = float(zz.min()), float(zz.max())
        norm = LogNorm(lo, hi) if lo > 0 and hi > 100 * lo else None  # (a wide range: the small values visible)
        mesh = ax.pcolormesh(x, y, zz.T, shading="nearest", cmap="viridis", norm=norm)
        fig.colorbar(mesh, ax=ax, label=zlabel)
    handles = []
    if shade is not None and np.any(shade):
        ax.pcolormesh(x, y, np.ma.masked_where(~np.asarray(shade).T, np.ones(np.shape(shade)).T),
                      shading="nearest", cmap=ListedColormap(["#b0b0b0"]), vmin=0.0, vmax=1.0)
        handles.append(Patch(color="#b0b0b0", label="periodic orbit unstable"))
    if marks is not None and np.any(marks):
        X, Y = np.meshgrid(x, y, indexing="ij")
        handles += ax.plot(X[marks], Y[marks], "x", color="#c0392b", ms=4, label="not converged")
    middle = 0.5 * (float(np.min(x)) + float(np.max(x)))
    for k, (name, pt) in enumerate((points or {}).items()):
        ax.plot(*pt, "^", color="white", mec="black", ms=8)
        right = pt[0] > middle  # (the label on the side with room)
        ax.annotate(name, pt, fontsize=7, xytext=(-8 if right else 8, 8 + 11 * k), textcoords="offset points",
                    ha="right" if right else "left", bbox={"boxstyle": "round,pad=0.2", "fc": "white", "alpha": 0.8})
    if handles:
        ax.legend(handles=handles, fontsize=8, loc="upper right")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    return _save(fig, Path(path), svg)


def plot_branches(branches: Mapping[str, Any], path: str | Path, *, output: str | None = None,
                  title: str = "", svg: bool = False) -> list[Path]:
    """Continued branches (label → :class:`~ofrf.solve.continuation.Branch`) on one axes.

    Stable parts solid, unstable dashed, special points marked (see :meth:`Branch.plot`).

    Parameters
    ----------
    branches
        Label → branch.
    path
        Output file (the suffix is replaced by ``.png`` / ``.svg``).
    output
        Output whose first-harmonic amplitude is drawn (default: each branch's first).
    title
        Axes title (none when empty).
    svg
        Also write SVG.

    Returns
    -------
    list of pathlib.Path
        The PNG file, then the SVG file when asked.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for label, br in branches.items():
        br.plot(output, ax=ax, label=label)
    y = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()])
    y = y[np.isfinite(y) & (y > 0)]
    if y.size and y.max() > 100 * y.min():  # (a wide range: the unstable and small parts stay visible)
        ax.set_yscale("log")
    if title:
        ax.set_title(title, fontsize=9)
    return _save(fig, Path(path), svg)


def plot_categories(x: np.ndarray, y: np.ndarray, code: np.ndarray, path: str | Path, *, colors: list[str],
                    xlabel: str, ylabel: str, title: str = "", marks: Mapping[str, tuple[float, float]] | None = None,
                    svg: bool = False) -> list[Path]:
    """A map of categories over a plane (``code[i, j]`` at ``(x[j], y[i])``), with labelled marks.

    Parameters
    ----------
    x, y
        Axis values, shapes ``(X,)`` and ``(Y,)``.
    code
        Category index per point, integers ``0 … len(colors) − 1``, shape ``(Y, X)``.
    path
        Output file (the suffix is replaced by ``.png`` / ``.svg``).
    colors
        One colour per category.
    xlabel, ylabel, title
        Axis labels (with units) and the title.
    marks
        Label → ``(x, y)`` points drawn as triangles with their labels.
    svg
        Also write SVG.

    Returns
    -------
    list of pathlib.Path
        The PNG file, then the SVG file when asked.
    """
    from matplotlib.colors import ListedColormap

    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.6, 4.4))
    n = len(colors)
    ax.pcolormesh(x, y, code, cmap=ListedColormap(colors), vmin=-0.5, vmax=n - 0.5, shading="nearest")
    for k, (name, pt) in enumerate((marks or {}).items()):
        ax.plot(*pt, "k^", ms=6)
        ax.annotate(name, pt, fontsize=7, xytext=(-60, -12 - 10 * k), textcoords="offset points",
                    arrowprops={"arrowstyle": "-", "lw": 0.5})
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=7)
    return _save(fig, Path(path), svg)
