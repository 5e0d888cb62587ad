"""ofrf — nonlinear frequency-domain analysis and design of vehicle suspensions.

The public names are re-exported here lazily, so that ``import ofrf`` (and the
command-line interface) start fast; the numerical modules load on first use.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "OfrfError": "ofrf.errors",
    "Status": "ofrf.status",
    "PolynomialSystem": "ofrf.model",
    "Parameter": "ofrf.model",
    "Input": "ofrf.model",
    "Output": "ofrf.model",
    "Term": "ofrf.model",
    "Coordinate": "ofrf.model",
    "parse_expression": "ofrf.model",
    "sdof_nondimensional": "ofrf.model",
    "quarter_car_1dof": "ofrf.model",
    "load_model": "ofrf.files",
    "save_model": "ofrf.files",
    "Sine": "ofrf.excitation",
    "BaseSine": "ofrf.excitation",
    "Multitone": "ofrf.excitation",
    "steady_state": "ofrf.solve",
    "SteadyState": "ofrf.solve",
    "HarmonicBalance": "ofrf.solve",
    "TimeDomain": "ofrf.solve",
    "sweep": "ofrf.solve.sweep",
    "gfrf": "ofrf.volterra",
    "output_spectrum": "ofrf.volterra",
    "parametric_characteristics": "ofrf.volterra",
    "analytic_ofrf": "ofrf.volterra",
    # (the class lives in ofrf.surrogate; loaded through its analytic producer so analytic JSON reads back)
    "OFRF": "ofrf.volterra",
    "OFRFTerm": "ofrf.surrogate",
    "PiecewiseOFRF": "ofrf.surrogate",
    "FitValidation": "ofrf.surrogate",
    "fit_ofrf": "ofrf.ofrf_fit",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'ofrf' has no attribute {name!r}") from None
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
