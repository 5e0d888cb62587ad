"""The kernels' two copies: small batches on the interpreted source, the rest compiled, the same numbers."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ofrf.components import PiecewiseLinearDamper
from ofrf.errors import SolverOptionError
from ofrf.excitation import BaseSine, Multitone
from ofrf.model import quarter_car_1dof
from ofrf.solve import steady_state
from ofrf.solve._backend import ENV, INTERPRETED_POINTS, kernel_tier, kernels
from ofrf.vehicle import quarter_car_2dof

from ..conftest import EXAMPLES, ROOT
from ..helpers import two_dof_system


CASES = {
    # the thesis's M2 over a small damper grid (the fused one-dof time-domain step)
    "M2": (quarter_car_1dof(), BaseSine(0.05, 7.6), {"a": [0.0, 1882.0, 3800.0], "b": [0.0, 1641.0, 4000.0]}),
    # two dofs, even and odd damper terms and a cubic spring on the stroke, a two-tone road input
    "two-dof": (two_dof_system(), Multitone([0.01, 0.003], [8.0, 20.0], [0.0, 0.5], input="zr"), None),
    # a quarter car with a piecewise-linear damper: windowed velocity terms
    "quarter car, piecewise damper": (
        quarter_car_2dof(damper=PiecewiseLinearDamper([-0.1, 0.2], [1500.0, 1000.0, 600.0])),
        BaseSine(0.02, 9.0), None),
}


@pytest.mark.parametrize("method", ["hb", "time"])
@pytest.mark.parametrize("case", list(CASES))
def test_the_interpreted_kernels_give_the_compiled_numbers(case, method):
    """Same source, two executions: equal statuses, and numbers equal to rounding (the compiled kernels
    reassociate sums under fast-math), far inside the solvers' tolerances."""
    system, excitation, values = CASES[case]
    runs = {}
    for tier in ("compiled", "interpreted"):
        with kernel_tier(tier):
            # (fixed harmonics for the windowed laws, whose spectra decay too slowly for harmonics="auto")
            options = {"harmonics": 9} if method == "hb" and "piecewise" in case else {}
            runs[tier] = steady_state(system, excitation, values=values, method=method, **options)
    comp, interp = runs["compiled"], runs["interpreted"]
    assert all(s.value in ("converged", "unstable") for s in comp.status), comp.message
    assert list(comp.status) == list(interp.status)
    for name in comp.output_names:
        a, b = comp.amplitude(name), interp.amplitude(name)
        assert np.allclose(a, b, rtol=1e-9, atol=1e-12 * np.abs(a).max()), name
    if method == "hb":
        mu_c = np.sort(np.abs(comp.floquet_multipliers), axis=1)
        mu_i = np.sort(np.abs(interp.floquet_multipliers), axis=1)
        assert np.allclose(mu_c, mu_i, rtol=1e-9, atol=1e-12)


def test_the_copy_is_chosen_by_batch_size_and_the_environment(monkeypatch):
    from ofrf.solve import _kernels

    monkeypatch.delenv(ENV, raising=False)
    # (this process has loaded the compiled kernels: the rule then runs every batch on them)
    assert kernels(1) is _kernels and kernels(10_000) is _kernels
    monkeypatch.setenv(ENV, "interpreted")
    assert kernels(10_000) is not _kernels and kernels(10_000).HB_CONVERGED == _kernels.HB_CONVERGED
    with kernel_tier("compiled"):
        assert kernels(1) is _kernels
    monkeypatch.setenv(ENV, "numba")
    with pytest.raises(SolverOptionError, match="OFRF_KERNELS must be one of auto, compiled, interpreted"):
        kernels(1)
    with pytest.raises(SolverOptionError, match="kernel tier must be one of"), kernel_tier("fast"):  # type: ignore[arg-type]
        pass


