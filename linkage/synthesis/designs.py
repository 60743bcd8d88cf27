"""Candidate designs: some points of a bike moved, checked and measured in batches.

A :class:`Problem` names the moved points, the region each must stay in,
the packaging checks and the metrics.  :func:`evaluate_designs` takes G
candidate positions of the moved points at once, re-solves every candidate
over the stroke with :func:`~linkage.kinematics.solver.solve_batch`, and
returns every metric and whether the candidate is feasible.  It is a pure
function of picklable data, so chunks of a population can be evaluated on
threads or on a ``dask.distributed`` cluster (:func:`map_chunks`) with
identical results.

Packaging checks (the default keep-out, which no real frame can violate):

* no point fixed to the frame inside the rear tyre's swept envelope: the
  distance from the point to the candidate's own axle path, at every stroke
  sample, must exceed ``R_rear + tyre_clearance``.  This holds for every
  moved frame point, and for every other frame point that the bike as drawn
  keeps clear (a point the drawn bike's own tyre already reaches is the
  designer's and is not held against the candidates);
* no moved point closer than ``min_spacing`` (default 25 mm) to any other
  point, unless the bike file draws the two concentric.

The shock is a part (:mod:`linkage.synthesis.shocks`): every candidate has
one of the problem's ``shock_sizes`` (default: the bike's own shock), its
eye-to-eye length and stroke exactly; when a moved point is a shock eye, or
the size differs from the drawn one, the other eye slides along the shock's
axis so that the drawn shock keeps its drawn stroke
(:meth:`Problem.design_coords`).
"""

from __future__ import annotations

import dataclasses
import math
import pickle
import warnings
import weakref
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from ..bike import TOPOUT_TOLERANCE, Bike
from ..curves import state_bodies, state_points
from .. import options
from ..errors import LinkageError
from ..kinematics.evaluators import single_threaded
from ..kinematics.kernel import backend
from ..kinematics.solver import solve, solve_batch, stroke_grid
from ..plausibility import feasible
from ..ride import from_bike, parse_road, ride
from .metrics import Metric, evaluate
from .packaging import keep_out_distances, plain_radii, ring_radius, too_close

if TYPE_CHECKING:
    from ..bike import Bike

__all__ = ["Problem", "Evaluation", "evaluate_designs", "evaluate_population", "join", "map_chunks", "REASONS",
           "DEFAULT_MIN_SPACING"]

#: Candidates per chunk handed to a worker.
CHUNK = 4096
#: Default minimum distance (mm) between a moved point and any other point.
DEFAULT_MIN_SPACING = 25.0

#: Why a candidate is infeasible (``Evaluation.reason`` codes).
REASONS = {0: "feasible", 1: "outside its region", 2: "a link length out of range", 3: "too close to another point",
           4: "does not assemble over the stroke", 5: "a frame point inside the rear tyre's swept envelope",
           6: "outside a refuse bound of the plausibility table (linkage.plausibility)",
           7: "a point inside the largest chainring's keep-out", 8: "a point on the chain's tension run"}


