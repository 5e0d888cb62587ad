"""One strategy run on evaluated arrays → :class:`SteadyState` (shared by the entry point and the resolver)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..excitation.signals import Excitation, InputSpectrum
from ..model.numeric import NumericSystem
from ..model.system import PolynomialSystem
from .evaluate import output_harmonics
from .method import SteadyStateMethod
from .result import SteadyState

__all__ = ["run_strategy"]


def run_strategy(strategy: SteadyStateMethod, system: PolynomialSystem, excitation: Excitation,
                 numeric: NumericSystem, spectrum: InputSpectrum, init: np.ndarray | None, chain: np.ndarray | None,
                 names: tuple[str, ...], index: Any) -> SteadyState:
    """Solve with ``strategy`` (HB or time domain) and compute the outputs ``names`` (model indices ``index``).

    Parameters
    ----------
    strategy
        A :class:`~ofrf.solve.HarmonicBalance`, :class:`~ofrf.solve.TimeDomain` or another
        :class:`~ofrf.solve.method.SteadyStateMethod`.
    system, excitation
        What is solved (kept in the result).
    numeric, spectrum
        Their evaluated arrays for the batch.
    init
        Starting dof harmonics ``(B, n, H'+1)`` or ``None``.
    chain
        Natural-continuation flags per point (HB) or ``None``.
    names, index
        Output names and their indices in the model (``None``: all).
    """
    raw = strategy.solve(numeric, spectrum, init, chain)
    # the dof harmonics as given (harmonic balance) or projected from the recorded period's states (time
    # domain), and the outputs' (B, no, H+1)
    H = int(raw.harmonics)
    Q, Y = output_harmonics(numeric, spectrum, H, Q=raw.dof_harmonics, samples=raw.samples, outputs=index)
    # harmonics above a point's own truncation order are not part of its solution
    used = np.asarray(raw.harmonics_used)
    if used.size and used.min() < H:
        above = np.arange(H + 1)[None, :] > used[:, None]
        Y[np.broadcast_to(above[:, None, :], Y.shape)] = 0.0
    harmonics = {name: Y[:, i] for i, name in enumerate(names)}
    return SteadyState(
        system=system,
        excitation=excitation,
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
