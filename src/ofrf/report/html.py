"""A self-contained HTML report: tables, embedded figures, warnings and the study files, no external assets.

Examples
--------
>>> html = render_report("Demo", [Section("Table", rows=[{"a": 1.0, "b": "x<y"}])])
>>> "<table>" in html and "x&lt;y" in html
True
"""

from __future__ import annotations

import base64
import html as _html
from collections.abc import Sequence
from dataclasses import KW_ONLY, dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Section", "render_report", "write_report"]

_STYLE = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em auto;max-width:1100px;color:#222}
h1{font-size:1.6em}h2{font-size:1.25em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.85em}td,th{border:1px solid #ccc;padding:.25em .5em}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}
.ok{color:#176f2c;font-weight:600}.bad{color:#a61b1b;font-weight:600}.warn{background:#fff6dd;border-left:4px solid
#e0a800;padding:.4em .8em;margin:.4em 0}img{max-width:100%;border:1px solid #ddd;margin:.4em 0}pre{background:#f7f7f7;
padding:.6em;overflow:auto;font-size:.8em}
"""


@dataclass
class Section:
    """One part of the report.

    Only ``title`` may be given by position (``Section("Title", rows=...)``); every other field is
    keyword-only, so that two sequences cannot be swapped silently.

    Attributes
    ----------
    title
        Heading.
    text
        Paragraphs (plain text, escaped).
    rows
        A table as a list of dicts (one per row; keys are the columns).
    figures
        PNG files to embed.
    warnings
        Highlighted lines.
    code
        ``(label, text)`` blocks shown folded (e.g. the study file).
    """

    title: str
    _: KW_ONLY
    text: Sequence[str] = ()
    rows: Sequence[dict[str, Any]] = ()
    figures: Sequence[Path] = ()
    warnings: Sequence[str] = ()
    code: Sequence[tuple[str, str]] = field(default_factory=list)


def _cell(v: Any) -> str:
    if isinstance(v, bool):
        return f'<td class="{"ok" if v else "bad"}">{"yes" if v else "no"}</td>'
    if isinstance(v, float):
        return f'<td class="num">{v:.6g}</td>'
    if isinstance(v, int):
        return f'<td class="num">{v}</td>'
    s = "" if v is None else str(v)
    cls = ' class="ok"' if s in ("reproduced", "converged") else (
        ' class="bad"' if s.startswith(("differs", "not reproducible", "failed", "diverging", "unstable")) else "")
    return f"<td{cls}>{_html.escape(s)}</td>"


def _table(rows: Sequence[dict[str, Any]]) -> str:
    keys = list(dict.fromkeys(k for r in rows for k in r))
    head = "".join(f"<th>{_html.escape(str(k))}</th>" for k in keys)
    body = "".join("<tr>" + "".join(_cell(r.get(k)) for k in keys) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _figure(path: Path) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    alt = _html.escape(Path(path).stem.replace("_", " "))
    return f'<figure><img alt="{alt}" src="data:image/png;base64,{data}"><figcaption>{alt}</figcaption></figure>'


def render_report(title: str, sections: Sequence[Section], *, subtitle: str = "") -> str:
    """The report as one HTML string (figures inlined as base64 PNG).

    Parameters
    ----------
    title
        Page title and top heading.
    sections
        The report's parts, in order (figures whose file is missing are skipped).
    subtitle
        A paragraph under the heading (none when empty).

    Returns
    -------
    str
        A complete HTML document.
    """
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{_html.escape(title)}</title>"
             f"<style>{_STYLE}</style></head><body><h1 id=\"title\">{_html.escape(title)}</h1>"]
    if subtitle:
        parts.append(f"<p>{_html.escape(subtitle)}</p>")
    for i, s in enumerate(sections):
        parts.append(f'<section id="s{i}"><h2>{_html.escape(s.title)}</h2>')
        parts += [f'<div class="warn">{_html.escape(w)}</div>' for w in s.warnings]
        parts += [f"<p>{_html.escape(t)}</p>" for t in s.text]
        if s.rows:
            parts.append(_table(s.rows))
        parts += [_figure(f) for f in s.figures if Path(f).exists()]
        for label, text in s.code:
            parts.append(f"<details><summary>{_html.escape(label)}</summary><pre>{_html.escape(text)}</pre></details>")
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(path: str | Path, title: str, sections: Sequence[Section], *, subtitle: str = "") -> Path:
    """Write :func:`render_report` to ``path`` atomically (a temporary file renamed into place).

    Parameters
    ----------
    path
        The HTML file to write (its folder must exist).
    title
        Page title and top heading.
    sections
        The report's parts, in order.
    subtitle
        A paragraph under the heading (none when empty).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    p = Path(path)
    text = render_report(title, sections, subtitle=subtitle)
    tmp = p.with_suffix(p.suffix + ".part")
    try:
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(p)
    except OSError:
        tmp.unlink(missing_ok=True)  # (a full disk or a read-only folder: no half-written report is left)
        raise
    return p