@dataclass(frozen=True, eq=False)
class Problem:
    """What a search moves, where, and what it measures.

    Attributes
    ----------
    bike : Bike
    moves : tuple of str
        The moved points (k of them).
    regions : tuple
        A shapely geometry per moved point (None: only the bounds).
    bounds : ndarray, shape (k, 2, 2)
        ``[[xmin, xmax], [ymin, ymax]]`` per moved point (mm).
    metrics : tuple of Metric
    gear : (int, int)
    attitude : str
    steps : int
        Stroke samples each candidate is solved and checked on.
    lengths : tuple of (str, str, float, float)
        Distance ranges (mm) between two points of the design.
    min_spacing : float or None
        None turns the spacing check off.
    tyre_clearance : float or None
        Margin (mm) of the tyre keep-out; None turns it off.
    fork : str or None
        Fork mode of the pitch attitude (None: the bike's default).
    shock_sizes : tuple of (float, float)
        The shock sizes (eye-to-eye, stroke; mm) a candidate may have; empty:
        the bike's own shock, held.  With more than one, the size is a
        discrete design variable.
    chainring_clearance, chain_clearance : float or None
        Margins (mm) of the chainring and chain-run keep-outs
        (:mod:`linkage.synthesis.packaging`); None turns one off.
    ride : (str, float, float, float) or None
        Road, speed (m/s), duration (s) and sample rate (Hz) of the ride of
        a ride metric (``comfort_av``).
    """

    bike: Bike
    moves: tuple[str, ...]
    regions: tuple
    bounds: np.ndarray
    metrics: tuple[Metric, ...]
    gear: tuple[int, int]
    attitude: str = "level"
    steps: int = 101
    lengths: tuple = ()
    min_spacing: float | None = DEFAULT_MIN_SPACING
    tyre_clearance: float | None = 0.0
    fork: str | None = None
    shock_sizes: tuple = ()
    chainring_clearance: float | None = None
    chain_clearance: float | None = None
    ride: tuple | None = None
    _index: tuple = field(init=False, repr=False, default=())
    _pack: tuple = field(init=False, repr=False, default=())
    _tyre_points: tuple = field(init=False, repr=False, default=())
    _slide: tuple = field(init=False, repr=False, default=())
    _variants: dict = field(init=False, repr=False, default_factory=dict)
    _own: tuple = field(init=False, repr=False, default=())

    def __post_init__(self):
        for name in self.moves:
            self.bike.index(name)  # an unknown point is a one-line error
        object.__setattr__(self, "_index", tuple(self.bike.index(n) for n in self.moves))
        shock = self.bike.shock
        own = (float(shock.eye_to_eye), float(shock.stroke))
        if not shock.eye_to_eye_given:  # the drawn length, to the 0.1 mm shock sizes are quoted in
            if abs(round(own[0], 1) - own[0]) <= TOPOUT_TOLERANCE:
                own = (round(own[0], 1), own[1])
        object.__setattr__(self, "_own", own)
        if not self.shock_sizes:
            object.__setattr__(self, "shock_sizes", (own,))
        object.__setattr__(self, "shock_sizes", tuple((float(e), float(s)) for e, s in self.shock_sizes))
        moved_eyes = [e for e in self.moves if e in shock.eyes]
        if len(moved_eyes) == 1:
            other = shock.eyes[1] if moved_eyes[0] == shock.eyes[0] else shock.eyes[0]
        elif len(moved_eyes) == 2:
            other = moved_eyes[1]
        else:
            other = shock.eyes[0] if shock.eyes[1] in self.bike.frame.points else shock.eyes[1]
        anchor = shock.eyes[0] if other == shock.eyes[1] else shock.eyes[1]
        object.__setattr__(self, "_slide", (self.bike.index(anchor), self.bike.index(other), bool(moved_eyes)))
        if self.tyre_clearance is not None:
            w = self.bike.wheels
            path = solve(self.bike, stroke_grid(self.bike, self.steps))[w.rear_axle]
            reach = w.rear_radius + self.tyre_clearance
            keep = [f for f in self.bike.frame.points if f != w.front_axle and (
                f in self.moves or np.min(np.hypot(*(path - self.bike.point(f)).T)) >= reach)]
            object.__setattr__(self, "_tyre_points", tuple(self.bike.index(f) for f in keep))
        if self.chainring_clearance is not None or self.chain_clearance is not None:
            self._packaging_limits()

    def _packaging_limits(self) -> None:
        """The points the chainring and chain-run keep-outs hold, and how close each may come.

        A point the drawing already puts closer than the margin may come no closer than drawn.
        """
        bike, d = self.bike, self.bike.drivetrain
        own = {bike.wheels.rear_axle, *(i.point for i in d.idlers), *((d.output,) if d.output else ())}
        slides = self._slide[2] or any(size != self._own for size in self.shock_sizes)
        names = [n for n in (*self.moves, *((self.slid_eye,) if slides else ())) if n not in own]
        names = list(dict.fromkeys(names))
        if not names:
            return
        sol = solve(bike, stroke_grid(bike, self.steps))
        paths = np.stack([sol[n] for n in names], axis=1)[None]
        ring_d, chain_d = keep_out_distances(bike, paths, sol[bike.wheels.rear_axle][None],
                                             [sol[i.point][None] for i in d.idlers],
                                             None if d.output is None else sol[d.output][None])
        inf = np.full(len(names), -np.inf)
        ring = inf if self.chainring_clearance is None else np.fmin(ring_radius(bike) + self.chainring_clearance,
                                                                    ring_d[0])
        chain = inf if self.chain_clearance is None else np.fmin(self.chain_clearance, chain_d[0])
        object.__setattr__(self, "_pack", (tuple(names), ring - 1e-9, chain - 1e-9))

    def __getstate__(self):
        state = dict(self.__dict__)
        state["bike"] = (self.bike.to_dict(), None if self.bike.source is None else str(self.bike.source))
        state["_variants"] = {}
        state.pop("_setups", None)
        return state

    def __setstate__(self, state):
        data, source = state["bike"]
        state = dict(state, bike=Bike.from_dict(data, source=source))
        self.__dict__.update(state)

    def __repr__(self) -> str:
        return f"Problem({self.bike.name!r}, moves={list(self.moves)}, {len(self.metrics)} metrics)"

    def coords(self, xy: np.ndarray) -> np.ndarray:
        """Full coordinate sets (G, n, 2) with the moved points at ``xy`` (G, k, 2)."""
        coords = np.broadcast_to(self.bike.coords, (xy.shape[0],) + self.bike.coords.shape).copy()
        coords[:, list(self._index)] = xy
        return coords

    @property
    def slid_eye(self) -> str:
        """The shock eye that slides along the shock's axis to keep the shock's size."""
        return self.bike.point_names[self._slide[1]]

    def slides(self, sizes) -> np.ndarray:
        """Whether the slid eye moves for designs of these size indices (G,)."""
        sizes = np.asarray(sizes, dtype=int)
        if self._slide[2]:
            return np.ones(sizes.shape, dtype=bool)
        other = np.array([size != self._own for size in self.shock_sizes], dtype=bool)  # per size, not per design
        return other[sizes]

    def design_coords(self, xy: np.ndarray, sizes=None, *, decimals: int | None = None) -> np.ndarray:
        """Full coordinate sets (G, n, 2): the moved points at ``xy`` (G, k, 2), the shock eye slid.

        The slid eye (:attr:`slid_eye`) moves along the line from the other
        eye so that the drawn eye-to-eye length is the size's eye-to-eye
        minus the drawn stroke of the bike file (clipped to the size's
        stroke): the shock keeps its size and the drawing its stroke.
        ``decimals`` rounds the slid eye as a bike file written from the design holds it.
        """
        coords = self.coords(xy)
        G = coords.shape[0]
        sizes = np.zeros(G, dtype=int) if sizes is None else np.asarray(sizes, dtype=int).reshape(G)
        move = self.slides(sizes)
        if not move.any():
            return coords
        a, o, _ = self._slide
        shock = self.bike.shock
        drawn = float(np.hypot(*(self.bike.coords[a] - self.bike.coords[o])))
        drawn_s = shock.eye_to_eye - drawn
        table = np.array(self.shock_sizes)
        e2e, stroke = table[sizes, 0], table[sizes, 1]
        length = e2e - np.clip(drawn_s, 0.0, stroke)
        d = coords[:, o] - coords[:, a]
        norm = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
        with np.errstate(invalid="ignore", divide="ignore"):
            new = coords[:, a] + d * (length / norm)[:, None]
        if decimals is not None:
            new = np.round(new, decimals)
        coords[move, o] = new[move]
        return coords

    def eye_to_eye(self, sizes) -> np.ndarray:
        """Top-out eye-to-eye length (mm) of designs of these size indices (G,)."""
        return np.array(self.shock_sizes)[np.asarray(sizes, dtype=int), 0]

    def variant(self, k: int):
        """The bike with shock size ``k`` (the slid eye drawn accordingly), or None if it is not a bike."""
        if k not in self._variants:
            e2e, stroke = self.shock_sizes[k]
            if (e2e, stroke) == (float(self.bike.shock.eye_to_eye), float(self.bike.shock.stroke)) \
                    or (not self._slide[2] and (e2e, stroke) == self._own):  # the bike as drawn
                self._variants[k] = self.bike
            else:
                data = self.bike.to_dict()
                xy = self.bike.coords[list(self._index)][None]
                drawn = self.design_coords(xy, [k])[0]
                o = self._slide[1]
                data["points"][self.bike.point_names[o]] = [float(v) for v in drawn[o]]
                data["shock"].update(eye_to_eye=e2e, stroke=stroke)
                try:
                    self._variants[k] = Bike.from_dict(data, source=self.bike.source)
                except LinkageError:
                    self._variants[k] = None
        return self._variants[k]

    def design_bike(self, points: dict, shock: tuple[float, float] | None = None):
        """A validated bike with ``points`` moved and the shock of size ``shock`` (eye-to-eye, stroke)."""
        data = self.bike.to_dict()
        for name, xy in points.items():
            self.bike.index(name)
            data["points"][name] = [float(xy[0]), float(xy[1])]
        if shock is not None:
            data["shock"].update(eye_to_eye=float(shock[0]), stroke=float(shock[1]))
        return Bike.from_dict(data, source=self.bike.source)


