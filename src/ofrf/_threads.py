"""Threads while the compiled kernels run: how many threads a call uses, and one BLAS thread.

**Threads of our own.** The compiled kernels are serial functions over a
range of their batch that release the GIL; :func:`run_blocks` splits a
batch into pieces and runs them on the calling thread and on a shared pool
of Python threads. numba's parallel loops (``parallel=True``, ``prange``)
did the same job, but their compilation took more than half of the solvers'
compile time (295 s → 128 s for every kernel, serially, on 2 cores:
``benchmarks/cold_start.py``), and their worker threads spin at every
barrier, which on a shared machine makes a call wait for a busy core.

**Threads by work size.** Waking threads costs more than the work they
share on a small batch, and on a shared machine a thread that waits for a
core holds the others up (measured on 2 cores with one busy background
process: a single HB point took 28–60 ms on 2 threads against 1.7–3.5 ms on
one). :func:`choose_threads` therefore runs a batch below
:data:`SERIAL_BELOW` points on one thread, and a larger one on at most as
many threads as there are cores not busy with other processes right now
(from ``procs_running`` of ``/proc/stat`` where it exists), and a batch of
:data:`SHARE_BUSY_FROM` points or more on one thread more than that, and never
on more threads than the batch has shares of :data:`POINTS_PER_THREAD` points.
``threads=`` of a call or the ``OFRF_THREADS`` environment variable set the count
instead.

**One BLAS thread.** The solvers alternate compiled kernels with small
numpy linear-algebra calls. An OpenBLAS call that runs multi-threaded leaves
its worker threads spinning for a while afterwards, and on a machine with few
cores they take CPU time from the next kernel (measured here: a time-domain
period of 10⁴ points took 7 ms instead of 3.7 ms). The numpy calls involved
are small, so they lose nothing by running on one thread.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import os
import queue
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

from .errors import SolverOptionError

__all__ = ["POINTS_PER_THREAD", "SERIAL_BELOW", "SHARE_BUSY_FROM", "busy_cores", "choose_threads", "current_threads",
           "kernel_threads", "run_blocks", "single_blas_thread", "with_single_blas_thread"]

#: batches smaller than this run on one thread (below it, waking and synchronising threads costs more than
#: the shared work saves; measured by ``benchmarks/threads.py``)
SERIAL_BELOW = 256

#: fewest points per thread: a call takes no more threads than its batch has shares of this size (the
#: break-even above, two threads from 256 points, gives each thread at least 128: measured on 2 cores, and
#: on a larger machine it keeps a small batch from waking every core for a few points each)
POINTS_PER_THREAD = SERIAL_BELOW // 2

#: from this many points on, a call on a loaded machine takes one thread more than the cores left free: its
#: threads share out the batch in many pieces, so one that waits for a busy core holds the others up little
#: (measured by ``benchmarks/threads.py`` with one busy process on 2 cores: two threads 16–27 % faster than one
#: from 2048 points on, about even at 1024, 1.6× slower at 512)
SHARE_BUSY_FROM = 2048

#: the environment variable that sets the thread count of every call (an integer ≥ 1)
ENV = "OFRF_THREADS"

#: pieces handed out per thread by :func:`run_blocks` (many, so that a thread that finishes early takes work
#: from one that is held up: lanes differ in cost, and on a shared machine threads differ in speed; each piece
#: costs one call, some tens of µs); a range of fewer units than that is handed out unit by unit
PIECES_PER_THREAD = 16

_controller: Any = None
F = TypeVar("F", bound=Callable[..., Any])
_local = threading.local()


class _Done(threading.Event):
    """Set when a task of :class:`_Pool` has run; ``error`` holds what it raised."""

    error: BaseException | None = None


class _Pool:
    """Daemon threads that run submitted functions (``SimpleQueue``: a put cannot be torn by a signal).

    Not :class:`concurrent.futures.ThreadPoolExecutor`: its threads are joined at exit behind a global lock
    that a Ctrl-C or SIGTERM arriving inside ``submit`` can leave held, so the interpreter never exits.
    """

    def __init__(self, size: int) -> None:
        self.tasks: queue.SimpleQueue[tuple[Callable[[], None], _Done]] = queue.SimpleQueue()
        for i in range(size):
            threading.Thread(target=self._loop, name=f"ofrf-kernel-{i}", daemon=True).start()

    def _loop(self) -> None:
        while True:
            fn, done = self.tasks.get()
            try:
                fn()
            except BaseException as exc:  # handed to the waiting caller
                done.error = exc
            finally:
                done.set()

    def submit(self, fn: Callable[[], None]) -> _Done:
        done = _Done()
        self.tasks.put((fn, done))
        return done


_pool: _Pool | None = None
_pool_lock = threading.Lock()


def _forget_pool() -> None:
    """In a forked child the pool's threads do not exist: start a new pool there when one is needed."""
    global _pool
    _pool = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def _executor() -> _Pool:
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = _Pool(max(1, (os.cpu_count() or 1) - 1))
        return _pool


