"""Design: minimise an output harmonic over a box on an OFRF surrogate, verified by the solvers
(:mod:`~ofrf.design.optimizer`); Pareto fronts of ride metrics on fitted surrogates, verified by rides
(:mod:`~ofrf.design.pareto`)."""

from .optimizer import DesignResult, optimize, optimize_conditions, steepest_descent
from .pareto import MetricFit, Objective, ParetoPoint, ParetoResult, fit_metric, non_dominated, pareto

__all__ = ["DesignResult", "optimize", "optimize_conditions", "steepest_descent", "MetricFit", "Objective",
           "ParetoPoint", "ParetoResult", "fit_metric", "non_dominated", "pareto"]
