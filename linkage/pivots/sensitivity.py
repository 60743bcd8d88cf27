"""Sensitivity maps: move one named point of any layout over a grid and map a metric at sag.

:func:`sensitivity_map` re-solves the whole mechanism at every candidate with
:func:`linkage.kinematics.solver.solve_batch` (in chunks) and takes every
metric of :data:`~linkage.pivots.maps.METRICS` through the curve pipeline;
candidates that do not assemble over the stroke are masked and counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..curves import rear_curves, rear_state, state_bodies, state_points
from ..errors import UsageError
from ..geometry import GEOMETRY_NAMES, fork_mode
from ..kinematics.solver import solve_batch, stroke_grid
from .maps import CHUNK, MapOutputs, sensitivity_metrics
from ..options import Attitude, check_count
from .regions import Grid, grid_over
from .torque import state_stroke
from ..terminal import progress_bar

if TYPE_CHECKING:
    from .regions import Grid

__all__ = ["SensitivityMap", "sensitivity_map", "moved_bike", "check_metric"]


@dataclass(frozen=True, repr=False)
class SensitivityMap(MapOutputs):
    """A metric at sag as one point of the bike moves over a grid.

    Attributes
    ----------
    point : str
        The moved point.
    metric : str
        The mapped metric (see :data:`METRICS`).
    grid : Grid
    values : ndarray, shape (NY, NX)
        ``metric`` at each node; NaN where masked.
    metrics : dict of str -> ndarray, shape (NY, NX)
        Every metric of :func:`~linkage.pivots.maps.sensitivity_metrics` of the bike.
    valid : ndarray of bool, shape (NY, NX)
        Nodes inside the region where the mechanism assembles over the
        whole stroke (and the chain can be routed at top-out, the state and
        full stroke).
    failed : int
        Nodes inside the region where it does not (masked).
    outside : int
        Nodes outside the region (not evaluated).
    current : dict
        Every metric with the point where the bike file draws it.
    stroke : float
        Shock stroke (mm) of the state the metrics are taken at.
    steps : int
        Stroke samples on which assembly was checked.
    gear : (int, int)
    attitude : str
    """

    point: str
    metric: str
    grid: Grid
    values: np.ndarray
    metrics: dict
    valid: np.ndarray
    failed: int
    outside: int
    current: dict
    stroke: float
    steps: int
    gear: tuple[int, int]
    attitude: str
    bike: object = field(default=None, repr=False, compare=False)

    @property
    def points(self) -> np.ndarray:
        """Node coordinates, shape (NY, NX, 2)."""
        return self.grid.points

    def fields(self) -> dict[str, np.ndarray]:
        """Every metric map by name."""
        return dict(self.metrics)


def moved_bike(bike, point: str, xy):
    """``bike`` with ``point`` drawn at ``xy``, as :func:`sensitivity_map` models it.

    Every other point stays where it is drawn, so the links through
    ``point`` change length.  The drawing keeps its shock stroke: when
    ``point`` is a shock eye, the top-out eye-to-eye length changes with the
    drawn shock length.
    """
    e2e = None
    if bike.shock.eye_to_eye_given and point in bike.shock.eyes:
        coords = np.array(bike.coords, dtype=float)
        coords[bike.index(point)] = np.asarray(xy, dtype=float)
        e2e = float(_eye_to_eye(bike, point, coords[None])[0])
    return bike.with_points({point: xy}, eye_to_eye=e2e)  # validated; else the top-out length is the drawn one


def _eye_to_eye(bike, point, coords):
    """Top-out eye-to-eye of each geometry (G,), keeping the drawing's shock stroke."""
    if point not in bike.shock.eyes:
        return np.full(coords.shape[0], bike.shock.eye_to_eye)
    i, j = bike.index(bike.shock.eyes[0]), bike.index(bike.shock.eyes[1])
    drawn = np.hypot(*(bike.coords[i] - bike.coords[j]))
    drawn_s = bike.shock.eye_to_eye - drawn
    return np.hypot(*(coords[:, i] - coords[:, j]).T) + drawn_s


