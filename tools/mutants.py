"""Targeted mutation run: each mutant is a small, plausible bug; the tests named with it must fail.

A mutant that survives means the suite would not notice that bug. The run edits one source file at a
time in place and always restores it (also on Ctrl-C). Run from the repository root::

    python tools/mutants.py            # all mutants
    python tools/mutants.py 3 5        # only mutants 3 and 5

Exit code 0 when every mutant is killed, 1 otherwise.
"""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "src" / "ofrf"


@dataclass(frozen=True)
class Mutant:
    what: str
    file: str  # relative to src/ofrf
    old: str
    new: str
    tests: tuple[str, ...]


MUTANTS = (
    Mutant("Floquet threshold 1 + tol written 1 − tol", "solve/harmonic_balance.py",
           "bad = ok & (mu > 1.0 + self.stability_tol)", "bad = ok & (mu > 1.0 - self.stability_tol)",
           ("tests/test_mutants.py",)),
    Mutant("branch stability threshold 1 + tol written 1 − tol", "solve/continuation.py",
           "stable = np.abs(mu).max(axis=1) <= 1.0 + opts.stability_tol",
           "stable = np.abs(mu).max(axis=1) <= 1.0 - opts.stability_tol",
           ("tests/solve/test_continuation.py::test_middle_branch_unstable_outer_branches_stable",
            "tests/test_mutants.py")),
    Mutant("published-value verdict without abs()", "studies/base.py",
           "\"reproduced\" if abs(diff) <= tolerance", "\"reproduced\" if diff <= tolerance",
           ("tests/test_mutants.py",)),
    Mutant("ride comfort RMS with the Wd weighting", "vehicle/ride.py",
           "float(weighted_rms(a, fs, weighting))", "float(weighted_rms(a, fs, \"Wd\"))",
           ("tests/test_mutants.py",)),
    Mutant("dynamic tyre load about the window mean", "vehicle/ride.py",
           "dyn = f[m] - self.static_load[i]", "dyn = f[m] - f[m].mean()",
           ("tests/test_mutants.py",)),
    Mutant("a non-valid point keeps its numbers", "solve/result.py",
           "bad = ~valid_mask(self.status)", "bad = np.zeros(len(self.status), dtype=bool)",
           ("tests/solve/test_honest_numbers.py",)),
    Mutant("exit code 0 for any valid orbit", "status.py",
           "return 0 if worst_status(statuses) is Status.CONVERGED else 1",
           "return 0 if all(Status(s).valid for s in statuses) else 1",
           ("tests/solve/test_honest_numbers.py::test_status_algebra",)),
    Mutant("fixed-H truncation check inverted", "solve/harmonic_balance.py",
           "trunc_bad = conv & (next_rel > self.truncation_tol)",
           "trunc_bad = conv & (next_rel < self.truncation_tol)",
           ("tests/solve/test_honest_numbers.py::test_fixed_harmonics_are_checked_for_truncation",)),
    Mutant("harmonics above a point's H kept in the outputs", "solve/_run.py",
           "above = np.arange(H + 1)[None, :] > used[:, None]", "above = np.arange(H + 1)[None, :] > H",
           ("tests/solve",)),
    Mutant("worst-stable returns the smallest stable orbit", "solve/resolve.py",
           "pick = max(found, key=lambda k: amps[k][b]) if found else None",
           "pick = min(found, key=lambda k: amps[k][b]) if found else None",
           ("tests/solve/test_resolve.py",)),
    Mutant("unchecked stability reported as converged", "solve/harmonic_balance.py",
           "status[good] = Status.UNCHECKED", "status[good] = Status.CONVERGED",
           ("tests/solve/test_honest_numbers.py", "tests/solve/test_jacobian.py")),
    Mutant("force limit passes with a negative margin", "components/realisability.py",
           "return Check(name=\"force limit\", ok=margin >= 0,", "return Check(name=\"force limit\", ok=margin >= -1e9,",
           ("tests/components", "tests/test_mutants.py")),
    Mutant("power limit passes with a negative margin", "components/realisability.py",
           "return Check(name=\"power limit\", ok=margin >= 0,", "return Check(name=\"power limit\", ok=margin >= -1e9,",
           ("tests/components", "tests/test_mutants.py")),
    Mutant("monotone check on F instead of dF/dv", "components/realisability.py",
           "dP = _velocity_polynomial(damper, x, \"monotone\").deriv()",
           "dP = _velocity_polynomial(damper, x, \"monotone\")",
           ("tests/components",)),
    Mutant("outputs skip the acceleration of time-domain samples", "solve/evaluate.py",
           "need_acc = samples is not None and bool(np.any(out_ddq != 0.0))", "need_acc = False",
           ("tests/solve/test_hb_vs_time.py", "tests/solve/test_options.py")),
    Mutant("worst status of a batch: the best one", "status.py",
           "worst = max(worst, Status(s).severity)", "worst = min(worst, Status(s).severity)",
           ("tests/solve/test_honest_numbers.py::test_status_algebra", "tests/studies/test_runner.py")),
)


def run(m: Mutant) -> tuple[bool, float]:
    """Apply ``m``, run its tests, restore; returns (killed, seconds). Killed means failing tests (pytest's
    exit code 1); a mutant that breaks collection or the run itself (any other code) stops the run."""
    path = SRC / m.file
    text = path.read_text(encoding="utf-8")
    if text.count(m.old) != 1:
        raise SystemExit(f"mutant '{m.what}': the original text occurs {text.count(m.old)} times in {m.file}")
    t0 = time.perf_counter()
    try:
        path.write_text(text.replace(m.old, m.new), encoding="utf-8")
        rc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *m.tests],
                            cwd=ROOT, capture_output=True, text=True).returncode
    finally:
        path.write_text(text, encoding="utf-8")
    if rc not in (0, 1):
        raise SystemExit(f"mutant '{m.what}': pytest exited {rc} (not a test failure: fix the mutant or its tests)")
    return rc == 1, time.perf_counter() - t0


def main() -> int:
    pick = {int(a) for a in sys.argv[1:]}
    survived = []
    for i, m in enumerate(MUTANTS):
        if pick and i not in pick:
            continue
        killed, dt = run(m)
        print(f"{i:2d} {'killed  ' if killed else 'SURVIVED'} {dt:6.1f} s  {m.what}", flush=True)
        if not killed:
            survived.append(m.what)
    print(f"{len(survived)} survived" + (": " + "; ".join(survived) if survived else ""))
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
