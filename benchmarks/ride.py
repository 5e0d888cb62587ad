"""Rides: the compiled batch (``simulate_rides``) against scipy's DOP853 ride by ride, at equal metric accuracy.

The 7-dof car of thesis table 4.2 with the cubic corner damper ``1000 v + b v³`` on correlated ISO 8608
class-C roads: ``designs × speeds × seeds`` rides of ``--duration`` s each (1000 rides of 20 s by default).

1. **Accuracy.** For a few rides, a DOP853 reference at ``rtol = 1e-11`` gives the metrics (body
   acceleration RMS and peak, stroke peaks, dynamic tyre loads); the compiled ride's largest relative error
   is measured, and so is DOP853's at ``rtol = 1e-5 … 1e-9``. The baseline is the loosest DOP853 tolerance
   whose error is no larger than the compiled ride's (equal accuracy; if none is, the tightest).
2. **Speed.** The whole batch through ``simulate_rides`` (after a warm-up call that compiles), and DOP853 at
   the baseline tolerance on a sample of the rides (its time per ride is the same for every ride of the
   batch to within a few per cent), alternating rounds. Reported: seconds per ride each way and their ratio.
3. **Under load**: the same with one busy background process (``--load``).

Run: ``python benchmarks/ride.py`` (``--designs 10 --speeds 10 --seeds 10 --duration 20``; ``--quick`` for a
small batch; ``--json``).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time

import numpy as np

from ofrf.vehicle import RideCase, SpeedProfile, full_car, iso8608_road, simulate_ride, simulate_rides

KEYS = ("body_acceleration_rms", "body_acceleration_peak")


def _busy(stop) -> None:  # pragma: no cover - a background load
    x = 0.0
    while not stop.is_set():
        x = (x + 1.0) % 7.0


def _metrics(r) -> dict[str, float]:
    m = r.metrics()
    return {k: v for k, v in m.items() if k in KEYS or k.endswith("_peak") or k.startswith("dynamic_tyre_load")}


def _error(a: dict[str, float], b: dict[str, float]) -> float:
    return max(abs(a[k] - b[k]) / max(abs(b[k]), 1e-12) for k in b)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=10)
    ap.add_argument("--speeds", type=int, default=10)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--fs", type=float, default=200.0)
    ap.add_argument("--baseline-rides", type=int, default=3, help="DOP853 rides timed per round")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--load", action="store_true", help="also measure with one busy background process")
    ap.add_argument("--quick", action="store_true", help="2 designs × 2 speeds × 2 seeds of 5 s")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.quick:
        args.designs = args.speeds = args.seeds = 2
        args.duration, args.baseline_rides, args.rounds = 5.0, 1, 1
    car = full_car(damper="1000*v + 1641*v**3")  # (the v³ coefficient is the parameter b)
    roads = [iso8608_road("C", length=args.duration * 30.0 + 10.0, seed=s, coherence=0.5) for s in range(args.seeds)]
    speeds = np.linspace(10.0, 28.0, args.speeds)
    designs = np.linspace(0.0, 4000.0, args.designs)
    cases = [RideCase(road, SpeedProfile(float(v)), {"b": float(b)}) for b in designs for v in speeds for road in roads]
    kw = dict(duration=args.duration, fs=args.fs, window=(args.duration / 4, args.duration))
    # 1. accuracy on the first and last rides
    sample = [cases[0], cases[-1]]
    refs = [_metrics(simulate_ride(car, c.road, c.speed, values=c.values, method="dop853", rtol=1e-11, atol=1e-13,
                                   **kw)) for c in sample]
    ours = simulate_rides(car, sample, **kw)
    err_ours = max(_error(_metrics(r), ref) for r, ref in zip(ours, refs))
    dop = {}
    for rtol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        runs = [simulate_ride(car, c.road, c.speed, values=c.values, method="dop853", rtol=rtol, atol=rtol * 1e-2,
                              **kw) for c in sample]
        dop[rtol] = max(_error(_metrics(r), ref) for r, ref in zip(runs, refs))
    ok = [r for r, e in dop.items() if e <= err_ours]
    rtol = max(ok) if ok else min(dop)
    # 2. speed, alternating rounds
    summary: dict[str, object] = {"rides": len(cases), "duration_s": args.duration, "fs_hz": args.fs,
                                  "compiled_error": err_ours, "dop853_errors": dop, "dop853_rtol": rtol}

    def measure(tag: str) -> None:
        batch, base = [], []
        for _ in range(args.rounds):
            t = time.perf_counter()
            simulate_rides(car, cases, **kw)
            batch.append((time.perf_counter() - t) / len(cases))
            t = time.perf_counter()
            for c in cases[:: max(1, len(cases) // args.baseline_rides)][: args.baseline_rides]:
                simulate_ride(car, c.road, c.speed, values=c.values, method="dop853", rtol=rtol, atol=rtol * 1e-2,
                              **kw)
            base.append((time.perf_counter() - t) / args.baseline_rides)
        summary[tag] = {"compiled_s_per_ride": min(batch), "dop853_s_per_ride": min(base),
                        "ratio": min(base) / min(batch), "batch_s": min(batch) * len(cases)}

    simulate_rides(car, cases[:2], **kw)  # (compiles, or loads the cached kernel)
    measure("quiet")
    if args.load:
        stop = mp.Event()
        p = mp.Process(target=_busy, args=(stop,), daemon=True)
        p.start()
        try:
            measure("under_load")
        finally:
            stop.set()
            p.join(5)
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
        return
    print(f"{len(cases)} rides of the 7-dof car, {args.duration:g} s of class-C road each, fs = {args.fs:g} Hz")
    print(f"  largest metric error: compiled {err_ours:.2g}; DOP853 " +
          ", ".join(f"rtol {k:g}: {v:.2g}" for k, v in dop.items()) + f" → baseline rtol {rtol:g}")
    for tag in ("quiet", "under_load"):
        if tag in summary:
            s = summary[tag]
            print(f"  {tag}: compiled {s['compiled_s_per_ride'] * 1e3:.1f} ms/ride (batch {s['batch_s']:.1f} s), "
                  f"DOP853 {s['dop853_s_per_ride']:.2f} s/ride: {s['ratio']:.0f}×")


if __name__ == "__main__":
    main()