def current_threads() -> int:
    """The thread count set for this thread's kernels by :func:`kernel_threads` (1 outside one)."""
    return int(getattr(_local, "threads", 1))


def run_blocks(kernel: Callable[..., Any], count: int, *args: Any, threads: int | None = None) -> None:
    """Run ``kernel(lo, hi, *args)`` over the ranges of ``[0, count)`` on :func:`current_threads` threads.

    The compiled kernels are serial functions over a range of their batch that release the GIL
    (``nogil=True``); this splits the batch into contiguous pieces and hands them to the calling thread and
    to threads of one shared pool as each comes free. Each point's arithmetic is the same whatever the
    pieces, so the result does not depend on the thread count. Replacing numba's parallel loops this way
    removes their compile time (more than half of the solvers' compile time, see ``benchmarks/cold_start.py``)
    and lets the thread count be chosen per call.

    Parameters
    ----------
    kernel
        A compiled function whose first two arguments are the range ``lo, hi``.
    count
        The size of the range (blocks, chunks or points, as the kernel counts them).
    *args
        The kernel's other arguments (the arrays it reads and writes).
    threads
        Threads to use instead of :func:`current_threads` (``1``: the calling thread only).

    Examples
    --------
    >>> import numpy as np
    >>> out = np.zeros(10)
    >>> def fill(lo, hi, out):
    ...     out[lo:hi] = np.arange(lo, hi)
    >>> with kernel_threads(10_000, threads=2):
    ...     run_blocks(fill, 10, out)
    >>> out.tolist() == list(range(10))
    True
    """
    k = min(count, current_threads() if threads is None else int(threads))
    if k <= 1:
        if count > 0:
            kernel(0, count, *args)
        return
    pieces = min(count, PIECES_PER_THREAD * k)
    bounds = [(i * count // pieces, (i + 1) * count // pieces) for i in range(pieces)]
    order = itertools.count()  # (next() on it is atomic: one piece per thread that asks)
    stop = threading.Event()

    def work() -> None:
        for i in iter(lambda: next(order), None):
            if i >= pieces or stop.is_set():
                return
            kernel(*bounds[i], *args)

    pool = _executor()
    helpers = [pool.submit(work) for _ in range(k - 1)]
    try:
        work()
        for h in helpers:
            h.wait()
    except BaseException:
        # an error, or Ctrl-C / SIGTERM (raised in this thread): no piece is started any more, and the pieces
        # already running (compiled code cannot be interrupted) are waited for, so that they finish writing
        # before the caller's arrays go; without the stop the pool would go on through the whole batch
        stop.set()
        for h in helpers:
            h.wait()
        raise
    for h in helpers:
        if h.error is not None:
            raise h.error


@contextlib.contextmanager
def single_blas_thread() -> Iterator[None]:
    """Limit BLAS libraries to one thread inside the block (a no-op where they cannot be controlled)."""
    global _controller
    try:
        if _controller is None:
            from threadpoolctl import ThreadpoolController

            _controller = ThreadpoolController()
        ctx: Any = _controller.limit(limits=1, user_api="blas")
    except Exception:  # threadpoolctl missing or an unknown BLAS: run as is
        ctx = contextlib.nullcontext()
    with ctx:
        yield


def with_single_blas_thread(fn: F) -> F:
    """Decorator form of :func:`single_blas_thread`.

    Parameters
    ----------
    fn
        The function whose calls run with one BLAS thread.
    """

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with single_blas_thread():
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def _own_running() -> int:
    """Runnable threads of this process (state ``R`` in ``/proc/self/task/*/stat``; 1 where unknown)."""
    try:
        tasks = os.listdir("/proc/self/task")
    except OSError:
        return 1
    running = 0
    for tid in tasks:
        try:
            with open(f"/proc/self/task/{tid}/stat", "rb") as fh:
                stat = fh.read()
        except OSError:
            continue
        # the state follows the command name in parentheses, which may itself hold spaces or parentheses
        if stat[stat.rfind(b")") + 2:stat.rfind(b")") + 3] == b"R":
            running += 1
    return max(1, running)


def busy_cores() -> int:
    """How many cores other processes keep busy right now (0 where the system does not say).

    The runnable threads of the whole machine (``procs_running`` of ``/proc/stat``) less this process's own
    (a kernel thread of this process is not another process's load).

    Examples
    --------
    >>> busy_cores() >= 0
    True
    """
    try:
        with open("/proc/stat", "rb") as fh:
            for line in fh:
                if line.startswith(b"procs_running"):
                    return max(0, int(line.split()[1]) - _own_running())
    except (OSError, ValueError, IndexError):
        pass
    return 0


def _requested(threads: int | None) -> int | None:
    """The count asked for by ``threads=`` or ``OFRF_THREADS`` (``None``: none asked for)."""
    if threads is not None:
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise SolverOptionError(f"threads: expected an integer ≥ 1, got {threads!r}")
        return threads
    text = os.environ.get(ENV)
    if text is None or not text.strip():
        return None
    text = text.strip()
    if not (text.isascii() and text.isdigit()) or int(text) < 1:
        raise SolverOptionError(f"{ENV}={text[:20]!r}: expected an integer ≥ 1")
    return int(text)


def choose_threads(points: int, *, threads: int | None = None, available: int | None = None) -> int:
    """The thread count of the compiled kernels for a call on ``points`` batch points.

    Parameters
    ----------
    points
        Batch size of the call (independent points the kernels share out).
    threads
        A count asked for by the caller (overrides the rule; clipped to ``available``).
    available
        Most threads a call may use (default: the ``NUMBA_NUM_THREADS`` environment variable, or else the
        CPUs this process may run on).

    Returns
    -------
    int
        1 below :data:`SERIAL_BELOW` points; otherwise the cores not busy with other processes, at least 1
        and at most ``available``, and from :data:`SHARE_BUSY_FROM` points on one more than those where other
        processes keep cores busy; never more than one per :data:`POINTS_PER_THREAD` points.
        ``threads`` or ``OFRF_THREADS`` replace the rule.

    Raises
    ------
    SolverOptionError
        For a ``threads`` or ``OFRF_THREADS`` that is not an integer ≥ 1.

    Examples
    --------
    >>> choose_threads(1, available=8), choose_threads(10_000, threads=1, available=8)
    (1, 1)
    >>> choose_threads(10_000, threads=64, available=8)
    8
    """
    if available is None:
        available = _available_threads()
    asked = _requested(threads)
    if asked is not None:
        return max(1, min(asked, available))
    if points < SERIAL_BELOW or available <= 1:
        return 1
    cores = os.cpu_count() or 1
    free = max(1, min(available, cores - busy_cores()))
    if points >= SHARE_BUSY_FROM and free < available:
        free += 1
    return max(1, min(free, points // POINTS_PER_THREAD))


def _available_threads() -> int:
    """``NUMBA_NUM_THREADS`` if set (as numba reads it), else the CPUs this process may run on.

    Read without importing numba: a call on the interpreted kernels (see :mod:`ofrf.solve._backend`) does not
    load it.
    """
    value = os.environ.get("NUMBA_NUM_THREADS", "").strip()
    if value.isdigit() and int(value) >= 1:
        return int(value)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # (not on every platform)
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def kernel_threads(points: int, *, threads: int | None = None) -> Iterator[int]:
    """Run the block's kernels on :func:`choose_threads` threads and BLAS on one; yields the count.

    The count holds for this thread's calls of :func:`run_blocks` inside the block (threads of its own for
    every calling thread: two calls from two threads do not change each other's count).

    Parameters
    ----------
    points
        Batch size of the work in the block.
    threads
        A count asked for by the caller (see :func:`choose_threads`).
    """
    n = choose_threads(points, threads=threads)
    before = getattr(_local, "threads", None)
    _local.threads = n
    try:
        with single_blas_thread():
            yield n
    finally:
        if before is None:
            del _local.threads
        else:
            _local.threads = before
