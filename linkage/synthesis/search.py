"""Searching designs: target bands and differential evolution.

:func:`optimize` moves points of a bike to meet target bands on metrics
(``anti_squat@sag`` in 95..110 %, ...), ranking the designs that meet every
band by a minimised (or maximised) metric, or by their distance to the
band centres.  The search is differential evolution
(:func:`~linkage.synthesis.evolution.evolve`): a whole population is one batch of
:func:`~linkage.synthesis.designs.evaluate_designs` (split into chunks for
threads or a ``dask.distributed`` client), then a polish step.  Candidates
that do not assemble or break a packaging check are infeasible, never an
error.  A run is deterministic for a given seed, whatever the number of
workers.

The score a search minimises, per candidate:

* infeasible geometry: ``INFEASIBLE`` (``1e12``);
* a band missed: ``BAND_MISSED (1e9) * (1 + sum of misses)``, each miss
  measured in band widths;
* every band met: the minimised metric (``-metric`` when maximised), or the
  mean squared distance to the centres of the closed bands, in half-widths
  (in 0..1; a half-open band such as ``kickback_end=:12`` is only met or
  missed).
"""

from __future__ import annotations

import itertools
import math
import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from ..design_check import check_design
from ..errors import LinkageError, UsageError
from ..fileio import json_safe
from .designs import REASONS, Evaluation, Problem, evaluate_designs, evaluate_drawn, evaluate_population, join
from .evolution import evolve
from .metrics import Metric, parse_metric
from .packaging import clearance_report
from .shocks import format_size

__all__ = ["Band", "parse_band", "shown", "Design", "OptimizeResult", "search", "scores", "closest_miss",
           "InfeasibleError", "INFEASIBLE", "BAND_MISSED"]

INFEASIBLE = 1e12
BAND_MISSED = 1e9
#: Designs are reported and written rounded to this many decimals of a mm.
DECIMALS = 2


def shown(value: float, *edges: float) -> str:
    """``value`` with the decimals that tell it from each finite edge (at least 2 significant digits)."""
    if value is None or not math.isfinite(value):
        return "-" if value is None or math.isnan(value) else ("inf" if value > 0 else "-inf")
    gaps = [abs(value - e) for e in edges if e is not None and math.isfinite(e) and value != e]
    decimals = 1 if abs(value) >= 10 else 2
    for g in gaps:
        decimals = max(decimals, min(9, math.ceil(-math.log10(g)) + 1) if g > 0 else decimals)
    return f"{value:.{decimals}f}"


@dataclass(frozen=True)
class Band:
    """A target band ``lo <= metric <= hi`` (either end may be infinite)."""

    metric: Metric
    lo: float
    hi: float
    curve: str = ""

    @property
    def centre(self) -> float:
        """Middle of the band (the finite end for a half-open band)."""
        if math.isfinite(self.lo) and math.isfinite(self.hi):
            return 0.5 * (self.lo + self.hi)
        return self.lo if math.isfinite(self.lo) else self.hi

    @property
    def scale(self) -> float:
        """Half-width of the band (1 for a half-open or zero-width band)."""
        w = 0.5 * (self.hi - self.lo)
        return w if math.isfinite(w) and w > 0 else 1.0

    def miss(self, values: np.ndarray) -> np.ndarray:
        """How far outside the band (in half-widths; 0 inside), shape of ``values``."""
        with np.errstate(invalid="ignore"):
            out = np.maximum(np.maximum(self.lo - values, values - self.hi), 0.0) / self.scale
        return np.where(np.isfinite(values), out, np.inf)

    def margins(self, values: np.ndarray) -> np.ndarray:
        """Distance (the metric's unit) to the nearer edge: positive inside, negative outside; -inf for NaN."""
        v = np.asarray(values, dtype=float)
        with np.errstate(invalid="ignore"):
            out = np.minimum(v - self.lo, self.hi - v)
        return np.where(np.isfinite(v), out, -np.inf)

    def shown_values(self, values: np.ndarray) -> np.ndarray:
        """The values :meth:`margins` measures (the metric itself)."""
        return np.asarray(values, dtype=float)

    def edges_at(self, i: int) -> tuple[float, float]:
        """The band's edges at sample ``i`` (the same everywhere for a plain band)."""
        return self.lo, self.hi

    def __str__(self) -> str:
        lo = f"{self.lo:g}" if math.isfinite(self.lo) else ""
        hi = f"{self.hi:g}" if math.isfinite(self.hi) else ""
        return f"{self.metric.text}={lo}:{hi}"


