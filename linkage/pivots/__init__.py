"""Pivot placement: torque maps, sensitivity maps, feasible regions and their plots.

:mod:`linkage.pivots.maps` computes the maps, :mod:`linkage.pivots.regions`
builds the shapely regions a pivot may lie in, and :mod:`linkage.pivots.plot`
draws both (imported on demand: it needs matplotlib).
"""

from .maps import (CHUNK, METRICS, TORQUE_FIELDS, DriveState, PivotTorque, SensitivityMap, TorqueMap, ZeroLine,
                   drive_state, moved_bike, pivot_torque, sensitivity_map, single_pivot_axle, torque_map)

__all__ = ["CHUNK", "METRICS", "TORQUE_FIELDS", "DriveState", "ZeroLine", "PivotTorque", "TorqueMap",
           "SensitivityMap", "drive_state", "pivot_torque", "torque_map", "single_pivot_axle", "sensitivity_map",
           "moved_bike"]
