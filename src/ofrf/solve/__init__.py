"""Periodic steady states: harmonic balance, time domain, sweeps."""

from ._backend import kernel_tier as kernel_tier
from ._chunked import steady_state_chunked as steady_state_chunked
from .api import steady_state as steady_state
from .harmonic_balance import HarmonicBalance as HarmonicBalance
from .method import RawSolution as RawSolution
from .method import SteadyStateMethod as SteadyStateMethod
from .result import SteadyState as SteadyState
from .time_domain import TimeDomain as TimeDomain

__all__ = ["HarmonicBalance", "RawSolution", "SteadyState", "SteadyStateMethod", "TimeDomain", "kernel_tier",
           "steady_state", "steady_state_chunked"]