def parse_band(text: str, bike=None) -> Band:
    """``METRIC=LO:HI`` (either end may be empty: ``kickback_end=:12``)."""
    name, eq, rng = str(text).rpartition("=")  # a metric may hold "gear=RxC"; LO:HI holds no "="
    lo_s, colon, hi_s = rng.partition(":")
    if not eq or not colon:
        raise UsageError(f"target {text!r} must be METRIC=LO:HI, e.g. anti_squat@sag=95:110")
    try:
        lo = float(lo_s) if lo_s.strip() else -math.inf
        hi = float(hi_s) if hi_s.strip() else math.inf
    except ValueError:
        raise UsageError(f"target {text!r}: LO and HI must be numbers") from None
    if math.isnan(lo) or math.isnan(hi) or lo > hi:
        raise UsageError(f"target {text!r}: LO must not exceed HI")
    return Band(parse_metric(name, bike), lo, hi)


@dataclass(frozen=True)
class Design:
    """One design found by a search.

    Attributes
    ----------
    points : dict of str -> (float, float)
        The moved points' coordinates (mm).
    score : float
        What the search minimised (see the module docstring).
    values : dict of str -> float or list of float
        Every metric of the run (a list per cog for ``:all_gears``).
    meets : bool
        Whether every band holds.
    shock : (float, float)
        The shock's eye-to-eye length and stroke (mm), exactly.
    derived : dict of str -> (float, float)
        Points the design moves besides ``points``: the slid shock eye (mm).
    """

    points: dict
    score: float
    values: dict
    meets: bool
    shock: tuple = ()
    derived: dict = field(default_factory=dict)

    def bike(self, problem: Problem):
        """The design as a validated :class:`~linkage.bike.Bike`, with its shock size exactly."""
        return problem.design_bike({**self.points, **self.derived}, self.shock or None)

    def clearances(self, problem: Problem):
        """The clearance report of the design (:func:`linkage.synthesis.packaging.clearance_report`)."""
        return clearance_report(self.bike(problem), steps=problem.steps)


