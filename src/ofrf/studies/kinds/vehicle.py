"""Vehicle step kinds: ``ride`` (the car over a road at several speeds, unilateral tyre contact) and
``handling`` (steady circular test or step steer on Fiala tyres).

Both compare *curves*: named designs (``curve = ["linear", "optimum"]``) or tables ``{name, set, use}``,
e.g. the linear damper against an OFRF-designed one.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import Field, field_validator

from ...errors import ModelError, OfrfError
from ...status import Status, worst_status
from ..base import CheckContext, Curve, Number, RunContext, StepOutcome, StepSpec, Writer, register
from ..laws import damper_law
from ..fields import SpecModel


__all__ = ["HandlingStep", "RideStep", "make_road"]

class RoadFileSpec(SpecModel):
    type: Literal["rdf"]
    file: str = "thesis"  # "thesis" or a path relative to the study file


class RoadSineSpec(SpecModel):
    type: Literal["sine"]
    amplitude: Number
    wavelength: Number
    start: Number = 0.0


class RoadIsoSpec(SpecModel):
    type: Literal["iso8608"]
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"]
    length: Number = 300.0
    dx: Number = 0.05
    seed: int = 0
    coherence: Number = 0.0
    components: int = 400
    period: Number | None = None  # m: the harmonics of this length (a periodic road), instead of log-spaced
    band: list[Number] = [0.011, 2.83]  # spatial frequencies, cycle/m (ISO 8608's band)


class RoadCsvSpec(SpecModel):
    type: Literal["csv"]
    file: str  # a measured profile: columns distance, left[, right], relative to the study file


class RoadBumpSpec(SpecModel):
    type: Literal["bump"]
    height: Number
    length: Number
    start: Number = 2.0
    tracks: Literal["both", "left", "right"] = "both"


RoadSpec = Annotated[Union[RoadFileSpec, RoadSineSpec, RoadIsoSpec, RoadBumpSpec, RoadCsvSpec],
                     Field(discriminator="type")]


@register
class RideStep(StepSpec):
    """Drive the vehicle over a road at several speeds (time domain, unilateral tyre contact)."""

    kind: Literal["ride"]
    road: RoadSpec
    speeds: list[Number]
    duration: Union[Number, Literal["auto"]] = "auto"  # s, or just long enough to settle (ofrf.vehicle.settling)
    window: list[Number] | None = None
    ramp: Number = 0.1
    start_speed: Number = 0.0    # m/s at t = 0: the speed changes linearly from it to each speed during the ramp
    contact: Literal["unilateral", "bilateral"] = "unilateral"
    fs: Number = 200.0
    method: Literal["rk4", "dop853"] = "rk4"  # the compiled batch, or scipy's DOP853 ride by ride
    rtol: Number = 1e-6          # DOP853 tolerance (atol = rtol/100)
    bump_stop: Number = 0.08     # free stroke to the stops, m (metric: fraction of time beyond it)
    weighting: Literal["Wk", "Wd", "Wb"] = "Wk"
    curve: list[Curve] = []

    needs_excitation = False
    vehicle = True

    def check(self, ctx: CheckContext) -> None:
        ctx.check_curves(self.curve)
        _check_ride(self, ctx.base)

    def data_files(self, base: Path) -> list[Path]:
        file = getattr(self.road, "file", "thesis")
        return [] if file == "thesis" else [(base / file).resolve()]

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        return _run_ride(self, ctx, out)

    @field_validator("speeds")
    @classmethod
    def _speeds(cls, v: list[float]) -> list[float]:
        if not v or any(not x > 0 for x in v):
            raise ValueError(f"expected positive speeds in m/s, got {v}")
        return v


@register
class HandlingStep(StepSpec):
    """Handling of the car on Fiala tyres: steady circular test or step steer, one row per damper design."""

    kind: Literal["handling"]
    test: Literal["steady_circle", "step_steer"]
    damper_law: str = "1000*v"      # corner damper law in v and the model's parameters
    radius0: Number = 15.0          # steady_circle, m
    speeds: list[Number] | None = None  # steady_circle, m/s
    speed: Number = 22.2            # step_steer, m/s
    steer_deg: Number = 2.0         # step_steer, front wheel angle
    duration: Number = 6.0          # step_steer, s
    roll_axis_height: Number = 0.1
    tyre: str = "thesis"            # "thesis" or a .tir file relative to the study
    curve: list[Curve] = []

    needs_excitation = False
    vehicle = True

    def check(self, ctx: CheckContext) -> None:
        ctx.check_curves(self.curve)
        _check_handling(self, ctx.system, ctx.base)

    def data_files(self, base: Path) -> list[Path]:
        return [] if self.tyre == "thesis" else [(base / self.tyre).resolve()]

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        return _run_handling(self, ctx, out)


def make_road(spec: Any, base: Path) -> Any:
    """The road of a ``ride`` step.

    Parameters
    ----------
    spec
        The step's ``road`` table.
    base
        Folder of the study file (road files are relative to it).
    """
    from ...vehicle.roads import THESIS_ROAD, Bump, SineRoad, iso8608_road, read_rdf, read_road_csv

    if spec.type == "rdf":
        return read_rdf(THESIS_ROAD if spec.file == "thesis" else (base / spec.file).resolve())
    if spec.type == "sine":
        return SineRoad(spec.amplitude, spec.wavelength, start=spec.start)
    if spec.type == "iso8608":
        return iso8608_road(spec.road_class, length=spec.length, dx=spec.dx, seed=spec.seed,
                            coherence=spec.coherence, components=spec.components, period=spec.period,
                            n_band=spec.band)
    if spec.type == "csv":
        return read_road_csv((base / spec.file).resolve())
    return Bump(spec.height, spec.length, start=spec.start, tracks=spec.tracks)


def _tyre(name: str, base: Path) -> Any:
    from ...vehicle.tyre import THESIS_TYRE, read_tir

    return read_tir(THESIS_TYRE if name == "thesis" else (base / name).resolve())


def _check_ride(s: Any, base: Path) -> None:
    auto = s.duration == "auto"
    longest = 120.0 if not auto else 300.0
    if not auto and not 0 < s.duration <= longest:
        raise ModelError(f"duration: expected a time in (0, {longest:g}] s or 'auto', got {s.duration}")
    if s.window is not None and (len(s.window) != 2 or not 0 <= s.window[0] < s.window[1]
                                 or (not auto and s.window[1] > s.duration)):
        raise ModelError(f"window: expected [t0, t1] with 0 ≤ t0 < t1 ≤ duration, got {s.window}")
    if not 50 <= s.fs <= 5000 or s.fs * (longest if auto else s.duration) > 2e5 * (2.5 if auto else 1):
        raise ModelError(f"fs: expected 50 … 5000 Hz with fs·duration ≤ 2e5, got {s.fs}")
    if not 1e-12 <= s.rtol <= 1e-3:
        raise ModelError(f"rtol: expected 1e-12 … 1e-3, got {s.rtol}")
    if not 0 <= s.ramp < (longest if auto else s.duration):
        raise ModelError(f"ramp: expected 0 ≤ ramp < duration, got {s.ramp}")
    if not s.bump_stop > 0:
        raise ModelError(f"bump_stop: expected the free stroke to the stops, a length > 0 m, got {s.bump_stop}")
    if not (math.isfinite(s.start_speed) and s.start_speed >= 0):
        raise ModelError(f"start_speed: expected a speed ≥ 0 m/s, got {s.start_speed}")
    try:
        make_road(s.road, base)
    except OfrfError as e:
        raise ModelError(f"road: {e}") from None


def _check_handling(s: Any, system: Any, base: Path) -> None:
    if "stroke_fl" not in {c.name for c in system.coordinates}:
        raise ModelError("a handling step needs the full car (builder = \"full_car\")")
    _tyre_checked(s, base)
    values = system.parameter_values
    for j, c in enumerate(s.curve or [None]):
        damper_law(s.damper_law, {**values, **(c.set if c else {})}, f"damper_law (curve {j})")
    if s.test == "steady_circle" and not s.radius0 > 0:
        raise ModelError(f"radius0: expected a radius in m, got {s.radius0}")
    if s.test == "step_steer" and not (s.speed > 0 and 0 < s.steer_deg < 20 and 0 < s.duration <= 60):
        raise ModelError("speed, steer_deg, duration: expected speed > 0, 0 < steer_deg < 20, 0 < duration ≤ 60")


def _tyre_checked(s: Any, base: Path) -> Any:
    try:
        return _tyre(s.tyre, base)
    except OfrfError as e:
        raise ModelError(f"tyre: {e}") from None


def _run_ride(s: RideStep, ctx: RunContext, out: Writer) -> StepOutcome:
    """Every curve at every speed over the road; metrics table, figures and lift-off warnings."""
    from ...report.figures import plot_lines

    road = make_road(s.road, ctx.base)
    curves = ctx.curves(s.curve)
    rows, statuses, warnings = [], [], []
    total = len(curves) * len(s.speeds)
    done = 0
    results = iter(_rides(s, ctx, road, curves))
    for name, values in curves:
        for v in s.speeds:
            r = next(results)
            statuses.append(r.status)
            row: dict[str, Any] = {"curve": name, "speed (m/s)": float(v), "status": r.status.value}
            if r.status == Status.CONVERGED:
                row.update({k: float(x) for k, x in r.metrics(weighting=s.weighting, bump_stop=s.bump_stop).items()})
                on_stops = [k for k, x in row.items() if k.endswith("_on_stops_fraction") and x > 0]
                if on_stops:
                    warnings.append(f"{name} at {v:g} m/s: stroke beyond ±{s.bump_stop:g} m (bump-stop contact) at "
                                    + ", ".join(k.removesuffix("_on_stops_fraction") for k in on_stops))
                lifted = {k: x for k, x in r.airborne.items() if x > 0}
                if lifted:
                    warnings.append(f"{name} at {v:g} m/s: wheels off the ground ("
                                    + ", ".join(f"{k} {100 * x:.0f} %" for k, x in lifted.items())
                                    + "); frequency-domain results do not apply there")
            else:
                warnings.append(f"{name} at {v:g} m/s: {r.message}")
            rows.append(row)
            done += 1
            ctx.progress(done, total)
    _compare_with_steady_state(ctx, road, curves, s.speeds, rows, s.contact)
    out.table("metrics", rows)
    speeds = np.array([float(v) for v in s.speeds])
    for key, label in (("body_acceleration_rms", "body acceleration RMS (m/s²)"),
                       (f"body_acceleration_{s.weighting}_rms", f"{s.weighting}-weighted RMS (m/s²)")):
        lines = {name: (speeds, np.array([r.get(key, np.nan) for r in rows if r["curve"] == name]))
                 for name, _ in curves}
        out.figure(plot_lines(lines, out.folder / f"{key}.png", xlabel="speed (m/s)", ylabel=label,
                              title=f"{s.contact} tyre contact", svg=True))
    strokes = sorted({k for r in rows for k in r if k.startswith("stroke") and k.endswith("_rms")})
    if strokes:
        lines = {name: (speeds, np.array([max(r.get(k, np.nan) for k in strokes) for r in rows
                                          if r["curve"] == name])) for name, _ in curves}
        out.figure(plot_lines(lines, out.folder / "stroke_rms.png", xlabel="speed (m/s)",
                              ylabel="largest suspension stroke RMS (m)", svg=True))
    _road_psd_figure(road, out)
    worst = worst_status(statuses)
    best = min((r for r in rows if "body_acceleration_rms" in r), key=lambda r: r["body_acceleration_rms"],
               default=None)
    from ...vehicle.models import modal_frequencies

    modes = [round(f, 3) for f in modal_frequencies(ctx.system)]
    msg = f"{len(rows)} rides ({len(curves)} curves × {len(s.speeds)} speeds); modes {modes} Hz" + (
        f"; lowest body acceleration RMS {best['body_acceleration_rms']:.4g} m/s² ({best['curve']}, "
        f"{best['speed (m/s)']:g} m/s)" if best else "")
    return out.outcome(worst, msg, {"rows": rows, "curves": [c for c, _ in curves], "modal_frequencies_hz": modes},
                       warnings)


def _road_psd_figure(road: Any, out: Writer) -> None:
    """The input: the displacement PSD of a random or measured road's tracks, with its ISO 8608 class line."""
    from ...report.figures import plot_lines
    from ...vehicle.roads import RandomRoad, iso8608_psd, road_psd

    spectra = road_psd(road)
    if spectra is None:
        return
    n, psd = spectra
    lines = {f"{t} track": (n, p) for t, p in psd.items()}
    if isinstance(road, RandomRoad) and road.road_class:
        lines[f"ISO 8608 class {road.road_class}"] = (n, iso8608_psd(n, road.road_class))
    out.figure(plot_lines(lines, out.folder / "road_psd.png", xlabel="spatial frequency n (cycle/m)",
                          ylabel="displacement PSD Gd(n) (m³)", title="road input (Welch, 100-m segments)",
                          logx=True, logy=True, svg=True))


