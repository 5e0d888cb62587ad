"""Threads by work size: the thread count a call chooses against 1 and 2 threads, quiet and under load.

Problem: M2 (the thesis's quarter car, Yb = 0.05 m, ω = 7.6 rad/s) with the damper's (a, b) on a grid over
[0, 4000]²; harmonic balance at H = 7 with Floquet stability, and the RK4 time domain, on batches of 1, 100
and 10⁴ points. Each (batch, method) is timed with ``threads=None`` (the call's own choice,
:func:`ofrf._threads.choose_threads`), ``threads=1`` and ``threads=2`` in alternating rounds; a time is the
fastest of ``--calls`` calls, a setting's time the fastest of its rounds. With ``--load`` (the default) one
busy background process (a Python ``while True`` loop) runs during the measurement, as on a shared machine.

The acceptance rule: the chosen count is never slower than one thread by more than 5 %. Where the call
chooses one thread, "chosen" and "1 thread" are the same setting timed twice, and their ratio shows the
timing noise of the machine.

Run: ``python benchmarks/threads.py`` (``--no-load`` for a quiet machine, ``--rounds 5``, ``--json``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

SETTINGS = {"chosen": None, "1 thread": 1, "2 threads": 2}


def _problem(points: int):
    from ofrf.excitation import BaseSine
    from ofrf.model import quarter_car_1dof

    n = max(1, int(round(np.sqrt(points))))
    a, b = np.meshgrid(np.linspace(0, 4000, n), np.linspace(0, 4000, n))
    values = {"a": a.ravel()[:points], "b": b.ravel()[:points]}
    if points == 1:
        values = {"a": np.array([1882.0]), "b": np.array([1641.0])}
    return quarter_car_1dof(), BaseSine(0.05, 7.6), values


METHODS = {"HB H=7 + stability": {"method": "hb", "harmonics": 7},
           "RK4 time domain": {"method": "time"}}


def _time(system, exc, values, opts, threads, calls):
    from ofrf.solve import steady_state

    best = float("inf")
    for _ in range(calls):
        t = time.perf_counter()
        steady_state(system, exc, values=values, outputs=["transmitted_force"], threads=threads, **opts)
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-load", action="store_true", help="no busy background process")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--calls", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    from ofrf._threads import choose_threads

    busy = None if args.no_load else subprocess.Popen([sys.executable, "-c", "while True: pass"])
    rows = []
    try:
        time.sleep(0.5)
        for points in (1, 100, 10_000):
            system, exc, values = _problem(points)
            for mname, opts in METHODS.items():
                _time(system, exc, values, opts, 1, 1)  # (compiled and warm)
                best = {k: float("inf") for k in SETTINGS}
                chosen = []
                for r in range(args.rounds):
                    order = list(SETTINGS) if r % 2 == 0 else list(reversed(SETTINGS))
                    for k in order:
                        if k == "chosen":
                            chosen.append(choose_threads(points))
                        best[k] = min(best[k], _time(system, exc, values, opts, SETTINGS[k], args.calls))
                rows.append({"points": points, "run": mname, "chosen threads": sorted(set(chosen)),
                             **{f"{k} (ms)": 1e3 * v for k, v in best.items()},
                             "chosen / 1 thread": best["chosen"] / best["1 thread"]})
                same = set(chosen) == {1}
                rows[-1]["chosen is 1 thread"] = same
                print(f"{points:>6} {mname:<20} chosen {sorted(set(chosen))}: "
                      + "  ".join(f"{k} {1e3 * v:8.2f} ms" for k, v in best.items())
                      + f"  chosen/1 = {best['chosen'] / best['1 thread']:.3f}"
                      + (" (the same setting twice: the ratio is the timing noise)" if same else ""), flush=True)
    finally:
        if busy is not None:
            busy.kill()
    differ = [r["chosen / 1 thread"] for r in rows if not r["chosen is 1 thread"]]
    noise = [abs(r["chosen / 1 thread"] - 1) for r in rows if r["chosen is 1 thread"]]
    worst = max(differ, default=1.0)
    print(f"\nload: {'none' if args.no_load else 'one busy process'}; where the chosen count is not 1, the worst "
          f"chosen/1-thread ratio is {worst:.3f} ({'within' if worst <= 1.05 else 'OVER'} the 5 % bound); "
          f"timing noise (one setting timed twice) up to {100 * max(noise, default=0.0):.1f} %")
    if args.json:
        print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
