"""Cold start: how long a fresh installation waits for its first answer, and where the compile time goes.

Every measurement runs in a subprocess whose numba cache is a fresh, empty folder (``NUMBA_CACHE_DIR``), so
nothing compiled by an earlier run (or by the source tree's ``__pycache__``) is reused:

1. the first ``ofrf response examples/m2_quarter_car.toml`` from an empty cache (wall time of the command),
   as a user runs it (a one-point batch: the interpreted kernels, see ``ofrf.solve._backend``), and with
   ``OFRF_KERNELS=compiled`` (what a first large batch pays: its kernels compile), then the latter again
   with that cache filled;
2. the first ``steady_state`` call inside a fresh process, import included: as a user runs it, and on the
   compiled kernels loaded from a filled cache;
3. ``ofrf compile`` from an empty cache (the kernel groups in parallel processes);
4. per kernel: numba's compile events (``numba:compile``) while each kernel group of
   :mod:`ofrf.solve.precompile` is compiled one after the other in one process, from an empty cache —
   seconds per function, summed over its specialisations, and how many specialisations it got. The time of
   a kernel includes that of the helpers it compiles first (the events nest).

Run: ``python benchmarks/cold_start.py`` (``--skip-compile`` leaves out step 3, ``--top 25`` rows of step 4,
``--json`` prints the summary as JSON).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OFRF = [sys.executable, "-m", "ofrf"]
M2 = str(ROOT / "examples" / "m2_quarter_car.toml")

PROFILE = r"""
import json, sys, time
from collections import defaultdict
import numba.core.event as ev
from ofrf.solve.precompile import GROUPS, _compile_group
from ofrf.vehicle.ride import compile_ride_kernel

out = {"groups": {}, "kernels": {}}
with ev.install_recorder("numba:compile") as rec:
    for g in GROUPS:
        t = time.perf_counter()
        _compile_group(g)
        out["groups"][g] = time.perf_counter() - t
    t = time.perf_counter()
    compile_ride_kernel()  # (the group ofrf.vehicle adds to `ofrf compile`)
    out["groups"]["rides"] = time.perf_counter() - t
start, total, count = {}, defaultdict(float), defaultdict(int)
for t, e in rec.buffer:
    d = e.data["dispatcher"]
    name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
    key = (name, str(e.data.get("args")))
    if e.is_start:
        start[key] = t
    elif key in start:
        total[name] += t - start.pop(key)
        count[name] += 1
out["kernels"] = {n: {"seconds": total[n], "specialisations": count[n]} for n in total}
print(json.dumps(out))
"""

WARM_CALL = r"""
import time
t = time.perf_counter()
from ofrf.excitation import BaseSine
from ofrf.model import quarter_car_1dof
from ofrf.solve import steady_state
res = steady_state(quarter_car_1dof(a=1882.0, b=1641.0), BaseSine(0.05, 7.6))
print(time.perf_counter() - t, res.status[0].value)
"""


def _env(cache: str, kernels: str) -> dict[str, str]:
    return {**os.environ, "NUMBA_CACHE_DIR": cache, "OFRF_KERNELS": kernels}


def _timed(cmd: list[str], cache: str, kernels: str = "auto") -> tuple[float, str]:
    t = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, env=_env(cache, kernels), cwd=ROOT)
    took = time.perf_counter() - t
    if res.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed ({res.returncode}): {res.stderr.strip()[-400:]}")
    return took, res.stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-compile", action="store_true", help="leave out the cold `ofrf compile`")
    ap.add_argument("--top", type=int, default=15, help="kernels listed in the breakdown")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = ap.parse_args()
    summary: dict[str, object] = {"cpus": os.cpu_count()}
    with tempfile.TemporaryDirectory(prefix="ofrf-cold-") as cache:
        summary["first_response_cold_s"], _ = _timed([*OFRF, "response", M2], cache)
        summary["cache_files_after_it"] = sum(1 for _ in Path(cache).rglob("*.nbi"))
        _, out = _timed([sys.executable, "-c", WARM_CALL], cache)
        summary["first_call_in_fresh_process_s"] = float(out.split()[0])
    with tempfile.TemporaryDirectory(prefix="ofrf-cold-") as cache:
        summary["first_response_cold_compiled_s"], _ = _timed([*OFRF, "response", M2], cache, "compiled")
        summary["first_response_warm_compiled_s"], _ = _timed([*OFRF, "response", M2], cache, "compiled")
        _, out = _timed([sys.executable, "-c", WARM_CALL], cache, "compiled")
        summary["first_call_in_warm_process_compiled_s"] = float(out.split()[0])
    if not args.skip_compile:
        with tempfile.TemporaryDirectory(prefix="ofrf-cold-") as cache:
            summary["compile_cold_s"], _ = _timed([*OFRF, "compile"], cache)
    with tempfile.TemporaryDirectory(prefix="ofrf-cold-") as cache:
        _, out = _timed([sys.executable, "-c", PROFILE], cache)
        prof = json.loads(out.strip().splitlines()[-1])
    summary["groups_serial_s"] = prof["groups"]
    kernels = sorted(prof["kernels"].items(), key=lambda kv: -kv[1]["seconds"])
    summary["kernels"] = dict(kernels)
    if args.json:
        print(json.dumps(summary, indent=2))
        return
    print(f"cold start on {summary['cpus']} CPUs (fresh NUMBA_CACHE_DIR per measurement)")
    print(f"  first `ofrf response m2_quarter_car.toml`, empty cache:   {summary['first_response_cold_s']:8.2f} s"
          f"  ({summary['cache_files_after_it']} kernels compiled)")
    print(f"  first steady_state call in a fresh process:               "
          f"{summary['first_call_in_fresh_process_s']:8.3f} s")
    print("  with OFRF_KERNELS=compiled (as a first large batch):")
    print(f"    first `ofrf response`, empty cache:                     "
          f"{summary['first_response_cold_compiled_s']:8.1f} s")
    print(f"    the same, cache filled:                                 "
          f"{summary['first_response_warm_compiled_s']:8.2f} s")
    print(f"    first steady_state call in a process, cache filled:     "
          f"{summary['first_call_in_warm_process_compiled_s']:8.3f} s")
    if "compile_cold_s" in summary:
        print(f"  `ofrf compile`, empty cache:                              {summary['compile_cold_s']:8.1f} s")
    print("  kernel groups compiled one after the other: " + ", ".join(
        f"{g} {s:.1f} s" for g, s in prof["groups"].items()))
    print(f"\n  {'kernel (its helpers included)':<52} {'seconds':>8} {'specialisations':>16}")
    for name, k in kernels[:args.top]:
        print(f"  {name.removeprefix('ofrf.'):<52} {k['seconds']:>8.1f} {k['specialisations']:>16}")


if __name__ == "__main__":
    main()
