"""Design: minimise an output harmonic over a box on an OFRF surrogate, verified by the solvers."""

from .optimizer import DesignResult, optimize, optimize_conditions, steepest_descent

__all__ = ["DesignResult", "optimize", "optimize_conditions", "steepest_descent"]
