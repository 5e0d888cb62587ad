"""Where the work runs: in this process, or on a ``dask.distributed`` cluster.

A :class:`Compute` says where; :func:`cluster` opens it (a ``LocalCluster``
of worker processes, or a client of a running scheduler) and
:func:`run_tasks` runs a list of independent tasks on it, handing each
result to a callback as soon as it is there. Local runs need no Dask; the
cluster runs need the optional extra ``ofrf[distributed]``.

The same function computes a task in both cases, so a distributed result is
identical to the local one. The callback runs in the calling process only,
one result at a time: that is where results are written, so two workers
never write the same file. A task whose worker is lost is run again on
another worker (by the scheduler, and once more here if the scheduler gives
up on it), up to :data:`RETRIES` times.

While a cluster is open, :func:`current_client` returns its client: work
deep inside a call (a design's fits and band checks, through
:func:`ofrf.solve.steady_state_chunked`; a sweep's chunks) finds the cluster
its caller opened without the client being handed down through every layer.
Inside a task on a worker, :func:`task_cluster` makes the cluster the open
one, so a study step's own batches fan out to the whole cluster.

For example, in this process:

>>> from ofrf.compute import Compute, cluster, run_tasks
>>> got = {}
>>> with cluster(Compute()) as client:
...     run_tasks(pow, [(2, 3), (3, 2)], client=client, on_result=got.__setitem__)
>>> got
{0: 8, 1: 9}
"""

from __future__ import annotations

import contextlib
import contextvars
import logging
import os
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from .errors import OfrfError

__all__ = ["Compute", "ComputeError", "RETRIES", "cluster", "current_client", "run_tasks", "task_cluster"]

#: how often a task is submitted again after its worker was lost (beyond the scheduler's own retries)
RETRIES = 3

#: seconds to wait for a scheduler before giving up with a one-line error
CONNECT_TIMEOUT = 5.0

#: the largest ``workers`` of a local cluster (a typing slip such as 1000 would start 1000 processes)
MAX_LOCAL_WORKERS = 256


#: the client of the cluster open in this context (see :func:`current_client`)
_CURRENT: contextvars.ContextVar[Any] = contextvars.ContextVar("ofrf_cluster_client", default=None)


class ComputeError(OfrfError):
    """A cluster that cannot be used: no scheduler at the address, Dask missing, a bad worker count."""


@dataclass(frozen=True)
class Compute:
    """Where the work runs.

    Parameters
    ----------
    scheduler
        Address of a running ``dask.distributed`` scheduler (``tcp://host:port``); the workers must see the
        files the work writes (a shared file system) for ``ofrf run``.
    workers
        Start a ``LocalCluster`` of this many worker processes (one thread each) for the run.

    Neither given: the work runs in this process.

    Raises
    ------
    ComputeError
        Both given, ``workers`` below 1 or above :data:`MAX_LOCAL_WORKERS`, or an address without a scheme.

    Examples
    --------
    >>> Compute(workers=2).distributed
    True
    >>> Compute(workers=0)
    Traceback (most recent call last):
    ...
    ofrf.compute.ComputeError: --workers must be ≥ 1, got 0
    """

    scheduler: str | None = None
    workers: int | None = None

    def __post_init__(self) -> None:
        if self.scheduler is not None and self.workers is not None:
            raise ComputeError("give --scheduler or --workers, not both")
        if self.workers is not None:
            if isinstance(self.workers, bool) or not isinstance(self.workers, int):
                raise ComputeError(f"--workers must be an integer, got {self.workers!r}")
            if self.workers < 1:
                raise ComputeError(f"--workers must be ≥ 1, got {self.workers}")
            if self.workers > MAX_LOCAL_WORKERS:
                raise ComputeError(f"--workers {self.workers}: at most {MAX_LOCAL_WORKERS} local worker processes")
        if self.scheduler is not None:
            s = self.scheduler
            if not isinstance(s, str) or "://" not in s or not s.split("://", 1)[1].strip():
                raise ComputeError(f"--scheduler {s!r}: expected an address such as tcp://host:8786")

    @property
    def distributed(self) -> bool:
        """Whether the work runs on a cluster."""
        return self.scheduler is not None or self.workers is not None

    def describe(self) -> str:
        """One line for logs and manifests."""
        if self.scheduler is not None:
            return f"dask scheduler {self.scheduler}"
        if self.workers is not None:
            return f"dask LocalCluster of {self.workers} worker processes"
        return "this process"


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise ComputeError("running on a cluster needs dask.distributed: pip install 'ofrf[distributed]'") from None
    return distributed


