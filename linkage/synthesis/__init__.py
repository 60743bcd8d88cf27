"""Synthesis: from target curves to pivot locations.

:func:`optimize` moves named points of a bike until the design meets target
bands on any metric of :mod:`linkage.synthesis.metrics`, inside shapely
regions and the default packaging keep-outs
(:mod:`linkage.synthesis.designs`); :func:`pareto_front` gives the non-dominated
designs over two metrics; :func:`sweep` evaluates a full-factorial grid.
All three evaluate whole populations at once with
:func:`~linkage.kinematics.solver.solve_batch`, on threads (``workers``) or
on a ``dask.distributed`` cluster (``client``; install the ``distributed``
extra).  Nothing here is imported by ``import linkage``.

Examples
--------
>>> import linkage
>>> bike = linkage.examples.load("horst")
>>> res = linkage.optimize(bike, moves=["horst_pivot"], targets=["anti_squat@sag=120:140"],
...                        maxiter=3, popsize=6, seed=1, progress=False)
>>> res.best.meets
True
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from .. import budget
from ..errors import UsageError
from ..extras import install_hint
from ..geometry import fork_mode
from ..options import BOUNDS, Attitude, check_count
from ..pivots.candidates import clearance
from ..pivots.regions import load_region, rectangle, region_from_bike, region_names
from ..ride.roads import parse_road
from .cluster import IDENTIFY_SECONDS, check_address, identify, local_cluster
from .packaging import CHAIN_CLEARANCE, CHAINRING_CLEARANCE
from .designs import DEFAULT_MIN_SPACING, RIDE_DEFAULTS, Evaluation, Problem, check_workers, evaluate_designs
from .metrics import Metric, did_you_mean, parse_metric
from .fronts import ParetoResult, SweepResult, pareto, sweep_designs
from .search import Band, Design, InfeasibleError, OptimizeResult, parse_band, search
from .shocks import load_sizes, parse_size
from .targets import parse_curve_target

__all__ = ["optimize", "pareto_front", "sweep", "make_problem", "Problem", "Band", "Design", "Metric",
           "OptimizeResult", "ParetoResult", "SweepResult", "Evaluation", "InfeasibleError", "evaluate_designs",
           "parse_metric", "parse_band", "connect"]

#: Default half-size (mm) of the square a moved point may range over when no region is given.
DEFAULT_SPAN = 40.0


def make_problem(bike, moves: Sequence[str], metrics: Sequence[str | Metric], *, gear=None, attitude: str = "level",
                 steps: int = 101, regions: Mapping | None = None, feasible: bool | None = None,
                 lengths: Sequence = (), keep_out: Sequence = (), span: float = DEFAULT_SPAN,
                 min_spacing: float = DEFAULT_MIN_SPACING, tyre_clearance: float = 0.0,
                 default_keep_out: bool = True, fork: str | None = None, shock=None,
                 shock_sizes=None, chainring_clearance: float | None = CHAINRING_CLEARANCE,
                 chain_clearance: float | None = CHAIN_CLEARANCE, ignore_regions: bool = False,
                 road: str | None = None, speed: float | None = None, ride_duration: float | None = None) -> Problem:
    """The search space and checks of a design problem.

    Parameters
    ----------
    bike : Bike
    moves : sequence of str
        Points to move.
    metrics : sequence of str or Metric
        Metrics to compute (see :mod:`linkage.synthesis.metrics`).
    gear : str or (int, int), optional
    attitude : {"level", "pitch"}
    steps : int
        Stroke samples each candidate is solved and checked on.
    regions : mapping of str -> shapely geometry or str, optional
        A region per moved point: a geometry, a polygon file, or the name of
        a ``[regions.NAME]`` table of the bike file.
    feasible : bool, optional
        True: every moved point must have a ``[regions.POINT]`` table, and
        stays in it; the default (None) uses the table of each moved point
        that has one; ``ignore_regions`` (or False) uses none.
    ignore_regions : bool
        Ignore the bike file's ``[regions]`` tables.
    chainring_clearance, chain_clearance : float or None
        Margins (mm) of the chainring and chain-run keep-outs
        (:mod:`linkage.synthesis.packaging`), part of the default keep-outs
        (None turns one off).
    lengths : sequence of (str, str, float, float)
        Distance ranges (mm) between two points of the design.
    keep_out : sequence of shapely geometries
        Areas no moved point may occupy.
    span : float
        Half-size (mm) of the square around the drawn position for a point without a region.
    min_spacing, tyre_clearance : float
        The default packaging keep-outs (mm): see :mod:`linkage.synthesis.designs`.
    default_keep_out : bool
        False turns both packaging keep-outs off.
    fork : {"top", "sag", "follow"}, optional
        Fork mode of the pitch attitude (default: ``sag`` with ``[fork]``, else ``top``).
    shock : str or (float, float), optional
        The shock size every design has, ``"210x55"`` (default: the bike's own, held).
    road, speed, ride_duration : optional
        The ride of the ``comfort_av`` metric: a road as ``linkage ride --road``
        takes it, or an ISO 8608 class letter (default ``C``), the speed (m/s,
        default 5) and the simulated seconds (default 4).
    shock_sizes : str or sequence of (float, float), optional
        Sizes the search chooses among: ``"metric"``, ``"trunnion"``, a TOML
        file (see :mod:`linkage.synthesis.shocks`) or pairs.

    Returns
    -------
    Problem
    """
    moves = tuple(dict.fromkeys(moves))
    if not moves:
        raise UsageError("give at least one point to move")
    for name in moves:
        check_point(bike, name)
    Attitude.parse(attitude)
    fork = fork_mode(bike, fork)
    steps = check_count("search_steps", steps, "steps")
    span = _positive(span, "span")
    regions = dict(regions or {})
    for name in regions:
        if name not in moves:
            raise UsageError(f"a region is given for {name!r}, which is not moved (moved: {', '.join(moves)})")
    geoms, bounds = [], []
    for name in moves:
        geom = None
        spec = regions.get(name)
        if isinstance(spec, str):
            geom = region_from_bike(bike, spec) if spec in region_names(bike) else load_region(spec)
        elif spec is not None:
            geom = spec
        if feasible or (feasible is None and not ignore_regions and name in region_names(bike)):
            own = region_from_bike(bike, name)
            geom = own if geom is None else geom.intersection(own)
        x, y = bike.point(name)
        if geom is None:
            geom = rectangle(x - span, x + span, y - span, y + span)
        for k in keep_out:
            geom = geom.difference(k)
        if geom.is_empty or not geom.area > 0:
            raise UsageError(f"the region of {name!r} is empty")
        x0, y0, x1, y1 = geom.bounds
        geoms.append(geom)
        bounds.append([[x0, x1], [y0, y1]])
    checked = []
    for item in lengths:
        a, b, lo, hi = item
        check_point(bike, a)
        check_point(bike, b)
        lo, hi = float(lo), float(hi)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
            raise UsageError(f"length {a}-{b}: need 0 <= MIN <= MAX, not {lo:g}..{hi:g}")
        checked.append((a, b, lo, hi))
    parsed = tuple(m if isinstance(m, Metric) else parse_metric(m, bike) for m in metrics)
    return Problem(bike, moves, tuple(geoms), np.array(bounds, dtype=float), parsed, bike.gear(gear),
                   attitude=attitude, steps=int(steps), lengths=tuple(checked),
                   min_spacing=clearance(min_spacing, "min spacing") if default_keep_out else None,
                   tyre_clearance=clearance(tyre_clearance, "tyre clearance") if default_keep_out else None,
                   fork=fork, shock_sizes=_shock_sizes(shock, shock_sizes),
                   chainring_clearance=clearance(chainring_clearance, "chainring clearance")
                   if default_keep_out and chainring_clearance is not None else None,
                   chain_clearance=clearance(chain_clearance, "chain clearance")
                   if default_keep_out and chain_clearance is not None else None,
                   ride=_ride(road, speed, ride_duration) if any(m.name == "comfort_av" for m in parsed) else None)


def _ride(road, speed, duration) -> tuple:
    spec = RIDE_DEFAULTS[0] if road is None else str(road)
    if len(spec) == 1 and spec.upper() in "ABCDEFGH":
        spec = f"iso8608:{spec.upper()}"
    parse_road(spec)  # a one-line error for a bad road
    v = RIDE_DEFAULTS[1] if speed is None else float(speed)
    if not budget.MIN_SPEED <= v <= budget.MAX_SPEED:
        raise UsageError(f"speed must be {budget.MIN_SPEED:g} to {budget.MAX_SPEED:g} m/s, not {v:g}")
    t = RIDE_DEFAULTS[2] if duration is None else float(duration)
    if not 0.5 <= t <= 60:
        raise UsageError(f"ride duration must be 0.5 to 60 s, not {t:g}")
    return (spec, v, t, RIDE_DEFAULTS[3])


def _shock_sizes(shock, sizes) -> tuple:
    if shock is not None and sizes is not None:
        raise UsageError("give either a shock size or shock sizes to choose from, not both")
    if shock is not None:
        return (parse_size(shock) if isinstance(shock, str) else parse_size(f"{shock[0]}x{shock[1]}"),)
    if sizes is None:
        return ()
    if isinstance(sizes, str):
        return load_sizes(sizes)
    return tuple(parse_size(f"{e}x{s}") for e, s in sizes)


def check_point(bike, name: str) -> None:
    """A one-line error naming the closest point and listing the bike's points, for an unknown ``name``."""
    if name not in bike.point_names:
        where = f"{bike.source}: " if bike.source else ""
        raise UsageError(f"{where}unknown point {name!r}{did_you_mean(name, bike.point_names)} "
                         f"(the points are {', '.join(bike.point_names)})")


def _positive(value, what, *, zero=False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{what} must be a number of mm, not {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not zero) or v > 1e5:
        raise UsageError(f"{what} must be a {'non-negative' if zero else 'positive'} number of mm up to 1e5, "
                         f"not {value}")
    return v


def _objective(minimize, maximize, bike) -> tuple[str | None, list[str]]:
    if minimize is not None and maximize is not None:
        raise UsageError("give either minimize or maximize, not both")
    if minimize is None and maximize is None:
        return None, []
    text = minimize if minimize is not None else maximize
    m = parse_metric(text, bike)
    return f"{'min' if minimize is not None else 'max'}:{m.text}", [m.text]


def optimize(bike, *, moves: Sequence[str], targets: Sequence[str | Band], minimize: str | None = None,
             maximize: str | None = None, target_curves: Sequence[str] = (), top: int = 3, seed: int = 0,
             popsize: int = 24, maxiter: int = 60, islands: int = 1,
             workers: int = 1, client=None, polish: bool = True, progress: bool | None = None,
             **problem_options) -> OptimizeResult:
    """Move ``moves`` until the design meets every target band.

    Parameters
    ----------
    bike : Bike
    moves : sequence of str
        Points to move.
    targets : sequence of str or Band
        Bands ``METRIC=LO:HI`` (``anti_squat@sag=95:110``, ``kickback_end=:12``).
    target_curves : sequence of str
        Curve targets ``CURVE=FILE.csv:TOL`` (see :mod:`linkage.synthesis.targets`).
    minimize, maximize : str, optional
        A metric ranking the designs that meet every band; without one,
        designs are ranked by their distance to the band centres.
    top : int
        Distinct designs returned (at least 0.5 mm apart).
    seed : int
        The search is deterministic for a given seed, whatever ``workers``.
    popsize, maxiter : int
        Differential evolution's population per moved coordinate (the
        population is ``popsize`` times the coordinates, rounded up to a
        power of two) and its generations
        (:func:`linkage.synthesis.evolution.evolve`).
    islands : int
        Independent searches run side by side, their candidates evaluated in
        one batch per generation (island 0 is the search of ``seed`` alone);
        the designs are the best of all.  Larger batches let a cluster pay.
    workers : int
        Threads evaluating chunks of each population.
    client : dask.distributed.Client, optional
        Evaluate chunks on this cluster instead.
    polish : bool
        Finish with a batched compass search
        (:func:`linkage.synthesis.search.polish_batched`).
    progress : bool, optional
        Progress bar with the best score (default: on a terminal).
    **problem_options
        Passed to :func:`make_problem` (``gear``, ``attitude``, ``regions``,
        ``feasible``, ``lengths``, ``keep_out``, ``span``, ``min_spacing``,
        ``tyre_clearance``, ``default_keep_out``, ``steps``).

    Returns
    -------
    OptimizeResult

    Raises
    ------
    InfeasibleError
        No candidate met every band: the message names the band and the closest value found.
    """
    if not targets and not target_curves:
        raise UsageError("give at least one target band METRIC=LO:HI (or a curve target)")
    bands = [t if isinstance(t, Band) else parse_band(t, bike) for t in targets]
    if target_curves:
        bands += [t if isinstance(t, Band) else parse_curve_target(t, bike) for t in target_curves]
    objective, extra = _objective(minimize, maximize, bike)
    for name, value, lo in (("top", top, 1), ("popsize", popsize, 4), ("maxiter", maxiter, 1)):
        size = BOUNDS["search_size"]
        dataclasses.replace(size, lo=max(size.lo, lo)).check(value, name)
    _seed(seed)
    check_count("islands", islands)
    metrics: list[str | Metric] = list(dict.fromkeys([*(b.metric for b in bands), *extra]))
    problem = make_problem(bike, moves, metrics, **problem_options)
    return search(problem, bands, objective=objective, seed=int(seed), top=int(top), popsize=int(popsize),
                  maxiter=int(maxiter), islands=int(islands), workers=check_workers(workers), client=client,
                  polish=polish, progress=progress)


def pareto_front(bike, *, moves: Sequence[str], axes: Sequence[str], targets: Sequence[str | Band] = (),
                 samples: int = 4096, seed: int = 0, workers: int = 1, client=None,
                 **problem_options) -> ParetoResult:
    """The non-dominated designs over two metrics (each ``METRIC`` minimised, or ``max:METRIC``).

    ``samples`` quasi-random (scrambled Sobol) designs over the moved points'
    regions are evaluated; those that are feasible and meet every band in
    ``targets`` are reduced to their non-dominated set.
    """
    if len(axes) != 2:
        raise UsageError("a Pareto front needs exactly two metrics, M1,M2")
    check_count("samples", samples)
    _seed(seed)
    named = []
    for a in axes:
        sense, text = ("max", a[4:]) if a.startswith("max:") else ("min", a[4:] if a.startswith("min:") else a)
        named.append(f"{sense}:{parse_metric(text, bike).text}")
    bands = [t if isinstance(t, Band) else parse_band(t, bike) for t in targets]
    metrics = list(dict.fromkeys([*(n.partition(":")[2] for n in named), *(b.metric.text for b in bands)]))
    problem = make_problem(bike, moves, metrics, **problem_options)
    return pareto(problem, bands, named, samples=int(samples), seed=int(seed), workers=check_workers(workers),
                  client=client)


def sweep(bike, points: Sequence[str], grid, metrics: Sequence[str], *, client=None, workers: int = 1,
          **problem_options) -> SweepResult:
    """Every combination of candidate positions of ``points`` (full factorial), with ``metrics``.

    Parameters
    ----------
    bike : Bike
    points : sequence of str
        The moved points.
    grid : mapping of str -> Grid or array_like of shape (c, 2)
        Candidate positions per point (a :class:`~linkage.pivots.regions.Grid`
        contributes its nodes inside its region).
    metrics : sequence of str
    client : dask.distributed.Client, optional
        Evaluate chunks of 2 x 10^4 combinations on this cluster.
    workers : int
        Threads, when no client is given.
    **problem_options
        Passed to :func:`make_problem`.

    Returns
    -------
    SweepResult
    """
    cands = []
    for name in points:
        if name not in grid:
            raise UsageError(f"no candidate positions for {name!r}")
        g = grid[name]
        cands.append(g.points[g.inside] if hasattr(g, "inside") else np.asarray(g, dtype=float).reshape(-1, 2))
    problem_options.setdefault("span", 1e5)
    problem = make_problem(bike, points, metrics, **problem_options)
    return sweep_designs(problem, cands, workers=check_workers(workers), client=client)


def _seed(seed) -> None:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**32:
        raise UsageError(f"seed must be an integer from 0 to 2**32 - 1, not {seed!r}")


def connect(address: str, *, workers: int = 2):
    """A ``dask.distributed`` client: ``"local"`` starts a LocalCluster on this machine (threads, on 127.0.0.1).

    Raises a one-line error when the ``distributed`` extra is not installed,
    the address is malformed, or no scheduler answers at it within
    :data:`~linkage.synthesis.cluster.IDENTIFY_SECONDS` (see
    :mod:`linkage.synthesis.cluster`: a refused port fails at once, a port
    that accepts but is not a scheduler within that deadline).
    """
    where = None if address == "local" else check_address(address)
    if where is not None:
        identify(where)  # before dask is imported: a refused port fails at once
    try:
        from dask.distributed import Client
    except ImportError:
        raise UsageError(f"--dask needs the distributed extra (dask.distributed is not installed): "
                         f"{install_hint('distributed')}") from None
    if where is None:
        return Client(local_cluster(workers))  # every server on 127.0.0.1
    try:
        return Client(str(where), timeout=max(IDENTIFY_SECONDS, 1.0))
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"cannot reach the dask scheduler at {where}: {exc}") from None
