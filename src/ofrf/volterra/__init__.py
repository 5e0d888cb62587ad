"""Volterra-series analysis of polynomial systems.

* :func:`gfrf` — symmetrised GFRFs ``H_n(jω_1, …, jω_n)`` of any order at any
  frequency tuple, as exact polynomials of the nonlinear parameters;
* :func:`output_spectrum` — the output spectrum of a (multi)tone input up to
  order ``N``, every harmonic, with a convergence diagnostic;
* :func:`parametric_characteristics` — the monomials each order contributes;
* :func:`analytic_ofrf` — the output spectrum as an explicit polynomial, an
  :class:`AnalyticOFRF` (a surrogate of :mod:`ofrf.surrogate`; :class:`OFRF`
  and :class:`OFRFTerm` are re-exported from there);
* :func:`gfrf_symbolic` — sympy expressions of low-order GFRFs for display.
"""

from ..surrogate import OFRF, OFRFTerm
from .characteristics import ParametricCharacteristics, parametric_characteristics
from .convergence import SeriesConvergence, series_convergence
from .gfrfs import GFRF, gfrf
from .ofrf import AnalyticOFRF, analytic_ofrf
from .spectrum import OutputSpectrum, output_spectrum
from .symbolic import frequency_symbols, gfrf_symbolic

__all__ = [
    "GFRF",
    "OFRF",
    "AnalyticOFRF",
    "OFRFTerm",
    "OutputSpectrum",
    "ParametricCharacteristics",
    "SeriesConvergence",
    "analytic_ofrf",
    "frequency_symbols",
    "gfrf",
    "gfrf_symbolic",
    "output_spectrum",
    "parametric_characteristics",
    "series_convergence",
]
