"""The linkage as CAD geometry: layers of circles, polylines and named points, in mm (pure numpy).

One :class:`Drawing` feeds both writers (DXF and SVG), so both hold the same
geometry on the same layers:

- ``points``: every named point of the bike file at its drawn position, and
  the BB (``bb``, the origin); the DXF writer makes each a block reference
  with a ``NAME`` attribute, which is what :func:`linkage.cad.read_sketch`
  reads back, so an export imports to the same bike exactly.
- ``BODY@STATE`` for every body at every chosen state (``0``, ``sag``,
  ``full`` or a stroke in mm): a circle at each of its points (the pivots and
  shock eyes) and its centre lines (the polygon of its points).
- ``shock@STATE``, ``wheels@STATE`` (both tyres), ``chain@STATE`` (every
  sprocket's pitch circle and every span of the tension run).
- ``axle_path`` and ``ic_trace``: polylines over the whole stroke (the
  instant-centre trace is split where the centre is at infinity or over 5 m
  away).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis import analyze
from ..errors import UsageError
from ..kinematics.solver import solve
from ..plot import chain_run_at

__all__ = ["Circle", "Polyline", "NamedPoint", "Drawing", "State", "parse_states", "drawing", "PIVOT_RADIUS",
           "POINTS_LAYER", "BB_NAME"]

#: Radius of the circle drawn at every pivot and shock eye (mm).
PIVOT_RADIUS = 8.0
#: The layer of the named points (the round trip's carrier).
POINTS_LAYER = "points"
#: The name the BB (the origin) carries in a sketch.
BB_NAME = "bb"
#: The instant-centre trace is cut where the centre is farther than this from the BB (mm).
IC_TRACE_LIMIT = 5000.0


@dataclass(frozen=True)
class Circle:
    """A circle on a layer: centre (mm), shape (2,), and radius (mm)."""

    layer: str
    centre: np.ndarray
    radius: float


@dataclass(frozen=True)
class Polyline:
    """An open or closed polyline on a layer: vertices (mm), shape (k, 2), k >= 2."""

    layer: str
    points: np.ndarray
    closed: bool = False


@dataclass(frozen=True)
class NamedPoint:
    """A named point on a layer: ``xy`` (mm), shape (2,)."""

    layer: str
    name: str
    xy: np.ndarray


@dataclass(frozen=True)
class State:
    """A state of the linkage to draw: its label (``0``, ``sag``, ``full`` or the stroke) and shock stroke (mm)."""

    label: str
    stroke: float


@dataclass(frozen=True)
class Drawing:
    """Everything a CAD file of one bike holds, in mm, frame coordinates (x forward, y up).

    Attributes
    ----------
    name : str
        The bike's name.
    layers : tuple of str
        Every layer, in drawing order.
    circles, polylines, points : tuple
        :class:`Circle`, :class:`Polyline` and :class:`NamedPoint` entities.
    states : tuple of State
        The states drawn.
    """

    name: str
    layers: tuple[str, ...]
    circles: tuple[Circle, ...]
    polylines: tuple[Polyline, ...]
    points: tuple[NamedPoint, ...]
    states: tuple[State, ...]

    def on(self, layer: str) -> tuple[list[Circle], list[Polyline], list[NamedPoint]]:
        """The circles, polylines and named points on ``layer``."""
        return ([c for c in self.circles if c.layer == layer], [p for p in self.polylines if p.layer == layer],
                [p for p in self.points if p.layer == layer])


def parse_states(bike, text: str) -> tuple[State, ...]:
    """The states named by ``--strokes``: comma-separated ``0``/``top``, ``sag``, ``full`` or a stroke in mm.

    Raises
    ------
    UsageError
        Naming the entry that is not a state or a stroke outside ``[0, stroke]``.
    """
    full = float(bike.shock.stroke)
    states: list[State] = []
    entries = [e.strip() for e in str(text).split(",")]
    if len(entries) > 50:
        raise UsageError(f"--strokes: at most 50 states, not {len(entries)}")
    for entry in entries:
        key = entry.lower()
        if key in ("top", "0"):
            state = State("0", 0.0)
        elif key == "sag":
            state = State("sag", float(bike.shock.sag_stroke))
        elif key in ("full", "end"):
            state = State("full", full)
        else:
            try:
                value = float(entry) if len(entry) <= 32 else float("nan")
            except ValueError:
                value = float("nan")
            if not np.isfinite(value) or not 0.0 <= value <= full:
                shown = entry if len(entry) <= 32 else entry[:32] + "..."
                raise UsageError(f"--strokes: {shown!r} is not 0, sag, full or a shock stroke from 0 to {full:g} mm")
            state = State(f"{value:g}", value)
        if all(s.label != state.label for s in states):
            states.append(state)
    return tuple(states)


def _trace(xy: np.ndarray, limit: float) -> list[np.ndarray]:
    """The runs of finite points of ``xy`` (shape (N, 2)) within ``limit`` of the origin, each of >= 2 points."""
    ok = np.isfinite(xy).all(axis=1) & (np.hypot(xy[:, 0], xy[:, 1]) <= limit)
    runs, start = [], None
    for k, good in enumerate(np.append(ok, False)):
        if good and start is None:
            start = k
        elif not good and start is not None:
            if k - start >= 2:
                runs.append(xy[start:k])
            start = None
    return runs


def drawing(bike, states: tuple[State, ...], *, gear=None, steps: int = 201) -> Drawing:
    """The :class:`Drawing` of ``bike`` at ``states``, with the axle path and IC trace over ``steps`` strokes.

    Every position comes from :func:`linkage.solve` and :func:`linkage.analyze`
    (level attitude: frame coordinates, the front axle as drawn).
    """
    idx = {n: i for i, n in enumerate(bike.point_names)}
    circles: list[Circle] = []
    polylines: list[Polyline] = []
    layers: list[str] = [POINTS_LAYER]
    points = [NamedPoint(POINTS_LAYER, BB_NAME, np.zeros(2))]
    if BB_NAME in idx:  # a bike point called "bb" is the BB: it must be at the origin to be the same point
        points = []
    points += [NamedPoint(POINTS_LAYER, n, np.array(xy, dtype=float)) for n, xy in zip(bike.point_names, bike.coords)]
    poses = solve(bike, np.array([s.stroke for s in states])).points
    w = bike.wheels
    for state, pose in zip(states, poses):
        for body in bike.bodies:
            layer = f"{body.name}@{state.label}"
            layers.append(layer)
            xy = pose[[idx[p] for p in body.points]]
            circles += [Circle(layer, c.copy(), PIVOT_RADIUS) for c in xy]
            if len(xy) >= 2:
                polylines.append(Polyline(layer, xy.copy(), closed=len(xy) > 2))
        shock, wheels, chain = (f"{what}@{state.label}" for what in ("shock", "wheels", "chain"))
        layers += [shock, wheels, chain]
        polylines.append(Polyline(shock, pose[[idx[e] for e in bike.shock.eyes]].copy()))
        circles.append(Circle(wheels, pose[idx[w.rear_axle]].copy(), float(w.rear_radius)))
        circles.append(Circle(wheels, pose[idx[w.front_axle]].copy(), float(w.front_radius)))
        run = chain_run_at(bike, pose, gear)
        circles += [Circle(chain, np.array(c, dtype=float), abs(float(r))) for c, r in zip(run.centres, run.radii)]
        polylines += [Polyline(chain, np.array(seg, dtype=float)) for seg in run.segments()]
    curves = analyze(bike, steps=steps, gear=gear).curves
    layers += ["axle_path", "ic_trace"]
    polylines.append(Polyline("axle_path", np.stack([curves.axle_x, curves.axle_y], axis=-1)))
    polylines += [Polyline("ic_trace", run) for run in _trace(np.stack([curves.ic_x, curves.ic_y], axis=-1),
                                                             IC_TRACE_LIMIT)]
    return Drawing(bike.name, tuple(layers), tuple(circles), tuple(polylines), tuple(points), states)
