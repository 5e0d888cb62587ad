"""The decorator of the kernel module: numba's ``njit``, or the identity in the module's interpreted copy.

:mod:`._kernels` is loaded twice at most: as itself (compiled by numba) and, by :mod:`._backend`, as
:data:`INTERPRETED_MODULE`, the same source run by Python.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["INTERPRETED_MODULE", "jit_decorator"]

#: the module name of the kernels' interpreted copy
INTERPRETED_MODULE = f"{__package__}._kernels_interpreted"


def jit_decorator(module_name: str) -> Callable[..., Any]:
    """numba's ``njit`` for the kernel module, the identity decorator for its interpreted copy.

    Parameters
    ----------
    module_name
        ``__name__`` of the module that decorates its kernels.

    Returns
    -------
    callable
        ``numba.njit``; in :data:`INTERPRETED_MODULE` a decorator that returns the function itself, used as
        ``@njit`` or ``@njit(cache=True, ...)`` alike.

    Examples
    --------
    >>> identity = jit_decorator(INTERPRETED_MODULE)
    >>> f = identity(cache=True)(lambda x: x + 1)
    >>> f(1), identity(f) is f
    (2, True)
    """
    if module_name != INTERPRETED_MODULE:
        from numba import njit

        return njit

    def identity(*args: Any, **options: Any) -> Any:
        if len(args) == 1 and callable(args[0]) and not options:
            return args[0]
        return lambda f: f

    return identity
