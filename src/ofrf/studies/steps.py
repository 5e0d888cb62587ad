"""The analyses a study can run, one function per step kind.

Each function computes one step into a work folder (tables as CSV and
Markdown, datasets as NetCDF, figures as PNG and SVG, a JSON result) and
returns a :class:`StepOutcome`. Result files hold results only (no times or
dates), so a step recomputed from the same inputs writes the same bytes.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _json
from ..status import Status, worst_status

__all__ = ["StepOutcome", "run_step", "worst_status", "md_table"]

@dataclass
class StepOutcome:
    """What a step computed.

    Attributes
    ----------
    status
        The worst status of the step's points (``converged`` when all are).
    message
        One line for the report and the terminal.
    summary
        JSON-ready key results (written to ``result.json``).
    files
        Files written in the step's folder, in report order.
    tables
        Table name → rows shown in the report.
    figures
        PNG files shown in the report.
    warnings
        Lines the report highlights (unstable regions, diverging series, …).
    """

    status: Status
    message: str
    summary: dict[str, Any]
    files: list[str] = field(default_factory=list)
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _counts(statuses: Iterable[Any]) -> dict[str, int]:
    out: dict[str, int] = {}
    for s in statuses:
        v = Status(s).value
        out[v] = out.get(v, 0) + 1
    return out


def _fmt(v: Any, digits: int = 6) -> str:
    if isinstance(v, bool) or v is None:
        return "" if v is None else str(v)
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def md_table(rows: list[dict[str, Any]], digits: int = 6) -> str:
    """Rows (dicts with the same keys) as a Markdown table.

    Parameters
    ----------
    rows
        One dict per row; the columns are the keys in first-seen order (missing cells are empty).
    digits
        Significant digits of float cells.

    Returns
    -------
    str
        The table, ending with a newline; ``""`` for no rows.
    """
    if not rows:
        return ""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_fmt(r.get(k), digits).replace("|", "\\|") for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


class _Writer:
    """Writes a step's files into its work folder and remembers them."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.outcome_files: list[str] = []
        self.tables: dict[str, list[dict[str, Any]]] = {}
        self.figures: list[str] = []

    def table(self, name: str, rows: list[dict[str, Any]]) -> None:
        if not rows:
            return
        keys = list(dict.fromkeys(k for r in rows for k in r))
        with (self.folder / f"{name}.csv").open("w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=keys, lineterminator="\n")
            w.writeheader()
            w.writerows([{k: r.get(k) for k in keys} for r in rows])
        (self.folder / f"{name}.md").write_text(md_table(rows), encoding="utf-8")
        self.outcome_files += [f"{name}.csv", f"{name}.md"]
        self.tables[name] = rows

    def json(self, name: str, data: Any) -> None:
        (self.folder / name).write_text(_json.dumps(data, indent=2) + "\n", encoding="utf-8")
        self.outcome_files.append(name)

    def dataset(self, name: str, ds: Any) -> None:
        from ..solve.sweep import write_netcdf

        write_netcdf(ds, self.folder / name)
        self.outcome_files.append(name)

    def figure(self, paths: list[Path]) -> None:
        for p in paths:
            self.outcome_files.append(p.name)
            if p.suffix == ".png":
                self.figures.append(p.name)

    def outcome(self, status: Status, message: str, summary: dict[str, Any], warnings: list[str]) -> StepOutcome:
        self.json("result.json", {"status": status.value, "message": message, **summary})
        return StepOutcome(status, message, summary, self.outcome_files, self.tables, self.figures, warnings)


def _unit(system: Any, output: str) -> str:
    u = system.output(output).unit
    return f" ({u})" if u else ""


def _plain_unit(system: Any, output: str) -> str:
    u = system.output(output).unit
    return f" {u}" if u else ""


def _complex(z: complex) -> dict[str, float]:
    z = complex(z)
    return {"re": z.real, "im": z.imag, "abs": abs(z), "phase_rad": math.atan2(z.imag, z.real)}


# ---------------------------------------------------------------------------
# steady state
# ---------------------------------------------------------------------------
def _steady_state(step: Any, system: Any, exc: Any, out: _Writer, progress: Callable[[int, int], None]) -> StepOutcome:
    from ..report.figures import plot_lines
    from ..solve import steady_state

    s = step
    res = steady_state(system, exc, method=s.method, **s.solver)
    progress(1, 1)
    outputs = s.outputs or list(res.output_names)
    rows = []
    summaries = {}
    for o in outputs:
        sm = res.summary(0, output=o, harmonics=5)
        summaries[o] = sm
        rows.append({"output": o, "unit": sm["unit"], "mean": sm["mean"],
                     **{f"amplitude {h['k']}": h["amplitude"] for h in sm["harmonics"]},
                     "phase 1 (rad)": sm["harmonics"][0]["phase_rad"] if sm["harmonics"] else None,
                     "rms": sm["rms"], "peak": sm["peak"]})
    out.table("harmonics", rows)
    out.dataset("steady_state.nc", res.to_xarray())
    for o in outputs:
        t, y = res.time_history(o, periods=s.periods)
        out.figure(plot_lines({o: (t[0], y[0])}, out.folder / f"history_{o}.png", xlabel="time (s or τ)",
                              ylabel=f"{o}{_unit(system, o)}", title=f"steady state ({res.method}), "
                              f"{s.periods:g} periods", svg=True))
    status = res.status[0]
    warnings = [] if status == Status.CONVERGED else [f"steady state: {status.value} — {res.message[0]}"]
    if any(o.startswith("tyre_force") for o in res.output_names) and "kt" in system.parameter_names:
        from ..vehicle.frequency import lift_off

        lifted = lift_off(res)
        if lifted:
            summary_lift = ", ".join(f"{k} (dynamic load down to {100 * v:.0f} % of the static)"
                                     for k, v in lifted.items())
            warnings.append(f"the tyres would have to pull: {summary_lift}; with real, unilateral contact the "
                            "wheels leave the ground and this frequency-domain result does not apply (run a ride)")
    summary = {"method": res.method, "outputs": summaries}
    if res.floquet_multipliers is not None:
        summary["max_floquet_multiplier"] = float(np.max(np.abs(res.floquet_multipliers[0])))
    first = summaries[outputs[0]]
    msg = (f"{outputs[0]}: amplitude {first['harmonics'][0]['amplitude']:.6g}{_plain_unit(system, outputs[0])}, "
           f"{status.value}" if first["harmonics"] else status.value)
    return out.outcome(status, msg, summary, warnings)


# ---------------------------------------------------------------------------
# sweep
# ---------------------------------------------------------------------------
def _sweep(step: Any, system: Any, exc: Any, out: _Writer, progress: Callable[[int, int], None]) -> StepOutcome:
    from ..report.figures import plot_lines, plot_map
    from ..solve.sweep import sweep
    from .study import axis_values

    s = step
    grid = {k: axis_values(a) for k, a in s.grid.items()}
    ds = sweep(system, exc, grid, method=s.method, progress=progress, **s.solver)
    out.dataset("sweep.nc", ds)
    output = system.output(s.output).name
    status = np.asarray(ds["status"].values).reshape(-1)
    counts = _counts(status)
    amp = 2 * np.abs(np.asarray(ds[output].isel(harmonic=s.harmonic).values)) if s.harmonic else \
        np.asarray(ds[output].isel(harmonic=0).values.real)
    ok = np.asarray(ds["status"].values) == Status.CONVERGED.value
    label = f"{output} {'amplitude' if s.harmonic else 'mean'}{_unit(system, output)}"
    names = list(grid)
    if len(names) == 1:
        out.figure(plot_lines({f"harmonic {s.harmonic}": (grid[names[0]], np.where(ok, amp, np.nan))},
                              out.folder / "sweep.png", xlabel=names[0], ylabel=label, svg=True))
        rows = [{names[0]: float(x), output: float(amp[i]), "status": str(status[i])}
                for i, x in enumerate(grid[names[0]])]
        out.table("sweep", rows)
    elif len(names) == 2:
        out.figure(plot_map(grid[names[0]], grid[names[1]], np.where(ok, amp, np.nan), out.folder / "sweep.png",
                            xlabel=names[0], ylabel=names[1], zlabel=label, marks=~ok, svg=True))
    out.table("status", [{"status": k, "points": v} for k, v in counts.items()])
    worst = worst_status(status)
    finite = amp[ok]
    summary = {"points": int(status.size), "status_counts": counts, "output": output, "harmonic": s.harmonic,
               "axes": {k: v.tolist() for k, v in grid.items()}}
    if finite.size:
        i = int(np.argmin(np.where(ok, amp, np.inf).reshape(-1)))
        summary["min"] = {"value": float(finite.min()), **{k: float(np.asarray(ds[k].values)[
            np.unravel_index(i, amp.shape)[names.index(k)]]) for k in names}}
        summary["max"] = float(finite.max())
    warnings = []
    bad = status.size - counts.get("converged", 0)
    if bad:
        warnings.append(f"{bad} of {status.size} points not converged: "
                        + ", ".join(f"{v} {k}" for k, v in counts.items() if k != "converged")
                        + " (masked in the figure; statuses in sweep.nc)")
    msg = f"{status.size} points: " + ", ".join(f"{v} {k}" for k, v in counts.items())
    return out.outcome(worst, msg, summary, warnings)


# ---------------------------------------------------------------------------
# GFRF
# ---------------------------------------------------------------------------
def _gfrf(step: Any, system: Any, exc: Any, out: _Writer, progress: Callable[[int, int], None]) -> StepOutcome:
    from ..volterra import gfrf

    s = step
    res = gfrf(system, list(s.at), output=s.output, params=list(s.params), input=s.input)
    progress(1, 1)
    value = complex(res.value[0])
    terms = [{"monomial": m, **{k: v for k, v in _complex(c[0]).items() if k != "phase_rad"}}
             for m, c in zip(res.monomials(), res.polynomial.values())] if s.params else []
    out.table("value", [{"order": res.order, "frequencies (rad/s)": ", ".join(f"{w:g}" for w in s.at),
                         "re": value.real, "im": value.imag, "abs": abs(value),
                         "phase (deg)": math.degrees(math.atan2(value.imag, value.real))}])
    if terms:
        out.table("terms", terms)
    status = res.status[0]
    summary = {"output": res.output, "input": res.input, "order": res.order, "frequencies_rad_s": list(s.at),
               "value": _complex(value), "params": list(res.params), "terms": terms}
    msg = f"H{res.order} of {res.output}: |H| = {abs(value):.6g}" + (
        f", a polynomial of {', '.join(res.params)} with {len(terms)} terms" if terms else "")
    warnings = [] if status == Status.CONVERGED else [f"{status.value}: {res.message[0]}"]
    return out.outcome(status, msg, summary, warnings)


# ---------------------------------------------------------------------------
# OFRF
# ---------------------------------------------------------------------------
def _ofrf_rows(o: Any) -> list[dict[str, Any]]:
    return [{"order": t.order, "monomial": t.text(o.params), "re": complex(t.coefficient).real,
             "im": complex(t.coefficient).imag, "abs": abs(complex(t.coefficient))} for t in o.terms]


def _ofrf(step: Any, system: Any, exc: Any, out: _Writer, progress: Callable[[int, int], None]) -> StepOutcome:
    from ..volterra import OFRF

    s = step
    warnings: list[str] = []
    if s.method == "analytic":
        o = OFRF.analytic(system, exc, params=s.params, order=s.order, output=s.output, harmonic=s.harmonic,
                          tol=1e-6 if s.tol is None else s.tol)
        progress(1, 1)
        data = o.to_dict()
        data["amplitude_at_model_values"] = float(o.amplitude())
        if o.convergence is not None:
            data["convergence"] = o.convergence.summary(0)
        out.json("ofrf.json", data)
        out.table("terms", _ofrf_rows(o))
        status, message = o.status, o.message
        summary = {"source": "analytic", "terms": len(o.terms), "params": list(o.params),
                   "amplitude_at_model_values": data["amplitude_at_model_values"],
                   "convergence": data.get("convergence", {})}
    else:
        from ..ofrf_fit import fit_ofrf

        fit = fit_ofrf(system, exc, {k: (v[0], v[1]) for k, v in s.space.items()}, output=s.output,
                       harmonic=s.harmonic, tol=0.01 if s.tol is None else s.tol, budget=s.budget, seed=s.seed)
        progress(1, 1)
        (out.folder / "ofrf.json").write_text(fit.to_json() + "\n", encoding="utf-8")
        out.outcome_files.append("ofrf.json")
        v = fit.validation
        pieces = getattr(fit, "pieces", None)
        out.table("validation", [{k: val for k, val in v.to_dict().items() if not isinstance(val, list | dict)}])
        if pieces is None:
            out.table("terms", _ofrf_rows(fit))
        status, message = fit.status, fit.message
        summary = {"source": "fit", "pieces": len(pieces) if pieces is not None else 1,
                   "validation": v.to_dict(), "space": s.space}
    if status != Status.CONVERGED:
        warnings.append(f"OFRF {status.value}: {message}")
    return out.outcome(Status(status), message, summary, warnings)


# ---------------------------------------------------------------------------
# design
# ---------------------------------------------------------------------------
def _design(step: Any, system: Any, exc: Any, out: _Writer, progress: Callable[[int, int], None]) -> StepOutcome:
    from ..design import optimize
    from ..ofrf_fit import fit_ofrf
    from .sections import constraint_functions

    s = step
    output = system.output(s.output).name
    box = {k: (v[0], v[1]) for k, v in s.space.items()}
    band = None if s.band is None else np.geomspace(s.band[0], s.band[1], int(s.band[2]))
    cons = constraint_functions(list(s.constraint), system, "design")
    surrogate = fit_ofrf(system, exc, box, output=output, harmonic=s.harmonic, tol=s.fit_tol, seed=s.seed)
    progress(1, 2)
    res = optimize(system, exc, box, surrogate=surrogate, output=output, harmonic=s.harmonic, method=s.method,
                   stability_margin=s.stability_margin, starts=s.starts, tol=s.tol, seed=s.seed,
                   constraints=cons or None, band=band)
    progress(2, 2)
    d = res.to_dict()
    d["surrogate"] = {"status": str(surrogate.status.value), "message": surrogate.message}
    out.json("design.json", d)
    u = _unit(system, output)
    out.table("optimum", [{**{k: float(v) for k, v in res.x.items()},
                           f"HB amplitude{u}": res.hb_amplitude, f"time domain{u}": res.time_amplitude,
                           f"surrogate{u}": res.surrogate_amplitude, "max |Floquet μ|": res.max_multiplier,
                           "stability": res.stability.value, "status": res.status.value}])
    out.table("history", [{"step": i + 1, "what": h} for i, h in enumerate(res.history)])
    warnings = [] if res.status == Status.CONVERGED else [f"design {res.status.value}: {res.message}"]
    msg = (", ".join(f"{k} = {v:.6g}" for k, v in res.x.items()) + f": {output} {res.hb_amplitude:.6g}"
           f"{_plain_unit(system, output)} "
           f"({res.status.value})")
    return out.outcome(res.status, msg, {"x": res.x, "hb_amplitude": res.hb_amplitude,
                                        "time_amplitude": res.time_amplitude, "stability": res.stability.value,
                                        "max_multiplier": res.max_multiplier, "message": res.message}, warnings)


# ---------------------------------------------------------------------------
# transmissibility
# ---------------------------------------------------------------------------
def _transmissibility(step: Any, system: Any, exc: Any, out: _Writer, progress: Callable[[int, int], None],
                      designs: Mapping[str, Mapping[str, float]]) -> StepOutcome:
    import xarray as xr

    from ..report.figures import plot_transmissibility
    from ..solve.transmissibility import transmissibility

    s = step
    lo, hi, n = s.frequencies[0], s.frequencies[1], int(s.frequencies[2])
    w = np.geomspace(lo, hi, n) if s.spacing == "log" else np.linspace(lo, hi, n)
    specs = s.curve or [None]
    curves = {}
    for i, c in enumerate(specs):
        if c is None:
            name, values = "model", {}
        else:
            name, values = c.name, {**(designs[c.use] if c.use else {}), **c.set}
        curves[name] = transmissibility(system.with_values(**values) if values else system, exc, w, output=s.output,
                                        harmonic=s.harmonic, **s.solver)
        progress(i + 1, len(specs))
    output = next(iter(curves.values())).output
    names = list(curves)
    ds = xr.concat([c.to_xarray() for c in curves.values()], dim=xr.DataArray(names, dims="curve", name="curve"))
    ds["multiple"] = ds["multiple"].astype(np.int8)  # NetCDF has no bool
    out.dataset("transmissibility.nc", ds)
    out.table("transmissibility", [{"frequency": float(x), **{n_: float(curves[n_].ratio[i]) for n_ in names},
                                    **{f"{n_} status": curves[n_].status[i].value for n_ in names}}
                                   for i, x in enumerate(w)])
    inp = system.input(getattr(exc, "input", None))
    uo = system.output(output).unit
    units = f" ({uo}/{inp.unit})" if uo and inp.unit else ""
    out.figure(plot_transmissibility(curves, out.folder / "transmissibility.png",
                                     xlabel="frequency (rad/s; Ω for non-dimensional models)",
                                     ylabel=f"{output} amplitude / input amplitude{units}", svg=True))
    rows, warnings, statuses = [], [], []
    for n_, c in curves.items():
        _, solved = c.solved()
        rows.append({"curve": n_, "peaks (frequency: ratio)": "; ".join(f"{f:.4g}: {r:.4g}" for f, r in c.peaks()),
                     "area (log axis)": c.area(axis="log") if solved.all() else None,
                     "unstable points": int(c.unstable.sum()), "multiple-solution points": int(c.multiple.sum()),
                     "unsolved points": int((~solved).sum())})
        statuses += [Status.FAILED if not ok else Status.CONVERGED for ok in solved]
        statuses += [Status.UNSTABLE] if c.unstable.any() and solved.all() else []
        if c.unstable.any():
            warnings.append(f"{n_}: unstable periodic orbit at {int(c.unstable.sum())} frequencies")
        if c.multiple.any():
            warnings.append(f"{n_}: coexisting periodic solutions at {int(c.multiple.sum())} frequencies "
                            f"(up and down sweeps differ)")
        if not solved.all():
            warnings.append(f"{n_}: no periodic solution at {int((~solved).sum())} of {solved.size} frequencies")
    out.table("curves", rows)
    worst = worst_status(statuses)
    msg = "; ".join(f"{r['curve']}: peak {r['peaks (frequency: ratio)'] or 'none'}" for r in rows)
    return out.outcome(worst, msg, {"output": output, "curves": rows}, warnings)


# ---------------------------------------------------------------------------
# continuation
# ---------------------------------------------------------------------------
def _continuation(step: Any, system: Any, exc: Any, out: _Writer,
                  progress: Callable[[int, int], None]) -> StepOutcome:
    from ..report.figures import plot_branches
    from ..solve.continuation import continue_branch, switch_branch

    s = step
    outputs = None if s.output is None else [system.output(s.output).name]
    start = None if s.start is None else float(s.start)
    main = continue_branch(system, exc, s.parameter, (float(s.span[0]), float(s.span[1])), start=start,
                           outputs=outputs, **s.solver)
    branches = {"branch": main}
    if s.switch:
        for i, point in enumerate(main.special("branch-point")):
            for j, half in enumerate(switch_branch(main, point)):
                branches[f"bifurcated-{i + 1}{'ab'[j]}"] = half
    progress(1, 1)
    for name, br in branches.items():
        out.dataset(f"{name}.nc", br.to_xarray())
    output = main.output_names[0]
    out.figure(plot_branches(branches, out.folder / "branches.png", output=output, svg=True,
                             title=f"{system.name}: {output} over {s.parameter}"))
    rows = [{"branch": name, "kind": p.kind, s.parameter: p.parameter, "message": p.message}
            for name, br in branches.items() for p in br.special_points]
    out.table("special_points", rows)
    out.table("branches", [{"branch": name, "points": len(br), "stable points": int(br.stable.sum()),
                            f"{s.parameter} from": float(br.values[0]), f"{s.parameter} to": float(br.values[-1]),
                            "ends": "; ".join(br.end_message)} for name, br in branches.items()])
    ends = [st for br in branches.values() for st in br.end_status]
    status = worst_status(np.array([e.value for e in ends]))
    warnings = [f"{name}: {m}" for name, br in branches.items() for st, m in zip(br.end_status, br.end_message)
                if st is not Status.CONVERGED]
    kinds = ", ".join(f"{r['kind']} at {r[s.parameter]:.6g}" for r in rows) or "no special points"
    msg = f"{len(branches)} branch(es), {sum(len(b) for b in branches.values())} points; {kinds}"
    summary = {"parameter": s.parameter, "branches": {n: b.to_dict(output=output) for n, b in branches.items()}}
    return out.outcome(status, msg, summary, warnings)


_RUNNERS = {"steady_state": _steady_state, "sweep": _sweep, "gfrf": _gfrf, "ofrf": _ofrf, "design": _design,
            "continuation": _continuation}


def run_step(step: Any, folder: Path, *, designs: Mapping[str, Mapping[str, float]],
             progress: Callable[[int, int], None] | None = None) -> StepOutcome:
    """Run one :class:`~ofrf.studies.study.LoadedStep` into ``folder``.

    Parameters
    ----------
    step
        The step (spec, system with ``set`` applied, excitation).
    folder
        Existing, empty folder for its files.
    designs
        Earlier design steps' optima, step name → parameter values (for ``use``).
    progress
        Called as ``progress(done, total)``.
    """
    progress = progress or (lambda done, total: None)
    system = step.system
    spec = step.spec
    if spec.use:
        system = system.with_values(**{**designs[spec.use], **spec.set})
    out = _Writer(folder)
    if spec.kind == "transmissibility":
        return _transmissibility(spec, system, step.excitation, out, progress, designs)
    if spec.kind in ("ride", "handling"):
        import dataclasses

        from .vehicle_steps import run_handling, run_ride

        run = run_ride if spec.kind == "ride" else run_handling
        return run(dataclasses.replace(step, system=system), out, progress, designs)
    return _RUNNERS[spec.kind](spec, system, step.excitation, out, progress)
