"""Regions where a pivot may go, and grids over them.

Regions are shapely geometries in frame coordinates (mm, BB origin, x
forwards, y up):

* :func:`rectangle` and :func:`polygon` (vertices from code),
  :func:`load_region` (a polygon file: JSON, TOML or CSV) and
  :func:`region_from_bike` (a ``[regions.NAME]`` table of the bike file);
* :func:`feasible_region`: the set of pivot locations allowed by ranges of
  link lengths, the intersection of annuli around the points the pivot links
  to, minus keep-out polygons such as :func:`tyre_envelope`, the area the
  rear tyre sweeps over the travel.

:class:`Grid` samples a rectangle (optionally masked by a region) for the
maps of :mod:`linkage.pivots.torque` and :mod:`linkage.pivots.sensitivity`.
:mod:`linkage.pivots.candidates` builds the region and grid of candidates
from the options of a command, and picks the best candidate of a map.

A ``[regions.NAME]`` table of a bike file may hold any of::

    [regions.horst_pivot]
    polygon = [[-420, -20], [-340, -20], [-340, 60], [-420, 60]]  # within this polygon
    lengths = { main_pivot = [360, 420], rear_axle = [30, 80] }    # link-length ranges (mm)
    keep_out = [[[-450, -40], [-430, -40], [-430, 0]]]             # polygons to exclude
    tyre_clearance = 10.0                                          # exclude the tyre's swept area + 10 mm

and the region is their intersection (minus the keep-outs).
"""

from __future__ import annotations

import csv
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import UsageError
from ..fileio import loads_nested, read_text
from ..kinematics.solver import solve
from ..options import BOUNDS
from ..sanity import COORDINATE_BOUND

__all__ = ["MAX_GRID", "MAX_VERTICES", "DEFAULT_TORQUE_GRID",
           "Grid", "make_grid", "grid_over", "rectangle", "polygon", "annulus",
           "load_region", "region_from_bike", "feasible_region", "tyre_envelope"]

#: Largest number of grid nodes along one axis.
MAX_GRID = BOUNDS["grid"].hi
#: Most vertices a region polygon may have (its checks are O(n log n); 100 000 take about a second).
MAX_VERTICES = 100_000
#: Segments per quarter circle used for the annuli of :func:`feasible_region`.
QUAD_SEGS = 64
#: Default torque-map grid: a 500 mm square around the BB (XMIN XMAX YMIN YMAX NX NY).
DEFAULT_TORQUE_GRID = (-200.0, 300.0, -100.0, 400.0, 101, 101)
#: Default sensitivity-map grid: the moved point +- this (mm), nodes per side.
DEFAULT_MOVE_HALF, DEFAULT_MOVE_NODES = 40.0, 41
#: Nodes per side of a grid laid over a region's bounding box (torque map, sensitivity map).
DEFAULT_REGION_NODES_TORQUE, DEFAULT_REGION_NODES_MOVE = 101, 41