def _metrics(bike, sol, *, gear, attitude, front, gearbox_ratio=None, fork="top",
             front_points=None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(routable mask, every metric of :data:`METRICS`) of a batch solution.

    Stroke 0 at sample 0, full stroke at -2, the state at -1.
    """
    state = rear_state(bike, sol, index=[0, -2, -1], front=front[:, None, :], fork=fork, front_points=front_points)
    c = rear_curves(bike, state, gear=gear, attitude=attitude, invalid="nan", gearbox_ratio=gearbox_ratio)
    lr = c.leverage_ratio
    with np.errstate(invalid="ignore", divide="ignore"):
        prog = 100.0 * (lr[:, 0] - lr[:, 1]) / lr[:, 0]
    routable = np.all(np.isfinite(c.chain_growth), axis=-1)  # False where the chain cannot be routed
    out = {"anti_squat": c.anti_squat[:, 2], "anti_rise": c.anti_rise[:, 2],
           "leverage_ratio": lr[:, 2].copy(), "progression": prog,
           "kickback_end": c.pedal_kickback[:, 1], "travel": c.wheel_travel[:, 1]}
    for name in sensitivity_metrics(bike):  # the geometry curves at the state, with [geometry]
        if name not in out:
            out[name] = np.asarray(c[name])[:, 2]
    return routable, out


def check_metric(bike, metric: str) -> None:
    """Raise a one-line :class:`~linkage.errors.UsageError` unless ``metric`` is a sensitivity metric of ``bike``."""
    names = sensitivity_metrics(bike)
    if metric in names:
        return
    where = f"{bike.source}: " if bike.source else ""
    hint = "; geometry metrics need a [geometry] table in the bike file" if metric in GEOMETRY_NAMES else ""
    raise UsageError(f"{where}unknown metric {metric!r} (choose from {', '.join(names)}){hint}")


def sensitivity_map(bike, point: str, grid, metric: str = "anti_squat", *, stroke=None, gear=None,
                    attitude: str = "level", steps: int = 101, shape: tuple[int, int] = (41, 41),
                    chunk: int | None = None, progress: bool | None = None,
                    gearbox_ratio=None, fork: str | None = None) -> SensitivityMap:
    """Move ``point`` over ``grid``, re-solve the whole mechanism at every node and map a metric.

    Parameters
    ----------
    bike : Bike
    point : str
        Any point of the bike file (a pivot, a shock eye, ...).
    grid : Grid or shapely geometry
        Candidate locations; a geometry is sampled by :func:`~linkage.pivots.regions.grid_over`
        with ``shape = (NX, NY)`` nodes.
    metric : str
        One of :data:`METRICS`: ``anti_squat``, ``anti_rise``, ``leverage_ratio``
        (at the state), ``progression``, ``kickback_end`` (pedal kickback at full
        stroke), ``travel`` (total wheel travel); with ``[geometry]`` also a
        geometry curve at the state (``bb_height``, ``head_angle``, ``reach``,
        ... of :func:`~linkage.pivots.maps.sensitivity_metrics`).  All are
        computed; this one is ``values``.
    stroke : float, optional
        Shock stroke (mm) of the state; default: sag.
    gear : str or (int, int), optional
    attitude : {"level", "pitch"}
    fork : {"top", "sag", "follow"}, optional
        Fork mode of the pitch attitude (default: ``sag`` with ``[fork]``, else
        ``top``); a moved head-tube point moves each candidate's steering axis.
    steps : int
        Stroke samples (0 to full stroke) on which each candidate is checked
        for assembly, as :func:`~linkage.kinematics.solver.solve_batch`
        checks its strokes; the metrics need the mechanism solved only at 0,
        the full stroke and the state, so the rest are ``checked`` strokes.
    chunk : int, optional
        Candidates per call of :func:`~linkage.kinematics.solver.solve_batch` (default
        :data:`CHUNK`); only the rear axle is kept, so memory stays bounded.
    progress : bool, optional
        Progress bar: None (default) shows one on a terminal for maps taking
        more than a second; False never; True always.
    gearbox_ratio : float, optional
        One of the bike's gearbox ratios (default the first); scales kickback.

    Returns
    -------
    SensitivityMap
        Candidates where the mechanism does not assemble (or toggles) at any
        sample are masked (NaN) and counted in ``failed``, never an error.

    Examples
    --------
    >>> from linkage import examples
    >>> from linkage.pivots import sensitivity_map
    >>> from linkage.pivots.regions import make_grid
    >>> grid = make_grid(-420, -380, 0, 40, 5, 5)
    >>> m = sensitivity_map(examples.load("horst"), "horst_pivot", grid, "anti_squat", steps=21)
    >>> m.values.shape, int(m.valid.sum()), m.failed
    ((5, 5), 25, 0)
    >>> print(f"anti-squat at sag {m.values.min():.1f} to {m.values.max():.1f} %")
    anti-squat at sag 94.9 to 126.4 %
    """
    if point not in bike.point_names:
        where = f"{bike.source}: " if bike.source else ""
        raise UsageError(f"{where}unknown point {point!r} (the bike has {', '.join(bike.point_names)})")
    check_metric(bike, metric)
    names = sensitivity_metrics(bike)
    Attitude.parse(attitude)
    fork = fork_mode(bike, fork)
    steps = check_count("map_steps", steps, "steps")
    if not isinstance(grid, Grid):
        grid = grid_over(grid, *shape)
    gear = bike.gear(gear)
    ratio = bike.drivetrain.gearbox_ratio(gearbox_ratio) if bike.drivetrain.gearbox_ratios else None
    s = state_stroke(bike, stroke)
    # solved at [0, full, state], which the metrics read, and checked at every sample
    strokes = np.array([0.0, bike.shock.stroke, s])
    checked = stroke_grid(bike, int(steps))[1:-1]
    k = bike.index(point)
    nodes = grid.points[grid.inside]  # (G, 2)
    G = nodes.shape[0]
    coords = np.broadcast_to(bike.coords, (G + 1,) + bike.coords.shape).copy()
    coords[1:, k] = nodes  # candidate 0: the bike as drawn
    e2e = _eye_to_eye(bike, point, coords)
    if chunk is None:
        chunk = CHUNK
    elif isinstance(chunk, bool) or int(chunk) != chunk or chunk < 1:
        raise UsageError(f"chunk must be a positive integer, not {chunk}")
    keep = state_points(bike)  # the rear axle, idlers and output sprocket: all the curves read
    bodies = state_bodies(bike)  # ... and the axle body's and brake link's rotation
    out = {m: np.full(G + 1, np.nan) for m in names}
    g = bike.geometry
    geo = None if g is None else [bike.index(g.head_top), bike.index(g.head_bottom), bike.index(g.saddle)]
    valid = np.zeros(G + 1, dtype=bool)
    bar = progress_bar(G + 1, progress, desc=f"{point} map", unit="pivot")
    try:
        for a in range(0, G + 1, int(chunk)):
            b = min(a + int(chunk), G + 1)
            sol = solve_batch(bike, coords[a:b], strokes, eye_to_eye=e2e[a:b], points=keep, bodies=bodies,
                              checked=checked)
            ok = sol.valid & np.all(np.isfinite(sol.points), axis=(1, 2, 3))
            front = coords[a:b, bike.index(bike.wheels.front_axle)]
            fronts = None if geo is None else coords[a:b][:, geo]
            routable, vals = _metrics(bike, sol, gear=gear, attitude=attitude, front=front, gearbox_ratio=ratio,
                                      fork=fork, front_points=fronts)
            ok &= routable
            for m, v in vals.items():
                out[m][a:b] = np.where(ok, v, np.nan)
            valid[a:b] = ok
            if bar is not None:
                bar.update(b - a)
    finally:
        if bar is not None:
            bar.close()
    current = {m: float(v[0]) for m, v in out.items()}
    maps = {}
    for m, v in out.items():
        full = np.full(grid.shape, np.nan)
        full[grid.inside] = v[1:]
        maps[m] = full
    vmask = np.zeros(grid.shape, dtype=bool)
    vmask[grid.inside] = valid[1:]
    return SensitivityMap(point, metric, grid, maps[metric], maps, vmask, int(G - valid[1:].sum()),
                          int(grid.inside.size - G), current, s, int(steps), gear, attitude, bike=bike)
