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

__all__ = ["examples_dir", "reproduce_thesis"]

EQ_3_7 = {"v": 937.2, "v^2": 1882.0, "v^3": 1641.0}


def examples_dir() -> Path:
    """The repository's ``examples/`` folder (the thesis study files live there)."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent / "examples" / "thesis_chapter2.toml"
        if cand.exists():
            return cand.parent
    raise OfrfError("the thesis study files (examples/thesis_chapter2.toml, thesis_chapter3.toml) were not found "
                    "next to the installed package; run from a source checkout")


def _rows_ch2(s: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for r in s["references"]:
        if r.get("published") is None:
            continue
        rows.append({"thesis": "table 2.1", "quantity": f"amplitude of F, {r['name']}", "thesis value": r["published"],
                     "ours": r["hb"], "difference": r["diff"], "verdict": r["verdict"]})
    d, p = s["design"], s.get("design_point_only", {})
    best = p.get("hb_amplitude", d["hb_amplitude"])
    rows.append({"thesis": "§2 optimum", "quantity": "best amplitude in a ∈ [0, 10], b ∈ [−1, 0] (Ω = 1)",
                 "thesis value": 0.251, "ours": best, "difference": (0.251 - best) / best,
                 "verdict": "source error explained: (3.89, −0.77) is not the box's optimum; "
                            f"{_pt(p.get('x', d['x']))} is better (verified), stable at Ω = 1 only"})
    band = d["hb_amplitude"]
    rows.append({"thesis": "§2 optimum", "quantity": "… requiring a stable response over Ω ∈ [0.1, 10]",
                 "thesis value": 0.251, "ours": band, "difference": (0.251 - band) / band,
                 "verdict": f"source error explained: {_pt(d['x'])} is better and stable over the band"})
    rows.append({"thesis": "table 2.2", "quantity": "areas under the transmissibility curves", "thesis value": None,
                 "ours": None, "difference": None,
                 "verdict": "not reproducible (the printed areas do not follow from the stated definition); "
                            "the ranking is reproduced, see the transmissibility table"})
    rows.append({"thesis": "eqs 2.32, 2.37", "quantity": "printed OFRF polynomials", "thesis value": None, "ours": None,
                 "difference": None, "verdict": "source error explained: garbled (method.md, known misprints: eq. 2.37 "
                                                "gives 0.773 at the reported optimum, not 0.251); not used"})
    return rows


def _pt(x: dict[str, float]) -> str:
    return "(" + ", ".join(f"{k} = {v:.4g}" for k, v in x.items()) + ")"


def _rows_ch3(s: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    fit3 = next(r for r in s["damper_fit"] if r["order"] == 3)
    for (name, want), got in zip(EQ_3_7.items(), fit3["coefficients"]):
        rows.append({"thesis": "eq. 3.7", "quantity": f"coefficient of {name}", "thesis value": want, "ours": got,
                     "difference": (want - got) / got,
                     "verdict": "reproduced" if abs(want / got - 1) <= 0.01 else "differs beyond tolerance"})
    for r in s["published"]:
        rows.append({"thesis": f"table {r['table']}", "quantity": f"{r['design']}, Yb = {r['amplitude']:g} m, "
                     f"ω = {r['frequency']:g} rad/s", "thesis value": r["published"], "ours": r["ours"],
                     "difference": r["diff"], "verdict": r["verdict"] + (
                         " (thesis read a leaky FFT window: +0.5…0.7 %)" if r["frequency"] == 7.6 else "")})
    real = {r["design"]: r for r in s["realisability"]}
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


def reproduce_thesis(out: str | Path) -> dict[str, Any]:
    """Run the chapter-2, -3 and -4 studies into ``out`` and write ``out/report.html``.

    Parameters
    ----------
    out
        Output folder (created if missing); the studies write into ``chapter2/``, ``chapter3/`` and
        ``chapter4/`` below it (chapter 4 is cached per step, so an interrupted run resumes).

    Returns
    -------
    dict
        ``{"report": path, "verdicts": {verdict: count}, "seconds": …}``.
    """
    from ..report.html import Section, write_report
    from .design_study import run_design_study

    t0 = time.perf_counter()
    ex = examples_dir()
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    s2 = run_design_study(ex / "thesis_chapter2.toml", outdir / "chapter2")
    s3 = run_design_study(ex / "thesis_chapter3.toml", outdir / "chapter3")
    from .runner import run_study

    r4 = run_study(ex / "thesis_chapter4.toml", outdir / "chapter4")  # cached per step: a re-run resumes
    rows4, trend4 = _rows_ch4(r4)
    rows = _rows_ch2(s2) + _rows_ch3(s3) + rows4
    (outdir / "thesis_tables.json").write_text(_json.dumps(rows, indent=2), encoding="utf-8")
    verdicts: dict[str, int] = {}
    for r in rows:
        key = r["verdict"].split(":")[0].split(" (")[0]
        verdicts[key] = verdicts.get(key, 0) + 1

    def figs(d: Path, names: list[str]) -> list[Path]:
        return [d / n for n in names if (d / n).exists()]

    c2, c3 = outdir / "chapter2", outdir / "chapter3"
    warn2 = [f"{a['curve']}: no periodic solution at {a['unsolved_both']} of the band's frequencies"
             for a in s2["transmissibility"]["areas"] if a["unsolved_both"]]
    warn2 += [f"{a['curve']}: unstable orbits at {a['unstable_points']} frequencies"
              for a in s2["transmissibility"]["areas"] if a["unstable_points"]]
    sections = [
        Section("Thesis values against ours", text=[
            "Each published number next to ours (harmonic balance, checked by the time domain), the relative "
            "difference (thesis − ours)/ours and a verdict."], rows=rows),
        Section("Chapter 2 — verified optimum of M1", warnings=warn2,
                text=[s2["design"]["message"], "Search: " + " | ".join(s2["design"]["history"])],
                rows=s2["references"], figures=figs(c2, ["transmissibility.png", "surfaces.png"])),
        Section("Chapter 2 — transmissibility areas", rows=s2["transmissibility"]["areas"]),
        Section("Chapter 3 — damper fit of the Eberhard et al. curve", rows=s3["damper_fit"]),
        Section("Chapter 3 — realisability", rows=s3["realisability"], figures=figs(c3, ["realisability_map.png"])),
        Section("Chapter 3 — realisable optimum and comparisons", text=[s3["design"]["message"]],
                rows=s3["references"], figures=figs(c3, ["transmissibility.png", "amplitude_sweep.png",
                                                         "time_histories.png"])),
        Section("Chapter 3 — amplitude × frequency grid", rows=s3["grid"]),
        Section("Chapter 4 — linear vs OFRF-designed corner damper on the sine road (trends)", rows=trend4,
                text=[next((s.message for s in r4.steps if s.name == "corner-design"), ""),
                      "The thesis's chapter-4 numbers come from a multibody model whose geometry it does not give: "
                      "compare trends, not digits. Time domain, tyres that cannot pull; the full chapter-4 report "
                      "is chapter4/report.html."],
                warnings=[w for s in r4.steps if s.name == "sine-road" for w in s.warnings][:8],
                figures=[s.folder / f for s in r4.steps if s.name in ("sine-road", "stroke", "steady-circle",
                                                                         "step-steer") for f in s.figures][:6]),
        Section("Chapter 4 — handling", rows=[r for s in r4.steps if s.kind == "handling"
                                               for r in s.summary.get("rows", [])]),
        Section("Study files", code=[(p.name, p.read_text(encoding="utf-8")) for p in
                                      (ex / "thesis_chapter2.toml", ex / "thesis_chapter3.toml",
                                       ex / "thesis_chapter4.toml", ex / "m1_nondimensional.toml")]),
    ]
    report = write_report(outdir / "report.html", "ofrf — the thesis reproduced", sections,
                          subtitle="Nonlinear frequency-domain analysis and design of vehicle suspensions, "
                                   "chapters 2, 3 and 4")
    return {"report": str(report), "verdicts": verdicts, "rows": len(rows), "seconds": time.perf_counter() - t0}
