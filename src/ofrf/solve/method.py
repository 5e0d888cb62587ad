"""The contract of a steady-state strategy: :class:`SteadyStateMethod` and the :class:`RawSolution` it returns.

A strategy (:class:`~ofrf.solve.HarmonicBalance`, :class:`~ofrf.solve.TimeDomain`) solves a batch of
evaluated problems — model arrays (:class:`~ofrf.model.NumericSystem`) and input harmonics
(:class:`~ofrf.excitation.InputSpectrum`) of ``B`` points — and returns a :class:`RawSolution`: the dofs'
periodic orbit of every point, as harmonics or as the samples of one period, with a status and a
message per point. :func:`~ofrf.solve.steady_state` turns it into a
:class:`~ofrf.solve.SteadyState` (the outputs' harmonics, the values and the problem kept with them).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from ..errors import SolverOptionError

if TYPE_CHECKING:  # pragma: no cover
    from ..excitation.signals import InputSpectrum
    from ..model.numeric import NumericSystem

__all__ = ["RawSolution", "SteadyStateMethod"]


@dataclass(frozen=True, kw_only=True, eq=False)
class RawSolution:
    """What a strategy's ``solve`` returns for a batch of ``B`` points (``n`` dofs).

    The orbit is given one of two ways: ``dof_harmonics`` (harmonic balance) or ``samples`` of one
    period (time domain, whose harmonics are projected by :func:`~ofrf.solve.evaluate.output_harmonics`).

    Attributes
    ----------
    harmonics
        Highest harmonic ``H`` of the solution: ``dof_harmonics`` holds ``H+1`` per dof, or the harmonics
        ``k = 0…H`` projected from ``samples`` (``2H < S``).
    status
        :class:`~ofrf.status.Status` per point, object array of shape ``(B,)``.
    message
        One line per point, saying how it was solved or why not, length ``B``.
    iterations
        Newton iterations (harmonic balance) or integrated periods (time domain), shape ``(B,)``.
    residual
        Harmonic balance: the max-norm of the residual relative to the forcing's; time domain: the
        estimated relative distance to the periodic orbit. Shape ``(B,)``.
    harmonics_used
        Harmonic truncation order of each point (``≤ H``; the harmonics above it are not part of its
        solution), integers, shape ``(B,)``.
    floquet_multipliers
        Complex Floquet multipliers, shape ``(B, 2n)`` (NaN where not computed), or ``None`` where the
        strategy computes none.
    dof_harmonics
        Complex two-sided dof harmonics ``k = 0…H``, shape ``(B, n, H+1)`` (m for translational dofs), or
        ``None`` where ``samples`` are given.
    samples
        The states ``(q, q̇)`` at the ``S`` phases ``θ_i = 2πi/S`` of one exact period, shape
        ``(B, 2n, S)``, or ``None`` where ``dof_harmonics`` are given.
    details
        Strategy-specific diagnostics (truncation measures, timings), arrays of shape ``(B,)`` or scalars.

    Raises
    ------
    SolverOptionError
        Neither or both of ``dof_harmonics`` and ``samples``, or arrays whose shapes do not fit ``harmonics``
        and each other.
    """

    harmonics: int
    status: np.ndarray
    message: tuple[str, ...]
    iterations: np.ndarray
    residual: np.ndarray
    harmonics_used: np.ndarray
    floquet_multipliers: np.ndarray | None
    dof_harmonics: np.ndarray | None = None
    samples: np.ndarray | None = None
    details: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if (self.dof_harmonics is None) == (self.samples is None):
            raise SolverOptionError("RawSolution: give exactly one of dof_harmonics and samples")
        H = self.harmonics
        if isinstance(H, bool) or not isinstance(H, (int, np.integer)) or H < 0:
            raise SolverOptionError(f"RawSolution: harmonics must be a non-negative integer, got {H!r}")
        if self.dof_harmonics is not None:
            shape = np.shape(self.dof_harmonics)
            if len(shape) != 3 or shape[-1] != H + 1:
                raise SolverOptionError(f"RawSolution: dof_harmonics must have shape (B, n, {H + 1}), got {shape}")
        else:
            shape = np.shape(self.samples)
            if len(shape) != 3 or shape[1] % 2 or 2 * H >= shape[-1]:
                raise SolverOptionError(
                    f"RawSolution: samples must have shape (B, 2n, S) with S > {2 * H}, got {shape}")
        B = shape[0]
        for name in ("status", "message", "iterations", "residual", "harmonics_used"):
            if len(getattr(self, name)) != B:
                raise SolverOptionError(f"RawSolution: {name} must have one entry per point ({B}), "
                                        f"got {len(getattr(self, name))}")

    @property
    def size(self) -> int:
        """Batch size ``B``."""
        return len(self.status)


@runtime_checkable
class SteadyStateMethod(Protocol):
    """A steady-state strategy: what :func:`~ofrf.solve.steady_state` needs of a method object.

    :class:`~ofrf.solve.HarmonicBalance` and :class:`~ofrf.solve.TimeDomain` implement it; options are
    the fields of the (frozen) object, fixed before it solves.
    """

    @property
    def name(self) -> str:
        """Short name of the method (``"hb"``, ``"time"``), kept in every result."""
        ...  # pragma: no cover

    def solve(self, numeric: NumericSystem, spectrum: InputSpectrum, initial: np.ndarray | None = None,
              chain: np.ndarray | None = None) -> RawSolution:
        """Periodic steady state of every point of a batch.

        Numerical trouble at a point is never raised: it is that point's status and message.

        Parameters
        ----------
        numeric
            Evaluated model arrays for a batch of ``B`` points.
        spectrum
            The inputs' harmonic content for the same batch.
        initial
            Starting complex dof harmonics, shape ``(B, n, H'+1)``; ``None`` for the method's own start.
        chain
            Boolean per point, shape ``(B,)``: ``True`` lets point ``b`` start from the solution of point
            ``b-1`` (natural continuation; a method may ignore it); ``None`` for no chaining.

        Returns
        -------
        RawSolution
        """
        ...  # pragma: no cover
