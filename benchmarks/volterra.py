"""Volterra engine speed: single-tone output spectra, analytic OFRFs and GFRFs at general tuples.

1. M2 quarter car with the thesis's fitted damper (a, b) = (1882, 1641), base
   input Yb = 0.002 m (weakly nonlinear, where the Volterra series converges):
   fundamental of the transmitted force to order 9 — one point, the same as an
   exact polynomial of (a, b), and a batch of 1000 frequencies in 4–10 rad/s.
   Accuracy against harmonic balance (tol 1e-13). Baseline: the
   ``solve_ivp`` loop of ``benchmarks/steady_state.py`` calibrated to the
   cheapest (rtol, periods) that meets 1e-6 on a subsample; the Volterra run
   at equal accuracy uses the lowest order that meets 1e-6 on the batch.
2. Full analytic OFRF of M1 in ξ1…ξ4 to order 7 (and in (a, b)).
3. GFRF of order 9 at 100 general frequency tuples (every subset is a state).

Run: ``python benchmarks/volterra.py`` (``--json`` for machine-readable output).
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

from steady_state import baseline_point, best_of, cheapest_settings

A_FIT, B_FIT, YB_WEAK = 1882.0, 1641.0, 0.002


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frequencies", type=int, default=1000, help="batch size of the frequency sweep")
    ap.add_argument("--baseline-points", type=int, default=8, help="solve_ivp subsample size")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from ofrf.excitation import BaseSine, Sine
    from ofrf.model import quarter_car_1dof, sdof_nondimensional
    from ofrf.solve import steady_state
    from ofrf.volterra import analytic_ofrf, gfrf, output_spectrum

    qc = quarter_car_1dof(a=A_FIT, b=B_FIT)
    out = "transmitted_force"
    one = BaseSine(YB_WEAK, 7.6)
    ref_one = steady_state(qc, one, method="hb", tol=1e-13).amplitude(out)[0]
    output_spectrum(qc, one, order=9, outputs=[out])  # builds the shared state tables
    rows = []

    t, spec = best_of(lambda: output_spectrum(qc, one, order=9, outputs=[out]), repeat=20)
    rows.append({"run": "M2 fundamental, order 9, one point", "seconds": t,
                 "max_rel_error": float(abs(spec.amplitude(out)[0] / ref_one - 1)), "status": str(spec.status[0])})
    t, spec = best_of(lambda: output_spectrum(qc, one, order=9, outputs=[out], params=["a", "b"]), repeat=20)
    rows.append({"run": "M2 fundamental, order 9, exact polynomial of (a, b)", "seconds": t,
                 "max_rel_error": float(abs(spec.amplitude(out)[0] / ref_one - 1)), "status": str(spec.status[0])})

    w = np.linspace(4.0, 10.0, args.frequencies)
    batch = BaseSine(YB_WEAK, w)
    ref = steady_state(qc, batch, method="hb", tol=1e-13).amplitude(out)
    orders = {}
    for order in (3, 5, 7, 9):
        t, spec = best_of(lambda order=order: output_spectrum(qc, batch, order=order, outputs=[out]))
        err = float(np.max(np.abs(spec.amplitude(out) / ref - 1)))
        orders[order] = (t, err, spec)
        rows.append({"run": f"M2 fundamental, order {order}, {w.size} frequencies", "seconds": t,
                     "us_per_point": 1e6 * t / w.size, "max_rel_error": err,
                     "status": dict(zip(*[x.tolist()
                                          for x in np.unique(spec.status.astype(str), return_counts=True)]))})
    equal = min((o for o, (_, e, _) in orders.items() if e <= 1e-6), default=9)

    # baseline at 1e-6
    rng = np.random.default_rng(1)
    pick = rng.choice(w.size, size=args.baseline_points, replace=False)

    def errors_and_costs(rtol, periods):
        counts = []
        amps = np.array([baseline_point(A_FIT, B_FIT, rtol, periods, yb=YB_WEAK, w=w[i], nfev=counts) for i in pick])
        return float(np.max(np.abs(amps / ref[pick] - 1))), float(np.mean(counts))

    best = cheapest_settings([(rtol, p) for p in (10, 12, 15, 20, 25) for rtol in (1e-6, 1e-7, 1e-8, 1e-9)], 1e-6,
                             errors_and_costs)
    if best is not None:
        t, _ = best_of(lambda: [baseline_point(A_FIT, B_FIT, best["rtol"], best["periods"], yb=YB_WEAK, w=w[i])
                                for i in pick])
        best["ms_per_point"] = 1e3 * t / pick.size
    t_eq = orders[equal][0]
    speedup = best["ms_per_point"] * 1e-3 / (t_eq / w.size) if best else float("nan")

    m1 = sdof_nondimensional(xi=0.2, xi1=1e-3, xi2=-1e-3, xi3=1e-3, xi4=1e-3)
    analytic_ofrf(m1, Sine(0.2, 1.0), order=7)
    t, o = best_of(lambda: analytic_ofrf(m1, Sine(0.2, 1.0), order=7), repeat=10)
    rows.append({"run": "M1 analytic OFRF in ξ1…ξ4, order 7", "seconds": t, "terms": len(o.terms),
                 "status": str(o.status)})
    m1ab = sdof_nondimensional(xi=0.2, form="ab", a=1e-3, b=-0.5)
    t, o = best_of(lambda: analytic_ofrf(m1ab, Sine(0.2, 1.0), params=["a", "b"], order=7), repeat=10)
    rows.append({"run": "M1 analytic OFRF in (a, b), order 7", "seconds": t, "terms": len(o.terms),
                 "status": str(o.status)})

    tuples = np.random.default_rng(2).uniform(-10, 10, size=(100, 9))
    gfrf(qc, tuples[:1])
    t, _ = best_of(lambda: gfrf(qc, tuples))
    rows.append({"run": "M2 GFRF H9 at 100 general tuples", "seconds": t, "us_per_point": 1e6 * t / 100})
    t, _ = best_of(lambda: gfrf(qc, tuples, params=["a", "b"]))
    rows.append({"run": "M2 GFRF H9 at 100 general tuples, polynomial of (a, b)", "seconds": t,
                 "us_per_point": 1e6 * t / 100})

    summary = {"cpus": os.cpu_count(), "baseline_solve_ivp_1e-6": best, "equal_accuracy_order": equal,
               "speedup_vs_solve_ivp_at_1e-6": speedup, "runs": rows}
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
        return
    print(f"Volterra engine, {os.cpu_count()} CPUs (numpy; no compiled kernels)")
    for r in rows:
        extra = []
        if "us_per_point" in r:
            extra.append(f"{r['us_per_point']:.1f} µs/point")
        if "max_rel_error" in r:
            extra.append(f"max rel. error vs HB {r['max_rel_error']:.1e}")
        if "terms" in r:
            extra.append(f"{r['terms']} terms")
        if "status" in r:
            extra.append(f"status {r['status']}")
        print(f"{r['run']:58s} {1e3 * r['seconds']:9.2f} ms   " + ", ".join(extra))
    if best:
        print(f"\nbaseline solve_ivp RK45 rtol={best['rtol']:g}, {best['periods']} periods from rest: "
              f"{best['ms_per_point']:.1f} ms/point (max rel. error {best['max_rel_error']:.1e})")
        print(f"at equal accuracy (1e-6): order {equal} Volterra batch, {1e6 * t_eq / w.size:.1f} µs/point → "
              f"{speedup:.0f}× the solve_ivp loop")


if __name__ == "__main__":
    main()
