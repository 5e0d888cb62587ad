"""Where the time of one harmonic-balance call goes: its compiled kernels, per point, on 1 and 2 threads.

Problem: the steady-state benchmark's (``steady_state.py``): M2 on the 100 × 100 grid of (a, b) over
[0, 4000]², harmonic balance at H = 7 with Floquet stability, one ``steady_state`` call on the stable points
as one batch. Each kernel launch (:func:`ofrf._threads.run_blocks`) is timed around the call; the rest of a
call is the Python and NumPy work around the kernels. ``threads=1`` and ``threads=2`` alternate, ``--calls``
calls each per round; a row gives the fastest call of a setting and its kernels' times.

Run: ``python benchmarks/hb_breakdown.py`` (``--rounds 3``, ``--calls 5``, ``--json``).
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict

import numpy as np

from steady_state import W, YB


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--calls", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from ofrf.excitation import BaseSine
    from ofrf.model import quarter_car_1dof
    from ofrf.solve import HarmonicBalance, _kernels, steady_state

    qc = quarter_car_1dof()
    exc = BaseSine(YB, W)
    a, b = np.meshgrid(np.linspace(0.0, 4000.0, 100), np.linspace(0.0, 4000.0, 100), indexing="ij")
    grid = {"a": a.ravel(), "b": b.ravel()}
    stable = steady_state(qc, exc, values=grid, harmonic_tol=1e-12).converged
    vals = {k: v[stable] for k, v in grid.items()}
    n = int(stable.sum())
    method = HarmonicBalance(harmonics=7)

    spent: dict[str, float] = defaultdict(float)
    launch = _kernels.run_blocks

    def timed(kernel, count, *a, threads=None):
        t = time.perf_counter()
        launch(kernel, count, *a, threads=threads)
        spent[kernel.__name__] += time.perf_counter() - t

    _kernels.run_blocks = timed
    rows: dict[int, dict] = {}
    try:
        for threads in (1, 2):  # (loads the kernels)
            steady_state(qc, exc, values=vals, method=method, threads=threads)
        for _ in range(args.rounds):
            for threads in (1, 2):
                row = rows.setdefault(threads, {"call_us": np.inf, "kernels_us": {}})
                for _ in range(args.calls):
                    spent.clear()
                    t = time.perf_counter()
                    steady_state(qc, exc, values=vals, method=method, outputs=["transmitted_force"],
                                 threads=threads).amplitude("transmitted_force")
                    t = time.perf_counter() - t
                    if 1e6 * t / n < row["call_us"]:  # (the fastest call, and its kernels)
                        row["call_us"] = 1e6 * t / n
                        row["kernels_us"] = {k: 1e6 * v / n for k, v in spent.items()}
    finally:
        _kernels.run_blocks = launch

    if args.json:
        print(json.dumps({"stable_points": n, "per_point_us": {str(k): v for k, v in rows.items()}}, indent=2))
        return
    print(f"M2, HB H = 7 with Floquet stability, one call on the {n} stable points; µs per point")
    for threads, row in rows.items():
        kern = row["kernels_us"]
        rest = row["call_us"] - sum(kern.values())
        parts = ", ".join(f"{k} {v:.2f}" for k, v in sorted(kern.items(), key=lambda kv: -kv[1]))
        print(f"  {threads} thread{'s' if threads > 1 else ' '}: call {row['call_us']:.2f} (fastest of "
              f"{args.rounds * args.calls}), of which {parts}; the rest {rest:.2f}")


if __name__ == "__main__":
    main()
