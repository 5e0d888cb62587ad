"""Compile the steady-state solvers' kernels ahead of their first use, in parallel processes.

numba compiles a kernel on its first call and caches the machine code on
disk (``cache=True``), so only the first compiled call in a fresh installation
pays: one to two minutes for all the solvers' kernels, one group after the
other (small batches run the interpreted kernels instead, see :mod:`._backend`).
:func:`precompile` compiles the independent groups in separate processes at
once, so that the wall time is that of the largest group rather than their
sum. Later calls, in any process, load the cached code.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator
from typing import Any
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context

import numpy as np

__all__ = ["COMPILE_NOTICE", "GROUP_SECONDS", "GROUPS", "first_compile_notice", "precompile"]

#: what :func:`first_compile_notice` says (the command line prints it on stderr)
COMPILE_NOTICE = ("compiling the solvers' kernels on their first use (once after installing or upgrading: "
                  "about a minute on 2 cores; later runs load them from the cache, and `ofrf compile` does it "
                  "ahead of time)")

#: The kernel groups, largest first; no two share a compiled function (a function two groups compiled in
#: separate processes would be compiled twice).
GROUPS = ("harmonic_balance", "time_domain", "outputs")

#: about how long each group compiles, in seconds on 2 cores (``benchmarks/cold_start.py``): the workers
#: take the groups largest first, so that the small ones fill in at the end
GROUP_SECONDS = {"harmonic_balance": 22.0, "time_domain": 18.0, "outputs": 3.0}


def _compile_group(name: str) -> float:
    """Compile one group by a small solve that calls its kernels; returns the seconds it took."""
    from ._backend import kernel_tier

    with kernel_tier("compiled"):  # (its small solves would otherwise run the interpreted kernels)
        return _compile_group_here(name)


def _compile_group_here(name: str) -> float:
    t0 = time.perf_counter()
    from ..excitation import BaseSine
    from ..model import quarter_car_1dof
    from ._backend import compiled
    from .harmonic_balance import HarmonicBalance
    from .time_domain import TimeDomain

    system = quarter_car_1dof(a=1882.0, b=1641.0)
    numeric = system.numeric({"a": np.array([0.0, 1882.0])})
    spectrum = BaseSine(0.05, 7.6).spectrum(numeric)
    if name == "time_domain":  # (the strategy alone: the outputs' harmonics are computed by the HB group)
        TimeDomain(steps_per_period=16, harmonics=3, max_periods=8).solve(numeric, spectrum)
    elif name == "harmonic_balance":
        HarmonicBalance(harmonics=3).solve(numeric, spectrum)
        from .continuation import continue_branch  # (its residual kernel shares the HB helpers)

        continue_branch(system, BaseSine(0.05, 7.6), "frequency", (7.0, 7.6), harmonics=2, max_points=3)
        from .harmonics import sample_phases, synthesize

        synthesize(np.ones((2, 1, 3), dtype=complex), sample_phases(8), np.ones(2))  # (its product kernel)
    elif name == "outputs":
        # the outputs at samples, by the kernel itself: output_samples would also synthesise the inputs by the
        # HB group's product kernel (and the outputs' harmonics are computed by the HB group's solves)
        B, n, N, m = numeric.size, numeric.n, 16, spectrum.U.shape[1]
        q = np.zeros((B, N, n))
        compiled().output_kernel(q, q, q.copy(), np.zeros((3, B, N, m)), numeric.W, numeric.coef, numeric.acts,
                                 numeric.pd, numeric.pv, numeric.win, numeric.out_q, numeric.out_dq, numeric.out_ddq,
                                 numeric.out_u, numeric.out_terms, numeric.Minv, numeric.C, numeric.K, numeric.forcing,
                                 True)
    else:
        raise ValueError(f"unknown kernel group {name!r} (groups: {', '.join(GROUPS)})")
    return time.perf_counter() - t0


def precompile(*, processes: int | None = None,
               extra: dict[str, tuple[Callable[[], Any], float]] | None = None) -> dict[str, float]:
    """Compile the solvers' kernels (those not cached yet), the groups in parallel processes.

    Parameters
    ----------
    processes
        Worker processes (default: the CPU count, at most one per group; 1 compiles in this process).
    extra
        More groups: name → a module-level function that compiles them by a small call, and about how many
        seconds it takes (as :data:`GROUP_SECONDS`); the packages above the solvers add theirs, e.g. the ride
        kernel of :mod:`ofrf.vehicle`.

    Returns
    -------
    dict
        Group name → seconds its compilation (or loading from the cache) took.
    """
    jobs: dict[str, tuple[Callable[..., float], tuple[Any, ...]]] = {g: (_compile_group, (g,)) for g in GROUPS}
    jobs.update({g: (_timed, (f,)) for g, (f, _) in (extra or {}).items()})
    cost = {**GROUP_SECONDS, **{g: float(t) for g, (_, t) in (extra or {}).items()}}
    jobs = dict(sorted(jobs.items(), key=lambda job: -cost[job[0]]))  # (largest first: see GROUP_SECONDS)
    workers = min(len(jobs), max(1, int(processes or os.cpu_count() or 1)))
    if workers == 1:
        return {g: f(*a) for g, (f, a) in jobs.items()}
    # (spawned, not forked: a fork of a process whose numba threads already run is unsafe)
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            futures = {g: pool.submit(f, *a) for g, (f, a) in jobs.items()}
            return {g: fut.result() for g, fut in futures.items()}
    except (OSError, BrokenProcessPool):  # no worker processes here: compile in this one
        return {g: f(*a) for g, (f, a) in jobs.items()}


def _timed(compile_group: Callable[[], Any]) -> float:
    """Seconds ``compile_group()`` took."""
    t0 = time.perf_counter()
    compile_group()
    return time.perf_counter() - t0


@contextlib.contextmanager
def first_compile_notice(write: Callable[[str], None]) -> Iterator[None]:
    """Call ``write(COMPILE_NOTICE)`` once if numba compiles a function inside the block.

    Compilation is told apart from loading a cached kernel by numba's ``numba:run_pass`` events (a compiler
    pass runs only on a cache miss), so a warm run says nothing. The listener is installed when the block
    loads the compiled kernels (at once if numba is loaded already): a command whose batches all run on the
    interpreted kernels (see :mod:`._backend`) never imports numba.

    Parameters
    ----------
    write
        Called with :data:`COMPILE_NOTICE` at the first compiler pass in the block.

    Examples
    --------
    >>> from numba import njit
    >>> said = []
    >>> with first_compile_notice(said.append):
    ...     f = njit(lambda x: x + 1)
    ...     f(1), f(2), njit(lambda x: x - 1)(1)
    (2, 3, 0)
    >>> said == [COMPILE_NOTICE]
    True
    """
    import sys

    from ._backend import on_compiled_load

    installed: list[Any] = []

    def install() -> None:
        if installed:
            return
        from numba.core import event

        class _First(event.Listener):
            said = False

            def on_start(self, ev: event.Event) -> None:
                if not self.said:
                    self.said = True
                    write(COMPILE_NOTICE)

            def on_end(self, ev: event.Event) -> None:
                pass

        listener = _First()
        event.register("numba:run_pass", listener)
        installed.append((event, listener))

    if "numba" in sys.modules:
        install()
    try:
        with on_compiled_load(install):
            yield
    finally:
        for event, listener in installed:
            event.unregister("numba:run_pass", listener)