@contextlib.contextmanager
def cluster(compute: Compute | None) -> Iterator[Any]:
    """Open the cluster ``compute`` names for the block; yields its client, or ``None`` for this process.

    Parameters
    ----------
    compute
        Where to run (``None`` or ``Compute()``: this process).

    Raises
    ------
    ComputeError
        No scheduler answers at the address within :data:`CONNECT_TIMEOUT` s, or Dask is not installed.
    """
    if compute is None or not compute.distributed:
        yield None
        return
    with _open(compute) as client:
        token = _CURRENT.set(client)
        try:
            yield client
        finally:
            _CURRENT.reset(token)


def current_client() -> Any:
    """The client of the cluster opened by the innermost :func:`cluster` block around this call, else ``None``.

    Examples
    --------
    >>> current_client() is None
    True
    """
    return _CURRENT.get()


@contextlib.contextmanager
def task_cluster() -> Iterator[Any]:
    """Inside a task that runs on a Dask worker: the cluster's client for the block, else ``None``.

    A study's step runs as one task; inside this block the large batches of that step (a design's fits and
    band checks, see :func:`current_client`) run as tasks of their own on the whole cluster. The step's
    task leaves its worker's slot while it waits for them (``distributed.worker_client``), so a cluster
    of one-thread workers does not stall. Outside a worker (a local run) the block changes nothing and
    imports nothing.

    Examples
    --------
    >>> with task_cluster() as client:
    ...     client is None
    True
    """
    distributed = sys.modules.get("distributed")
    if distributed is None:
        yield None
        return
    try:
        distributed.get_worker()
    except ValueError:  # (not in a worker's task)
        yield None
        return
    with distributed.worker_client() as client:
        token = _CURRENT.set(client)
        try:
            yield client
        finally:
            _CURRENT.reset(token)


@contextlib.contextmanager
def _open(compute: Compute) -> Iterator[Any]:
    """The client of the cluster ``compute`` names (a distributed one)."""
    distributed = _distributed()
    if compute.scheduler is not None:
        try:
            client = distributed.Client(compute.scheduler, timeout=f"{CONNECT_TIMEOUT}s")
        except (OSError, TimeoutError, ValueError) as exc:
            why = " ".join(str(exc).split())[:160] or type(exc).__name__
            raise ComputeError(f"--scheduler {compute.scheduler}: no scheduler reachable ({why})") from None
        with client:
            yield client
        return
    cores = os.cpu_count() or 1
    threads = max(1, cores // int(compute.workers or 1))
    try:
        local = distributed.LocalCluster(n_workers=compute.workers, threads_per_worker=1, processes=True,
                                         dashboard_address=None, silence_logs=logging.ERROR,
                                         env={"OFRF_THREADS": str(threads)})
    except (RuntimeError, OSError) as exc:
        why = " ".join(str(exc).split())[:120] or type(exc).__name__
        raise ComputeError(f"--workers {compute.workers}: the local worker processes did not start ({why}); a "
                           "script that starts a cluster must guard its main code with "
                           "if __name__ == '__main__':") from None
    with local, distributed.Client(local) as client:
        yield client


def run_tasks(fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], *, client: Any,
              on_result: Callable[[int, Any], Iterable[tuple[Any, ...]] | None],
              retries: int = RETRIES) -> None:
    """Run ``fn(*tasks[i])`` for every ``i`` and call ``on_result(i, result)`` for each, here.

    Parameters
    ----------
    fn
        A module-level function (it is sent to the workers by reference).
    tasks
        The argument tuples.
    client
        A client from :func:`cluster`, or ``None`` to run in order in this process.
    on_result
        Called in this process with each task's index and result, in the order they finish. It may return
        further argument tuples (tasks that could only start now, such as steps whose inputs were just
        computed); they are run too, with the next indices in the order given.
    retries
        Submissions again of a task whose worker was lost and that the scheduler gave up on.

    Raises
    ------
    Exception
        The first error a task raised (the results handed over before it are kept by ``on_result``).
    """
    tasks = list(tasks)
    if client is None:
        i = 0
        while i < len(tasks):
            tasks += list(on_result(i, fn(*tasks[i])) or ())
            i += 1
        return
    distributed = _distributed()
    lost = distributed.KilledWorker
    futures = {client.submit(fn, *args, pure=False): i for i, args in enumerate(tasks)}
    tries = dict.fromkeys(futures.values(), 0)
    pending = distributed.as_completed(list(futures))
    for fut in pending:
        i = futures.pop(fut)
        try:
            result = fut.result()
        except lost:
            tries[i] += 1
            if tries[i] > retries:
                raise ComputeError(f"task {i} was lost with its worker {tries[i]} times; giving up") from None
            again = client.submit(fn, *tasks[i], pure=False)
            futures[again] = i
            pending.add(again)
            continue
        fut.release()
        for args in on_result(i, result) or ():
            tasks.append(args)
            tries[len(tasks) - 1] = 0
            more = client.submit(fn, *args, pure=False)
            futures[more] = len(tasks) - 1
            pending.add(more)
