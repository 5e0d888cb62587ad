"""Integer outcome codes and layout constants shared by the kernels and the solvers that call them.

They live apart from :mod:`._kernels` so that a solver can read them without loading numba (see
:mod:`._backend`). The codes never leave the solvers: they are mapped to :class:`ofrf.status.Status`.
"""

from __future__ import annotations

# Newton status codes
HB_CONVERGED = 0
HB_MAX_ITER = 1
HB_SINGULAR = 2
HB_NO_DESCENT = 3
HB_NONFINITE = 4

# time-domain status codes
TD_CONVERGED = 0
TD_DIVERGED = 1
TD_MAX_PERIODS = 2
TD_SLOW = 3  # contracting, but too slowly to settle within the period budget

#: lane states of :func:`._kernels.hb_march`
MARCH_ACTIVE, MARCH_END, MARCH_MAX_POINTS, MARCH_FAILED = 0, 1, 2, 3

#: monomials q^i q̇^j of a single-dof polynomial of total degree ≤ 3, in the order of ``P`` in the fused
#: time-domain step of one-dof models (the thesis's M1 and M2 families)
CUBIC_MONOMIALS = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3))