@dataclass(frozen=True)
class Evaluation:
    """Metrics and feasibility of G candidates.

    Attributes
    ----------
    values : dict of str -> ndarray, shape (G,) or (G, ncogs)
        Every metric (by its text); NaN where the candidate does not assemble.
    reason : ndarray of int, shape (G,)
        0 where feasible, else a code of :data:`REASONS` (the first failed check).
    """

    values: dict
    reason: np.ndarray

    @property
    def feasible(self) -> np.ndarray:
        """Candidates that pass every check, shape (G,)."""
        return self.reason == 0

    def __repr__(self) -> str:
        return f"Evaluation({self.reason.size} candidates, {int(self.feasible.sum())} feasible)"


def evaluate_designs(problem: Problem, xy, sizes=None, *, coords=None) -> Evaluation:
    """Check and measure G candidates: ``xy`` of shape (G, k, 2), the moved points' positions (mm).

    ``sizes`` (G,) indexes ``problem.shock_sizes`` (default: the first);
    ``coords`` (G, n, 2) gives the full coordinates to measure instead of
    :meth:`Problem.design_coords` (the checks still see ``xy``).
    """
    import shapely

    bike = problem.bike
    xy = np.asarray(xy, dtype=float).reshape(-1, len(problem.moves), 2)
    G = xy.shape[0]
    sizes = np.zeros(G, dtype=int) if sizes is None else np.asarray(sizes, dtype=int).reshape(G)
    reason = np.zeros(G, dtype=np.int8)

    def fail(mask, code):
        reason[(reason == 0) & mask] = code

    for k, region in enumerate(problem.regions):
        lo, hi = problem.bounds[k, :, 0], problem.bounds[k, :, 1]
        inside = np.all((xy[:, k] >= lo) & (xy[:, k] <= hi), axis=1)
        if region is not None:
            inside &= shapely.contains_xy(region, xy[:, k, 0], xy[:, k, 1])
        fail(~inside, 1)
    coords = problem.design_coords(xy, sizes) if coords is None else np.asarray(coords, dtype=float)
    for a, b, lo, hi in problem.lengths:
        d = coords[:, bike.index(a)] - coords[:, bike.index(b)]
        length = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
        fail((length < lo) | (length > hi), 2)
    if problem.min_spacing is not None:
        moved, other = _spacing_pairs(problem)
        d = coords[:, other] - coords[:, moved]
        fail(np.any(np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2) < problem.min_spacing, axis=1), 3)
    values = {m.text: np.full(_shape(m, bike, G), np.nan) for m in problem.metrics}
    for k in np.unique(sizes[reason == 0]):
        todo = np.flatnonzero((reason == 0) & (sizes == k))
        variant = problem.variant(int(k))
        if variant is None:  # this size cannot be drawn on this bike
            reason[todo] = 4
            continue
        _measure(problem, variant, coords, todo, values, reason)
    return Evaluation(values, reason)


