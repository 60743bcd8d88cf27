"""Pivot placement: torque maps, sensitivity maps, feasible regions and their plots.

:mod:`linkage.pivots.torque` maps the torque of the pedalling forces about
candidate pivots, :mod:`linkage.pivots.sensitivity` moves one point of any
layout over a grid (both share :mod:`linkage.pivots.maps`; their outputs are
written by :mod:`linkage.pivots.output`), :mod:`linkage.pivots.regions`
builds the shapely regions a pivot may lie in and grids over them,
:mod:`linkage.pivots.candidates` picks the best candidate of a map, and
:mod:`linkage.pivots.plot` draws them (imported on demand: it needs
matplotlib).
"""

from .maps import CHUNK, METRICS, TORQUE_FIELDS
from .sensitivity import SensitivityMap, moved_bike, sensitivity_map
from .torque import (DriveState, PivotTorque, TorqueMap, ZeroLine, drive_state, pivot_torque, single_pivot_axle,
                     torque_map)

__all__ = ["CHUNK", "METRICS", "TORQUE_FIELDS", "DriveState", "ZeroLine", "PivotTorque", "TorqueMap",
           "SensitivityMap", "drive_state", "pivot_torque", "torque_map", "single_pivot_axle", "sensitivity_map",
           "moved_bike"]
