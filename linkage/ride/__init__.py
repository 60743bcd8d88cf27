"""Ride: springs and dampers, the bike-rider vibration model, roads, comfort.

Spring and damper sizing through the linkage, a bike-rider vibration model,
road inputs, ISO 2631-1 comfort and response surfaces.

Sources: the vibration model and the rear spring/damper sizing are those of
Bereket Tesfaye and Gudeta Berhanu, "Design of a bicycle rear suspension
system", engineering design report (undated); the response surfaces follow
BU Yan, HUANG Tian, XIANG Zhongxia, WU Xiaofan, CHEN Chun, "Optimal Design
of Mountain Bicycle Based on Biomechanics", Transactions of Tianjin
University 16 (2010) 45-49, doi:10.1007/s12209-010-0009-2.

Modules
-------
:mod:`~linkage.ride.spring`
    Leverage curve, coil and air springs, wheel force and rate, mass split.
:mod:`~linkage.ride.sizing`
    Coil/air sizing for a sag, damping, and the reproduction of Tesfaye &
    Berhanu's K4/C4.
:mod:`~linkage.ride.model`
    The five-coordinate Lagrange model (run time uses the generated numpy
    code in :mod:`~linkage.ride._generated_model`).
:mod:`~linkage.ride.derive`, :mod:`~linkage.ride.generate`
    Its sympy derivation, and the code generation that writes and checks
    the generated module (``python -m linkage.ride``).
:mod:`~linkage.ride.roads`
    Sine, bump and ISO 8608 roads.
:mod:`~linkage.ride.response`, :mod:`~linkage.ride.nonlinear`
    Linear and nonlinear time response (the nonlinear rear suspension along
    the linkage, end stops, tyre lift-off).
:mod:`~linkage.ride.frequency`
    Frequency response, critical speeds of a sine road.
:mod:`~linkage.ride.comfort`
    ISO 2631-1 comfort of a ride at the saddle and the handlebar.
:mod:`~linkage.ride.iso2631`
    Wk/Wd weightings, a_w, VDV, crest factor, comfort wording.
:mod:`~linkage.ride.response_surface`
    Quadratic response surfaces and constrained optima (Bu et al. 2010).
:mod:`~linkage.ride.setup`
    From a bike to a sized suspension and a model (:func:`from_bike`).

sympy and matplotlib are imported only when a model is derived or a figure
drawn.
"""

from __future__ import annotations

from .iso2631 import ComfortResult, comfort_reaction, evaluate, weight, weighting_magnitude
from .model import COORDINATES, Modes, RideGeometry, RideModel, build_model
from .params import DEFAULTS, RideParameters, parameters_from_section
from .comfort import RideComfort, ride_comfort
from .frequency import CriticalSpeeds, FrequencyResponse, critical_speeds, frequency_response
from .response import RearSuspension, TimeResponse, simulate
from .response_surface import (ResponseSurface, fit_response_surface, minimise_direct, minimise_surface,
                               bu2010_equation_5, bu2010_equation_6, study)
from .result import run_ride
from .roads import BumpRoad, ISO8608Road, RoadInput, SineRoad, parse_road, road_input
from .setup import AirSpec, RideSetup, from_bike, ride_setup
from .sizing import size_air, size_coil, size_damper, tesfaye_rear_sizing
from .spring import AirSpring, CoilSpring, LeverageCurve, mass_split, wheel_rate

__all__ = [
    "ComfortResult", "comfort_reaction", "evaluate", "weight", "weighting_magnitude",
    "COORDINATES", "Modes", "RideGeometry", "RideModel", "build_model",
    "DEFAULTS", "RideParameters", "parameters_from_section",
    "CriticalSpeeds", "FrequencyResponse", "RearSuspension", "RideComfort", "TimeResponse", "critical_speeds",
    "frequency_response", "ride_comfort", "simulate",
    "ResponseSurface", "fit_response_surface", "minimise_direct", "minimise_surface", "bu2010_equation_5",
    "bu2010_equation_6", "study",
    "BumpRoad", "ISO8608Road", "RoadInput", "SineRoad", "parse_road", "road_input",
    "AirSpec", "RideSetup", "from_bike", "ride_setup",
    "AirSpring", "CoilSpring", "LeverageCurve", "mass_split", "tesfaye_rear_sizing", "size_air", "size_coil",
    "size_damper", "wheel_rate", "ride",
]


def ride(setup: RideSetup, road, *, speed: float, duration: float = 10.0, fs: float = 1000.0,
         nonlinear: bool = True, discard: float | None = None, frequencies=None):
    """Simulate a ride of a :class:`RideSetup` and evaluate it (see :class:`RideResult`)."""
    return run_ride(setup, road, speed=speed, duration=duration, fs=fs, nonlinear=nonlinear, discard=discard,
                    frequencies=frequencies)
