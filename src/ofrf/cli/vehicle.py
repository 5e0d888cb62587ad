"""Commands ``ofrf vehicle ride|handling STUDY.toml`` (a study's vehicle steps), ``ofrf road show FILE.rdf`` and
``ofrf tyre show FILE.tir`` (vehicle data files)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import _json
from ..status import exit_code
from .options import JsonOpt, SchedulerOpt, WorkersOpt, compute_option
from .runs import ForceOpt, NoReportOpt, OutOpt, QuietOpt, StudyArg, run_study_file

__all__ = ["PANEL", "register", "road_show", "tyre_show", "vehicle_handling", "vehicle_ride"]

PANEL = "Vehicles"
vehicle_app = typer.Typer(help="Vehicle studies: rides over roads and handling manoeuvres.", no_args_is_help=True)
road_app = typer.Typer(help="Road files (Adams .rdf sine roads, measured profiles as CSV).", no_args_is_help=True)
tyre_app = typer.Typer(help="Tyre property files (Adams .tir, Fiala).", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    """Add the command groups ``vehicle`` (``ride``, ``handling``), ``road`` (``show``) and ``tyre`` (``show``)
    to ``app``.

    Parameters
    ----------
    app
        The ``ofrf`` application.
    """
    app.add_typer(vehicle_app, name="vehicle", rich_help_panel=PANEL)
    app.add_typer(road_app, name="road", rich_help_panel=PANEL)
    app.add_typer(tyre_app, name="tyre", rich_help_panel=PANEL)


@vehicle_app.command("ride")
def vehicle_ride(study: StudyArg, out: OutOpt, force: ForceOpt = False, no_report: NoReportOpt = False,
                 quiet: QuietOpt = False, as_json: JsonOpt = False, scheduler: SchedulerOpt = None,
                 workers: WorkersOpt = None) -> None:
    """Run a study's ride steps (and the design steps they use): metrics per speed, lift-off warnings."""
    statuses = run_study_file(study, out, force=force, no_report=no_report, quiet=quiet, as_json=as_json,
                              kinds=("ride",), compute=compute_option(scheduler, workers))
    raise typer.Exit(exit_code(statuses))


@vehicle_app.command("handling")
def vehicle_handling(study: StudyArg, out: OutOpt, force: ForceOpt = False, no_report: NoReportOpt = False,
                     quiet: QuietOpt = False, as_json: JsonOpt = False, scheduler: SchedulerOpt = None,
                     workers: WorkersOpt = None) -> None:
    """Run a study's handling steps (steady circle, step steer) and the design steps they use."""
    statuses = run_study_file(study, out, force=force, no_report=no_report, quiet=quiet, as_json=as_json,
                              kinds=("handling",), compute=compute_option(scheduler, workers))
    raise typer.Exit(exit_code(statuses))


FileArg = Annotated[Path, typer.Argument(help="The file.", show_default=False)]


@road_app.command("show")
def road_show(path: FileArg, as_json: JsonOpt = False) -> None:
    """The road in SI units: a sine road with the excitation frequency it gives at a few speeds, a measured
    profile (``.csv``: distance, left, right) with its extent and RMS heights."""
    from ..vehicle.roads import read_rdf, read_road_csv

    if path.suffix.lower() == ".csv":
        import numpy as np

        prof = read_road_csv(path)
        lo, hi = prof.extent
        rms = {k: float(np.sqrt(np.mean((v - v.mean()) ** 2))) for k, v in (("left", prof.left), ("right", prof.right))}
        if as_json:
            typer.echo(_json.dumps({"file": str(path), "type": "profile", "points": int(prof.x.size), "from_m": lo,
                                    "to_m": hi, "rms_m": rms}, indent=2))
        else:
            typer.echo(f"{path.name}: measured profile, {prof.x.size} points from x = {lo:g} m to {hi:g} m; RMS "
                       f"height about the mean: left {1e3 * rms['left']:.4g} mm, right {1e3 * rms['right']:.4g} mm")
        raise typer.Exit(0)
    road = read_rdf(path)
    speeds = [1.0, 5.0, 10.0, 15.0]
    data = {"file": str(path), "type": "sine", "amplitude_m": road.amplitude, "wavelength_m": road.wavelength,
            "start_m": road.start, "offset_m": road.offset, "mu": road.mu,
            "frequency_hz_at": {f"{v:g} m/s": v / road.wavelength for v in speeds}}
    if as_json:
        typer.echo(_json.dumps(data, indent=2))
    else:
        typer.echo(f"{path.name}: sine road, amplitude {road.amplitude:g} m, wavelength {road.wavelength:g} m, "
                   f"from x = {road.start:g} m, offset {road.offset:g} m, μ = {road.mu:g}")
        typer.echo("excitation: " + ", ".join(f"{v:g} m/s → {v / road.wavelength:.3g} Hz" for v in speeds))
    raise typer.Exit(0)  # (a data file's contents: no computed status)


@tyre_app.command("show")
def tyre_show(path: FileArg, as_json: JsonOpt = False) -> None:
    """The Fiala tyre in SI units, with its lateral force at a few slip angles and loads."""
    import math

    from ..vehicle.tyre import read_tir

    tyre = read_tir(path)
    loads = [2000.0, 4000.0, 6000.0]
    alphas = [1.0, 2.0, 4.0, 8.0]
    table = {f"{fz:g} N": {f"{a:g} deg": float(tyre.lateral_force(math.radians(a), fz)) for a in alphas}
             for fz in loads}
    data = {"file": str(path), "model": "FIALA", "properties_si": tyre.to_dict(), "lateral_force_n": table,
            "critical_slip_angle_deg": {f"{fz:g} N": math.degrees(float(tyre.critical_slip_angle(fz)))
                                        for fz in loads}}
    if as_json:
        typer.echo(_json.dumps(data, indent=2))
    else:
        t = tyre
        typer.echo(f"{path.name}: Fiala tyre, radius {t.unloaded_radius:g} m, width {t.width:g} m, "
                   f"kz {t.vertical_stiffness:g} N/m, cz {t.vertical_damping:g} N·s/m")
        typer.echo(f"cornering stiffness {t.calpha:.6g} N/rad ({t.calpha * math.pi / 180:.6g} N/deg), "
                   f"slip stiffness {t.cslip:g} N, μ {t.umin:g} … {t.umax:g}")
        for fz, row in table.items():
            crit = data["critical_slip_angle_deg"][fz]
            typer.echo(f"  Fz {fz}: " + ", ".join(f"{a} → {f:.5g} N" for a, f in row.items())
                       + f" (slides beyond {crit:.3g} deg)")
    raise typer.Exit(0)  # (a data file's contents: no computed status)
