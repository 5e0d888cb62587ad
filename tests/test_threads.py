"""Threads by work size: the rule, its overrides, and that the thread count never changes a number."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from ofrf import _threads
from ofrf._threads import (POINTS_PER_THREAD, SERIAL_BELOW, SHARE_BUSY_FROM, choose_threads, current_threads,
                           kernel_threads, run_blocks)
from ofrf.errors import SolverOptionError
from ofrf.excitation import BaseSine
from ofrf.model import quarter_car_1dof
from ofrf.solve import steady_state

from .conftest import EXAMPLES, run_cli


def test_small_batches_run_on_one_thread_large_ones_on_the_free_cores_a_share_each(monkeypatch):
    monkeypatch.delenv("OFRF_THREADS", raising=False)
    monkeypatch.setattr(_threads.os, "cpu_count", lambda: 8)
    monkeypatch.setattr(_threads, "busy_cores", lambda: 0)
    assert choose_threads(1, available=8) == 1
    assert choose_threads(SERIAL_BELOW - 1, available=8) == 1
    assert choose_threads(SERIAL_BELOW, available=8) == SERIAL_BELOW // POINTS_PER_THREAD == 2
    assert choose_threads(4 * POINTS_PER_THREAD - 1, available=8) == 3  # (one thread per full share)
    assert choose_threads(8 * POINTS_PER_THREAD, available=8) == 8
    assert choose_threads(10_000, available=4) == 4  # never more than numba has
    monkeypatch.setattr(_threads, "busy_cores", lambda: 3)  # three cores taken by other processes
    assert choose_threads(SHARE_BUSY_FROM - 1, available=8) == 5
    assert choose_threads(SHARE_BUSY_FROM, available=8) == 6  # (a large batch takes one more)
    monkeypatch.setattr(_threads, "busy_cores", lambda: 50)
    assert choose_threads(SHARE_BUSY_FROM - 1, available=8) == 1
    assert choose_threads(10_000, available=8) == 2
    assert choose_threads(10_000, available=1) == 1


def test_the_caller_and_the_environment_override_the_rule(monkeypatch):
    monkeypatch.setattr(_threads, "busy_cores", lambda: 0)
    monkeypatch.setenv("OFRF_THREADS", "1")
    assert choose_threads(10_000, available=8) == 1
    assert choose_threads(1, threads=3, available=8) == 3  # the call's own count wins
    monkeypatch.setenv("OFRF_THREADS", "64")
    assert choose_threads(1, available=8) == 8


@pytest.mark.parametrize("value", ["0", "-1", "two", "1.5", "１"])
def test_a_bad_environment_value_is_a_one_line_error(monkeypatch, value):
    monkeypatch.setenv("OFRF_THREADS", value)
    with pytest.raises(SolverOptionError, match="OFRF_THREADS=.*expected an integer ≥ 1") as info:
        choose_threads(10, available=2)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("value", [0, -2, 1.5, True, "2"])
def test_a_bad_threads_argument_is_refused(value):
    with pytest.raises(SolverOptionError, match="threads: expected an integer ≥ 1"):
        steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), threads=value)


def test_kernel_threads_sets_and_restores_the_count(monkeypatch):
    monkeypatch.delenv("OFRF_THREADS", raising=False)
    assert current_threads() == 1  # (outside a block: the calling thread only)
    with kernel_threads(1) as n:
        assert n == 1 and current_threads() == 1
        with kernel_threads(10_000, threads=2) as m:
            assert current_threads() == m == min(2, numba.config.NUMBA_NUM_THREADS)
        assert current_threads() == 1
    assert current_threads() == 1
    with pytest.raises(RuntimeError), kernel_threads(10_000, threads=2):
        raise RuntimeError("boom")
    assert current_threads() == 1


def test_run_blocks_covers_the_range_once_on_the_threads_asked_for():
    import threading

    seen: list[tuple[int, int, str]] = []

    def kernel(lo, hi, out):
        seen.append((lo, hi, threading.current_thread().name))
        out[lo:hi] += 1

    for count, threads in [(0, 2), (1, 2), (7, 1), (1000, 2), (1000, 3), (5, 8)]:
        seen.clear()
        out = np.zeros(count)
        run_blocks(kernel, count, out, threads=threads)
        assert np.all(out == 1), (count, threads)  # every index once
        assert sorted(lo for lo, _, _ in seen) == [lo for lo, _, _ in sorted(seen)]
        assert len({name for _, _, name in seen}) <= max(1, min(count, threads))
        if threads == 1 and count:
            assert seen == [(0, count, threading.current_thread().name)]
    with pytest.raises(ZeroDivisionError):  # an error of a piece reaches the caller
        run_blocks(lambda lo, hi: 1 / 0, 10, threads=2)


@pytest.mark.parametrize("method", ["hb", "time"])
def test_the_thread_count_does_not_change_a_number(method):
    a, b = np.meshgrid(np.linspace(0, 4000, 20), np.linspace(0, 4000, 20))
    values = {"a": a.ravel(), "b": b.ravel()}
    runs = [steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6), values=values, method=method, threads=t)
            for t in (1, min(2, numba.config.NUMBA_NUM_THREADS))]
    assert np.array_equal(runs[0].amplitude("transmitted_force"), runs[1].amplitude("transmitted_force"),
                          equal_nan=True)
    assert list(runs[0].status) == list(runs[1].status)
    # the diagnostics too, also of the points that never settle (the time domain's error estimate and period
    # count of those once depended on the chunk a point fell in)
    assert np.array_equal(runs[0].residual, runs[1].residual, equal_nan=True)
    assert np.array_equal(runs[0].iterations, runs[1].iterations)
    if method == "time":
        assert sum(s.value == "not-periodic" for s in runs[0].status) > 0  # (the grid has such points)


def test_the_command_line_reports_a_bad_environment_value(monkeypatch, capsys):
    monkeypatch.setenv("OFRF_THREADS", "many")
    code, _, err = run_cli(monkeypatch, capsys, "response", str(EXAMPLES / "m2_quarter_car.toml"))
    assert code == 2 and "OFRF_THREADS='many': expected an integer ≥ 1" in err and err.count("\n") == 1


def test_a_first_compilation_is_announced_once_and_a_cached_kernel_is_not():
    from numba import njit

    from ofrf.solve.precompile import COMPILE_NOTICE, first_compile_notice

    said: list[str] = []
    with first_compile_notice(said.append):
        steady_state(quarter_car_1dof(), BaseSine(0.05, 7.6))  # (compiled already: loaded, nothing said)
    assert said == []
    with first_compile_notice(said.append):
        f = njit(lambda x: 2 * x)
        assert (f(2), f(3.0), njit(lambda x: -x)(1)) == (4, 6.0, -1)
    assert said == [COMPILE_NOTICE]
    assert "ofrf compile" in COMPILE_NOTICE


def test_an_interrupt_stops_the_pieces_not_yet_started():
    """Ctrl-C (or SIGTERM, which the runner turns into one) in the calling thread: run_blocks raises it after
    the pieces already running, and the pool starts no further piece (it would hold up the exit)."""
    import threading
    import time

    main = threading.current_thread()
    after: list[int] = []
    started: list[int] = []
    raised = threading.Event()

    def kernel(lo, hi):
        started.append(lo)
        if threading.current_thread() is main:
            time.sleep(0.02)
            raised.set()
            raise KeyboardInterrupt
        if raised.is_set():
            after.append(lo)
        time.sleep(0.01)

    with pytest.raises(KeyboardInterrupt):
        run_blocks(kernel, 1000, threads=2)  # 32 pieces of ~0.01 s
    assert len(after) <= 1  # at most the piece the pool thread was on
    assert len(started) < 32  # the rest of the batch was never started
