"""Status of a computed result.

Every result object of ofrf carries, per point, one :class:`Status` and a
message. Statuses are string-valued so they print, serialise and compare
plainly (``Status.CONVERGED == "converged"``).
"""

from __future__ import annotations

from enum import Enum

__all__ = ["Status"]


class Status(str, Enum):
    """Outcome of one computation.

    Members
    -------
    CONVERGED
        A periodic steady state was found to the requested tolerance and, where
        checked, it is stable.
    UNSTABLE
        A periodic solution satisfies the equations but is unstable (a Floquet
        multiplier lies outside the unit circle): it is not what the system
        settles to.
    DIVERGING
        The response grows without bound (time domain escape, or a series whose
        partial sums do not settle).
    ILL_CONDITIONED
        The linear systems met on the way are numerically singular (for
        example at a fold of the response curve); the numbers are unreliable.
    NOT_PERIODIC
        The time-domain response did not settle to a periodic orbit with the
        excitation's period within the allowed time (sub-harmonic,
        quasi-periodic or chaotic response, or a very slow transient).
    FAILED
        The method did not reach its tolerance (Newton and continuation failed,
        or the harmonic truncation tolerance was not met).
    """

    CONVERGED = "converged"
    UNSTABLE = "unstable"
    DIVERGING = "diverging"
    ILL_CONDITIONED = "ill-conditioned"
    NOT_PERIODIC = "not-periodic"
    FAILED = "failed"

    def __str__(self) -> str:  # pragma: no cover - trivial
        return self.value
