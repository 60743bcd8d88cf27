"""linkage: planar linkage kinematics and pivot analysis for bicycle rear suspensions.

Data flows one way: bike file -> :class:`Bike` -> :func:`solve` (positions
over the stroke) -> :func:`analyze` (curves) -> outputs (table, JSON, CSV,
plot, viewer).  Units: mm, degrees, N, N*m, %.  Coordinates: BB origin, x
towards the front wheel, y up, drive side in view.
"""

from __future__ import annotations

__version__ = "0.1.0"

import importlib

from . import examples
from .analysis import CURVE_NAMES, Analysis, Curves, analyze
from .bike import Bike, Body, Drivetrain, Shock, Wheels
from .errors import AssemblyError, BikeFileError, GeometryError, LinkageError, UsageError
from .kinematics.solution import BatchSolution, Solution
from .kinematics.solver import solve, solve_batch
from .bikefile import load_bike

#: Names served lazily, so ``import linkage`` stays light (scipy.optimize is imported on first use).
_LAZY = {"optimize": "synthesis", "sweep": "synthesis", "loads": "statics", "tolerance": "tolerances"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'linkage' has no attribute {name!r}")


__all__ = [
    "__version__", "examples", "Analysis", "Curves", "CURVE_NAMES", "analyze", "Bike", "Body", "Drivetrain",
    "Shock", "Wheels", "load_bike", "Solution", "BatchSolution", "solve", "solve_batch", "LinkageError",
    "BikeFileError", "GeometryError", "AssemblyError", "UsageError", "optimize", "sweep", "loads", "tolerance",
]
