"""Design studies from TOML files: OFRF fits, a verified optimum, reference points, transmissibility, surfaces.

A design study file (schema version 1; ``examples/thesis_chapter2.toml`` is
the thesis's chapter 2)::

    version = 1
    name = "..."
    model = "m1_nondimensional.toml"          # a model file (relative to this file) …
    # model = { builder = "sdof_nondimensional", form = "ab", xi = 0.01 }   # … or a builder
    set = { xi = 0.01 }                       # parameter overrides

    [excitation]                              # optional when the model file has one
    type = "sine"
    amplitude = 0.2
    frequency = 1.0

    [design]
    space = { a = [0, 10], b = [-1, 0] }
    output = "transmitted_force"

    [[fit]]                                   # further numerical OFRFs to report
    name = "F over (xi1, xi2)"
    model = { builder = "sdof_nondimensional", form = "xi" }
    space = { xi1 = [0.1, 1], xi2 = [0, 1] }

    [[reference]]                             # points to recompute (published tables)
    name = "linear, xi = 0.01"
    set = { a = 0, b = 0 }
    published = 20.0

    [transmissibility]
    frequencies = [0.1, 10, 200]              # start, stop, count (log-spaced)
    curves = ["linear, xi = 0.01", "optimum"] # reference names and/or "optimum"

    [surfaces]                                # 1-dof models: F_d(y, y') and F_s(y, y')
    velocity = [-1.5, 1.5]
    displacement = [-0.04, 0.04]
    damping = ["damping_v3"]                  # term names counted as damping (plus C q')
    spring = ["stiffness_x3"]                 # term names counted as spring (plus K q)
    designs = ["optimum"]

:func:`run_design_study` writes to an output folder: ``summary.md``,
``design.json``, ``references.csv``, ``fits.json``, ``transmissibility.csv``
and ``.png``, ``areas.csv``, ``surfaces.png``; and returns the summary as a
dictionary. Every error names the file and the key.
"""

from __future__ import annotations

import csv
import time
import tomllib
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from .. import _json
from ..errors import ModelError, OfrfError
from ..model.io import (
    ExcitationSpec,
    _excitation_from_spec,
    format_validation_error,
    load_model,
)
from ..status import Status
from .sections import (
    DamperFitSpec,
    DesignOptions,
    GridSpec,
    HistorySpec,
    MapSpec,
    PublishedSpec,
    Range,
    RealisabilitySpec,
    SweepSpec,
    check_box,
    constraint_functions,
    run_amplitude_sweep,
    run_damper_fit,
    run_grid,
    run_histories,
    run_published,
    run_realisability,
    run_realisability_map,
)

__all__ = ["DesignStudy", "load_design_study", "run_design_study"]

BUILDERS = ("sdof_nondimensional", "quarter_car_1dof")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class DesignSpec(DesignOptions):
    compare_point_only: bool = False


class FitSpec(_Strict):
    name: str
    space: dict[str, Range]
    model: str | dict[str, Any] | None = None
    set: dict[str, float] = {}
    output: str | None = None
    tol: float = 0.01
    seed: int = 0

    _box = field_validator("space")(check_box)


class ReferenceSpec(_Strict):
    name: str
    set: dict[str, float] = {}
    published: float | None = None
    tolerance: float | None = None
    source: str = ""


class TransmissibilitySpec(_Strict):
    frequencies: list[float] = [0.1, 10.0, 200]
    curves: list[str]
    spacing: Literal["log", "linear"] = "log"


class SurfacesSpec(_Strict):
    velocity: list[float] = [-1.5, 1.5]
    displacement: list[float] = [-0.04, 0.04]
    points: int = 41
    damping: list[str]
    spring: list[str]
    designs: list[str] = ["optimum"]


