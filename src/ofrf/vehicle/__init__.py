"""Vehicle models, roads, tyres and ride metrics (thesis chapter 4).

- :mod:`~ofrf.vehicle.models`: quarter, half and full car as ordinary :class:`~ofrf.model.PolynomialSystem`
  objects (harmonic balance, time domain, sweeps, GFRFs and OFRF fitting all work on them);
- :mod:`~ofrf.vehicle.roads`: the Adams sine road (.rdf), ISO 8608 random roads, measured profiles (CSV),
  bumps, speed profiles;
- :mod:`~ofrf.vehicle.ride`: rides over a road with unilateral tyre contact (lift-off), ride metrics;
- :mod:`~ofrf.vehicle.comfort`: ISO 2631-1 Wk/Wd and BS 6841 Wb weightings, weighted RMS, VDV, crest factor;
- :mod:`~ofrf.vehicle.tyre`: the Fiala tyre (.tir) and its lateral force;
- :mod:`~ofrf.vehicle.handling`: a yaw–roll car on Fiala tyres with load transfer: steady circular test
  (understeer gradient, characteristic speed) and step steer (where the dampers show);
- :mod:`~ofrf.vehicle.frequency`: a car at constant speed on a sine road as a one-input model; a quarter car
  whose tyre cannot pull, for harmonic balance.
"""

from .comfort import WEIGHTINGS, Weighting, crest_factor, vdv, weight_signal, weighted_rms, weighting_response
from .frequency import sine_road_excitation, unilateral_tyre
from .handling import HandlingModel, handling_model, steady_circle, steady_turn, step_steer
from .models import CORNERS, VehicleGeometry, full_car, half_car, modal_frequencies, quarter_car_2dof
from .ride import RideCase, RideResult, simulate_ride, simulate_rides, static_wheel_loads
from .roads import (
           THESIS_ROAD,
           Bump,
           ProfileRoad,
           RandomRoad,
           SineRoad,
           SpeedProfile,
           iso8608_psd,
           iso8608_road,
           read_rdf,
           read_road_csv,
           wheel_inputs,
)
from .tyre import THESIS_TYRE, FialaTyre, read_tir

__all__ = ["CORNERS", "VehicleGeometry", "quarter_car_2dof", "half_car", "full_car", "modal_frequencies",
           "Weighting", "WEIGHTINGS", "weighting_response", "weight_signal", "weighted_rms", "vdv", "crest_factor",
           "RideCase", "RideResult", "simulate_ride", "simulate_rides", "static_wheel_loads", "SineRoad",
           "RandomRoad", "ProfileRoad", "Bump", "SpeedProfile",
           "iso8608_psd", "iso8608_road", "read_rdf", "read_road_csv", "wheel_inputs", "FialaTyre", "read_tir",
           "THESIS_ROAD", "THESIS_TYRE", "HandlingModel", "handling_model", "steady_circle", "steady_turn",
           "step_steer", "sine_road_excitation", "unilateral_tyre"]
