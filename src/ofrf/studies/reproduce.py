"""``ofrf reproduce thesis``: chapters 2, 3 and 4 of the thesis recomputed, one HTML report with verdicts.

Every published number sits next to ours with the difference and a verdict: *reproduced* (within the
stated tolerance), *source error explained* (the thesis is wrong and we say why), or *not reproducible*
(the thesis's definition cannot be recomputed).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from .. import _json
from ..errors import OfrfError
from .base import verdict

__all__ = ["THESIS_STUDY_FILES", "VERDICTS", "percent", "reproduce_thesis", "summary_line", "thesis_studies",
           "verdict_counts"]

#: the study files of :func:`thesis_studies` (the chapters' studies, the one beyond the thesis and the model file
#: chapter 2 uses)
THESIS_STUDY_FILES = ("thesis_chapter2.toml", "thesis_chapter3.toml", "thesis_chapter4.toml",
                      "beyond_thesis_ride.toml", "m1_nondimensional.toml")

EQ_3_7 = {"v": 937.2, "v^2": 1882.0, "v^3": 1641.0}


def thesis_studies() -> Path:
    """The folder of the thesis's study files, shipped inside the package (``ofrf/data/studies``).

    ``thesis_chapter2.toml``, ``thesis_chapter3.toml``, ``thesis_chapter4.toml``, the model file
    ``m1_nondimensional.toml`` they use, and ``beyond_thesis_ride.toml`` (the thesis's chapter-5 future work);
    a source checkout links them from ``examples/``.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    OfrfError
        When the installation lacks them (a broken install).

    Examples
    --------
    >>> sorted(p.name for p in thesis_studies().glob("thesis_*.toml"))
    ['thesis_chapter2.toml', 'thesis_chapter3.toml', 'thesis_chapter4.toml']
    """
    from importlib.resources import files

    folder = Path(str(files("ofrf") / "data" / "studies"))
    missing = [n for n in THESIS_STUDY_FILES if not (folder / n).is_file()]
    if missing:
        raise OfrfError(f"this installation of ofrf lacks its thesis study files ({', '.join(missing)} in "
                        f"{folder}); reinstall it")
    return folder


def _rows(res: Any, step: str) -> list[dict[str, Any]]:
    """The ``rows`` of a step's summary (none when the step is missing or failed)."""
    rec = next((r for r in res.steps if r.name == step), None)
    return list(rec.summary.get("rows", [])) if rec is not None else []


def _summary(res: Any, step: str) -> dict[str, Any]:
    rec = next((r for r in res.steps if r.name == step), None)
    return dict(rec.summary) if rec is not None else {}


def _rows_ch2(res: Any) -> list[dict[str, Any]]:
    rows = []
    for r in _rows(res, "table-2.1"):
        if r.get("published") is None:
            continue
        rows.append({"thesis": "table 2.1", "quantity": f"amplitude of F, {r['design']}",
                     "thesis value": r["published"], "ours": r["hb"], "difference": r["diff"],
                     "verdict": r["verdict"]})
    d, p = _summary(res, "optimum"), _summary(res, "optimum-at-resonance")
    if p:
        best = p["hb_amplitude"]
        rows.append({"thesis": "§2 optimum", "quantity": "best amplitude in a ∈ [0, 10], b ∈ [−1, 0] (Ω = 1)",
                     "thesis value": 0.251, "ours": best, "difference": (0.251 - best) / best,
                     "verdict": "source error explained: (3.89, −0.77) is not the box's optimum; "
                                f"{_pt(p['x'])} is better (verified), stable at Ω = 1 only"})
    if d:
        band = d["hb_amplitude"]
        rows.append({"thesis": "§2 optimum", "quantity": "… requiring a stable response over Ω ∈ [0.1, 10]",
                     "thesis value": 0.251, "ours": band, "difference": (0.251 - band) / band,
                     "verdict": f"source error explained: {_pt(d['x'])} is better and stable over the band"})
    rows.append({"thesis": "table 2.2", "quantity": "areas under the transmissibility curves", "thesis value": None,
                 "ours": None, "difference": None,
                 "verdict": "not reproducible (the printed areas do not follow from the stated definition); "
                            "the ranking is reproduced, see the transmissibility table"})
    rows.append({"thesis": "eqs 2.32, 2.37", "quantity": "printed OFRF polynomials", "thesis value": None, "ours": None,
                 "difference": None, "verdict": "source error explained: garbled (the method notes, known misprints: "
                                                "eq. 2.37 gives 0.773 at the reported optimum, not 0.251); not used"})
    return rows


def _pt(x: dict[str, float]) -> str:
    return "(" + ", ".join(f"{k} = {v:.4g}" for k, v in x.items()) + ")"


def _rows_ch3(res: Any) -> list[dict[str, Any]]:
    rows = []
    fit3 = next((r for r in _rows(res, "damper-fit") if r["order"] == 3), None)
    for (name, want), got in zip(EQ_3_7.items(), fit3["coefficients"] if fit3 else []):
        diff, said = verdict(want, got, 0.01)
        rows.append({"thesis": "eq. 3.7", "quantity": f"coefficient of {name}", "thesis value": want, "ours": got,
                     "difference": diff, "verdict": said})
    for r in _rows(res, "published"):
        rows.append({"thesis": f"table {r['table']}", "quantity": f"{r['design']}, Yb = {r['amplitude']:g} m, "
                     f"ω = {r['frequency']:g} rad/s", "thesis value": r["published"], "ours": r["ours"],
                     "difference": r["diff"], "verdict": r["verdict"] + (
                         " (thesis read a leaky FFT window: +0.5…0.7 %)" if r["frequency"] == 7.6 else "")})
    real = {r["design"]: r for r in _rows(res, "realisability")}
    rej = real.get("rejected (4000, 4000)")
    if rej is not None:
        rows.append({"thesis": "§3 design", "quantity": "(4000, 4000) rejected as non-dissipative on [−0.5, −0.4] m/s",
                     "thesis value": None, "ours": None, "difference": None,
                     "verdict": f"reproduced: {rej['dissipative_detail']}"})
    pick = real.get("OFRF-designed")
    if pick is not None:
        rows.append({"thesis": "§3 design", "quantity": "(3800, 4000) picked as the realisable design",
                     "thesis value": None, "ours": None, "difference": None,
                     "verdict": f"source error explained: dissipative but {pick['monotone_detail']}"})
    return rows


def _rows_ch4(res: Any) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Verdict rows and the trend table of the chapter-4 run (no published numbers: trends only)."""
    steps = {s.name: s for s in res.steps}
    verdict = ("not reproducible (the thesis's Adams model and its geometry are not given): trends compared, "
               "see the chapter-4 tables")
    rows = [{"thesis": "ch. 4", "quantity": q, "thesis value": None, "ours": None, "difference": None,
             "verdict": verdict}
            for q in ("sine road: body acceleration RMS and peak at 1, 5, 5.1, 5.2, 5.5, 6 m/s",
                      "suspension stroke at 1, 5, 10, 15 m/s", "steady circular test (α1 − α2)")]
    trend = []
    sine = steps.get("sine-road")
    if sine is not None and "rows" in sine.summary:
        by = {(r["curve"], r["speed (m/s)"]): r for r in sine.summary["rows"]}
        for v in sorted({r["speed (m/s)"] for r in sine.summary["rows"]}):
            lin, des = by.get(("linear", v)), by.get(("OFRF design", v))
            if not lin or not des or "body_acceleration_rms" not in lin or "body_acceleration_rms" not in des:
                continue
            air = max((x for k, x in lin.items() if k.startswith("airborne")), default=0.0)
            trend.append({"speed (m/s)": v, "linear RMS (m/s²)": lin["body_acceleration_rms"],
                          "designed RMS (m/s²)": des["body_acceleration_rms"],
                          "designed / linear": des["body_acceleration_rms"] / lin["body_acceleration_rms"],
                          "linear peak (m/s²)": lin["body_acceleration_peak"],
                          "designed peak (m/s²)": des["body_acceleration_peak"],
                          "linear: most airborne wheel": air})
    return rows, trend


def _figures(res: Any, steps: tuple[str, ...], limit: int = 6) -> list[Path]:
    return [r.folder / f for r in res.steps if r.name in steps for f in r.figures][:limit]


def _warnings(res: Any, step: str, limit: int = 8) -> list[str]:
    return [w for r in res.steps if r.name == step for w in r.warnings][:limit]


def percent(difference: float | None) -> float | None:
    """A relative difference as a percentage with sensible digits (two decimals, two significant digits
    below 0.1 %), ``None`` for none.

    Parameters
    ----------
    difference
        (thesis − ours)/ours.

    Examples
    --------
    >>> percent(0.006145), percent(-4.99963e-05), percent(None)
    (0.61, -0.005, None)
    """
    if difference is None:
        return None
    p = 100.0 * float(difference)
    return round(p, 2) if abs(p) >= 0.1 else float(f"{p:.2g}")


def _with_percent(row: dict[str, Any]) -> dict[str, Any]:
    """The row with its ``difference`` (a ratio) replaced, in place, by ``difference (%)``."""
    return {("difference (%)" if k == "difference" else k): (percent(v) if k == "difference" else v)
            for k, v in row.items()}


#: the verdicts a row can have (the first words of its verdict text), in the order the summary line names them
VERDICTS = ("reproduced", "source error explained", "ranking reproduced", "not reproducible",
            "differs beyond tolerance")


def verdict_counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    """How many rows have each verdict (by the verdict text's first words; an unknown one under its own text).

    Parameters
    ----------
    rows
        Rows with a ``verdict`` text.
    """
    counts: dict[str, int] = {}
    for r in rows:
        text = str(r["verdict"])
        key = next((v for v in VERDICTS if text.startswith(v)), text.split(":")[0].split(" (")[0])
        counts[key] = counts.get(key, 0) + 1
    return counts


def summary_line(counts: dict[str, int], total: int) -> str:
    """``"N thesis values: N reproduced, N source errors explained, …"`` from :func:`verdict_counts`.

    Parameters
    ----------
    counts
        Verdict → rows.
    total
        Rows in all.

    Examples
    --------
    >>> summary_line({"reproduced": 30, "source error explained": 6, "not reproducible": 4}, 40)
    '40 thesis values: 30 reproduced, 6 source errors explained, 0 rankings reproduced, 4 not reproducible'
    """
    names = {"reproduced": "reproduced", "source error explained": "source errors explained",
             "ranking reproduced": "rankings reproduced", "not reproducible": "not reproducible",
             "differs beyond tolerance": "differ beyond tolerance"}
    parts = [f"{counts.get(v, 0)} {names[v]}" for v in VERDICTS if v != "differs beyond tolerance"]
    parts += [f"{n} {names.get(v, v)}" for v, n in counts.items() if v not in VERDICTS[:4]]
    return f"{total} thesis values: " + ", ".join(parts)


def _beyond(r5: Any) -> list[Any]:
    """The section of the study beyond the thesis: the verified front and the thesis's dampers beside it."""
    from ..report.html import Section

    step = next((s for s in r5.steps if s.kind == "pareto"), None)
    if step is None:
        return []
    summ = step.summary
    keys = list(summ.get("params", [])) + list(summ.get("objectives", []))
    front = [{k: r.get(k) for k in keys + ["origin"]} for r in summ.get("front", [])]
    refs = [{"design": n, **{k: r.get(k) for k in keys}, "against the front": r.get("against the front")}
            for n, r in summ.get("references", {}).items()]
    return [Section("Beyond the thesis — comfort, working space and road holding on random roads and a bump",
                    text=[step.message, "The thesis's chapter 5 asks for designs over random roads and pulses, with "
                          "nonlinear springs, for more than one requirement. Every point of the front is a design "
                          "ridden again (compiled rides, one checked against DOP853) and not beaten in every "
                          "objective by any other ridden design; the surrogates only guide the search. "
                          "The full report is beyond/report.html.",
                          "Search: " + " | ".join(summ.get("history", []))],
                    warnings=list(step.warnings)[:6], rows=refs + front, figures=_figures(r5, ("pareto",)))]


def _sections(ex: Path, r2: Any, r3: Any, r4: Any, rows: list[dict[str, Any]],
              trend4: list[dict[str, Any]], summary: str, r5: Any = None) -> list[Any]:
    from ..report.html import Section

    d2, d3 = _summary(r2, "optimum"), _summary(r3, "optimum")
    return [
        Section("Thesis values against ours", text=[
            summary + ".",
            "Each published number next to ours (harmonic balance, checked by the time domain), the relative "
            "difference (thesis − ours)/ours in per cent and a verdict. The published values, their tolerances "
            "and the evidence behind each verdict are those of the package's reference table "
            "(ofrf/data/thesis_reference.toml)."], rows=rows),
        Section("Chapter 2 — verified optimum of M1", warnings=_warnings(r2, "transmissibility"),
                text=[d2.get("message", ""), "Search: " + " | ".join(d2.get("history", [])),
                      "The objective map is the box at Ω = 1 by harmonic balance: grey where the periodic orbit it "
                      "finds is unstable (Floquet), with the thesis's point, the optimum at resonance only and the "
                      "optimum with a stable response over Ω ∈ [0.1, 10]."],
                rows=_rows(r2, "table-2.1"),
                figures=_figures(r2, ("objective-map", "transmissibility", "surfaces"))),
        Section("Chapter 2 — transmissibility", rows=_summary(r2, "transmissibility").get("curves", [])),
        Section("Chapter 3 — damper fit of the Eberhard et al. curve", rows=_rows(r3, "damper-fit")),
        Section("Chapter 3 — realisability", rows=_rows(r3, "realisability"),
                figures=_figures(r3, ("realisability-map",))),
        Section("Chapter 3 — realisable optimum and comparisons", text=[d3.get("message", "")],
                rows=_rows(r3, "comparisons"),
                figures=_figures(r3, ("transmissibility", "amplitude-sweep", "histories"))),
        Section("Chapter 3 — amplitude × frequency grid", rows=_rows(r3, "grid")),
        Section("Chapter 4 — linear vs OFRF-designed corner damper on the sine road (trends)", rows=trend4,
                text=[next((s.message for s in r4.steps if s.name == "corner-design"), ""),
                      "The thesis's chapter-4 numbers come from a multibody model whose geometry it does not give: "
                      "compare trends, not digits. Time domain, tyres that cannot pull; the full chapter-4 report "
                      "is chapter4/report.html."],
                warnings=_warnings(r4, "sine-road"),
                figures=_figures(r4, ("sine-road", "stroke", "steady-circle", "step-steer"))),
        Section("Chapter 4 — handling", rows=[r for s in r4.steps if s.kind == "handling"
                                               for r in s.summary.get("rows", [])]),
        *(_beyond(r5) if r5 is not None else []),
        Section("Study files", code=[(name, (ex / name).read_text(encoding="utf-8")) for name in THESIS_STUDY_FILES]),
    ]


def reproduce_thesis(out: str | Path) -> dict[str, Any]:
    """Run the chapter-2, -3 and -4 studies and the one beyond the thesis into ``out`` and write
    ``out/report.html``.

    Parameters
    ----------
    out
        Output folder (created if missing); the studies write into ``chapter2/``, ``chapter3/``,
        ``chapter4/`` and ``beyond/`` below it (each cached per step, so an interrupted run resumes).

    Returns
    -------
    dict
        ``{"report": path, "verdicts": {verdict: count}, "rows": n, "status": worst step status, "seconds": …}``.
    """
    from ..report.html import write_report
    from ..status import worst_status
    from .runner import run_study

    t0 = time.perf_counter()
    ex = thesis_studies()
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    r2 = run_study(ex / "thesis_chapter2.toml", outdir / "chapter2")
    r3 = run_study(ex / "thesis_chapter3.toml", outdir / "chapter3")
    r4 = run_study(ex / "thesis_chapter4.toml", outdir / "chapter4")
    r5 = run_study(ex / "beyond_thesis_ride.toml", outdir / "beyond")
    rows4, trend4 = _rows_ch4(r4)
    rows = [_with_percent(r) for r in _rows_ch2(r2) + _rows_ch3(r3) + rows4]
    (outdir / "thesis_tables.json").write_text(_json.dumps(rows, indent=2), encoding="utf-8")
    verdicts = verdict_counts(rows)
    report = write_report(outdir / "report.html", "ofrf — the thesis reproduced",
                          _sections(ex, r2, r3, r4, rows, trend4, summary_line(verdicts, len(rows)), r5),
                          subtitle="Nonlinear frequency-domain analysis and design of vehicle suspensions, "
                                   "chapters 2, 3 and 4, and beyond")
    status = worst_status(s.status for r in (r2, r3, r4, r5) for s in r.steps)
    return {"report": str(report), "summary": summary_line(verdicts, len(rows)), "verdicts": verdicts,
            "rows": len(rows), "status": status.value,
            "seconds": time.perf_counter() - t0}
