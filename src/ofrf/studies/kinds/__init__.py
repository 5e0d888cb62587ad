"""The built-in step kinds of study files (importing this package registers them)."""

from .analysis import (
    ContinuationStep,
    GfrfStep,
    OfrfStep,
    SteadyStateStep,
    SweepStep,
    TransmissibilityStep,
    axis_values,
)
from .components import DamperFitStep, RealisabilityMapStep, RealisabilityStep
from .design import (
    AmplitudeSweepStep,
    DesignStep,
    GridStep,
    HistoriesStep,
    PointsStep,
    PublishedStep,
    PublishedTable,
    SurfacesStep,
)
from .pareto import ParetoStep
from .vehicle import HandlingStep, RideStep, make_road

__all__ = [
    "AmplitudeSweepStep", "ContinuationStep", "DamperFitStep", "DesignStep", "GfrfStep", "GridStep", "HandlingStep",
    "HistoriesStep", "OfrfStep", "ParetoStep", "PointsStep", "PublishedStep", "PublishedTable", "RealisabilityMapStep",
    "RealisabilityStep", "RideStep", "SteadyStateStep", "SurfacesStep", "SweepStep", "TransmissibilityStep",
    "axis_values", "make_road",
]