@dataclass(frozen=True)
class OptimizeResult:
    """The result of :func:`linkage.optimize`.

    Attributes
    ----------
    problem : Problem
    bands : tuple of Band
    objective : str or None
        ``"min:METRIC"`` / ``"max:METRIC"``, or None (distance to the band centres).
    designs : tuple of Design
        The best distinct designs, best first.
    history : ndarray, shape (generations,)
        Best score after each generation.
    evaluations : int
        Candidates evaluated.
    seconds : float
    seed : int or None
        The search's seed.
    start : dict or None
        Every metric of the bike as drawn.
    islands : int
        Independent populations the search evolved side by side.
    """

    problem: Problem
    bands: tuple
    objective: str | None
    designs: tuple
    history: np.ndarray
    evaluations: int
    seconds: float
    seed: int | None = None
    start: dict | None = None
    islands: int = 1

    def design_table(self, design: Design | None = None) -> dict:
        """The ``[design]`` table a written design carries: what was asked, so ``linkage check`` can re-ask it."""
        p = self.problem
        d = design if design is not None else self.best
        out: dict = {"moves": list(p.moves), "targets": [str(b) for b in self.bands if not b.curve]}
        curves = [b.curve for b in self.bands if b.curve]
        if curves:
            out["target_curves"] = curves
        if self.objective:
            out["objective"] = self.objective
        out.update(gear=f"{p.gear[0]}x{p.gear[1]}", attitude=p.attitude)
        if p.fork is not None:
            out["fork"] = p.fork
        out["steps"] = int(p.steps)
        if d.shock:
            out["shock"] = format_size(*d.shock)
        if p.ride is not None:
            out.update(road=p.ride[0], speed=float(p.ride[1]), ride_duration=float(p.ride[2]))
        if self.seed is not None:
            out["seed"] = int(self.seed)
        if self.islands > 1:
            out["islands"] = int(self.islands)
        out["version"] = __version__
        return out

    @property
    def best(self) -> Design:
        """The best design."""
        return self.designs[0]

    def __repr__(self) -> str:
        state = "meets every band" if self.designs and self.best.meets else "misses a band"
        return f"OptimizeResult({len(self.designs)} designs, best {state}, {self.evaluations} evaluations)"

    def to_json_dict(self) -> dict:
        """Plain data: bands, objective and every design (NaN as None)."""
        return json_safe({"bike": self.problem.bike.name, "moves": list(self.problem.moves),
                          "bands": [{"metric": b.metric.text, "lo": b.lo, "hi": b.hi, "unit": b.metric.unit}
                                    for b in self.bands],
                          "objective": self.objective, "evaluations": self.evaluations,
                          "designs": [{"points": {k: list(v) for k, v in d.points.items()}, "score": d.score,
                                       "meets": d.meets, "values": d.values, "shock": list(d.shock),
                                       "derived": {k: list(v) for k, v in d.derived.items()},
                                       "clearances": _clearances(d, self.problem)}
                                      for d in self.designs],
                          "history": self.history.tolist()})

    def to_table(self) -> str:
        """Each band's start and result values with units and margins, each point's move, each design's shock."""
        p = self.problem
        lines = [f"{p.bike.name}: {len(self.designs)} design{'s' if len(self.designs) != 1 else ''}, "
                 f"{self.evaluations} evaluations in {self.seconds:.1f} s"]
        if self.objective:
            lines.append(f"  objective {self.objective}")
        start = self.start or {}
        ranks = [f"#{r}" for r in range(1, len(self.designs) + 1)]
        lines.append(f"  {'band':<36} {'unit':<5} {'start':>10} " + " ".join(f"{r:>10} {'margin':>8}" for r in ranks))
        for b in self.bands:
            cells = []
            for d in self.designs:
                v, lo, hi, m = _worst(b, d.values.get(b.metric.text))
                cells.append(f"{shown(v, lo, hi):>10} {shown(m, 0.0):>8}")
            v0 = _worst(b, start.get(b.metric.text))[0] if b.metric.text in start else math.nan
            lines.append(f"  {str(b):<36} {b.metric.unit or '-':<5} {shown(v0, b.lo, b.hi):>10} " + " ".join(cells))
        others = [k for k in (self.designs[0].values if self.designs else {}) if k not in
                  {b.metric.text for b in self.bands}]
        for k in others:
            unit = parse_metric(k).unit or "-"
            v0 = start.get(k, math.nan)
            cells = [f"{shown(_scalar(d.values[k])):>10} {'':>8}" for d in self.designs]
            lines.append(f"  {k:<36} {unit:<5} {shown(_scalar(v0)):>10} " + " ".join(cells))
        for rank, d in enumerate(self.designs, 1):
            lines.append("")
            size = f"shock {d.shock[0]:g} x {d.shock[1]:g} mm" if d.shock else ""
            lines.append(f"  #{rank}  {'meets every band' if d.meets else 'misses a band'}  {size}")
            try:
                lines.extend(d.clearances(p).to_lines())
            except LinkageError:  # a design that is not a bike has no report
                pass
            for name, (x, y) in {**d.points, **d.derived}.items():
                x0, y0 = p.bike.point(name)
                dx, dy = x - x0, y - y0
                note = "  (slid: keeps the shock's size)" if name in d.derived else ""
                lines.append(f"    {name:<24} ({x0:.2f}, {y0:.2f}) -> ({x:.2f}, {y:.2f}) mm: moved "
                             f"{math.hypot(dx, dy):.2f} mm ({dx:+.2f}, {dy:+.2f}){note}")
        return "\n".join(lines) + "\n"


def _clearances(d: Design, problem: Problem):
    try:
        return d.clearances(problem).to_json_dict()
    except LinkageError:
        return None


def _scalar(v) -> float:
    if isinstance(v, (list, tuple, np.ndarray)):
        return float(np.max(v))
    return float(v) if v is not None else math.nan


def _worst(b: Band, v):
    """The value, edges and margin of band ``b`` where it is tightest (the worst cog or travel sample)."""
    if v is None:
        return math.nan, b.lo, b.hi, math.nan
    arr = np.atleast_1d(np.asarray(v, dtype=float))
    m = np.atleast_1d(b.margins(arr))
    k = int(np.argmin(m))
    lo, hi = b.edges_at(k)
    return float(np.ravel(b.shown_values(arr))[k]), lo, hi, float(m[k])


