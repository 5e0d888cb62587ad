"""Vehicle models and ride metrics (thesis chapter 4): quarter, half and full car; ISO 2631-1 weighting, VDV.

:mod:`ofrf.vehicle.models` builds the ride models as ordinary
:class:`~ofrf.model.PolynomialSystem` objects, so harmonic balance, the time
domain, sweeps, GFRFs and OFRF fitting all work on them;
:mod:`ofrf.vehicle.comfort` weights accelerations as ISO 2631-1 (Wk, Wd) and
BS 6841 (Wb) prescribe and computes RMS, VDV and crest factors.
"""

from .comfort import WEIGHTINGS, Weighting, crest_factor, vdv, weight_signal, weighted_rms, weighting_response
from .models import CORNERS, VehicleGeometry, full_car, half_car, modal_frequencies, quarter_car_2dof

__all__ = ["CORNERS", "VehicleGeometry", "quarter_car_2dof", "half_car", "full_car", "modal_frequencies",
           "Weighting", "WEIGHTINGS", "weighting_response", "weight_signal", "weighted_rms", "vdv", "crest_factor"]