class DesignStudy(_Strict):
    """Validated design study file (see the module docstring)."""

    version: Literal[1]
    name: str = ""
    description: str = ""
    model: str | dict[str, Any]
    set: dict[str, float] = {}
    excitation: ExcitationSpec | None = None
    design: DesignSpec
    fit: list[FitSpec] = []
    reference: list[ReferenceSpec] = []
    transmissibility: TransmissibilitySpec | None = None
    surfaces: SurfacesSpec | None = None
    realisability: RealisabilitySpec | None = None
    damper_fit: DamperFitSpec | None = None
    published: list[PublishedSpec] = []
    grid: GridSpec | None = None
    amplitude_sweep: SweepSpec | None = None
    histories: HistorySpec | None = None
    realisability_map: MapSpec | None = None


def _build_model(spec: str | dict[str, Any], base: Path, source: str, where: str) -> tuple[Any, Any]:
    if isinstance(spec, str):
        path = (base / spec).resolve()
        try:
            return load_model(path)
        except OfrfError as exc:
            raise ModelError(f"{source}: {where}: {exc}") from None
    spec = dict(spec)
    builder = spec.pop("builder", None)
    if builder not in BUILDERS:
        raise ModelError(f"{source}: {where}.builder: expected one of {', '.join(BUILDERS)}, got {builder!r}")
    from ..model import builders

    try:
        return getattr(builders, builder)(**spec), None
    except TypeError as exc:
        raise ModelError(f"{source}: {where}: {exc}") from None
    except OfrfError as exc:
        raise ModelError(f"{source}: {where}: {exc}") from None