def scores(ev: Evaluation, bands, objective: str | None) -> np.ndarray:
    """The score of each candidate (lower is better; see the module docstring)."""
    G = ev.reason.size
    miss = np.zeros(G)
    for b in bands:
        m = b.miss(ev.values[b.metric.text])
        miss += m.max(axis=-1) if m.ndim > 1 else m
    if objective is None:
        d2 = np.zeros(G)
        closed = [b for b in bands if math.isfinite(b.lo) and math.isfinite(b.hi)]
        for b in closed:  # a half-open band is met or missed, it has no centre to aim at
            v = ev.values[b.metric.text]
            r = ((v - b.centre) / b.scale) ** 2
            d2 += r.max(axis=-1) if r.ndim > 1 else r
        inner = d2 / max(len(closed), 1)
    else:
        sense, _, text = objective.partition(":")
        v = ev.values[text]
        if v.ndim > 1:
            v = v.max(axis=-1) if sense == "min" else v.min(axis=-1)
        inner = v if sense == "min" else -v
    with np.errstate(invalid="ignore"):
        out = np.where(miss > 0, BAND_MISSED * (1.0 + np.minimum(miss, 1e3)), inner)
    out = np.where(np.isfinite(out), out, BAND_MISSED * 1001.0)
    return np.where(ev.feasible, out, INFEASIBLE)


def worst_miss(bands, ev: Evaluation, i: int) -> str:
    """The band candidate ``i`` misses most (in band widths), and by how much in its unit; "" if none."""
    if not ev.feasible[i]:
        return f"infeasible: {REASONS[int(ev.reason[i])]}"
    worst, text = 0.0, ""
    for b in bands:
        v = np.atleast_1d(ev.values[b.metric.text][i])
        rel = float(np.max(b.miss(v)))
        if rel > worst:
            off = -float(np.min(b.margins(v)))
            unit = f" {b.metric.unit}" if b.metric.unit else ""
            worst, text = rel, f"{b} missed by {shown(off, 0.0)}{unit}"
    return text