# --------------------------------------------------------------------- grids
@dataclass(frozen=True)
class Grid:
    """A rectangular grid of candidate points, optionally masked by a region.

    Attributes
    ----------
    x : ndarray, shape (NX,)
        Node x coordinates (mm), increasing.
    y : ndarray, shape (NY,)
        Node y coordinates (mm), increasing.
    inside : ndarray of bool, shape (NY, NX)
        Nodes inside the region (all True without one).
    region : shapely geometry or None
    """

    x: np.ndarray
    y: np.ndarray
    inside: np.ndarray
    region: Any = None

    @property
    def points(self) -> np.ndarray:
        """Node coordinates, shape (NY, NX, 2): ``points[j, i] = (x[i], y[j])``."""
        xx, yy = np.meshgrid(self.x, self.y)
        return np.stack([xx, yy], axis=-1)

    @property
    def shape(self) -> tuple[int, int]:
        """(NY, NX)."""
        return (self.y.size, self.x.size)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the nodes (mm)."""
        return float(self.x[0]), float(self.x[-1]), float(self.y[0]), float(self.y[-1])


_LO = BOUNDS["grid"].lo


def _count(value, what: str) -> int:
    if isinstance(value, bool):
        raise UsageError(f"grid {what} must be an integer from {_LO} to {MAX_GRID}, not {value!r}")
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"grid {what} must be an integer from {_LO} to {MAX_GRID}, not {value!r}") from None
    if not math.isfinite(f) or f != int(f) or not _LO <= int(f) <= MAX_GRID:
        shown = int(f) if math.isfinite(f) and f == int(f) else value
        raise UsageError(f"grid {what} must be an integer from {_LO} to {MAX_GRID}, not {shown}")
    return int(f)


def finite_number(value, what: str) -> float:
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{what} must be a number, not {value!r}") from None
    if not math.isfinite(f):
        raise UsageError(f"{what} must be finite, not {value!r}")
    return f


def make_grid(xmin, xmax, ymin, ymax, nx, ny, *, region=None) -> Grid:
    """An ``nx`` x ``ny`` grid from (xmin, ymin) to (xmax, ymax) (mm), masked by ``region``.

    Raises
    ------
    UsageError
        If a limit is not finite, ``xmin >= xmax`` or ``ymin >= ymax``, or
        ``nx``/``ny`` is not an integer from 2 to :data:`MAX_GRID`.

    Examples
    --------
    >>> from linkage.pivots.regions import make_grid
    >>> grid = make_grid(-420, -380, 0, 40, 5, 5)
    >>> grid.x.tolist()
    [-420.0, -410.0, -400.0, -390.0, -380.0]
    >>> grid.points.shape  # (ny, nx, xy)
    (5, 5, 2)
    """
    xmin, xmax = finite_number(xmin, "grid XMIN"), finite_number(xmax, "grid XMAX")
    ymin, ymax = finite_number(ymin, "grid YMIN"), finite_number(ymax, "grid YMAX")
    nx, ny = _count(nx, "NX"), _count(ny, "NY")
    if not xmin < xmax:
        raise UsageError(f"grid XMIN {xmin:g} must be less than XMAX {xmax:g}")
    if not ymin < ymax:
        raise UsageError(f"grid YMIN {ymin:g} must be less than YMAX {ymax:g}")
    x = np.linspace(xmin, xmax, nx)
    y = np.linspace(ymin, ymax, ny)
    if region is None:
        inside = np.ones((ny, nx), dtype=bool)
    else:
        import shapely

        region = check_region(region)
        xx, yy = np.meshgrid(x, y)
        inside = shapely.intersects_xy(region, xx, yy)  # boundary nodes count as inside
        if not inside.any():
            raise UsageError(f"no grid node lies inside the region (grid {xmin:g}..{xmax:g} x "
                             f"{ymin:g}..{ymax:g} mm, region bounds {_fmt_bounds(region)})")
    return Grid(x, y, inside, region)


def grid_over(region, nx: int = 41, ny: int = 41) -> Grid:
    """An ``nx`` x ``ny`` grid over the bounding box of ``region``, masked by it."""
    region = check_region(region)
    x0, y0, x1, y1 = region.bounds
    if not (x1 > x0 and y1 > y0):
        raise UsageError(f"region has no area (bounds {_fmt_bounds(region)})")
    return make_grid(x0, x1, y0, y1, nx, ny, region=region)


def _fmt_bounds(region) -> str:
    x0, y0, x1, y1 = region.bounds
    return f"x {x0:g}..{x1:g}, y {y0:g}..{y1:g} mm"


# ------------------------------------------------------------------- regions
def check_region(region, what: str = "region"):
    """Validate a shapely geometry as a region: polygonal, valid, non-empty, with area."""
    from shapely.geometry.base import BaseGeometry
    from shapely.validation import explain_validity

    if not isinstance(region, BaseGeometry):
        raise UsageError(f"{what} must be a shapely geometry, not {type(region).__name__}")
    if region.is_empty:
        raise UsageError(f"{what} is empty")
    if region.geom_type not in ("Polygon", "MultiPolygon", "GeometryCollection"):
        raise UsageError(f"{what} must be a polygon, not a {region.geom_type}")
    if not region.is_valid:
        raise UsageError(f"{what} is not a valid polygon ({explain_validity(region)})")
    if not region.area > 0.0:
        raise UsageError(f"{what} has no area")
    return region


def rectangle(xmin, xmax, ymin, ymax):
    """The rectangle ``xmin..xmax`` x ``ymin..ymax`` (mm) as a shapely Polygon."""
    from shapely.geometry import box

    xmin, xmax = finite_number(xmin, "rectangle XMIN"), finite_number(xmax, "rectangle XMAX")
    ymin, ymax = finite_number(ymin, "rectangle YMIN"), finite_number(ymax, "rectangle YMAX")
    if not (xmin < xmax and ymin < ymax):
        raise UsageError(f"rectangle {xmin:g}..{xmax:g} x {ymin:g}..{ymax:g} mm has no area")
    return box(xmin, ymin, xmax, ymax)


def polygon(vertices, *, what: str = "polygon"):
    """A validated shapely Polygon from vertices ``[[x, y], ...]`` (mm; at least 3, not closed or closed).

    Raises
    ------
    UsageError
        Fewer than 3 vertices, a vertex that is not two finite numbers, a
        self-intersecting outline, or no area.
    """
    from shapely.geometry import Polygon

    if isinstance(vertices, np.ndarray):
        vertices = vertices.tolist()
    if not isinstance(vertices, (list, tuple)):
        raise UsageError(f"{what} must be a list of [x, y] vertices")
    pts = []
    for k, v in enumerate(vertices):
        if (not isinstance(v, (list, tuple)) or len(v) != 2
                or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v)
                or not all(math.isfinite(c) for c in v)):
            raise UsageError(f"{what} vertex {k + 1} must be [x, y] with finite numbers, not {v!r}")
        if max(abs(float(c)) for c in v) > COORDINATE_BOUND:
            raise UsageError(f"{what} vertex {k + 1} {list(v)!r} lies beyond the coordinate bound "
                             f"+-{COORDINATE_BOUND:g} mm")
        pts.append((float(v[0]), float(v[1])))
    if len(pts) >= 2 and pts[0] == pts[-1]:
        pts = pts[:-1]
    if len(pts) < 3:
        raise UsageError(f"{what} needs at least 3 vertices, not {len(pts)}")
    if len(pts) > MAX_VERTICES:
        raise UsageError(f"{what} has {len(pts):,} vertices; at most {MAX_VERTICES:,}")
    rel = np.asarray(pts) - pts[0]
    extent = float(np.max(np.abs(rel))) or 1.0
    # collinear: every vertex on the line from the first to the farthest one (O(n); the largest cross
    # product over all pairs is at most twice the largest against that one)
    far = rel[int(np.argmax(np.hypot(rel[:, 0], rel[:, 1])))]
    if np.max(np.abs(rel[:, 0] * far[1] - rel[:, 1] * far[0])) <= 1e-12 * extent ** 2:
        raise UsageError(f"{what} has no area (its vertices are collinear)")
    return check_region(Polygon(pts), what)


def annulus(centre, r_min: float, r_max: float, *, quad_segs: int = QUAD_SEGS):
    """Points at distance ``r_min..r_max`` (mm) from ``centre``: a shapely Polygon.

    ``r_min`` may be 0 (a disc).  Circles are polygons with ``4 quad_segs``
    sides, inscribed; the area is low by about ``(pi / (2 quad_segs))**2 / 6``.
    """
    from shapely.geometry import Point

    c = np.asarray(centre, dtype=float)
    r_min, r_max = finite_number(r_min, "annulus inner radius"), finite_number(r_max, "annulus outer radius")
    if not 0.0 <= r_min < r_max:
        raise UsageError(f"link-length range {r_min:g}..{r_max:g} mm must have 0 <= min < max")
    # Beyond the coordinate bound nothing can lie: a radius past 3x the bound already covers the whole
    # bounded square from any centre in it, and keeps shapely's arithmetic exact.
    reach = 3.0 * COORDINATE_BOUND
    if r_min >= reach:
        raise UsageError(f"link-length range {r_min:g}..{r_max:g} mm lies beyond the coordinate bound "
                         f"+-{COORDINATE_BOUND:g} mm")
    r_max = min(r_max, reach)
    outer = Point(c[0], c[1]).buffer(r_max, quad_segs=quad_segs)
    if r_min == 0.0:
        return outer
    return outer.difference(Point(c[0], c[1]).buffer(r_min, quad_segs=quad_segs))


def tyre_envelope(bike, *, clearance: float = 0.0, steps: int = 101):
    """The area the rear tyre sweeps over the whole travel: the axle path buffered by ``R_rear + clearance``."""
    from shapely.geometry import LineString

    clearance = finite_number(clearance, "tyre clearance")
    if clearance < 0:
        raise UsageError(f"tyre clearance must not be negative, not {clearance:g}")
    path = solve(bike, steps=steps)[bike.wheels.rear_axle]
    return LineString(path).buffer(bike.wheels.rear_radius + clearance, quad_segs=QUAD_SEGS)


def feasible_region(bike, lengths: Mapping[str, Sequence[float]], *, within=None, keep_out: Sequence = (),
                    tyre_clearance: float | None = None):
    """Where a pivot may go given ranges of the lengths of the links it joins.

    Parameters
    ----------
    bike : Bike
        Supplies the drawn positions of the points named in ``lengths``.
    lengths : mapping of point name (or an ``(x, y)`` tuple) -> (min, max)
        Distance range (mm) from the pivot to each point it links to.
    within : shapely geometry, optional
        Intersect with this region too.
    keep_out : sequence of shapely geometries
        Areas the pivot may not occupy.
    tyre_clearance : float, optional
        Also keep out of the rear tyre's swept envelope grown by this
        clearance (mm) (see :func:`tyre_envelope`).

    Returns
    -------
    shapely geometry
        Intersection of the annuli (and ``within``) minus the keep-outs.

    Raises
    ------
    UsageError
        If nothing constrains the region, or it is empty.
    """
    parts = []
    for name, rng in dict(lengths).items():
        centre = bike.point(name) if isinstance(name, str) else np.asarray(name, dtype=float)
        try:
            lo, hi = rng
        except (TypeError, ValueError):
            raise UsageError(f"link-length range for {name!r} must be [min, max], not {rng!r}") from None
        parts.append(annulus(centre, lo, hi))
    if within is not None:
        parts.append(check_region(within))
    if not parts:
        raise UsageError("a feasible region needs link-length ranges or a polygon")
    region = parts[0]
    for p in parts[1:]:
        region = region.intersection(p)
    for k, k_out in enumerate(keep_out):
        region = region.difference(check_region(k_out, f"keep-out polygon {k + 1}"))
    if tyre_clearance is not None:
        region = region.difference(tyre_envelope(bike, clearance=tyre_clearance))
    region = _polygonal(region)
    if region.is_empty or not region.area > 0.0:
        names = ", ".join(f"{n} {lo:g}..{hi:g} mm" for n, (lo, hi) in dict(lengths).items()
                          if isinstance(n, str))
        raise UsageError(f"the feasible region is empty ({names or 'polygon'} after keep-outs)")
    return region


def _polygonal(geom):
    """Drop the lines and points a boolean operation may leave behind."""
    from shapely.geometry import MultiPolygon

    if geom.geom_type in ("Polygon", "MultiPolygon"):
        return geom
    polys = []
    for g in getattr(geom, "geoms", []):
        if g.geom_type == "Polygon":
            polys.append(g)
        elif g.geom_type == "MultiPolygon":
            polys.extend(g.geoms)
    return MultiPolygon(polys)


def load_region(path: str | Path):
    """Read a polygon from a file (mm).

    Formats by extension: ``.json`` (``[[x, y], ...]`` or ``{"polygon": [...]}``),
    ``.toml`` (``polygon = [[x, y], ...]``), ``.csv`` (two columns x, y; an
    optional header row).
    """
    path = Path(path)
    text = read_text(path, what="region file")
    ext = path.suffix.lower()
    try:
        if ext == ".json":
            data = loads_nested(json.loads, text, where=path)
            vertices = data.get("polygon") if isinstance(data, dict) else data
        elif ext == ".toml":
            vertices = loads_nested(tomllib.loads, text, where=path).get("polygon")
        elif ext == ".csv":
            vertices = []
            for k, row in enumerate(csv.reader(text.splitlines())):
                if not row or all(not c.strip() for c in row):
                    continue
                try:
                    vertices.append([float(row[0]), float(row[1])])
                except (ValueError, IndexError):
                    if k == 0 and not vertices:
                        continue  # header
                    raise UsageError(f"{path}:{k + 1}: expected x,y numbers, not {','.join(row)!r}") from None
        else:
            raise UsageError(f"{path}: region file must be .json, .toml or .csv")
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise UsageError(f"{path}: malformed {ext[1:].upper()} ({str(exc).splitlines()[0]})") from None
    if vertices is None:
        raise UsageError(f"{path}: no polygon in the region file (expected a list of [x, y] vertices)")
    return polygon(vertices, what=f"{path}: polygon")


def region_names(bike) -> list[str]:
    """Names of the ``[regions.NAME]`` tables of a bike file."""
    regions = bike.sections.get("regions", {})
    return list(regions) if isinstance(regions, Mapping) else []


def region_from_bike(bike, name: str):
    """The region of table ``[regions.NAME]`` of the bike file (see the module docstring)."""
    regions = bike.sections.get("regions", {})
    where = f"{bike.source}: " if bike.source else ""
    if not isinstance(regions, Mapping) or name not in regions:
        have = ", ".join(region_names(bike)) or "none"
        raise UsageError(f"{where}no [regions.{name}] table in the bike file (it has: {have})")
    table = regions[name]
    if not isinstance(table, Mapping):
        raise UsageError(f"{where}[regions.{name}] must be a table")
    unknown = set(table) - {"polygon", "lengths", "keep_out", "tyre_clearance"}
    if unknown:
        raise UsageError(f"{where}[regions.{name}] has unknown key {sorted(unknown)[0]!r} "
                         "(expected polygon, lengths, keep_out, tyre_clearance)")
    within = polygon(_thaw(table["polygon"]), what=f"{where}[regions.{name}] polygon") if "polygon" in table else None
    lengths = table.get("lengths", {})
    if not isinstance(lengths, Mapping):
        raise UsageError(f"{where}[regions.{name}] lengths must be a table of point = [min, max]")
    for p in lengths:
        if p not in bike.point_names:
            raise UsageError(f"{where}[regions.{name}] lengths names unknown point {p!r}")
    keep = [polygon(_thaw(v), what=f"{where}[regions.{name}] keep_out {k + 1}")
            for k, v in enumerate(table.get("keep_out", ()))]
    clearance = table.get("tyre_clearance")
    if within is not None and not lengths and not keep and clearance is None:
        return within
    return feasible_region(bike, {p: tuple(v) for p, v in lengths.items()}, within=within, keep_out=keep,
                           tyre_clearance=None if clearance is None else finite_number(clearance, "tyre_clearance"))


def _thaw(value):
    if isinstance(value, (list, tuple)):
        return [_thaw(v) for v in value]
    return value