FRESH = r"""
import json, sys, time
import numpy as np
from ofrf.excitation import BaseSine
from ofrf.model import quarter_car_1dof
from ofrf.solve import _backend, steady_state

m2, exc = quarter_car_1dof(), BaseSine(0.05, 7.6)
out = {}
steady_state(m2, exc)
out["one point: numba loaded"] = "numba" in sys.modules
out["interpreted work"] = _backend.interpreted_work()
steady_state(m2, exc, values={"a": np.linspace(0.0, 3800.0, %(big)d)})
out["big batch: compiled loaded"] = "ofrf.solve._kernels" in sys.modules
spent = _backend.interpreted_work()
steady_state(m2, exc)
out["then one point: interpreted work added"] = _backend.interpreted_work() - spent
print(json.dumps(out))
"""


def test_a_fresh_process_answers_a_small_batch_without_numba_and_a_large_one_compiled():
    env = {k: v for k, v in os.environ.items() if k != ENV}
    res = subprocess.run([sys.executable, "-c", FRESH % {"big": INTERPRETED_POINTS + 1}], capture_output=True,
                         text=True, env=env, cwd=ROOT, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    out = json.loads(res.stdout)
    assert out["one point: numba loaded"] is False
    assert out["interpreted work"] > 0
    assert out["big batch: compiled loaded"] is True
    assert out["then one point: interpreted work added"] == 0


BUDGET = r"""
import sys
from ofrf.excitation import BaseSine
from ofrf.model import quarter_car_1dof
from ofrf.solve import _backend, steady_state

_backend.INTERPRETED_BUDGET = 0  # (spent at once: the next small call loads the compiled kernels)
steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6))
print("ofrf.solve._kernels" in sys.modules, _backend.interpreted_work())
"""


def test_small_calls_go_compiled_once_the_interpreted_budget_is_spent():
    env = {k: v for k, v in os.environ.items() if k != ENV}
    res = subprocess.run([sys.executable, "-c", BUDGET], capture_output=True, text=True, env=env, cwd=ROOT,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.split() == ["True", "0"]


DISABLED = r"""
import json
import numpy as np
from ofrf.excitation import BaseSine
from ofrf.model import quarter_car_1dof
from ofrf.solve import steady_state
from ofrf.vehicle import _ride_kernel  # (its helpers too)

res = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), values={"a": np.array([0.0, 1882.0])}, harmonics=7)
print(json.dumps({"status": [str(s) for s in res.status],
                  "amplitude": res.amplitude("transmitted_force").tolist()}))
"""


def test_the_kernels_run_with_numba_jit_disabled():
    """numba's debugging switch NUMBA_DISABLE_JIT=1 makes njit return the plain function: the kernel modules
    still import (the helper decorator leaves such a function as it is) and the compiled tier solves."""
    env = {**os.environ, ENV: "compiled", "NUMBA_DISABLE_JIT": "1"}
    res = subprocess.run([sys.executable, "-c", DISABLED], capture_output=True, text=True, env=env, cwd=ROOT,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    out = json.loads(res.stdout)
    with kernel_tier("compiled"):
        ref = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), values={"a": np.array([0.0, 1882.0])},
                           harmonics=7)
    assert out["status"] == [str(s) for s in ref.status] == ["converged", "converged"]
    np.testing.assert_allclose(out["amplitude"], ref.amplitude("transmitted_force"), rtol=1e-9)


def test_a_first_response_on_an_empty_cache_compiles_nothing(tmp_path):
    """A fresh install's first command: answered by the interpreted kernels, so numba writes no cache file
    and the command prints no compile note."""
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    env = {**{k: v for k, v in os.environ.items() if k != ENV}, "NUMBA_CACHE_DIR": str(cache)}
    res = subprocess.run([sys.executable, "-m", "ofrf", "response", str(EXAMPLES / "m2_quarter_car.toml"),
                          "--json"], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["status"] == "converged"
    assert "compiling" not in res.stderr
    assert list(cache.rglob("*")) == []


def test_a_bad_kernels_variable_is_a_one_line_error(monkeypatch, capsys):
    from ..conftest import run_cli

    monkeypatch.setenv(ENV, "gpu")
    code, _, err = run_cli(monkeypatch, capsys, "response", str(EXAMPLES / "m2_quarter_car.toml"))
    assert code == 2 and err == "error: OFRF_KERNELS must be one of auto, compiled, interpreted, got 'gpu'\n"
