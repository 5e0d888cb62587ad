"""Start-up time of the command-line interface: ``ofrf --help`` in fresh processes (target under 1 s).

Also lists which heavy modules (numba, xarray, matplotlib, scipy, numpy, sympy) the CLI imports before a
command needs them (none should be).

Run: ``python benchmarks/cli_startup.py`` (``--runs 10``).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time

HEAVY = ("numba", "xarray", "matplotlib", "scipy", "numpy", "sympy")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    args = ap.parse_args()
    exe = shutil.which("ofrf")
    cmd = [exe, "--help"] if exe else [sys.executable, "-m", "ofrf", "--help"]
    times = []
    for _ in range(args.runs):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    probe = ("import sys, ofrf.cli; print(','.join(m for m in %r if m in sys.modules))" % (HEAVY,))
    loaded = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True).stdout.strip()
    times.sort()
    print(f"`{' '.join(cmd[-2:])}`: median {times[len(times) // 2]:.3f} s, best {times[0]:.3f} s over {args.runs} runs "
          f"(target < 1 s)")
    print(f"heavy modules imported by the CLI at start-up: {loaded or 'none'}")


if __name__ == "__main__":
    main()
