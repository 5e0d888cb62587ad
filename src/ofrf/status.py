"""Status of a computed result.

Every result object of ofrf carries, per point, one :class:`Status` and a
message. Statuses are string-valued so they print, serialise and compare
plainly (``Status.CONVERGED == "converged"``).
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import Enum
from typing import Any

__all__ = ["Status", "VALID", "exit_code", "valid_mask", "worst_status"]


class Status(str, Enum):
    """Outcome of one computation.

    Attributes
    ----------
    CONVERGED
        A periodic steady state was found to the requested tolerance and, where
        checked, it is stable.
    UNSTABLE
        A periodic solution satisfies the equations but is unstable (a Floquet
        multiplier lies outside the unit circle): it is not what the system
        settles to.
    UNCHECKED
        A periodic solution satisfies the equations; its stability was not
        checked (harmonic balance with ``stability=False``), so whether the
        system settles to it is unknown.
    DIVERGING
        The response grows without bound (time domain escape, or a series whose
        partial sums do not settle).
    ILL_CONDITIONED
        The linear systems met on the way are numerically singular (for
        example at a fold of the response curve); the numbers are unreliable.
    NOT_SETTLED
        A ride's analysis window still holds the start-up transient, or the
        run is too short for one after it (see :mod:`ofrf.vehicle.settling`):
        its metrics are not steady-state values.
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
    UNCHECKED = "unchecked"
    DIVERGING = "diverging"
    ILL_CONDITIONED = "ill-conditioned"
    NOT_SETTLED = "not-settled"
    NOT_PERIODIC = "not-periodic"
    FAILED = "failed"

    def __str__(self) -> str:  # pragma: no cover - trivial
        return self.value

    @property
    def valid(self) -> bool:
        """Whether a point of this status carries the numbers of a periodic solution
        (``converged``, ``unstable`` or ``unchecked``); every other point holds NaN."""
        return self in VALID

    @property
    def is_ok(self) -> bool:
        """Whether this is a verified steady state: ``converged`` only.

        Stricter than :attr:`valid`: an ``unstable`` or ``unchecked`` point carries a periodic solution's
        numbers but is not known to be what the system settles to (see :func:`exit_code`).

        Examples
        --------
        >>> Status.CONVERGED.is_ok, Status.UNCHECKED.is_ok, Status.UNSTABLE.valid
        (True, False, True)
        """
        return self is Status.CONVERGED

    @property
    def severity(self) -> int:
        """Rank from 0 (``converged``) to 7 (``failed``): a batch reports its worst point."""
        return _SEVERITY.index(self)

    @classmethod
    def worst(cls, statuses: Iterable[Any]) -> Status:
        """The most severe of ``statuses`` by :attr:`severity` (``converged`` for none).

        The order, from a verified answer to none at all: ``converged``, ``unchecked``, ``unstable``,
        ``not-settled``, ``not-periodic``, ``diverging``, ``ill-conditioned``, ``failed``.

        Parameters
        ----------
        statuses
            :class:`Status` members or their string values (``"converged"``, ``"failed"`` …).

        Raises
        ------
        ValueError
            For a string that is no status.

        Examples
        --------
        >>> Status.worst(["converged", Status.UNSTABLE, "unchecked"]).value
        'unstable'
        >>> Status.worst([]).value
        'converged'
        """
        worst = 0
        for s in statuses:
            worst = max(worst, Status(s).severity)
        return _SEVERITY[worst]


#: statuses whose points carry a periodic solution's numbers (the others hold NaN)
VALID = frozenset({Status.CONVERGED, Status.UNSTABLE, Status.UNCHECKED})

# from a verified answer to none at all
_SEVERITY = (Status.CONVERGED, Status.UNCHECKED, Status.UNSTABLE, Status.NOT_SETTLED, Status.NOT_PERIODIC,
             Status.DIVERGING, Status.ILL_CONDITIONED, Status.FAILED)


def worst_status(statuses: Iterable[Any]) -> Status:
    """The most severe of ``statuses`` (``converged`` for none): :meth:`Status.worst` as a function.

    Parameters
    ----------
    statuses
        :class:`Status` members or their string values (``"converged"``, ``"failed"`` …).

    Examples
    --------
    >>> worst_status(["converged", "unstable", "converged"]).value
    'unstable'
    >>> worst_status([]).value
    'converged'
    """
    return Status.worst(statuses)


def valid_mask(statuses: Iterable[Any]) -> Any:
    """Boolean array: which points carry a periodic solution's numbers (see :attr:`Status.valid`).

    Parameters
    ----------
    statuses
        :class:`Status` members or their string values, one per point.

    Examples
    --------
    >>> valid_mask(["converged", "failed", "unchecked"]).tolist()
    [True, False, True]
    """
    import numpy as np

    arr = np.asarray(list(statuses) if not isinstance(statuses, np.ndarray) else statuses, dtype=object)
    out = np.zeros(arr.shape, dtype=bool)
    for k in VALID:
        out |= arr == k
    return out


def exit_code(statuses: Iterable[Any]) -> int:
    """The command-line exit code of a result: 0 when every point converged, else 1.

    (Bad input exits 2 before anything is computed.) A point that is
    ``unstable``, ``unchecked``, ``not-settled``, ``diverging``,
    ``not-periodic``, ``ill-conditioned`` or ``failed`` is not a verified steady state, so the
    command exits 1 and its status says why.

    Parameters
    ----------
    statuses
        :class:`Status` members or their string values, one per point (or step).

    Examples
    --------
    >>> exit_code(["converged", "converged"]), exit_code(["converged", "unstable"]), exit_code([])
    (0, 1, 0)
    """
    return 0 if worst_status(statuses) is Status.CONVERGED else 1