def _compare_with_steady_state(ctx: RunContext, road: Any, curves: list[tuple[str, dict[str, float]]],
                               speeds: list[float], rows: list[dict[str, Any]], contact: str) -> None:
    """On a sine road, each settled ride whose wheels stay on the ground next to harmonic balance's steady state
    of the same car (its one-input model at that speed, :func:`~ofrf.vehicle.frequency.sine_road_excitation`):
    the columns ``hb body_acceleration_rms`` and ``ride / hb − 1`` (in place)."""
    from ...solve import steady_state
    from ...vehicle.frequency import sine_road_excitation
    from ...vehicle.roads import SineRoad

    if not isinstance(road, SineRoad):
        return
    by = {(r["curve"], r["speed (m/s)"]): r for r in rows}
    for name, values in curves:
        system = ctx.system.with_values(**values) if values else ctx.system
        for v in speeds:
            row = by[(name, float(v))]
            grounded = contact == "bilateral" or all(x == 0.0 for k, x in row.items()
                                                      if k.startswith("airborne_fraction"))
            if row["status"] != Status.CONVERGED.value or not grounded or "body_acceleration_rms" not in row:
                continue
            one, exc = sine_road_excitation(system, road, float(v))
            hb = steady_state(one, exc, outputs=["body_acceleration"])
            if hb.status[0] is not Status.CONVERGED:
                row["hb body_acceleration_rms"] = None
                continue
            rms = float(hb.rms("body_acceleration")[0])
            row["hb body_acceleration_rms"] = rms
            row["ride / hb − 1"] = row["body_acceleration_rms"] / rms - 1.0


