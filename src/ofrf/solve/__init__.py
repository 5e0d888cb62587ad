"""Periodic steady states: harmonic balance, time domain, sweeps."""

from .api import steady_state as steady_state
from .harmonic_balance import HarmonicBalance as HarmonicBalance
from .result import SteadyState as SteadyState
from .time_domain import TimeDomain as TimeDomain

__all__ = ["HarmonicBalance", "SteadyState", "TimeDomain", "steady_state"]
