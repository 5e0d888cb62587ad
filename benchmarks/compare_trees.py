"""Per-point steady-state speed of two source trees of ofrf, in alternating rounds (a refactor's check).

Each round runs, in a fresh subprocess per tree (its own ``sys.path``, its own numba cache next to its
sources, compiled beforehand by a warm-up call), the steady-state runs of ``benchmarks/steady_state.py``'s
problem (M2, Yb = 0.05 m, ω = 7.6 rad/s, an (a, b) grid over [0, 4000]²): harmonic balance H = 7 without and
with Floquet stability, auto H, and the compiled RK4 time domain. A run's time is the fastest of ``--calls``
calls; a tree's time is its fastest round. Rounds alternate the trees, so both sides of a ratio share the
machine's minutes.

Run: ``python benchmarks/compare_trees.py --other /path/to/other/checkout [--grid 100 --rounds 5]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
import numpy as np
import ofrf
assert ofrf.__file__.startswith(sys.argv[1]), ofrf.__file__
from ofrf.excitation import BaseSine
from ofrf.model import quarter_car_1dof
from ofrf.solve import steady_state
n, calls = int(sys.argv[2]), int(sys.argv[3])
a, b = np.meshgrid(np.linspace(0, 4000, n), np.linspace(0, 4000, n))
values = {"a": a.ravel(), "b": b.ravel()}
system, exc = quarter_car_1dof(), BaseSine(0.05, 7.6)
runs = {
    "HB H=7": dict(method="hb", harmonics=7, stability=False),
    "HB H=7 + stability": dict(method="hb", harmonics=7),
    "HB auto H + stability": dict(method="hb"),
    "RK4 time domain": dict(method="time"),
}
out = {}
for name, opts in runs.items():
    steady_state(system, exc, values={k: v[:4] for k, v in values.items()}, outputs=["transmitted_force"], **opts)
    best = float("inf")
    for _ in range(calls):
        t = time.perf_counter()
        res = steady_state(system, exc, values=values, outputs=["transmitted_force"], **opts)
        best = min(best, time.perf_counter() - t)
    out[name] = {"us_per_point": 1e6 * best / a.size, "amplitude_sum": float(np.nansum(res.amplitude("transmitted_force")))}
print(json.dumps(out))
"""


def _round(tree: Path, grid: int, calls: int) -> dict:
    res = subprocess.run([sys.executable, "-c", CHILD, str(tree / "src"), str(grid), str(calls)], capture_output=True,
                         text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--other", type=Path, required=True, help="the other checkout (its src/ is imported)")
    ap.add_argument("--grid", type=int, default=100, help="points per axis (default 100: 10⁴ points)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--calls", type=int, default=3)
    args = ap.parse_args()
    trees = {"this": HERE, "other": args.other.resolve()}
    best: dict[str, dict[str, float]] = {k: {} for k in trees}
    sums: dict[str, dict[str, float]] = {k: {} for k in trees}
    for r in range(args.rounds):
        for label in (("this", "other") if r % 2 == 0 else ("other", "this")):
            for name, v in _round(trees[label], args.grid, args.calls).items():
                best[label][name] = min(best[label].get(name, float("inf")), v["us_per_point"])
                sums[label][name] = v["amplitude_sum"]
        print(f"round {r + 1}: " + "; ".join(f"{n}: {best['this'][n]:.2f} vs {best['other'][n]:.2f} µs/point"
                                             for n in best["this"]), flush=True)
    print(f"\n{args.grid ** 2} points, best of {args.rounds} alternating rounds × {args.calls} calls")
    print(f"{'run':<24} {'this (µs/pt)':>13} {'other (µs/pt)':>14} {'this/other':>11}  same numbers")
    for n in best["this"]:
        same = sums["this"][n] == sums["other"][n]
        print(f"{n:<24} {best['this'][n]:>13.2f} {best['other'][n]:>14.2f} {best['this'][n] / best['other'][n]:>11.3f}"
              f"  {'yes' if same else 'NO (%.3g)' % (sums['this'][n] - sums['other'][n])}")


if __name__ == "__main__":
    main()
