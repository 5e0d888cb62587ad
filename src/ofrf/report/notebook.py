"""Helpers behind the result objects' ``.plot()`` and notebook ``_repr_html_`` (matplotlib imported lazily).

Examples
--------
>>> html = repr_html("SteadyState", [{"output": "F", "amplitude": 1526.86}], note="converged")
>>> html.startswith("<div") and "<b>SteadyState</b>" in html and "1526.86" in html
True
"""

from __future__ import annotations

import html as _html
from collections.abc import Sequence
from typing import Any

__all__ = ["repr_html", "figure_axes", "status_colour"]

_MAX_ROWS = 30


def status_colour(status: str) -> str:
    """CSS colour of a status string (green converged, amber unstable, red otherwise).

    Parameters
    ----------
    status
        A status value such as ``"converged"`` (anything with a matching ``str()``).

    Returns
    -------
    str
        A hex CSS colour, e.g. ``"#176f2c"``.
    """
    return {"converged": "#176f2c", "unstable": "#b36b00"}.get(str(status), "#a61b1b")


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return f'<td style="text-align:right">{v:.6g}</td>'
    if isinstance(v, complex):
        return f'<td style="text-align:right">{v.real:.6g}{v.imag:+.6g}j</td>'
    s = "" if v is None else str(v)
    if s in ("converged", "unstable", "failed", "diverging", "ill-conditioned", "not-periodic", "not-settled"):
        return f'<td style="color:{status_colour(s)};font-weight:600">{_html.escape(s)}</td>'
    return f"<td>{_html.escape(s)}</td>"


def repr_html(title: str, rows: Sequence[dict[str, Any]], *, note: str = "") -> str:
    """A compact HTML table for Jupyter.

    Parameters
    ----------
    title
        Bold heading (the class name).
    rows
        Table rows, dicts with the same keys; at most 30 are shown (a line says how many were left out).
    note
        Text after the title (e.g. a status summary).
    """
    head = f"<b>{_html.escape(title)}</b>" + (f" — {_html.escape(note)}" if note else "")
    parts = [f'<div style="font-size:90%">{head}']
    if rows:
        keys = list(dict.fromkeys(k for r in rows for k in r))
        parts.append('<table style="border-collapse:collapse"><tr>'
                     + "".join(f"<th>{_html.escape(str(k))}</th>" for k in keys) + "</tr>")
        for r in rows[:_MAX_ROWS]:
            parts.append("<tr>" + "".join(_cell(r.get(k)) for k in keys) + "</tr>")
        parts.append("</table>")
        if len(rows) > _MAX_ROWS:
            parts.append(f"<i>… {len(rows) - _MAX_ROWS} more rows</i>")
    parts.append("</div>")
    return "".join(parts)


def figure_axes(ax: Any = None, *, figsize: tuple[float, float] = (6.4, 4.0)) -> tuple[Any, Any]:
    """``(figure, axes)``: those of ``ax``, or a new figure with one axes.

    Parameters
    ----------
    ax
        Existing matplotlib axes to draw into, or ``None``.
    figsize
        Size of a new figure, inches.
    """
    if ax is not None:
        return ax.figure, ax
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=figsize)
    ax.grid(True, alpha=0.3)
    return fig, ax
