"""BLAS threads while the compiled kernels run.

The steady-state solvers alternate parallel numba kernels with small numpy
linear-algebra calls. An OpenBLAS call that runs multi-threaded leaves its
worker threads spinning for a while afterwards, and on a machine with few
cores they take CPU time from the next parallel kernel (measured here: a
time-domain period of 10⁴ points took 7 ms instead of 3.7 ms). The numpy
calls involved are small, so they lose nothing by running on one thread.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

__all__ = ["single_blas_thread", "with_single_blas_thread"]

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