def _rides(s: RideStep, ctx: RunContext, road: Any, curves: list[tuple[str, dict[str, float]]]) -> list[Any]:
    """Every curve at every speed: one compiled batch (``method = "rk4"``) or DOP853 ride by ride."""
    from ...vehicle.ride import RideCase, simulate_ride, simulate_rides
    from ...vehicle.roads import SpeedProfile

    win = tuple(s.window) if s.window is not None else None
    cases = [RideCase(road, SpeedProfile(float(v), ramp=s.ramp, start=s.start_speed), values or None)
             for _, values in curves
             for v in s.speeds]
    if s.method == "rk4":
        return simulate_rides(ctx.system, cases, duration=s.duration, window=win, contact=s.contact, fs=s.fs)
    return [simulate_ride(ctx.system, c.road, c.speed, duration=s.duration, window=win, contact=s.contact, fs=s.fs,
                          rtol=s.rtol, atol=s.rtol * 1e-2, values=c.values, method="dop853") for c in cases]


def _run_handling(s: HandlingStep, ctx: RunContext, out: Writer) -> StepOutcome:
    """Steady circular test or step steer of every curve's damper on the study's car."""
    from ...report.figures import plot_lines
    from ...vehicle.handling import handling_model, steady_circle, step_steer

    system = ctx.system
    tyre = _tyre(s.tyre, ctx.base)
    geometry = _geometry(system)
    curves = ctx.curves(s.curve)
    rows, statuses, warnings, lines, lines2 = [], [], [], {}, {}
    for i, (name, values) in enumerate(curves):
        law = damper_law(s.damper_law, {**system.parameter_values, **values}, f"curve {name}")
        model = handling_model(geometry=geometry, damper=law, roll_axis_height=s.roll_axis_height, tyre=tyre,
                               body_mass=_p(system, "ms", 2010.0), unsprung_mass=_p(system, "mu", 29.2),
                               ixx=_p(system, "ixx", 1060.0),
                               stiffness=(_p(system, "ks_f", 129.8e3), _p(system, "ks_r", 129.8e3)),
                               anti_roll=(_p(system, "karb_f", 0.0), _p(system, "karb_r", 0.0)))
        if s.test == "steady_circle":
            sc = steady_circle(model, radius0=s.radius0, speeds=s.speeds)
            ok = np.array([x == Status.CONVERGED for x in sc.status])
            statuses.append(Status.CONVERGED if ok.any() else Status.FAILED)
            rows.append({"curve": name, "damper": law.text(),
                         "understeer gradient (deg/g)": sc.understeer_gradient_deg_per_g,
                         "characteristic speed (m/s)": sc.characteristic_speed,
                         "max lateral acceleration (g)": float(np.nanmax(sc.lateral_acceleration) / 9.80665)
                         if ok.any() else None,
                         "speeds held": f"{int(ok.sum())} of {ok.size}"})
            lines[name] = (sc.lateral_acceleration / 9.80665, sc.slip_difference_deg)
            lines2[name] = (sc.speed, sc.radius_ratio)
            if not ok.all():
                warnings.append(f"{name}: the tyres cannot hold the {s.radius0:g} m circle above "
                                f"{float(sc.speed[ok][-1]) if ok.any() else 0:g} m/s")
        else:
            ss = step_steer(model, speed=s.speed, steer=math.radians(s.steer_deg), duration=s.duration)
            statuses.append(ss.status)
            rows.append({"curve": name, "damper": law.text(),
                         **{f"response time {k} (s)": v for k, v in ss.response_time.items()},
                         "peak roll angle (deg)": _degrees(ss.peak.get("roll_angle")),
                         "peak roll rate (deg/s)": _degrees(ss.peak.get("roll_rate")),
                         "yaw-rate overshoot": ss.peak.get("overshoot_yaw"),
                         "steady lateral acceleration (m/s²)": ss.steady.get("lateral_acceleration"),
                         "status": ss.status.value})
            lines[name] = (ss.t, np.degrees(ss.roll_rate))
            lines2[name] = (ss.t, ss.yaw_rate)
            if ss.status != Status.CONVERGED:
                warnings.append(f"{name}: {ss.message}")
        ctx.progress(i + 1, len(curves))
    out.table("handling", rows)
    if s.test == "steady_circle":
        out.figure(plot_lines(lines, out.folder / "slip_difference.png", xlabel="lateral acceleration (g)",
                              ylabel="α1 − α2 (deg)", title=f"steady circle, R0 = {s.radius0:g} m", svg=True))
        out.figure(plot_lines(lines2, out.folder / "radius_ratio.png", xlabel="speed (m/s)", ylabel="R/R0",
                              svg=True))
    else:
        out.figure(plot_lines(lines, out.folder / "roll_rate.png", xlabel="time (s)", ylabel="roll rate (deg/s)",
                              title=f"step steer {s.steer_deg:g}° at {s.speed:g} m/s", svg=True))
        out.figure(plot_lines(lines2, out.folder / "yaw_rate.png", xlabel="time (s)", ylabel="yaw rate (rad/s)",
                              svg=True))
    msg = f"{s.test}: " + "; ".join(
        f"{r['curve']}: " + (f"{r['understeer gradient (deg/g)']:.3g} deg/g" if s.test == "steady_circle"
                             else f"peak roll rate {r['peak roll rate (deg/s)']:.3g} deg/s") for r in rows)
    return out.outcome(worst_status(statuses), msg, {"rows": rows}, warnings)


def _degrees(rad: float | None) -> float | None:
    """An SI angle (rad) or angular rate (rad/s) in degrees (deg/s) for a table; ``None`` stays ``None``."""
    return None if rad is None else math.degrees(rad)


def _p(system: Any, name: str, default: float) -> float:
    return float(system.parameter(name).value) if name in system.parameter_names else default


def _geometry(system: Any) -> Any:
    """The geometry of a half or full car model, read back from its stroke coordinates."""
    from ...vehicle.models import VehicleGeometry
    from ...vehicle.ride import constant_value

    w = {c.name: dict(c.weights) for c in system.coordinates}
    if "stroke_fl" in w:
        a = constant_value(w["stroke_fl"]["theta"])
        b = -constant_value(w["stroke_rl"]["theta"])
        return VehicleGeometry(wheelbase=a + b, cg_to_front=a, track_front=2 * constant_value(w["stroke_fl"]["phi"]),
                               track_rear=2 * constant_value(w["stroke_rl"]["phi"]))
    if "stroke_f" in w:
        a = constant_value(w["stroke_f"]["theta"])
        b = -constant_value(w["stroke_r"]["theta"])
        return VehicleGeometry(wheelbase=a + b, cg_to_front=a)
    return VehicleGeometry()

