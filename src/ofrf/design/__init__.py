"""Design: minimise an output harmonic over a box on an OFRF surrogate, verified by the solvers."""

from .optimizer import DesignResult, optimize, steepest_descent

__all__ = ["DesignResult", "optimize", "steepest_descent"]
