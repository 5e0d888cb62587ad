"""The kernel groups of ``ofrf compile`` are disjoint: compiled in parallel processes, a function that two
groups compile would be compiled twice (each group here in its own process, from its own empty cache)."""

import itertools
import json
import os
import subprocess
import sys

import pytest

from ofrf.solve.precompile import GROUPS

#: (in both child scripts) ``names`` collects the ofrf functions numba compiles after ``record()``
RECORD = r"""
import numba.core.event as ev

names = set()


class Record(ev.Listener):
    def on_start(self, e):
        pass

    def on_end(self, e):
        f = e.data["dispatcher"].py_func
        if f.__module__.startswith("ofrf."):
            names.add(f"{f.__module__}.{f.__qualname__}")


def record():
    ev.register("numba:compile", Record())
"""

CHILD = RECORD + r"""
import json, sys
from ofrf.solve.precompile import _compile_group

record()
if sys.argv[1] == "rides":
    from ofrf.vehicle.ride import compile_ride_kernel
    compile_ride_kernel()
else:
    _compile_group(sys.argv[1])
print(json.dumps(sorted(names)))
"""


@pytest.mark.slow
def test_no_two_kernel_groups_compile_the_same_function(tmp_path):
    compiled = {}
    for group in (*GROUPS, "rides"):
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / group))
        out = subprocess.run([sys.executable, "-c", CHILD, group], env=env, capture_output=True, text=True,
                             check=True).stdout
        compiled[group] = set(json.loads(out.strip().splitlines()[-1]))
        assert compiled[group], f"group {group} compiled nothing from an empty cache"
    for a, b in itertools.combinations(compiled, 2):
        assert not compiled[a] & compiled[b], f"{a} and {b} both compile {sorted(compiled[a] & compiled[b])}"


READY = RECORD + r"""
import json, sys
import numpy as np
from ofrf.excitation import BaseSine
from ofrf.model import quarter_car_1dof
from ofrf.solve import kernel_tier, steady_state
from ofrf.solve.continuation import continue_branch
from ofrf.solve.precompile import GROUPS, _compile_group
from ofrf.vehicle.models import quarter_car_2dof
from ofrf.vehicle.ride import RideCase, compile_ride_kernel, simulate_rides
from ofrf.vehicle.roads import Bump, SpeedProfile

for group in GROUPS:
    _compile_group(group)
compile_ride_kernel()
record()
system, exc = quarter_car_1dof(), BaseSine(0.05, 7.6)
values = {"a": np.linspace(0.0, 3000.0, 9), "b": np.linspace(0.0, 2000.0, 9)}
with kernel_tier("compiled"):
    for method in ("hb", "time"):
        res = steady_state(system, exc, values=values, method=method)
        res.time_history("transmitted_force")
    continue_branch(system, exc, "frequency", (5.0, 9.0), values={"a": 1000.0, "b": 500.0}, max_points=20)
    simulate_rides(quarter_car_2dof(damper="1000*v + 1641*v**3"),
                   [RideCase(Bump(0.05, 0.5, start=0.1), SpeedProfile(8.0))] * 3, duration=0.5, fs=200.0)
print(json.dumps(sorted(names)))
"""


@pytest.mark.slow
def test_the_kernel_groups_ready_every_kernel_a_solve_needs(tmp_path):
    """``ofrf compile`` leaves nothing to compile for the first steady states, branch and rides after it."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", READY], env=env, capture_output=True, text=True, check=True).stdout
    assert json.loads(out.strip().splitlines()[-1]) == []
