"""What every pivot map shares: the metric and field units, and the grid axes and outputs of a map result.

:mod:`linkage.pivots.torque` maps the torque of the pedalling forces about
candidate single pivots; :mod:`linkage.pivots.sensitivity` moves one point of
any layout over a grid; both return results built on :class:`MapOutputs`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..fileio import atomic_write_text
from ..geometry import GEOMETRY_NAMES, UNITS
from ..options import OutputFormat
from . import output
from .output import TORQUE_FIELDS, json_dict

__all__ = ["METRICS", "TORQUE_FIELDS", "CHUNK", "MapOutputs", "sensitivity_metrics"]

#: Sensitivity-map metrics of every bike and their units.
METRICS = {"anti_squat": "%", "anti_rise": "%", "leverage_ratio": "", "progression": "%", "kickback_end": "deg",
           "travel": "mm"}


def sensitivity_metrics(bike) -> dict[str, str]:
    """The sensitivity-map metrics of ``bike`` and their units.

    :data:`METRICS`, then, for a bike with ``[geometry]``, every geometry
    curve of :data:`linkage.geometry.GEOMETRY_NAMES` (``bb_height``,
    ``head_angle``, ``reach``, ...) at the map's state, in the pitch attitude
    at the fork's compression.
    """
    if getattr(bike, "geometry", None) is None:
        return dict(METRICS)
    return {**METRICS, **{name: UNITS[name] for name in GEOMETRY_NAMES}}


#: Candidates a sensitivity map solves per call of solve_batch (it chunks further inside);
#: the progress bar advances by this much.
CHUNK = 2048


class MapOutputs:
    """Grid axes of a map result (``x`` (NX,) and ``y`` (NY,) in mm) and its outputs."""

    # fields of the map classes that use it
    grid: Any
    state: Any
    point: str
    metric: str
    metrics: dict
    stroke: float

    @property
    def x(self) -> np.ndarray:
        """Grid x (NX,), mm."""
        return self.grid.x

    @property
    def y(self) -> np.ndarray:
        """Grid y (NY,), mm."""
        return self.grid.y

    @property
    def units(self) -> dict[str, str]:
        """Unit of every field."""
        if hasattr(self, "zero_line"):
            return dict(TORQUE_FIELDS)
        return {k: METRICS[k] if k in METRICS else UNITS[k] for k in self.metrics}

    def to_json_dict(self, *, choice=None) -> dict:
        """The JSON document of ``linkage pivots`` (NaN as None).

        ``choice`` (a :class:`~linkage.pivots.candidates.Choice`) adds ``best``.
        """
        return json_dict(self, choice)

    def to_json(self, *, choice=None) -> str:
        """:meth:`to_json_dict` as one line of JSON."""
        return output.to_json(self, choice)

    def to_csv(self) -> str:
        """One row per grid node: x, y and every field; undefined values empty."""
        return output.to_csv(self)

    def to_table(self, *, choice=None) -> str:
        """A readable summary: state, grid, zero line, field ranges and the best candidate of ``choice``."""
        return output.to_table(self, choice)

    def write(self, path, *, format: str = "json", choice=None):
        """Write JSON, CSV or the table to ``path`` atomically."""
        OutputFormat.parse(format, what="format")
        text = self.to_csv() if format == "csv" else getattr(self, f"to_{format}")(choice=choice)
        return atomic_write_text(path, text)

    def __repr__(self) -> str:
        x0, x1, y0, y1 = self.grid.bounds
        ny, nx = self.grid.shape
        what = "state" if hasattr(self, "zero_line") else f"{self.metric} of {self.point!r}"
        st = self.state.stroke if hasattr(self, "zero_line") else self.stroke
        return (f"{type(self).__name__}({what}, {nx} x {ny} nodes over x {x0:g}..{x1:g}, y {y0:g}..{y1:g} mm, "
                f"stroke {st:.1f} mm)")
