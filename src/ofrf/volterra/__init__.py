"""Volterra-series analysis of polynomial systems.

* :func:`gfrf` — symmetrised GFRFs ``H_n(jω_1, …, jω_n)`` of any order at any
  frequency tuple, as exact polynomials of the nonlinear parameters;
* :func:`output_spectrum` — the output spectrum of a (multi)tone input up to
  order ``N``, every harmonic, with a convergence diagnostic;
* :func:`parametric_characteristics` — the monomials each order contributes;
* :class:`OFRF` — the output spectrum as an explicit polynomial
  (:meth:`OFRF.analytic`);
* :func:`gfrf_symbolic` — sympy expressions of low-order GFRFs for display.
"""

from .characteristics import ParametricCharacteristics, parametric_characteristics
from .convergence import SeriesConvergence, series_convergence
from .gfrfs import GFRF, gfrf
from .ofrf import OFRF, OFRFTerm
from .spectrum import OutputSpectrum, output_spectrum
from .symbolic import frequency_symbols, gfrf_symbolic

__all__ = [
    "GFRF",
    "OFRF",
    "OFRFTerm",
    "OutputSpectrum",
    "ParametricCharacteristics",
    "SeriesConvergence",
    "frequency_symbols",
    "gfrf",
    "gfrf_symbolic",
    "output_spectrum",
    "parametric_characteristics",
    "series_convergence",
]
