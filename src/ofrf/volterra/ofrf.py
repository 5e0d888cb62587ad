"""The analytic Output Frequency Response Function (OFRF): the producer of exact surrogates.

At one excitation point the output spectrum is a polynomial of the nonlinear
parameters, ``F(jhω) = Σ_terms φ_term · θ^monomial`` (the method notes,
``docs/method.md``, "The OFRF"). :func:`analytic_ofrf` builds it exactly from the
GFRFs, to a truncation order, as an :class:`AnalyticOFRF`: a
:class:`~ofrf.surrogate.OFRF` whose values are NaN wherever the truncated
Volterra series does not converge (:meth:`AnalyticOFRF.check`). The numerical
fit (:func:`ofrf.ofrf_fit.fit_ofrf`) produces the same surrogate types.

Examples
--------
>>> from ofrf.model import sdof_nondimensional
>>> from ofrf.excitation import Sine
>>> m1 = sdof_nondimensional(xi=0.2, form="ab", a=0.002, b=-0.5)
>>> ofrf = analytic_ofrf(m1, Sine(0.2, 1.0), params=["a", "b"], order=7)
>>> [t.text(ofrf.params) for t in ofrf.terms if t.order == 3]
['a', 'a*b', 'a*b^2', 'a*b^3']
>>> str(ofrf.status)
'converged'
>>> bool(abs(ofrf(a=0.0, b=0.0) - ofrf.terms[0].coefficient) < 1e-15)
True
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .._arrays import as_int
from ..errors import ModelError
from ..status import Status
from ..surrogate import OFRF, OFRFTerm
from .convergence import SeriesConvergence, series_convergence
from .probing import default_polynomial_parameters
from .spectrum import output_spectrum

if TYPE_CHECKING:  # pragma: no cover
    from ..excitation.signals import Excitation
    from ..model.system import PolynomialSystem

__all__ = ["AnalyticOFRF", "analytic_ofrf"]

# default relative tolerance of the series-convergence check (the output spectrum's own default)
_SERIES_TOL = 1e-6


class AnalyticOFRF(OFRF, source="analytic"):
    """An OFRF from the truncated Volterra series: valid where the series converges.

    Built by :func:`analytic_ofrf`; the constructor takes the arguments of
    :class:`~ofrf.surrogate.OFRF` (``source`` ``"analytic"``) and the
    convergence diagnostic. ``info`` holds ``order``, ``tol`` (the
    convergence tolerance) and ``min_order`` (the largest degree of the
    model's nonlinear terms).

    Parameters
    ----------
    convergence
        Series convergence at ``defaults`` (``None``: not computed).
    **kwargs
        The keyword arguments of :class:`~ofrf.surrogate.OFRF`.
    """

    def __init__(self, *, convergence: SeriesConvergence | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.convergence = convergence

    def _converges(self, contrib: np.ndarray) -> np.ndarray:
        """Where the series with per-order contributions ``contrib (*shape, N)`` converges, ``shape``."""
        if self.status is Status.ILL_CONDITIONED:  # every coefficient is unreliable
            return np.zeros(contrib.shape[:-1], dtype=bool)
        flat = contrib.reshape(-1, contrib.shape[-1])
        conv = series_convergence(np.abs(flat), np.abs(flat.sum(axis=1)),
                                  tol=float(self.info.get("tol", _SERIES_TOL)), min_order=self.info.get("min_order"))
        return (np.asarray(conv.status, dtype=object) == Status.CONVERGED).reshape(contrib.shape[:-1])

    def _valid(self, vals: list[np.ndarray]) -> np.ndarray:
        return self._converges(self._by_order(vals))

    def _value(self, vals: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        contrib = self._by_order(vals)  # the value is the sum of the orders the check judges
        return contrib.sum(axis=-1), self._converges(contrib)

    def check(self, **values: Any) -> SeriesConvergence:
        """Convergence of the truncated series at parameter values (flattened batch).

        Parameters
        ----------
        **values
            Parameter name → value (scalars or arrays, broadcast together); parameters not given take
            :attr:`defaults`.
        """
        contrib = self.by_order(**values)
        N = contrib.shape[-1]
        flat = contrib.reshape(-1, N)
        return series_convergence(np.abs(flat), np.abs(flat.sum(axis=1)), tol=float(self.info.get("tol", _SERIES_TOL)),
                                  min_order=self.info.get("min_order"))


def analytic_ofrf(system: PolynomialSystem, excitation: Excitation, *, params: Sequence[str] | None = None,
                  order: int = 7, output: str | None = None, harmonic: int = 1,
                  tol: float = _SERIES_TOL) -> AnalyticOFRF:
    """The OFRF from the Volterra series, exactly, to a truncation order.

    Parameters
    ----------
    system
        The model.
    excitation
        One excitation point (scalar amplitude and frequency).
    params
        Nonlinear parameters ``θ`` (default: every parameter of the
        nonlinear terms).
    order
        Truncation order ``N`` of the Volterra series.
    output
        Output name (default: the model's first output).
    harmonic
        Harmonic of the fundamental (1 = fundamental, 0 = mean).
    tol
        Relative tolerance of the convergence check.

    Returns
    -------
    AnalyticOFRF
        With ``status`` ``converged`` or ``diverging`` at the model's
        parameter values (see :meth:`AnalyticOFRF.check` for other values).

    Raises
    ------
    ModelError
        For a batch of excitation points, a parameter outside the nonlinear
        terms or a negative harmonic.
    """
    harmonic = as_int(harmonic, "harmonic", ModelError, minimum=0)
    if params is None:
        params = default_polynomial_parameters(system)
    output = system.output(output).name
    spec = output_spectrum(system, excitation, order=order, outputs=[output], params=params, tol=tol)
    if spec.size != 1:
        raise ModelError(f"analytic_ofrf needs one excitation point, got {spec.size} (loop over the batch)")
    terms = [OFRFTerm(m, c, n) for m, c, n in spec.polynomial(output, harmonic=harmonic)]
    if not terms:
        terms = [OFRFTerm((0,) * len(spec.params), 0j, 1)]
    defaults = dict(zip(spec.params, spec.param_values[:, 0]))
    min_order = system.max_degree if system.terms else None
    obj = AnalyticOFRF(params=spec.params, terms=terms, output=output, harmonic=harmonic,
                       frequency=float(spec.frequency[0]), source="analytic", defaults=defaults,
                       status=Status.CONVERGED, message="",
                       info={"order": int(order), "tol": float(tol), "min_order": min_order})
    conv = obj.check()
    obj.convergence = conv
    obj.status = conv.status[0]
    obj.message = conv.message[0]
    if spec.status[0] == Status.ILL_CONDITIONED:  # a singular L(jΩ) makes every coefficient unreliable
        obj.status, obj.message = Status.ILL_CONDITIONED, spec.message[0]
    return obj
