"""The numerical OFRF: designs of experiments, bases, scaled least squares, subsections, validation.

:func:`fit_ofrf` produces the surrogates of :mod:`ofrf.surrogate`; :class:`PiecewiseOFRF` and
:class:`FitValidation` are re-exported from there.
"""

from ..surrogate import FitValidation, PiecewiseOFRF
from .basis import Basis, characteristic_basis, regression_matrix, total_degree_basis
from .doe import design_points
from .fit import fit_ofrf

__all__ = [
    "Basis",
    "characteristic_basis",
    "total_degree_basis",
    "regression_matrix",
    "design_points",
    "FitValidation",
    "PiecewiseOFRF",
    "fit_ofrf",
]