def _spacing_pairs(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Each moved point and each other point it must keep ``min_spacing`` from (those apart as drawn).

    Two (m,) index arrays, kept with the problem.
    """
    cache = problem.__dict__
    if "_spacing" not in cache:
        drawn = problem.bike.coords
        pairs = [(i, j) for i in problem._index for j, d0 in enumerate(np.hypot(*(drawn - drawn[i]).T))
                 if j != i and d0 > 1e-6]
        cache["_spacing"] = tuple(np.array([p[k] for p in pairs], dtype=int) for k in (0, 1))
    return cache["_spacing"]


def _measure(problem: Problem, bike, coords, todo, values, reason) -> None:
    """Solve and measure the candidates ``todo`` of one shock size (``bike`` has that shock).

    Each check measures only the candidates every earlier one passed (a
    candidate's verdict is its first failed check), and the metrics only the
    candidates that assemble; every per-candidate number is the same as
    measured over the whole batch.
    """
    if todo.size:
        setup = _setup(problem, bike)
        compiled = backend() == "numba"
        strokes, packed = setup["strokes"], setup["packed"]
        w = bike.wheels
        sol = solve_batch(bike, coords[todo], strokes, eye_to_eye=bike.shock.eye_to_eye, points=setup["points"],
                          bodies=setup["bodies"])  # the axle first, then any idlers
        ok = sol.valid
        sub = np.zeros(todo.size, dtype=np.int8)
        sub[~ok] = 4
        if packed:
            _keep_out(problem, bike, sol, coords[todo], sub)
        if problem.tyre_clearance is not None and compiled:  # the same test compiled
            from ._fast import tyre_hits

            live = np.flatnonzero(sub == 0)
            if live.size and problem._tyre_points:
                hit = tyre_hits(sol.points[live, :-1, 0], coords[todo[live]][:, list(problem._tyre_points)],
                                w.rear_radius + problem.tyre_clearance)
                sub[live[hit]] = 5
        elif problem.tyre_clearance is not None:
            reach = w.rear_radius + problem.tyre_clearance
            live = np.flatnonzero(sub == 0)
            if live.size and problem._tyre_points:
                axle = sol.points[live, :-1, 0]  # (g, N, 2): the axle path, gathered once
                ax, ay = axle[..., 0], axle[..., 1]
                held = coords[todo[live]]
                hit = np.zeros(live.size, dtype=bool)
                for f in problem._tyre_points:
                    dx = ax - held[:, f, 0:1]
                    dy = ay - held[:, f, 1:2]
                    hit |= np.any(dx ** 2 + dy ** 2 < reach * reach, axis=1)
                sub[live[hit]] = 5
        live = np.flatnonzero(sub == 0)
        if live.size:
            plausible = feasible(bike, coords[todo[live]], strokes[:-1], sol.points[live, :-1, 0],
                                 sol.velocities[live, :-1, 0, 1], small=todo.size < 8,
                                 reductions=_compiled_reductions() if compiled else None)
            sub[live[~plausible]] = 6
        if not ok.all():  # the metrics of the candidates that assemble (the others hold NaN)
            keep = np.flatnonzero(ok)
            sol = dataclasses.replace(sol, points=sol.points[keep], velocities=sol.velocities[keep],
                                      omega=sol.omega[keep], valid=ok[keep],
                                      ic=None if sol.ic is None else sol.ic[keep])
        else:
            keep = np.arange(todo.size)
        at = todo[keep]
        if at.size:
            front = coords[at, bike.index(w.front_axle)]
            with np.errstate(invalid="ignore", divide="ignore"):
                g = bike.geometry
                heads = None if g is None else coords[at][:, [bike.index(g.head_top), bike.index(g.head_bottom),
                                                               bike.index(g.saddle)]]
                got = evaluate(bike, sol, problem.metrics, gear=problem.gear, attitude=problem.attitude,
                               front=front, fork=problem.fork, front_points=heads)
            for key, v in got.items():
                values[key][at] = v
        reason[todo] = sub
        rides = [m for m in problem.metrics if m.name == "comfort_av"]
        if rides:
            _ride_metrics(problem, bike, coords, todo[sub == 0], values, rides)


def _compiled_reductions():
    from ._fast import path_reductions

    return path_reductions


def _setup(problem: Problem, bike) -> dict:
    """What every batch of one shock size re-uses: the strokes, the solved points and bodies (kept per problem)."""
    cache = problem.__dict__.setdefault("_setups", {})
    compiled = backend() == "numba"
    key = (id(bike), compiled)
    if key not in cache or cache[key][0] is not bike:
        packed = problem._pack[0] if problem._pack else ()
        # a frame point is where the design draws it at every stroke: the compiled keep-outs read it from the
        # coordinates, and the solve returns only the points that move (less to write for a large batch); the
        # numpy ones gather every held point from the solve at once
        moving = packed if not compiled else tuple(n for n in packed if n not in bike.frame.points)
        cache[key] = (bike, {"strokes": np.append(stroke_grid(bike, problem.steps), bike.shock.sag_stroke),
                             "packed": packed,
                             "points": tuple(dict.fromkeys((*state_points(bike), *moving))),
                             "bodies": state_bodies(bike)})
    return cache[key][1]


def _ride_metrics(problem: Problem, bike, coords, todo, values, metrics) -> None:
    """``comfort_av`` of each candidate ``todo``: its bike ridden as ``linkage ride`` does (one simulation each)."""
    road, speed, duration, fs = problem.ride or RIDE_DEFAULTS
    surface = parse_road(road)
    data = bike.to_dict()
    for g in todo:
        data["points"] = {n: [float(x), float(y)] for n, (x, y) in zip(bike.point_names, coords[g])}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # a plausibility warning of one candidate is not the run's
                design = Bike.from_dict(data, source=bike.source)
                res = ride(from_bike(design), surface, speed=speed, duration=duration, fs=fs)
            av = float(res.comfort.saddle.total)
        except LinkageError:
            av = np.nan
        for m in metrics:
            values[m.text][g] = av


#: Road, speed (m/s), duration (s) and sample rate (Hz) of a ride metric by default.
RIDE_DEFAULTS = ("iso8608:C", 5.0, 4.0, 500.0)


def _shape(m: Metric, bike, G: int) -> tuple:
    """Shape of metric ``m`` over G candidates: (G,), (G, ncogs) for ``:all_gears``, (G, M) for a curve target."""
    if m.target:
        return (G, len(m.target[0]))
    return (G, len(bike.drivetrain.cogs)) if m.all_gears else (G,)


def evaluate_drawn(problem: Problem) -> Evaluation:
    """Every metric and the checks of the bike as drawn (one candidate), with its own shock."""
    bike = problem.bike
    values = {m.text: np.full(_shape(m, bike, 1), np.nan) for m in problem.metrics}
    reason = np.zeros(1, dtype=np.int8)
    _measure(problem, bike, bike.coords[None], np.array([0]), values, reason)
    return Evaluation(values, reason)


def _keep_out(problem: Problem, bike, sol, coords, sub) -> None:
    """Refuse (codes 7, 8) candidates whose held points come too near the chainring or the chain run.

    ``coords`` (G, n, 2) are the solved designs' points: a held frame point is
    read there (the solve returns the moving ones only, see :func:`_setup`).
    """
    names, ring_limit, chain_limit = problem._pack
    pts = sol.point_names
    d = bike.drivetrain
    live = np.flatnonzero(sub == 0)  # only the candidates every earlier check passed

    if not live.size:
        return
    if backend() == "numba" and not d.idlers and d.output is None:  # compiled, read in place (no gather)
        from ._fast import too_close_in

        r_ring, cogs = plain_radii(bike)
        axle, N = pts.index(bike.wheels.rear_axle), sol.points.shape[1] - 1
        check_chain = bool(np.any(chain_limit > 0))
        solved, drawn = _held(names, pts)
        order = solved + drawn  # the solved paths, read in place, then the drawn frame points
        ring_bad, chain_bad = too_close_in(sol.points, sol.points, live, [pts.index(names[k]) for k in solved], axle,
                                           N, ring_limit[order], chain_limit[order], r_ring, cogs, check_chain,
                                           ring_first=True, fixed=coords,
                                           fixed_cols=[bike.index(names[k]) for k in drawn])
    else:
        ring_bad, chain_bad = _too_close_gathered(bike, sol, coords, live, sub.size, names, ring_limit, chain_limit)
    sub[live[ring_bad]] = 7
    if np.isfinite(chain_limit).any():
        sub[live[chain_bad & ~ring_bad]] = 8


def _held(names, solved_names) -> tuple[list[int], list[int]]:
    """Indices into ``names`` of the held points the solve returned, and of the others (frame points, as drawn)."""
    return ([k for k, n in enumerate(names) if n in solved_names],
            [k for k, n in enumerate(names) if n not in solved_names])


def _too_close_gathered(bike, sol, coords, live, G: int, names, ring_limit, chain_limit):
    """:func:`~linkage.synthesis.packaging.too_close` of the candidates ``live`` (of G), their paths gathered once.

    A held point the solve did not return (a frame point) is read from ``coords`` (G, n, 2).
    """
    pts = sol.point_names
    d = bike.drivetrain
    solved, drawn = _held(names, pts)
    cols = [pts.index(n) for n in (*(names[k] for k in solved), bike.wheels.rear_axle, *(i.point for i in d.idlers),
                                   *((d.output,) if d.output is not None else ()))]
    every = sol.points[:, :-1]  # every stroke sample but the sag state
    picked = every[live] if live.size < G else every
    picked = picked[:, :, cols]  # (g, N, solved + 1 + idlers (+ output), 2), one gather
    P = len(solved)
    paths = picked[:, :, :P]
    if drawn:  # the frame points after the solved ones (any order gives the same verdicts), the limits with them
        at_rest = (coords[live] if live.size < G else coords)[:, None, [bike.index(names[k]) for k in drawn]]
        paths = np.concatenate([paths, np.broadcast_to(at_rest, paths.shape[:2] + at_rest.shape[2:])], axis=2)
        order = solved + drawn
        ring_limit, chain_limit = np.asarray(ring_limit)[order], np.asarray(chain_limit)[order]

    def at(k):
        return picked[:, :, P + k]

    return too_close(bike, paths, at(0), ring_limit, chain_limit, [at(1 + j) for j in range(len(d.idlers))],
                     None if d.output is None else at(1 + len(d.idlers)), ring_first=True)


def _evaluate_chunk(problem: Problem, chunk) -> Evaluation:
    xy, sizes = chunk
    return evaluate_designs(problem, xy, sizes)


def evaluate_population(problem: Problem, xy: np.ndarray, sizes=None, *, workers: int = 1,
                        client=None) -> Evaluation:
    """:func:`evaluate_designs` over chunks of ``xy`` (G, k, 2) and ``sizes`` (G,), on threads or a dask client."""
    G = xy.shape[0]
    sizes = np.zeros(G, dtype=int) if sizes is None else np.asarray(sizes, dtype=int).reshape(G)
    n_chunks = max(1, workers if client is None else len(client.scheduler_info().get("workers", {})) or 1)
    size = min(CHUNK, max(1, math.ceil(G / n_chunks)))
    chunks = [(xy[a:a + size], sizes[a:a + size]) for a in range(0, G, size)]
    return join(map_chunks(partial(_evaluate_chunk, problem), chunks, workers=workers, client=client))


def join(evs) -> Evaluation:
    """One :class:`Evaluation` of evaluated chunks, in order."""
    values = {k: np.concatenate([e.values[k] for e in evs]) for k in evs[0].values}
    return Evaluation(values, np.concatenate([e.reason for e in evs]))


def map_chunks(fn, chunks, *, workers: int = 1, client=None) -> list:
    """``[fn(c) for c in chunks]``, on threads (``workers``) or a ``dask.distributed`` client; order kept.

    Each chunk on a thread of ``workers`` or a dask worker solves on that
    thread alone (:func:`~linkage.kinematics.evaluators.single_threaded`): the
    workers, not the kernel, spread the work over the cores.
    """
    chunks = list(chunks)
    if client is not None:  # a worker process runs under this process's settings (kernel, cache)
        if isinstance(fn, partial) and len(fn.args) == 1 and not fn.keywords:
            # the problem goes with every chunk as its pickle (a few kB) and is rebuilt once per worker process
            futures = client.map(_under_with, chunks, settings=options.current(), call=fn.func,
                                 first=Shipped(fn.args[0]), pure=False)
        else:
            futures = client.map(partial(_under, options.current(), fn), chunks, pure=False)
        return client.gather(futures)
    if workers is None or workers <= 1 or len(chunks) <= 1:
        return [fn(c) for c in chunks]
    with ThreadPoolExecutor(int(workers)) as pool:
        return list(pool.map(partial(_alone, fn), chunks))


def _alone(fn, chunk):
    with single_threaded():
        return fn(chunk)


def _under(settings, fn, chunk):
    with options.using(kernel=settings.kernel, cache=settings.cache), single_threaded():
        return fn(chunk)


class Shipped:
    """An object sent to dask workers as its pickle, and rebuilt once per worker process.

    A scattered future would do the same until the scheduler drops the
    replicas it thinks idle (its memory manager does, within seconds); the
    chunks then go to the worker that still holds the data, and another gets
    one only by stealing it and fetching the data.  A problem pickles to a
    few kB, so each chunk carries it; a worker rebuilds
    it only the first time it sees those bytes (:data:`SHIPPED_KEPT` kept),
    and keeps its caches (solving plans, compiled kernels) between chunks.
    In this process (a threads cluster), ``obj`` is the object itself.
    """

    __slots__ = ("obj",)

    def __init__(self, obj):
        self.obj = obj

    def __reduce__(self):
        return _rebuilt, (_pickled(self.obj),)


#: The shipped objects a worker process keeps, by their pickle.
SHIPPED_KEPT = 8
_REBUILT: dict = {}
_PICKLED: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _pickled(obj) -> bytes:
    try:
        blob = _PICKLED.get(obj)
    except TypeError:  # not weak-referenceable
        return pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    if blob is None:
        blob = _PICKLED[obj] = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    return blob


def _rebuilt(blob: bytes) -> Shipped:
    held = _REBUILT.pop(blob, None)
    if held is None:
        held = Shipped(pickle.loads(blob))
        while len(_REBUILT) >= SHIPPED_KEPT:
            _REBUILT.pop(next(iter(_REBUILT)))
    _REBUILT[blob] = held  # the most recently used last
    return held


def _under_with(chunk, *, settings, call, first):
    with options.using(kernel=settings.kernel, cache=settings.cache), single_threaded():
        return call(first.obj, chunk)


def check_workers(workers) -> int:
    """A positive worker count, or a one-line error."""
    return options.check_count("workers", workers)