def load_design_study(path: str | Path) -> tuple[DesignStudy, Any, Any]:
    """Read and validate a design study file.

    Parameters
    ----------
    path
        Design study TOML file; relative paths inside it are resolved against its folder.

    Returns
    -------
    study : DesignStudy
    system : PolynomialSystem
        The study's model with ``set`` applied.
    excitation : Excitation

    Raises
    ------
    ModelError
        One line naming the file, the key path and the problem.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ModelError(f"{p}: no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{p.name}: invalid TOML: {exc}") from None
    if data.get("version") != 1:
        raise ModelError(f"{p.name}: version: expected version = 1, got {data.get('version')!r}")
    try:
        study = DesignStudy.model_validate(data)
    except ValidationError as exc:
        raise ModelError(format_validation_error(exc, p.name)) from None
    system, exc = _build_model(study.model, p.parent, p.name, "model")
    try:
        system = system.with_values(**study.set) if study.set else system
    except OfrfError as e:
        raise ModelError(f"{p.name}: set: {e}") from None
    if study.excitation is not None:
        exc = _excitation_from_spec(study.excitation, p.name)
    if exc is None:
        raise ModelError(f"{p.name}: excitation: the model has none; add an [excitation] table")
    known = [r.name for r in study.reference] + ["optimum"]
    if study.design.compare_point_only:
        known.append("optimum at the design frequency only")
    for where, names in (("transmissibility.curves", study.transmissibility.curves if study.transmissibility else []),
                         ("surfaces.designs", study.surfaces.designs if study.surfaces else []),
                         ("realisability.designs", study.realisability.designs if study.realisability else []),
                         ("grid.designs", study.grid.designs if study.grid else []),
                         ("amplitude_sweep.designs", study.amplitude_sweep.designs if study.amplitude_sweep else []),
                         ("histories.designs", study.histories.designs if study.histories else []),
                         ("realisability_map.designs",
                          study.realisability_map.designs if study.realisability_map else []),
                         ("published.values", [n for p_ in study.published for n in p_.values])):
        for n in names:
            if n not in known:
                raise ModelError(f"{p.name}: {where}: unknown curve '{n}' (known: {', '.join(known)})")
    try:
        exc.check(system)
        system.check_parameter_names(study.design.space)
        for r in study.reference:
            system.check_parameter_names(r.set)
    except OfrfError as e:
        raise ModelError(f"{p.name}: {e}") from None
    return study, system, exc


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    if not rows:
        return
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _md_table(rows: list[dict[str, Any]], digits: int = 6) -> str:
    if not rows:
        return ""
    keys = list(rows[0])

    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.{digits}g}"
        return "" if v is None else str(v)

    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def _surface(system: Any, values: dict[str, float], spec: SurfacesSpec) -> dict[str, np.ndarray]:
    if system.n_dofs != 1:
        raise OfrfError("surfaces: only for 1-dof models")
    names = {t.name for t in system.terms}
    for n in spec.damping + spec.spring:
        if n not in names:
            raise OfrfError(f"surfaces: unknown term '{n}' (terms: {', '.join(sorted(names))})")
    sysv = system.with_values(**values)
    num = sysv.numeric()
    v = np.linspace(*spec.velocity, spec.points)
    x = np.linspace(*spec.displacement, spec.points)
    V, X = np.meshgrid(v, x)
    damping = num.C[0, 0, 0] * V
    spring = num.K[0, 0, 0] * X
    for i, t in enumerate(sysv.terms):
        px = sum(p for _, p in t.displacement)
        pv = sum(p for _, p in t.velocity)
        f = num.coef[0, i] * X**px * V**pv
        if t.name in spec.damping:
            damping = damping + f
        if t.name in spec.spring:
            spring = spring + f
    return {"v": v, "x": x, "damping": damping, "spring": spring}


def run_design_study(path: str | Path, out: str | Path) -> dict[str, Any]:
    """Run a design study file and write its results to ``out`` (created if needed).

    Parameters
    ----------
    path
        Design study TOML file (see :func:`load_design_study`).
    out
        Output folder for ``design.json``, tables and figures.

    Returns
    -------
    dict
        The summary written to ``design.json``.
    """
    from ..design import optimize
    from ..ofrf_fit import fit_ofrf
    from ..report.figures import plot_surfaces, plot_transmissibility
    from ..solve import steady_state
    from ..solve.transmissibility import transmissibility

    t0 = time.perf_counter()
    src = Path(path)
    study, system, exc = load_design_study(src)
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    d = study.design
    output = system.output(d.output).name
    summary: dict[str, Any] = {"study": study.name or src.name, "file": str(src), "output": output,
                               "excitation": _exc_dict(exc)}

    # further numerical OFRFs
    fits = []
    for i, f in enumerate(study.fit):
        fsys, fexc = (system, exc) if f.model is None else _build_model(f.model, src.parent, src.name,
                                                                        f"fit[{i}].model")
        fsys = fsys.with_values(**f.set) if f.set else fsys
        fexc = exc if fexc is None or study.excitation is not None else fexc
        tf = time.perf_counter()
        ofrf = fit_ofrf(fsys, fexc, {k: tuple(v) for k, v in f.space.items()}, output=f.output, tol=f.tol,
                        seed=f.seed)
        v = ofrf.validation
        fits.append({"name": f.name, "space": f.space, "status": str(ofrf.status.value), "message": ofrf.message,
                     "pieces": len(getattr(ofrf, "pieces", [ofrf])), "terms": v.terms,
                     "max_rel_error": v.max_rel_error, "cond_unscaled": v.cond_unscaled,
                     "cond_scaled": v.cond_scaled, "points": v.points_solved, "excluded": v.excluded,
                     "seconds": time.perf_counter() - tf, "ofrf": ofrf.to_dict()})

    # the verified design
    band = None if d.band is None else np.geomspace(d.band[0], d.band[1], int(d.band[2]))
    box = {k: tuple(v) for k, v in d.space.items()}
    cons = constraint_functions(d.constraint, system, f"{src.name}: design")
    common = {"output": output, "harmonic": d.harmonic, "method": d.method, "stability_margin": d.stability_margin,
              "starts": d.starts, "tol": d.tol, "seed": d.seed, "constraints": cons or None}
    td0 = time.perf_counter()
    surrogate = fit_ofrf(system, exc, box, output=output, harmonic=d.harmonic, tol=d.fit_tol, seed=d.seed)
    res = optimize(system, exc, box, surrogate=surrogate, band=band, **common)
    design = res.to_dict()
    design["seconds"] = time.perf_counter() - td0
    design["band"] = d.band
    design["surrogate"] = {"status": str(surrogate.status.value), "message": surrogate.message}
    summary["design"] = design
    extra: dict[str, dict[str, float]] = {}
    if d.compare_point_only and band is not None:
        point = optimize(system, exc, box, surrogate=surrogate, **common)
        note = "optimised and verified at the design frequency only; see transmissibility for the band"
        own = steady_state(system, exc, values={p: np.array([v]) for p, v in point.x.items()}, method="hb",
                           outputs=[d.output])
        if own.status[0] is not Status.CONVERGED:
            # what a design on harmonic balance's own orbit misses there
            note += (f"; harmonic balance's own orbit at this point is {own.status[0].value} "
                     f"(amplitude {float(own.amplitude(d.output)[0]):.6g}): the design's orbit is another, stable "
                     "one that a design on HB's own orbit would not see")
        summary["design_point_only"] = {**point.to_dict(), "note": note}
        extra["optimum at the design frequency only"] = point.x

    # reference points (published tables)
    refs: dict[str, dict[str, float]] = {r.name: dict(r.set) for r in study.reference}
    refs_opt = {**refs, "optimum": res.x, **extra}
    rows = []
    if study.reference:
        names = [r.name for r in study.reference]
        pts = {p: np.array([refs[n].get(p, system.parameter(p).value) for n in names])
               for p in {k for r in study.reference for k in r.set}}
        hb = steady_state(system, exc, values=pts or None, method="hb")
        tdr = steady_state(system, exc, values=pts or None, method="time", tol=1e-10, steps_per_period=256)
        for i, r in enumerate(study.reference):
            amp = float(hb.amplitude(output, d.harmonic)[i])
            row = {"name": r.name, **{k: float(v) for k, v in r.set.items()}, "published": r.published,
                   "hb": amp, "time_domain": float(tdr.amplitude(output, d.harmonic)[i]),
                   "status": str(hb.status[i].value), "time_status": str(tdr.status[i].value)}
            if r.published is not None:
                diff = (r.published - amp) / amp
                row["diff"] = diff
                tol = r.tolerance
                row["verdict"] = ("reproduced" if tol is None or abs(diff) <= tol else
                                  "differs beyond tolerance")
            rows.append(row)
        rows.append({"name": "optimum (ours)", **res.x, "published": None, "hb": res.hb_amplitude,
                     "time_domain": res.time_amplitude, "status": str(res.stability.value),
                     "time_status": "converged" if res.solver_disagreement < 1e-4 else "differs"})
        if "design_point_only" in summary:
            p = summary["design_point_only"]
            rows.append({"name": "optimum at the design frequency only", **p["x"], "published": None,
                         "hb": p["hb_amplitude"], "time_domain": p["time_amplitude"], "status": p["stability"],
                         "time_status": "converged" if p["solver_disagreement"] < 1e-4 else "differs"})
        keys = list(dict.fromkeys(k for r in rows for k in r))
        rows = [{k: r.get(k) for k in keys} for r in rows]
        _write_csv(outdir / "references.csv", rows)
    summary["references"] = rows

    # transmissibility
    curves_out: dict[str, Any] = {}
    if study.transmissibility is not None:
        ts = study.transmissibility
        lo_f, hi_f, n_f = ts.frequencies[0], ts.frequencies[1], int(ts.frequencies[2])
        w = np.geomspace(lo_f, hi_f, n_f) if ts.spacing == "log" else np.linspace(lo_f, hi_f, n_f)
        curves = {}
        for name in ts.curves:
            if name not in refs_opt:
                raise ModelError(f"{src.name}: transmissibility.curves: unknown curve '{name}' "
                                 f"(references: {', '.join(refs_opt)})")
            curves[name] = transmissibility(system.with_values(**refs_opt[name]), exc, w, output=output)
        table = [{"frequency": float(x), **{k: v for n, c in curves.items()
                                             for k, v in ((n, float(c.ratio[i])), (f"{n} status", c.status[i].value))}}
                 for i, x in enumerate(w)]
        _write_csv(outdir / "transmissibility.csv", table)
        areas = []
        for n, c in curves.items():
            cd = c.to_dict()
            areas.append({
                "curve": n, "area_linear": cd["area_linear"], "area_log": cd["area_log"],
                "unstable_points": int(c.unstable.sum()), "multiple_solution_points": int(c.multiple.sum()),
                "unsolved_up": int(np.sum((c.status != Status.CONVERGED) & ~c.unstable)),
                "unsolved_both": int((~c.solved()[1]).sum()),
                "peaks": "; ".join(f"{f:.3g}: {r:.4g}" for f, r in c.peaks()),
            })
        _write_csv(outdir / "areas.csv", areas)
        plot_transmissibility(curves, outdir / "transmissibility.png", xlabel="frequency (rad/s or Ω)",
                              ylabel=f"{output} amplitude / input amplitude")
        curves_out = {"areas": areas}
    summary["transmissibility"] = curves_out

    if study.surfaces is not None:
        sf = study.surfaces
        surfaces = {}
        for name in sf.designs:
            if name not in refs_opt:
                raise ModelError(f"{src.name}: surfaces.designs: unknown design '{name}'")
            try:
                surfaces[name] = _surface(system, refs_opt[name], sf)
            except OfrfError as e:
                raise ModelError(f"{src.name}: {e}") from None
        plot_surfaces(surfaces, outdir / "surfaces.png", velocity_label="velocity y'", displacement_label="y")
        summary["surfaces"] = {n: {"damping_range": [float(s["damping"].min()), float(s["damping"].max())],
                                   "spring_range": [float(s["spring"].min()), float(s["spring"].max())]}
                               for n, s in surfaces.items()}

    # chapter-3 style sections
    unit_out = f" ({system.output(output).unit})" if system.output(output).unit else ""
    inp = system.input(getattr(exc, "input", None))
    unit_in = f" ({inp.unit})" if inp.unit else ""
    if study.damper_fit is not None:
        summary["damper_fit"] = run_damper_fit(study.damper_fit, src.parent)
        _write_csv(outdir / "damper_fit.csv", summary["damper_fit"])
    if study.realisability is not None:
        summary["realisability"] = run_realisability(study.realisability, system, refs_opt)
        _write_csv(outdir / "realisability.csv", summary["realisability"])
    if study.realisability_map is not None:
        summary["realisability_map"] = run_realisability_map(study.realisability_map, system, refs_opt,
                                                             outdir / "realisability_map.png")
        summary.setdefault("figures", []).append("realisability_map.png")
    if study.published:
        summary["published"] = run_published(study.published, system, exc, refs_opt, output)
        _write_csv(outdir / "published.csv", summary["published"])
    if study.grid is not None:
        summary["grid"] = run_grid(study.grid, system, exc, refs_opt, output)
        if summary.get("realisability"):
            ok = {r["design"] for r in summary["realisability"] if r["dissipative"] and r["monotone"]}
            for row in summary["grid"]:
                cand = [(row[n], n) for n in study.grid.designs if n in ok and row[f"{n} status"] == "converged"]
                row["winner among realisable"] = min(cand)[1] if cand else "none"
        _write_csv(outdir / "grid.csv", summary["grid"])
    if study.amplitude_sweep is not None:
        from ..report.figures import plot_lines

        amps, curves_a, status_a = run_amplitude_sweep(study.amplitude_sweep, system, exc, refs_opt, output)
        _write_csv(outdir / "amplitude_sweep.csv",
                   [{"amplitude": float(A), **{n: float(c[i]) for n, c in curves_a.items()},
                     **{f"{n} status": status_a[n][i].value for n in curves_a}} for i, A in enumerate(amps)])
        plot_lines({n: (amps, np.where(status_a[n] == Status.CONVERGED, c, np.nan)) for n, c in curves_a.items()},
                   outdir / "amplitude_sweep.png", xlabel=f"input amplitude{unit_in}",
                   ylabel=f"{output} amplitude{unit_out}",
                   title=f"ω = {study.amplitude_sweep.frequency:g} rad/s")
        summary.setdefault("figures", []).append("amplitude_sweep.png")
    if study.histories is not None:
        from ..report.figures import plot_lines

        hist = run_histories(study.histories, system, exc, refs_opt, output)
        hname = study.histories.output or output
        hunit = f" ({system.output(hname).unit})" if system.output(hname).unit else ""
        plot_lines(hist, outdir / "time_histories.png", xlabel="time (s)", ylabel=f"{hname}{hunit}",
                   title="steady state (two periods)")
        summary.setdefault("figures", []).append("time_histories.png")

    summary["fits"] = [{k: v for k, v in f.items() if k != "ofrf"} for f in fits]
    summary["seconds"] = time.perf_counter() - t0
    (outdir / "fits.json").write_text(_json.dumps(fits, indent=2), encoding="utf-8")
    (outdir / "design.json").write_text(_json.dumps(summary, indent=2), encoding="utf-8")
    (outdir / "summary.md").write_text(_summary_md(summary, res, rows, fits, curves_out), encoding="utf-8")
    return summary


def _exc_dict(exc: Any) -> dict[str, Any]:
    from ..excitation.signals import excitation_fields

    return excitation_fields(exc)


def _summary_md(summary: dict[str, Any], res: Any, rows: list, fits: list, curves: dict) -> str:
    lines = [f"# {summary['study']}", "", f"Output: `{summary['output']}`; excitation: {summary['excitation']}", ""]
    lines += ["## Verified optimum", "", f"- point: {res.x}", f"- HB amplitude {res.hb_amplitude:.6g}, time domain "
              f"{res.time_amplitude:.6g}, surrogate {res.surrogate_amplitude:.6g}",
              f"- status: {res.status.value} — {res.message}", f"- margins: {res.margins}",
              f"- best admissible point the solver verified: {res.best_sampled}", "", "Steps:", ""]
    lines += [f"1. {h}" for h in res.history]
    if "design_point_only" in summary:
        p = summary["design_point_only"]
        lines += ["", "## Optimum at the design frequency only", "", f"- point: {p['x']}",
                  f"- amplitude {p['hb_amplitude']:.6g} (time domain {p['time_amplitude']:.6g}), {p['status']}",
                  f"- {p['note']}"]
    if rows:
        lines += ["", "## Reference points", "", _md_table(rows)]
    if fits:
        lines += ["", "## Numerical OFRFs", ""]
        lines += [_md_table([{k: f[k] for k in ("name", "status", "pieces", "terms", "max_rel_error",
                                                 "cond_unscaled", "cond_scaled", "points", "seconds")}
                             for f in fits])]
    if curves:
        lines += ["", "## Transmissibility", "", _md_table(curves["areas"]), "", "![](transmissibility.png)"]
    if "surfaces" in summary:
        lines += ["", "## Force surfaces", "", "![](surfaces.png)"]
    for key, title in (("damper_fit", "Damper fits"), ("realisability", "Realisability"),
                       ("published", "Published tables"), ("grid", "Amplitude × frequency grid")):
        if summary.get(key):
            lines += ["", f"## {title}", "", _md_table(summary[key])]
    if summary.get("realisability_map"):
        lines += ["", "## Realisability map", "", _md_table([summary["realisability_map"]])]
    for fig, title in (("realisability_map.png", "Realisability map (figure)"),
                       ("amplitude_sweep.png", "Amplitude sweep"), ("time_histories.png", "Time histories")):
        if fig in summary.get("figures", []):
            lines += ["", f"## {title}", "", f"![]({fig})"]
    return "\n".join(lines) + "\n"
