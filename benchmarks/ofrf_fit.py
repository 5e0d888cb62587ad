"""Numerical OFRF and verified design: time to determine an OFRF and to run one verified design.

1. M1 in ξ1…ξ4 (ξ = 0.01, Y = 0.2, Ω = 1) to Volterra order 5 — the thesis's
   truncation, 15 monomials — on a weakly nonlinear box ξ_i ∈ [0, 2e-6] where
   that order suffices (checked against the analytic OFRF of order 15);
2. M1 in (a, b) on the thesis box a ∈ [0.01, 10], b ∈ [−1, 0], adaptive (orders
   and pieces) to a 1 % held-out error;
3. one verified design on the thesis box a ∈ [0, 10], b ∈ [−1, 0] (surrogate
   fit included), and the same with the band admissibility check.

Baseline: what the thesis did per point — integrate the ODE (here
``scipy.integrate.solve_ivp`` RK45, rtol 1e-6) long enough for the transient to
decay to 1e-3 (ξ = 0.01: ~1100 time units) and take the fundamental of the
last period; its time per point, measured on a few of the fit's points, times
the number of solver points the fit used.

Run: ``python benchmarks/ofrf_fit.py`` (``--json`` for machine-readable output).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def baseline_point(a: float, b: float, xi: float = 0.01, Y: float = 0.2, W: float = 1.0, *, rtol: float = 1e-6,
                   settle: float = 1100.0, samples: int = 64) -> float:
    """solve_ivp from rest, then the exact-period DFT of F over the last period (amplitude)."""
    from scipy.integrate import solve_ivp

    T = 2 * np.pi / W
    periods = int(np.ceil(settle / T)) + 1

    def nl(y, v):
        return a * (v + b * y) ** 3

    def rhs(t, s):
        y, v = s
        return [v, Y * np.sin(W * t) - y - xi * v - nl(y, v)]

    t_eval = (periods - 1) * T + T * np.arange(samples) / samples
    sol = solve_ivp(rhs, (0.0, periods * T), [0.0, 0.0], rtol=rtol, atol=rtol * 1e-3, t_eval=t_eval)
    y, v = sol.y
    F = y + xi * v + nl(y, v)
    return float(2 * abs(np.fft.rfft(F)[1]) / samples)


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-points", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from ofrf.design import optimize
    from ofrf.excitation import Sine
    from ofrf.model import sdof_nondimensional
    from ofrf.ofrf_fit import fit_ofrf
    from ofrf.volterra import analytic_ofrf

    exc = Sine(0.2, 1.0)
    m1x = sdof_nondimensional(xi=0.01)
    m1ab = sdof_nondimensional(form="ab")
    # warm the compiled kernels
    fit_ofrf(m1ab, exc, {"a": (1.0, 2.0), "b": (-0.1, 0.0)}, order=3, max_order=3, tol=0.5, budget=64)
    rows = []

    box4 = {f"xi{i}": (0.0, 2e-6) for i in range(1, 5)}
    t, fit4 = timed(lambda: fit_ofrf(m1x, exc, box4, order=5, max_order=5, tol=1e-3, seed=1))
    exact = analytic_ofrf(m1x, exc, order=15)
    rng = np.random.default_rng(5)
    pts = {p: rng.uniform(0, 2e-6, 200) for p in box4}
    err_vs_analytic = float(np.max(np.abs(fit4(**pts) - exact(**pts)) / np.abs(exact(**pts))))
    rows.append({"run": "M1 OFRF in ξ1…ξ4, order 5 (15 terms), ξi ∈ [0, 2e-6]", "seconds": t,
                 "solver_points": fit4.validation.points_solved, "held_out_error": fit4.validation.max_rel_error,
                 "vs_analytic_order15": err_vs_analytic, "status": str(fit4.status.value),
                 "cond": [fit4.validation.cond_unscaled, fit4.validation.cond_scaled]})

    t, fitab = timed(lambda: fit_ofrf(m1ab, exc, {"a": (0.01, 10.0), "b": (-1.0, 0.0)}, tol=0.01, seed=1))
    v = fitab.validation
    rows.append({"run": "M1 OFRF in (a, b), a ∈ [0.01, 10], b ∈ [-1, 0], 1 % target", "seconds": t,
                 "solver_points": v.points_solved, "held_out_error": v.max_rel_error,
                 "pieces": len(getattr(fitab, "pieces", [fitab])), "status": str(fitab.status.value),
                 "cond": [v.cond_unscaled, v.cond_scaled]})

    t, des = timed(lambda: optimize(m1ab, exc, {"a": (0.0, 10.0), "b": (-1.0, 0.0)}, seed=1))
    rows.append({"run": "verified design on the thesis box (fit + search + HB + time domain)", "seconds": t,
                 "x": des.x, "hb_amplitude": des.hb_amplitude, "status": str(des.status.value)})
    t, desb = timed(lambda: optimize(m1ab, exc, {"a": (0.0, 10.0), "b": (-1.0, 0.0)}, seed=1,
                                     band=np.geomspace(0.1, 10, 40)))
    rows.append({"run": "… with stability required at 40 frequencies in [0.1, 10]", "seconds": t,
                 "x": desb.x, "hb_amplitude": desb.hb_amplitude, "status": str(desb.status.value)})

    # baseline per point on the (a, b) fit's own points
    samples = fitab.samples
    ok = np.flatnonzero(samples["status"] == "converged")
    pick = np.random.default_rng(0).choice(ok, size=min(args.baseline_points, ok.size), replace=False)
    t0 = time.perf_counter()
    base = [baseline_point(*samples["values"][i]) for i in pick]
    per_point = (time.perf_counter() - t0) / len(pick)
    ref = 2 * np.abs(samples["F"][pick])
    base_err = float(np.max(np.abs(np.array(base) / ref - 1)))
    for r in rows:
        if "solver_points" in r:
            r["baseline_seconds"] = per_point * r["solver_points"]
            r["speedup"] = r["baseline_seconds"] / r["seconds"]

    summary = {"cpus": os.cpu_count(), "baseline_seconds_per_point": per_point,
               "baseline_error_vs_hb": base_err, "runs": rows}
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
        return
    print(f"numerical OFRF and design, {os.cpu_count()} CPUs")
    print(f"baseline: solve_ivp RK45 from rest, 1100 time units, {per_point:.2f} s/point "
          f"(agrees with HB to {base_err:.1e})")
    for r in rows:
        extra = {k: v for k, v in r.items() if k not in ("run", "seconds")}
        print(f"- {r['run']}: {r['seconds']:.2f} s")
        print("    " + ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in extra.items()))


if __name__ == "__main__":
    main()