def decode(problem: Problem, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Design vectors (S, D) as moved points (S, k, 2) and shock-size indices (S,)."""
    k2 = 2 * len(problem.moves)
    pop = X[:, :k2].reshape(X.shape[0], -1, 2)
    n = len(problem.shock_sizes)
    sizes = np.clip(np.rint(X[:, k2]), 0, n - 1).astype(int) if X.shape[1] > k2 else np.zeros(X.shape[0], int)
    return pop, sizes


class _Objective:
    """The vectorised function differential evolution calls; keeps an archive of every candidate."""

    def __init__(self, problem, bands, objective, *, workers, client, bar):
        self.problem, self.bands, self.objective = problem, bands, objective
        self.workers, self.client, self.bar = workers, client, bar
        self.xs: list[np.ndarray] = []
        self.fs: list[np.ndarray] = []
        self.evs: list[Evaluation] = []
        self.best = math.inf
        self.worst = "no feasible candidate yet"

    def __call__(self, x):
        x = np.asarray(x, dtype=float)
        single = x.ndim == 1
        X = (x.reshape(-1, 1) if single else x).T  # (S, D)
        pop, sizes = decode(self.problem, X)
        ev = evaluate_population(self.problem, pop, sizes, workers=self.workers, client=self.client)
        f = scores(ev, self.bands, self.objective)
        self.xs.append(X)
        self.fs.append(f)
        self.evs.append(ev)
        i = int(np.argmin(f))
        if float(f[i]) < self.best:
            self.best = float(f[i])
            self.worst = worst_miss(self.bands, ev, i)
        return float(f[0]) if single else f


def search(problem: Problem, bands, *, objective: str | None = None, seed: int = 0, top: int = 3,
           popsize: int = 24, maxiter: int = 60, islands: int = 1, workers: int = 1, client=None, polish: bool = True,
           progress: bool | None = None) -> OptimizeResult:
    """Differential evolution over the moved points' bounds (see :func:`linkage.optimize`)."""
    bounds = [tuple(problem.bounds[k, axis]) for k in range(len(problem.moves)) for axis in (0, 1)]
    n_sizes = len(problem.shock_sizes)
    integrality = None
    if n_sizes > 1:  # the shock size: a discrete variable
        bounds.append((0.0, float(n_sizes - 1)))
        integrality = [False] * (len(bounds) - 1) + [True]
    t0 = time.perf_counter()
    bar = _bar(maxiter, progress)
    fn = _Objective(problem, bands, objective, workers=workers, client=client, bar=bar)
    history: list[float] = []

    def callback():
        history.append(fn.best)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(fn.worst if fn.best >= BAND_MISSED else f"every band met, score {fn.best:.4g}")

    x0 = np.concatenate([problem.bike.coords[problem.bike.index(n)] for n in problem.moves])
    if n_sizes > 1:
        x0 = np.append(x0, 0.0)
    x0 = np.clip(x0, [b[0] for b in bounds], [b[1] for b in bounds])
    try:
        res = evolve(fn, bounds, seed=int(seed), popsize=popsize, maxiter=maxiter, islands=islands, x0=x0,
                     callback=callback, integrality=integrality)
        if polish:
            polish_batched(fn, res.x, bounds, continuous=len(problem.moves) * 2)
    finally:
        if bar is not None:
            bar.close()
    X = np.concatenate(fn.xs)
    F = np.concatenate(fn.fs)
    refusals: list[str] = []
    designs = _distinct_best(problem, bands, objective, X, F, top, workers=workers, client=client,
                             refusals=refusals)
    if not designs or not designs[0].meets:
        archive = join(fn.evs)
        if refusals and not designs:
            raise InfeasibleError(f"{problem.bike.name}: every design found that the batch checks pass is refused "
                                  f"by the plausibility table (as linkage analyze would refuse it), e.g. "
                                  f"{refusals[0]}")
        if not archive.feasible.any() or not designs:
            raise InfeasibleError(f"{problem.bike.name}: " + closest_miss(bands, archive))
        conflict = smallest_conflict(problem, bands, archive, seed=int(seed), workers=workers, client=client)
        raise InfeasibleError(f"{problem.bike.name}: " + explain(conflict, bands, designs[0], archive),
                              conflict=conflict, compromise=designs[0])
    ev0 = evaluate_drawn(problem)
    start = {k: (v[0].tolist() if v.ndim > 1 else float(v[0])) for k, v in ev0.values.items()}
    return OptimizeResult(problem, tuple(bands), objective, designs, np.asarray(history), int(F.size),
                          time.perf_counter() - t0, seed=int(seed), start=start, islands=int(islands))


#: Steps (mm) of the batched polish: the first, and the last (below the 0.01 mm a bike file is written to).
POLISH_START, POLISH_END = 2.0, 0.004


def polish_batched(fn, x, bounds, *, continuous: int, rounds: int = 60) -> np.ndarray:
    """A compass search from ``x``, each round one batch: every coordinate +- three step sizes.

    The polish step of :func:`search`: where scipy's polish evaluates one
    candidate at a time, each round here evaluates ``6 * continuous``
    candidates at once (steps ``h``, ``h/4``, ``h/16`` along each of the
    first ``continuous`` coordinates, both ways); the best improvement is
    taken and ``h`` becomes its step, else ``h`` shrinks 64-fold, down to
    :data:`POLISH_END` mm.  Returns the best point.
    """
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    x = np.asarray(x, dtype=float).copy()
    f = float(np.atleast_1d(fn(x[:, None]))[0])
    h = POLISH_START
    eye = np.eye(x.size)[:continuous]
    for _ in range(rounds):
        if h < POLISH_END:
            break
        scales = np.array([h, h / 4, h / 16])
        steps = (scales[:, None, None, None] * np.array([1.0, -1.0])[None, :, None, None]
                 * eye[None, None]).reshape(-1, x.size)  # (scale, sign, coordinate) order
        cand = np.clip(x + steps, lo, hi)
        F = np.asarray(fn(cand.T))
        i = int(np.argmin(F))
        if F[i] < f:
            x, f = cand[i], float(F[i])
            h = float(scales[i // (2 * continuous)])
        else:
            h /= 64.0
    return x


class InfeasibleError(UsageError):
    """No candidate met every band.

    The message names the smallest set of bands that conflict and the best
    compromise found, with each band's miss in its unit.

    Attributes
    ----------
    conflict : tuple of Band
        The smallest set of bands no candidate met together (empty when unknown).
    compromise : Design or None
        The candidate closest to meeting every band.
    """

    def __init__(self, message: str, *, conflict: tuple = (), compromise=None):
        super().__init__(message)
        self.conflict = tuple(conflict)
        self.compromise = compromise


#: Cheap re-runs of the search that :func:`smallest_conflict` may spend.
CONFLICT_RUNS = 40


def _met(bands, ev: Evaluation) -> np.ndarray:
    """Which band (columns) each candidate (rows) meets, feasible candidates only."""
    cols = []
    for b in bands:
        m = b.miss(ev.values[b.metric.text])
        cols.append((m.max(axis=-1) if m.ndim > 1 else m) == 0)
    return np.stack(cols, axis=1)[ev.feasible] if cols else np.zeros((0, 0), bool)


def smallest_conflict(problem: Problem, bands, archive: Evaluation, *, seed: int = 0, workers: int = 1,
                      client=None) -> tuple:
    """The smallest set of ``bands`` that no design meets together.

    Subsets are tried from the smallest up.  A subset some candidate of the
    ``archive`` (every candidate the failed search evaluated) meets is
    satisfiable; any other is searched again cheaply on its own (a short
    differential evolution, stopped as soon as one candidate meets it).  The
    first subset still unmet is returned; with many bands, when the budget of
    :data:`CONFLICT_RUNS` re-runs is spent, every band.
    """
    bands = tuple(bands)
    met = _met(bands, archive)
    runs = 0
    for size in range(1, len(bands) + 1):
        for subset in itertools.combinations(range(len(bands)), size):
            if met.size and np.any(np.all(met[:, list(subset)], axis=1)):
                continue
            if runs >= CONFLICT_RUNS:
                return bands
            runs += 1
            found = _search_subset(problem, [bands[i] for i in subset], seed=seed, workers=workers, client=client)
            if found is None:
                return tuple(bands[i] for i in subset)
            row = _met(bands, found)
            met = np.concatenate([met, row]) if met.size else row
    return bands


def _search_subset(problem, bands, *, seed, workers, client) -> Evaluation | None:
    """A short search for a candidate meeting every one of ``bands``: its evaluations, or None if none met them."""
    bounds = [tuple(problem.bounds[k, axis]) for k in range(len(problem.moves)) for axis in (0, 1)]
    integrality = None
    if len(problem.shock_sizes) > 1:
        bounds.append((0.0, float(len(problem.shock_sizes) - 1)))
        integrality = [False] * (len(bounds) - 1) + [True]
    fn = _Objective(problem, bands, None, workers=workers, client=client, bar=None)
    evolve(fn, bounds, seed=seed, popsize=8, maxiter=20, integrality=integrality,
           callback=lambda: fn.best < BAND_MISSED)
    if fn.best >= BAND_MISSED:
        return None
    ev = join(fn.evs)
    keep = np.flatnonzero(ev.feasible)
    return Evaluation({k: v[keep] for k, v in ev.values.items()}, ev.reason[keep])


def explain(conflict, bands, compromise: Design, archive: Evaluation) -> str:
    """One line: the conflicting bands, and the best compromise with each band's miss in its unit."""
    if len(conflict) == 1:
        head = closest_miss(conflict, archive)
    else:
        names = [str(b) for b in conflict]
        head = (f"no design meets every band: the bands {', '.join(names[:-1])} and {names[-1]} conflict "
                "(each can be met, never all together)")
    parts = []
    for b in bands:
        v = compromise.values.get(b.metric.text)
        m = float(np.min(b.margins(np.atleast_1d(np.asarray(v, dtype=float))))) if v is not None else -math.inf
        unit = f" {b.metric.unit}" if b.metric.unit else ""
        parts.append(f"{b} {'holds' if m >= 0 else 'missed by ' + shown(-m, 0.0) + unit}")
    return f"{head}; best compromise: {', '.join(parts)}"


#: Rounds of :func:`_distinct_best` looking further down the archive for designs the plausibility table takes.
PLAUSIBLE_ROUNDS = 7


def _distinct_best(problem, bands, objective, X, F, top, *, workers, client, refusals=None) -> tuple:
    """The ``top`` best archive entries at least 0.5 mm apart, rounded to 0.01 mm and measured again.

    A design :func:`linkage.design_check.check_design` refuses is never
    returned (:func:`refusal`): while fewer than ``top`` are kept, the next
    distinct entries of the archive are measured, twice as many each round
    (at most :data:`PLAUSIBLE_ROUNDS` rounds); the refusals met are appended
    to the list ``refusals``.
    """
    order = np.argsort(F, kind="stable")
    order = order[F[order] < INFEASIBLE]
    picked: list[int] = []
    kept: list[Design] = []
    pos = 0
    for round_ in range(PLAUSIBLE_ROUNDS):
        batch: list[int] = []
        # a few more than asked for (rounding can push one at a band's edge out of it), twice as many each round
        while pos < order.size and len(batch) < 4 * top * 2 ** round_:
            i = int(order[pos])
            pos += 1
            if all(np.max(np.abs(X[i] - X[j])) >= 0.5 for j in picked):
                picked.append(i)
                batch.append(i)
        if not batch:
            break
        for d in sorted(_measured(problem, bands, objective, X[batch]), key=lambda d: (not d.meets, d.score)):
            if len(kept) >= top:
                break
            why = refusal(problem, d)
            if why is None:
                kept.append(d)
            elif refusals is not None:
                refusals.append(why)
        if len(kept) >= top:
            break
    return tuple(sorted(kept, key=lambda d: (not d.meets, d.score)))


def _measured(problem, bands, objective, X) -> list:
    """The designs of archive rows ``X``, rounded to 0.01 mm as a bike file holds them and measured again."""
    xy, sizes = decode(problem, X)
    xy = np.round(xy, DECIMALS)  # what a bike file holds; measured again as written
    coords = problem.design_coords(xy, sizes, decimals=DECIMALS)
    ev = evaluate_designs(problem, xy, sizes, coords=coords)
    out = []
    for r in range(X.shape[0]):
        values = {k: (v[r].tolist() if v.ndim > 1 else float(v[r])) for k, v in ev.values.items()}
        meets = bool(ev.feasible[r]) and all(
            float(np.max(b.miss(ev.values[b.metric.text][r]))) == 0.0 for b in bands)
        out.append(design_of(problem, xy, sizes, coords, r, score=float(scores(_row(ev, r), bands, objective)[0]),
                             values=values, meets=meets))
    return out


def design_of(problem: Problem, xy, sizes, coords, r: int, *, score: float = math.nan, values=None,
              meets: bool = True) -> Design:
    """Row ``r`` of moved points ``xy`` (G, k, 2), shock-size indices ``sizes`` and full ``coords`` as a Design."""
    slid, o = bool(problem.slides(sizes[r:r + 1])[0]), problem._slide[1]  # this row's size only
    pts = {n: (float(xy[r, k, 0]), float(xy[r, k, 1])) for k, n in enumerate(problem.moves)}
    derived = {problem.slid_eye: (float(coords[r, o, 0]), float(coords[r, o, 1]))} if slid else {}
    for n in derived:
        pts.pop(n, None)
    return Design(pts, score, values or {}, meets,
                  shock=problem.shock_sizes[int(sizes[r])] if slid else
                  (float(problem.bike.shock.eye_to_eye), float(problem.bike.shock.stroke)), derived=derived)


def refusal(problem: Problem, design: Design) -> str | None:
    """Why ``linkage analyze`` would refuse the design (it is no bike, or a design-stage refuse bound), or None.

    The batch mask applies the static and motion refuse bounds of
    :mod:`linkage.plausibility`; the design-stage ones (anti-squat, anti-rise,
    chain growth and kickback in every gear, the geometry at top-out) are
    checked here, on each design returned, exactly as every command checks a
    bike it loads (:func:`linkage.design_check.check_design`).
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a warning about a candidate is the written file's, not the search's
            check_design(design.bike(problem))
    except LinkageError as exc:
        return str(exc)
    return None


def _row(ev: Evaluation, r: int) -> Evaluation:
    return Evaluation({k: v[r:r + 1] for k, v in ev.values.items()}, ev.reason[r:r + 1])


def closest_miss(bands, ev: Evaluation) -> str:
    """One line naming the band no candidate met and the closest value found."""
    feas = ev.feasible
    if not feas.any():
        codes, counts = np.unique(ev.reason, return_counts=True)
        return f"no candidate is feasible (most: {REASONS[int(codes[np.argmax(counts)])]})"
    for b in bands:
        v = ev.values[b.metric.text][feas]
        m = b.miss(v)
        m = m.max(axis=-1) if m.ndim > 1 else m
        if np.all(m > 0):
            vk = np.ravel(v[int(np.argmin(m))])
            val = float(vk[int(np.argmax(b.miss(vk)))])
            unit = f" {b.metric.unit}" if b.metric.unit else ""
            return f"no candidate meets the band {b}{unit} (closest value found: {val:.4g}{unit})"
    return "no candidate meets every band at once"


def _bar(total, progress):
    if progress is False:
        return None
    from tqdm import tqdm

    tty = bool(getattr(sys.stderr, "isatty", lambda: False)())
    return tqdm(total=total, desc="optimize", unit="gen", leave=False, disable=not (tty or progress),
                file=sys.stderr)
