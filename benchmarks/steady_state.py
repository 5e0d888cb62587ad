"""Steady-state speed at equal accuracy: ofrf's batched HB and RK4 vs a ``solve_ivp`` loop.

Problem: the thesis's ch.-3 quarter car (M2, m = 290 kg, k = 16812 N/m,
c = 937.2 N·s/m), base input Yb = 0.05 m at ω = 7.6 rad/s, damper
F_d = c v + a v² + b v³ on an (a, b) grid over [0, 4000]² (100 × 100 = 10⁴
points by default). Quantity: amplitude of the fundamental of the transmitted
force. Reference: harmonic balance with ``harmonic_tol=1e-12``. Like the
baseline, our runs compute that one output (``outputs=["transmitted_force"]``);
one run computes every output of the model, to show what the others cost.

Baseline (what a user would otherwise write): for each point,
``scipy.integrate.solve_ivp`` over a whole number of periods, ``t_eval`` on
the last period, exact-period DFT of the transmitted force. The user's
choices are all tried: the method (RK45, DOP853, LSODA) and the start (from
rest, or from the linear steady state, which cuts the transient). For each
accuracy target the benchmark picks, on a random subsample of the stable
points, the cheapest (method, start, rtol, periods) whose measured error
meets the target (fewest right-hand-side evaluations; each method is then
timed and the fastest kept as the baseline); the two "RK4 calibrated" runs
get the same treatment on our side: the (steps per period, tol) with the
fewest RK4 steps per point whose error over all the stable points meets the
target. Each run (on the stable points, as one batch) and its baseline are
then timed in alternating rounds, and the ratio is that of the fastest round
of each: the machine's speed drifts over minutes, and alternating keeps both
sides of a ratio in the same minutes. Each side of a round is a loop: the
baseline over its subsample, ours over a few calls on all the stable points
(the first call after the baseline's work, on cold caches and sleeping
threads, is also reported alone).

Run: ``python benchmarks/steady_state.py`` (``--grid 50`` for a quicker run).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

M, K, C, YB, W = 290.0, 16812.0, 937.2, 0.05, 7.6


BASELINE_METHODS = ("RK45", "DOP853", "LSODA")
BASELINE_STARTS = ("rest", "linear")


def _linear_start(a: float, b: float, yb: float, w: float) -> list[float]:
    """State at t = 0 of the linear steady state (damper c v only) under the base input ``yb sin(w t)``."""
    X = M * yb * w * w / complex(K - M * w * w, C * w)  # x = Im(X e^{jwt})
    return [X.imag, (1j * w * X).imag]


def baseline_point(a: float, b: float, rtol: float, periods: int, samples: int = 64, *, yb: float = YB,
                   w: float = W, nfev: list[int] | None = None, method: str = "RK45", start: str = "rest") -> float:
    """The loop body a user would write: integrate from rest (or from the linear orbit), project the last
    period.

    Returns the amplitude of the fundamental of the transmitted force (N) for
    the base input ``yb sin(w t)``; the right-hand-side evaluations are
    appended to ``nfev`` where given.
    """
    from scipy.integrate import solve_ivp

    T = 2 * np.pi / w

    def rhs(t, y):
        x, v = y
        return [v, (M * yb * w * w * np.sin(w * t) - K * x - C * v - a * v * v - b * v**3) / M]

    y0 = [0.0, 0.0] if start == "rest" else _linear_start(a, b, yb, w)
    t_eval = (periods - 1) * T + T * np.arange(samples) / samples
    sol = solve_ivp(rhs, (0.0, periods * T), y0, method=method, rtol=rtol, atol=rtol * 1e-3, t_eval=t_eval)
    if nfev is not None:
        nfev.append(sol.nfev)
    x, v = sol.y
    force = K * x + C * v + a * v * v + b * v**3
    return float(2 * abs(np.fft.rfft(force)[1]) / samples)


def cheapest_settings(candidates, target: float, errors_and_costs) -> dict | None:
    """The (rtol, periods) of ``candidates`` with the fewest right-hand-side evaluations whose error meets
    ``target``: the settings a user tuning the loop for that accuracy would keep. The evaluation count is
    deterministic, whereas a timing of each candidate would let the machine's noise pick.

    ``errors_and_costs(rtol, periods)`` returns the maximum relative error and the mean evaluations per point.
    """
    best = None
    met: set[int] = set()  # periods at which a looser rtol already met the target (a tighter one only costs more)
    for rtol, periods in sorted(candidates, key=lambda c: -c[0]):  # loose to tight
        if periods in met:
            continue
        err, cost = errors_and_costs(rtol, periods)
        if err <= target:
            met.add(periods)
            if best is None or cost < best["nfev_per_point"]:
                best = {"rtol": rtol, "periods": periods, "nfev_per_point": cost, "max_rel_error": err}
    return best


def fastest_baseline(pick, vals, ref_amp, target: float, repeat: int = 3) -> dict:
    """For each (method, start) the cheapest settings meeting ``target`` on the points ``pick``, then the one
    whose loop over them is fastest (best of ``repeat``): the baseline a user tuning the loop would keep.
    Exits when none meets the target."""
    periods = (4, 6, 8, 10, 12, 15, 20, 25, 30, 40)
    candidates = [(rtol, p) for p in periods for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)]
    tried = []
    for method in BASELINE_METHODS:
        for start in BASELINE_STARTS:
            def errors_and_costs(rtol, n, method=method, start=start):
                counts = []
                amps = np.array([baseline_point(vals["a"][i], vals["b"][i], rtol, n, nfev=counts, method=method,
                                                start=start) for i in pick])
                return float(np.max(np.abs(amps / ref_amp[pick] - 1.0))), float(np.mean(counts))

            best = cheapest_settings(candidates, target, errors_and_costs)
            if best is None:
                continue
            best.update(method=method, start=start)
            t = []
            for _ in range(repeat):
                t0 = time.perf_counter()
                for i in pick:
                    baseline_point(vals["a"][i], vals["b"][i], best["rtol"], best["periods"], method=method,
                                   start=start)
                t.append((time.perf_counter() - t0) / len(pick))
            best["calibration_ms_per_point"] = 1e3 * min(t)
            tried.append(best)
    if not tried:
        raise SystemExit(f"no solve_ivp setting meets the {target:g} target")
    out = min(tried, key=lambda d: d["calibration_ms_per_point"])
    out["tried"] = [{k: d[k] for k in ("method", "start", "rtol", "periods", "nfev_per_point",
                                       "calibration_ms_per_point")} for d in tried]
    return out


def best_of(fn, repeat: int = 3):
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def cold_compile_seconds() -> float:
    """First call in a fresh process with an empty numba cache (compilation included)."""
    code = (
        "import time, numpy as np\n"
        "t = time.perf_counter()\n"
        "from ofrf.model import quarter_car_1dof\n"
        "from ofrf.excitation import BaseSine\n"
        "from ofrf.solve import steady_state\n"
        "qc = quarter_car_1dof(a=1882.0, b=1641.0)\n"
        "steady_state(qc, BaseSine(0.05, 7.6), values={'a': np.array([1.0, 2.0])})\n"
        "steady_state(qc, BaseSine(0.05, 7.6), values={'a': np.array([1.0, 2.0])}, method='time')\n"
        "print(time.perf_counter() - t)\n"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=100, help="points per axis (default 100 → 10⁴ points)")
    ap.add_argument("--baseline-points", type=int, default=16, help="solve_ivp subsample size")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=5, help="alternating rounds of each run and its baseline")
    ap.add_argument("--calls", type=int, default=3, help="consecutive calls of ours timed per round")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-compile measurement")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = ap.parse_args()

    import numba

    from ofrf.excitation import BaseSine
    from ofrf.model import quarter_car_1dof
    from ofrf.solve import HarmonicBalance, TimeDomain, steady_state
    from ofrf.solve.sweep import sweep

    cold = None if args.no_cold else cold_compile_seconds()
    t0 = time.perf_counter()
    qc = quarter_car_1dof()
    exc = BaseSine(YB, W)
    steady_state(qc, exc, values={"a": np.array([1.0, 2.0])})
    steady_state(qc, exc, values={"a": np.array([1.0, 2.0])}, method="time")
    warm_first_call = time.perf_counter() - t0

    g = args.grid
    a_ax = np.linspace(0.0, 4000.0, g)
    b_ax = np.linspace(0.0, 4000.0, g)
    A, Bm = np.meshgrid(a_ax, b_ax, indexing="ij")
    vals = {"a": A.ravel(), "b": Bm.ravel()}
    n_pts = A.size
    ref = steady_state(qc, exc, values=vals, harmonic_tol=1e-12)
    ref_amp = ref.amplitude("transmitted_force")
    stable = ref.converged
    stable_vals = {k: v[stable] for k, v in vals.items()}

    def err_of(amp, ok, ref_a):
        return float(np.max(np.abs(amp[ok] / ref_a[ok] - 1.0))) if ok.any() else float("nan")

    def calibrated_time_domain(target: float) -> tuple[int, float]:
        """Our side of the baseline's calibration: the (steps per period, tol) with the fewest RK4 steps per
        stable point (mean integrated periods × steps per period, deterministic) whose error over all the
        stable points meets ``target``, with at most 0.5 % of them not converged (those next to the stability
        boundary settle too slowly; they are reported not-periodic)."""
        best = None
        for S in (24, 26, 28, 30, 32, 40, 48, 56, 64, 80, 96, 112, 128):
            for tol in (1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 1e-8):
                res = steady_state(qc, exc, values=stable_vals,
                                   method=TimeDomain(steps_per_period=S, tol=tol, harmonics=8, max_periods=200))
                ok = res.converged
                err = err_of(res.amplitude("transmitted_force"), ok, ref_amp[stable])
                cost = float(np.mean(res.iterations)) * S
                if ok.mean() >= 0.995 and err <= target and (best is None or cost < best[0]):
                    best = (cost, S, tol)
        if best is None:
            raise SystemExit(f"no time-domain setting meets the {target:g} target")
        return best[1], best[2]

    s4, tol4 = calibrated_time_domain(1e-4)
    s6, tol6 = calibrated_time_domain(1e-6)
    ONE = ["transmitted_force"]  # (the baseline's one output; None: all of them)
    # label → (outputs, method, accuracy target the run is held to and compared at)
    runs = {
        "HB H=7 + Floquet stability": (ONE, HarmonicBalance(harmonics=7), 1e-6),
        "HB H=7, no stability": (ONE, HarmonicBalance(harmonics=7, stability=False), 1e-6),
        "HB defaults (auto H, harmonic_tol 1e-9) + stability": (ONE, HarmonicBalance(), 1e-6),
        "HB H=5 + Floquet stability": (ONE, HarmonicBalance(harmonics=5), 1e-4),
        "HB H=5, no stability": (ONE, HarmonicBalance(harmonics=5, stability=False), 1e-4),
        "RK4 32 steps/period, tol 1e-5": (
            ONE, TimeDomain(steps_per_period=32, tol=1e-5, harmonics=8, max_periods=200), 1e-4),
        "RK4 32 steps/period, tol 1e-5, all 5 outputs": (
            None, TimeDomain(steps_per_period=32, tol=1e-5, harmonics=8, max_periods=200), 1e-4),
        "RK4 32 steps/period, tol 1e-5, linear start": (
            ONE, TimeDomain(steps_per_period=32, tol=1e-5, harmonics=8, max_periods=200, start="linear"), 1e-4),
        "RK4 128 steps/period, tol 1e-8": (ONE, TimeDomain(steps_per_period=128, tol=1e-8, max_periods=200), 1e-6),
        f"RK4 calibrated: {s4} steps/period, tol {tol4:.0e}": (
            ONE, TimeDomain(steps_per_period=s4, tol=tol4, harmonics=8, max_periods=200), 1e-4),
        f"RK4 calibrated: {s6} steps/period, tol {tol6:.0e}": (
            ONE, TimeDomain(steps_per_period=s6, tol=tol6, harmonics=8, max_periods=200), 1e-6),
    }
    rows = []
    for label, (outs, meth, target) in runs.items():
        # whole grid, as a sweep (HB follows the grid rows by continuation)
        t_grid, ds = best_of(lambda meth=meth, outs=outs: sweep(qc, exc, {"a": a_ax, "b": b_ax}, method=meth,
                                                                chunk_size=n_pts, outputs=outs))
        amp = 2 * np.abs(ds["transmitted_force"].values[..., 1]).ravel()
        st = ds["status"].values.ravel()
        ok = ((st == "converged") | (st == "unchecked")) & stable
        # stable points only, as one batch: the call timed below, and the error reported is this call's
        res = steady_state(qc, exc, values=stable_vals, method=meth, outputs=outs)
        ok_s = res.valid  # (converged; or unchecked where the run skips the stability check)
        err = err_of(res.amplitude("transmitted_force"), ok_s, ref_amp[stable])
        rows.append({
            "run": label,
            "grid_seconds": t_grid,
            "grid_us_per_point": 1e6 * t_grid / n_pts,
            "grid_max_rel_error": err_of(amp, ok, ref_amp),
            "max_rel_error": err,
            "converged_share": float(ok_s.mean()),
            "meets_target": bool(err <= target and ok_s.mean() >= 0.995),
            "statuses": {str(k): int(v) for k, v in zip(*np.unique(st, return_counts=True))},
            "target": target,
            # Newton iterations (HB) or integrated periods (time domain) per stable point
            "iterations": {"mean": float(np.mean(res.iterations)), "median": float(np.median(res.iterations)),
                           "p99": float(np.percentile(res.iterations, 99)), "max": int(np.max(res.iterations))},
        })

    rng = np.random.default_rng(args.seed)
    pick = rng.choice(np.flatnonzero(stable), size=min(args.baseline_points, int(stable.sum())), replace=False)
    # calibrate the baseline: the (rtol, periods) with the fewest evaluations that meets each target on the subsample
    baselines = {}
    for target in (1e-4, 1e-6):
        best = fastest_baseline(pick, vals, ref_amp, target)
        best["points"] = int(pick.size)
        baselines[target] = best
    # the machine's speed drifts over minutes: time each run and its baseline alternately (same minutes),
    # and take the ratio of the fastest of each
    for r, (outs, meth, _) in zip(rows, runs.values()):
        base = baselines[r["target"]]
        t_base, t_ours, t_first = [], [], []
        for _ in range(args.rounds):
            t = time.perf_counter()
            for i in pick:
                baseline_point(vals["a"][i], vals["b"][i], base["rtol"], base["periods"], method=base["method"],
                               start=base["start"])
            t_base.append((time.perf_counter() - t) / pick.size)
            # like the baseline's loop over its points, a loop of calls (the first right after the baseline's work
            # runs on cold caches and sleeping threads: reported on its own)
            t = time.perf_counter()
            for c in range(args.calls):
                steady_state(qc, exc, values=stable_vals, method=meth, outputs=outs).amplitude("transmitted_force")
                if c == 0:
                    t_first.append((time.perf_counter() - t) / stable.sum())
            t_ours.append((time.perf_counter() - t) / stable.sum() / args.calls)
        r["stable_us_per_point"] = 1e6 * min(t_ours)
        r["first_call_us_per_point"] = 1e6 * min(t_first)
        r["baseline_ms_per_point"] = 1e3 * min(t_base)
        base["ms_per_point"] = min(base.get("ms_per_point", np.inf), r["baseline_ms_per_point"])
        r["speedup_vs_solve_ivp"] = min(t_base) / min(t_ours)

    summary = {
        "machine": {"cpus": os.cpu_count(), "numba_threads": numba.get_num_threads()},
        "grid_points": n_pts,
        "stable_points": int(stable.sum()),
        "compile_cold_seconds": cold,
        "first_call_warm_cache_seconds": warm_first_call,
        "baseline_solve_ivp": {str(k): v for k, v in baselines.items()},
        "runs": rows,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
        return
    print(f"M2 quarter car, Yb = {YB} m, ω = {W} rad/s, (a, b) grid {g}×{g} = {n_pts} points "
          f"({int(stable.sum())} stable), {os.cpu_count()} CPUs, {numba.get_num_threads()} numba threads")
    if cold is not None:
        print(f"first call, empty numba cache (compilation): {cold:.1f} s")
    print(f"first call, warm cache (loading compiled kernels): {warm_first_call:.2f} s")
    for target, bl in baselines.items():
        print(f"baseline solve_ivp {bl['method']} rtol={bl['rtol']:g}, {bl['periods']} periods from {bl['start']} "
              f"(fewest evaluations meeting the target: {bl['nfev_per_point']:.0f} per point): "
              f"fastest {bl['ms_per_point']:.1f} ms/point, max rel. error {bl['max_rel_error']:.1e} "
              f"({bl['points']} points) [target {target:g}]")
        for d in bl["tried"]:
            print(f"    tried {d['method']:6s} from {d['start']:6s}: rtol {d['rtol']:g}, {d['periods']} periods, "
                  f"{d['nfev_per_point']:.0f} evaluations, {d['calibration_ms_per_point']:.1f} ms/point")
    print()
    head = (f"{'run':58s} {'grid s':>8s} {'µs/pt grid':>11s} {'µs/pt stable':>13s} {'(1st call)':>10s} {'max err':>9s} "
            f"{'× solve_ivp':>12s} {'× fastest':>10s}")
    print(head)
    print("-" * len(head))
    for r in rows:
        fastest = baselines[r["target"]]["ms_per_point"] * 1e3 / r["stable_us_per_point"]
        print(f"{r['run']:58s} {r['grid_seconds']:8.3f} {r['grid_us_per_point']:11.1f} "
              f"{r['stable_us_per_point']:13.2f} {r['first_call_us_per_point']:10.2f} {r['max_rel_error']:9.1e} "
              f"{r['speedup_vs_solve_ivp']:12.0f} "
              f"{fastest:10.0f}")
        it = r["iterations"]
        what = "periods" if r["run"].startswith("RK4") else "Newton iterations"
        verdict = "meets" if r["meets_target"] else "MISSES"
        print(f"{'':58s} {verdict} its {r['target']:g} target (error of the timed call; whole grid "
              f"{r['grid_max_rel_error']:.1e}); statuses: {r['statuses']}; "
              f"baseline timed alongside: {r['baseline_ms_per_point']:.1f} ms/point")
        print(f"{'':58s} {what} per stable point: mean {it['mean']:.1f}, median {it['median']:.0f}, "
              f"99th percentile {it['p99']:.0f}, max {it['max']}")
    print(f"\n× solve_ivp = baseline time per point at the same accuracy target (a loop over {int(pick.size)} "
          f"points) / ours per stable point (a loop of {args.calls} calls on all of them), each the fastest of "
          f"{args.rounds} alternating rounds (the machine's speed drifts over minutes). "
          "1st call: the first call of a round alone. "
          "× fastest: against the fastest baseline round of the whole run at that target (the conservative ratio).")
    missed = [r["run"] for r in rows if not r["meets_target"]]
    if missed:
        print(f"runs that miss their accuracy target (their ratios do not count): {'; '.join(missed)}")
        sys.exit(1)


if __name__ == "__main__":
    main()
