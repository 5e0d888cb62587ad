"""Which copy of the solvers' kernels a call runs: compiled by numba, or the same source run by Python.

numba compiles a kernel on its first call, which in a fresh installation takes most of a minute (see
``benchmarks/cold_start.py``), and even loading the cached machine code costs about half a second per
process. For a handful of points the kernels' own work is far smaller: one harmonic-balance point with
its stability check takes about 0.1 s when Python runs the kernels' source as it is, a time-domain point
about 0.02 s. So the solvers run small batches on an **interpreted copy** of :mod:`._kernels` (its source
loaded a second time, with numba's decorator replaced by the identity) for a bounded amount of work per
process, and everything else on the compiled kernels:

* a kernel call on at most :data:`INTERPRETED_POINTS` points runs interpreted while this process has not
  loaded the compiled kernels and its interpreted calls so far add up to fewer than
  :data:`INTERPRETED_BUDGET` points (a harmonic-balance solve of one point makes 4–30 kernel calls of
  some milliseconds each, so the budget is some seconds of interpreted work);
* any other call, and every call after that, runs compiled (compiling on first use, as before).

The budget counts work, not seconds, so which calls run interpreted depends on the calls alone, never on
how busy the machine is: the same script gives the same numbers on every run.

A first ``ofrf response`` on a fresh install therefore answers in about a second, and a loop of small
calls pays the compilation once, after a bounded detour. Both copies run the same arithmetic; they
differ in rounding only (the compiled kernels use fast-math reassociation), far below every solver
tolerance. ``OFRF_KERNELS=compiled`` (or ``interpreted``) fixes the copy for the whole process, e.g. for
results that must be bit-identical across processes.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import os
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any, Literal

import numpy as np

from ..errors import SolverOptionError
from .._jit import INTERPRETED_MODULE as _INTERPRETED

__all__ = ["ENV", "INTERPRETED_BUDGET", "INTERPRETED_POINTS", "TIERS", "compiled", "interpreted_work", "kernel_tier",
           "kernels", "on_compiled_load"]

#: the environment variable that fixes the kernels' copy: ``auto`` (the default rule), ``compiled`` or
#: ``interpreted``
ENV = "OFRF_KERNELS"
TIERS = ("auto", "compiled", "interpreted")
#: batches of at most this many points may run interpreted
INTERPRETED_POINTS = 4
#: interpreted work per process (kernel calls × their points) after which every call runs compiled
INTERPRETED_BUDGET = 300

_COMPILED = f"{__package__}._kernels"
_lock = threading.RLock()
_local = threading.local()
_spent = [0]  # interpreted work so far (see INTERPRETED_BUDGET)
_hooks: list[Callable[[], None]] = []

Tier = Literal["auto", "compiled", "interpreted"]


def _tier() -> str:
    forced = getattr(_local, "tier", None)
    if forced is not None:
        return forced
    value = os.environ.get(ENV, "auto").strip().lower() or "auto"
    if value not in TIERS:
        raise SolverOptionError(f"{ENV} must be one of {', '.join(TIERS)}, got {os.environ.get(ENV)!r}")
    return value


@contextlib.contextmanager
def kernel_tier(tier: Tier) -> Iterator[None]:
    """Run the solvers' kernel calls of this thread, inside the block, on one copy of the kernels.

    By default (``auto``) a call on at most :data:`INTERPRETED_POINTS` points runs the kernels' source
    interpreted by Python, so that a fresh process or installation answers it without loading or compiling
    numba code, and every other call runs the compiled kernels. Both give the same numbers to rounding. A
    study's steps and a sweep's chunks always run ``compiled``, so that their stored results are the same
    bit for bit whichever process computes them. The ``OFRF_KERNELS`` environment variable sets the copy
    for a whole process; this block overrides it.

    Parameters
    ----------
    tier
        ``compiled``, ``interpreted``, or ``auto`` (the rule above).

    Raises
    ------
    SolverOptionError
        For another ``tier``.

    Examples
    --------
    >>> from ofrf.excitation import BaseSine
    >>> from ofrf.model import quarter_car_1dof
    >>> from ofrf.solve import steady_state
    >>> with kernel_tier("interpreted"):
    ...     res = steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), harmonics=5)
    >>> res.status[0].value
    'converged'
    """
    if tier not in TIERS:
        raise SolverOptionError(f"kernel tier must be one of {', '.join(TIERS)}, got {tier!r}")
    before = getattr(_local, "tier", None)
    _local.tier = tier
    try:
        yield
    finally:
        _local.tier = before


def compiled() -> ModuleType:
    """The compiled kernel module (imported, and numba with it, on the first call)."""
    loaded = sys.modules.get(_COMPILED)
    if loaded is not None:
        return loaded
    with _lock:
        from . import _kernels

        for hook in list(_hooks):
            hook()
        return _kernels


@contextlib.contextmanager
def on_compiled_load(hook: Callable[[], None]) -> Iterator[None]:
    """Call ``hook()`` when the compiled kernels are loaded inside the block (at once if they are already).

    Parameters
    ----------
    hook
        Called without arguments (e.g. to install a numba event listener, once numba is loaded).
    """
    with _lock:
        if _COMPILED in sys.modules:
            hook()
        _hooks.append(hook)
    try:
        yield
    finally:
        with _lock:
            _hooks.remove(hook)


def _interpreted_module() -> ModuleType:
    loaded = sys.modules.get(_INTERPRETED)
    if loaded is not None:
        return loaded
    with _lock:
        if _INTERPRETED not in sys.modules:
            spec = importlib.util.spec_from_file_location(_INTERPRETED, Path(__file__).with_name("_kernels.py"))
            assert spec is not None and spec.loader is not None
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            sys.modules[_INTERPRETED] = module
        return sys.modules[_INTERPRETED]


class _Interpreted:
    """The interpreted kernels; each call runs with numpy's floating-point warnings off, as compiled code
    has none."""

    def __init__(self, module: ModuleType) -> None:
        self._module = module

    def __getattr__(self, name: str) -> Any:
        obj = getattr(self._module, name)
        if not callable(obj):
            return obj

        @functools.wraps(obj)
        def call(*args: Any, **kwargs: Any) -> Any:
            with np.errstate(all="ignore"):
                return obj(*args, **kwargs)

        return call


def interpreted_work() -> int:
    """The interpreted work of this process so far (kernel calls × their points, see :data:`INTERPRETED_BUDGET`)."""
    return _spent[0]


def kernels(points: int) -> Any:
    """The kernels a batch of ``points`` points runs on (see the module's rule).

    Parameters
    ----------
    points
        Batch size of the call.

    Returns
    -------
    module
        :mod:`._kernels` compiled, or its interpreted copy (same functions and constants).

    Raises
    ------
    SolverOptionError
        For an ``OFRF_KERNELS`` value other than ``auto``, ``compiled``, ``interpreted``.
    """
    tier = _tier()
    points = max(1, int(points))
    if tier == "auto":
        small = points <= INTERPRETED_POINTS and _spent[0] < INTERPRETED_BUDGET
        tier = "interpreted" if small and _COMPILED not in sys.modules else "compiled"
    if tier == "compiled":
        return compiled()
    with _lock:
        _spent[0] += points
    return _Interpreted(_interpreted_module())
