"""Threads while the compiled kernels run: how many numba threads a call uses, and one BLAS thread.

**numba threads by work size.** A parallel kernel pays for waking its
threads and for every barrier between its loops; on a small batch that costs
more than the work it shares, and on a shared machine a thread that waits
for a core holds the others up at each barrier (measured on 2 cores with one
busy background process: a single HB point took 28–60 ms on 2 threads
against 1.7–3.5 ms on one). :func:`choose_threads` therefore runs a batch
below :data:`SERIAL_BELOW` points on one thread, and a larger one on at most
as many threads as there are cores not busy with other processes right now
(from ``procs_running`` of ``/proc/stat`` where it exists). ``threads=`` of
a call or the ``OFRF_THREADS`` environment variable set the count instead.

**One BLAS thread.** The solvers alternate parallel numba kernels with small
numpy linear-algebra calls. An OpenBLAS call that runs multi-threaded leaves
its worker threads spinning for a while afterwards, and on a machine with few
cores they take CPU time from the next parallel kernel (measured here: a
time-domain period of 10⁴ points took 7 ms instead of 3.7 ms). The numpy
calls involved are small, so they lose nothing by running on one thread.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

from .errors import SolverOptionError

__all__ = ["SERIAL_BELOW", "busy_cores", "choose_threads", "kernel_threads", "single_blas_thread",
           "with_single_blas_thread"]

#: batches smaller than this run on one thread (below it, waking and synchronising threads costs more than
#: the shared work saves; measured by ``benchmarks/threads.py``)
SERIAL_BELOW = 256

#: the environment variable that sets the thread count of every call (an integer ≥ 1)
ENV = "OFRF_THREADS"

_controller: Any = None
F = TypeVar("F", bound=Callable[..., Any])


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
    (a numba worker still spinning after a kernel is not another process's load).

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
    """The numba thread count for a call on ``points`` batch points.

    Parameters
    ----------
    points
        Batch size of the call (independent points the kernels share out).
    threads
        A count asked for by the caller (overrides the rule; clipped to the threads numba has).
    available
        Threads numba can use (default: ``numba.config.NUMBA_NUM_THREADS``).

    Returns
    -------
    int
        1 below :data:`SERIAL_BELOW` points; otherwise the cores not busy with other processes, at least 1
        and at most ``available``. ``threads`` or ``OFRF_THREADS`` replace the rule.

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
        import numba

        available = int(numba.config.NUMBA_NUM_THREADS)
    asked = _requested(threads)
    if asked is not None:
        return max(1, min(asked, available))
    if points < SERIAL_BELOW or available <= 1:
        return 1
    cores = os.cpu_count() or 1
    return max(1, min(available, cores - busy_cores()))


@contextlib.contextmanager
def kernel_threads(points: int, *, threads: int | None = None) -> Iterator[int]:
    """Run the block's numba kernels on :func:`choose_threads` threads and BLAS on one; yields the count.

    Parameters
    ----------
    points
        Batch size of the work in the block.
    threads
        A count asked for by the caller (see :func:`choose_threads`).
    """
    import numba

    n = choose_threads(points, threads=threads)
    before = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        with single_blas_thread():
            yield n
    finally:
        numba.set_num_threads(before)
