"""Suspension components: damper and spring characteristics, fits to published curves, realisability, export."""

from .characteristics import AsymmetricDamper, PiecewiseLinearDamper, ProgressiveSpring, TableDamper, check_curve
from .damper import PolynomialDamper, quarter_car_with
from .fitting import (
    EBERHARD_CURVE,
    THESIS_CALIBRATION,
    AxisCalibration,
    FitReport,
    compare_orders,
    fit_damper,
    read_curve,
)
from .io import read_spline, write_csv, write_spline
from .realisability import (
    Check,
    check_all,
    dissipative,
    force_limit,
    monotone,
    power_limit,
)

__all__ = [
    "PolynomialDamper",
    "quarter_car_with",
    "AsymmetricDamper",
    "PiecewiseLinearDamper",
    "TableDamper",
    "ProgressiveSpring",
    "check_curve",
    "AxisCalibration",
    "THESIS_CALIBRATION",
    "EBERHARD_CURVE",
    "read_curve",
    "fit_damper",
    "compare_orders",
    "FitReport",
    "Check",
    "dissipative",
    "monotone",
    "force_limit",
    "power_limit",
    "check_all",
    "write_csv",
    "write_spline",
    "read_spline",
]
