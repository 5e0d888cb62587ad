"""One strategy run on evaluated arrays → :class:`SteadyState` (shared by the entry point and the resolver)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..excitation.signals import Excitation, InputSpectrum
from ..model.numeric import NumericSystem
from ..model.system import PolynomialSystem
from .evaluate import output_harmonics
from .method import SteadyStateMethod
from .result import SteadyState

__all__ = ["Problem", "run_strategy"]


@dataclass(frozen=True, kw_only=True)
class Problem:
    """A batch of steady states to compute: what is solved, its evaluated arrays and the outputs wanted.

    Parameters
    ----------
    system, excitation
        The model and its excitation (kept in every result).
    numeric, spectrum
        Their evaluated arrays for the batch of ``B`` points.
    names, index
        The names of the outputs computed and their indices in the model (``None``: all).
    """

    system: PolynomialSystem
    excitation: Excitation
    numeric: NumericSystem
    spectrum: InputSpectrum
    names: tuple[str, ...]
    index: Any

    @property
    def size(self) -> int:
        """Number of points ``B``."""
        return self.numeric.size

    def take(self, index: np.ndarray) -> Problem:
        """The sub-batch at ``index``, same outputs.

        Parameters
        ----------
        index
            Integer array of shape ``(B',)``: the points kept.
        """
        return replace(self, numeric=self.numeric.take(index), spectrum=self.spectrum.take(index))


def run_strategy(strategy: SteadyStateMethod, problem: Problem, *, init: np.ndarray | None = None,
                 chain: np.ndarray | None = None) -> SteadyState:
    """Solve ``problem`` with ``strategy`` (HB or time domain) and compute its outputs.

    Parameters
    ----------
    strategy
        A :class:`~ofrf.solve.HarmonicBalance`, :class:`~ofrf.solve.TimeDomain` or another
        :class:`~ofrf.solve.method.SteadyStateMethod`.
    problem
        The batch, its evaluated arrays and the outputs computed.
    init
        Starting dof harmonics ``(B, n, H'+1)`` or ``None``.
    chain
        Natural-continuation flags per point (HB) or ``None``.
    """
    numeric, spectrum = problem.numeric, problem.spectrum
    raw = strategy.solve(numeric, spectrum, init, chain)
    # the dof harmonics as given (harmonic balance) or projected from the recorded period's states (time
    # domain), and the outputs' (B, no, H+1)
    H = int(raw.harmonics)
    Q, Y = output_harmonics(numeric, spectrum, H, Q=raw.dof_harmonics, samples=raw.samples, outputs=problem.index)
    # harmonics above a point's own truncation order are not part of its solution
    used = np.asarray(raw.harmonics_used)
    if used.size and used.min() < H:
        above = np.arange(H + 1)[None, :] > used[:, None]
        Y[np.broadcast_to(above[:, None, :], Y.shape)] = 0.0
    harmonics = {name: Y[:, i] for i, name in enumerate(problem.names)}
    return SteadyState(
        system=problem.system,
        excitation=problem.excitation,
        method=strategy.name,
        values=numeric.values,
        frequency=spectrum.omega,
        dof_harmonics=Q,
        output_harmonics=harmonics,
        status=raw.status,
        message=raw.message,
        harmonics_used=raw.harmonics_used,
        residual=raw.residual,
        iterations=raw.iterations,
        floquet_multipliers=raw.floquet_multipliers,
        details=raw.details,
        _numeric=numeric,
        _spectrum=spectrum,
    )
