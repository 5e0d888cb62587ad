"""Python entries for the compiled helper kernels that the tests call directly.

A helper has no Python entry of its own (see :func:`ofrf._jit.jit_decorator`); each entry here is a small
compiled caller, cached like the kernels.
"""

from __future__ import annotations

from numba import njit

from ofrf.solve import _kernels as kern


@njit(cache=True)
def lapack_solve(*args):
    """:func:`ofrf.solve._kernels._lapack_solve`."""
    return kern._lapack_solve(*args)


@njit(cache=True)
def spectral_radius(*args):
    """:func:`ofrf.solve._kernels._spectral_radius`."""
    return kern._spectral_radius(*args)


@njit(cache=True)
def secant_point(*args):
    """:func:`ofrf.solve._kernels._secant_point`."""
    return kern._secant_point(*args)


@njit(cache=True)
def secant_lanes2(*args):
    """:func:`ofrf.solve._kernels._secant_lanes2`."""
    return kern._secant_lanes2(*args)
