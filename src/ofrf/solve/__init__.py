"""Periodic steady states: harmonic balance, time domain, sweeps."""

from ._backend import kernel_tier as kernel_tier
from .api import steady_state as steady_state
from .harmonic_balance import HarmonicBalance as HarmonicBalance
from .method import RawSolution as RawSolution
from .method import SteadyStateMethod as SteadyStateMethod
from .result import SteadyState as SteadyState
from .time_domain import TimeDomain as TimeDomain

__all__ = ["HarmonicBalance", "RawSolution", "SteadyState", "SteadyStateMethod", "TimeDomain", "kernel_tier",
           "steady_state"]
