"""The geometry report of ``linkage geometry``: the bike's geometry at top-out, sag and full travel.

:func:`geometry_table` solves the bike at three strokes and reads the
geometry curves of :mod:`linkage.geometry` in the pitch attitude;
:func:`sizes_table` sets every frame size side by side.  (The curves are a
stage of the curve pipeline; this report is an output built on it.)
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

from .curves import rear_curves, rear_state
from .errors import UsageError
from .fileio import json_safe
from .geometry import UNITS, fork_mode
from .jsonio import dumps
from .kinematics.solver import solve

__all__ = ["TABLE_ROWS", "COLUMNS", "GeometryTable", "geometry_table", "SizesTable", "sizes_table"]

#: Rows of :func:`geometry_table`, in order, with their labels.
TABLE_ROWS = (("wheel_travel", "rear wheel travel"), ("fork_compression", "fork compression"),
              ("head_angle", "head angle"), ("seat_angle", "seat angle (effective)"), ("bb_height", "BB height"),
              ("bb_drop", "BB drop"), ("wheelbase", "wheelbase"), ("reach", "reach"), ("stack", "stack"),
              ("trail", "trail"), ("front_centre", "front centre"), ("rear_centre", "rear centre"),
              ("chainstay", "chainstay (direct)"))

COLUMNS = ("top_out", "sag", "full", "per_10mm")
#: Unit of each quantity of :data:`TABLE_ROWS`.
ROW_UNITS = {"wheel_travel": "mm", **UNITS}


@dataclass(frozen=True)
class GeometryTable:
    """The geometry at top-out, at sag and at full travel, and its change per 10 mm of rear wheel travel.

    Attributes
    ----------
    bike : str
        The bike's name.
    fork : str
        Fork mode.
    fork_travel, fork_sag : float or None
        From ``[fork]`` (None without one).
    values : dict of str -> dict of str -> float
        ``values[row][column]`` for every row of :data:`TABLE_ROWS` and column
        of :data:`COLUMNS`; ``per_10mm`` = 10 (full - top_out) / total rear
        wheel travel, the mean rate over the travel.
    """

    bike: str
    fork: str
    fork_travel: float | None
    fork_sag: float | None
    values: dict

    def to_json_dict(self) -> dict:
        """The JSON document of ``linkage geometry --format json`` (NaN as None)."""
        return json_safe({"bike": self.bike, "fork": self.fork, "fork_travel": self.fork_travel,
                          "fork_sag": self.fork_sag, "units": {r: ROW_UNITS[r] for r, _ in TABLE_ROWS},
                          "columns": list(COLUMNS), "geometry": self.values})

    def to_json(self) -> str:
        """:meth:`to_json_dict` as JSON text, written by :func:`linkage.jsonio.dumps`."""
        return dumps(self.to_json_dict())

    def to_csv(self) -> str:
        """One row per quantity: name, unit and the four columns; undefined values empty."""
        return _csv(self.values, COLUMNS)

    def to_table(self) -> str:
        """The table as aligned text."""
        fork = "" if self.fork_travel is None or self.fork_sag is None else \
            f", fork {self.fork_travel:g} mm, sag {100 * self.fork_sag:g} %"
        lines = [f"{self.bike}  (fork mode {self.fork}{fork}; pitch attitude, ground frame)", "",
                 f"  {'rear suspension at':30} {'top-out':>9} {'sag':>9} {'full':>9}   {'per 10 mm travel':>16}"]
        for row, label in TABLE_ROWS:
            v = self.values[row]
            spec = ".2f" if ROW_UNITS[row] == "deg" else ".1f"
            cells = [format(v[c], spec) if math.isfinite(v[c]) else "n/a" for c in COLUMNS]
            per = cells[3] if row != "wheel_travel" else ""
            lines.append(f"  {label + ' (' + ROW_UNITS[row] + ')':30} {cells[0]:>9} {cells[1]:>9} {cells[2]:>9}   "
                         f"{per:>16}")
        return "\n".join(lines) + "\n"


def geometry_table(bike, *, fork: str | None = None) -> GeometryTable:
    """The magazine table of ``linkage geometry`` (see :class:`GeometryTable`).

    Raises
    ------
    UsageError
        When the bike has no ``[geometry]`` table, or for an unusable fork mode.
    """
    if bike.geometry is None:
        where = f"{bike.source}: " if bike.source else ""
        raise UsageError(f"{where}no [geometry] table: give head_tube = [top, bottom] and saddle "
                         "to measure the geometry")
    mode = fork_mode(bike, fork)
    sol = solve(bike, [0.0, bike.shock.sag_stroke, bike.shock.stroke])
    state = rear_state(bike, sol, fork=mode)
    c = rear_curves(bike, state, gear=bike.gear(None), attitude="pitch")
    travel = float(c.wheel_travel[2])
    values = {}
    for row, _ in TABLE_ROWS:
        v = c[row]
        values[row] = {"top_out": float(v[0]), "sag": float(v[1]), "full": float(v[2]),
                       "per_10mm": float(10.0 * (v[2] - v[0]) / travel) if travel else math.nan}
    values["wheel_travel"]["per_10mm"] = math.nan
    return GeometryTable(bike.name, mode, None if bike.fork is None else bike.fork.travel,
                         None if bike.fork is None else bike.fork.sag, values)


@dataclass(frozen=True)
class SizesTable:
    """The geometry of every frame size side by side (``linkage geometry --sizes``).

    Attributes
    ----------
    bike : str
        The bike file's name (of its first size).
    fork : str
        Fork mode.
    sizes : tuple of str
        The size names, in file order.
    values : dict of str -> dict of str -> float
        ``values[row][size]``: each row of :data:`TABLE_ROWS` at rear
        top-out (the chart's attitude when the fork mode is ``top``).
    """

    bike: str
    fork: str
    sizes: tuple[str, ...]
    values: dict

    def to_json_dict(self) -> dict:
        """The JSON document of ``linkage geometry --sizes --format json`` (NaN as None)."""
        return json_safe({"bike": self.bike, "fork": self.fork, "sizes": list(self.sizes),
                          "units": {r: ROW_UNITS[r] for r, _ in TABLE_ROWS}, "geometry": self.values})

    def to_json(self) -> str:
        """:meth:`to_json_dict` as JSON text."""
        return dumps(self.to_json_dict())

    def to_csv(self) -> str:
        """One row per quantity: name, unit and one column per size."""
        return _csv(self.values, self.sizes)

    def to_table(self) -> str:
        """The sizes as aligned text columns."""
        width = max(9, *(len(s) + 1 for s in self.sizes))
        lines = [f"{self.bike}  (every size at rear top-out, fork mode {self.fork}; pitch attitude, ground frame)",
                 "", f"  {'size':30} " + " ".join(f"{s:>{width}}" for s in self.sizes)]
        for row, label in TABLE_ROWS:
            if row == "wheel_travel":
                continue
            spec = ".2f" if ROW_UNITS[row] == "deg" else ".1f"
            cells = [format(self.values[row][s], spec) if math.isfinite(self.values[row][s]) else "n/a"
                     for s in self.sizes]
            lines.append(f"  {label + ' (' + ROW_UNITS[row] + ')':30} " + " ".join(f"{c:>{width}}" for c in cells))
        return "\n".join(lines) + "\n"


def sizes_table(bikes, *, fork: str | None = None) -> SizesTable:
    """Every size's geometry at rear top-out (see :class:`SizesTable`).

    Parameters
    ----------
    bikes : mapping of str -> Bike
        The sizes, e.g. from :func:`linkage.bikefile.load_sizes`.
    fork : str, optional
        Fork mode (see :func:`fork_mode`; the default of the first size).
    """
    tables = {name: geometry_table(b, fork=fork) for name, b in bikes.items()}
    first = next(iter(tables.values()))
    values = {row: {name: t.values[row]["top_out"] for name, t in tables.items()} for row, _ in TABLE_ROWS}
    base = next(iter(bikes.values())).name
    return SizesTable(base.rsplit(", size ", 1)[0], first.fork, tuple(bikes), values)


def _csv(values: dict, columns) -> str:
    """The CSV of a geometry table: one row per quantity of :data:`TABLE_ROWS`.

    Each row is the name, the unit, then ``values[quantity][c]`` for each column ``c`` (undefined values empty).
    """
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["quantity", "unit", *columns])
    for row, _ in TABLE_ROWS:
        writer.writerow([row, ROW_UNITS[row], *("" if not math.isfinite(values[row][c]) else repr(float(values[row][c]))
                                                for c in columns)])
    return buf.getvalue()
