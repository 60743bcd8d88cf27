"""Trade-offs and sweeps: Pareto fronts over two metrics, and full-factorial sweeps."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np

from ..errors import UsageError
from ..fileio import json_safe
from ..plot import axes_for
from .designs import Evaluation, Problem, evaluate_designs, evaluate_population, join, map_chunks
from .metrics import parse_metric
from .search import InfeasibleError, closest_miss, design_of, refusal

__all__ = ["ParetoResult", "SweepResult", "non_dominated", "pareto", "sweep_designs"]


@dataclass(frozen=True)
class ParetoResult:
    """Non-dominated designs over two metrics.

    Attributes
    ----------
    problem : Problem
    axes : (str, str)
        The two objectives, each ``min:METRIC`` or ``max:METRIC``.
    points : ndarray, shape (P, k, 2)
        The moved points of each non-dominated design (mm), sorted by the first metric.
    values : dict of str -> ndarray, shape (P,)
        Every metric of each.
    evaluations : int
    """

    problem: Problem
    axes: tuple
    points: np.ndarray
    values: dict
    evaluations: int

    def __repr__(self) -> str:
        return f"ParetoResult({self.points.shape[0]} designs over {' / '.join(self.axes)})"

    def to_json_dict(self) -> dict:
        """Plain data (NaN as None)."""
        return json_safe({"bike": self.problem.bike.name, "moves": list(self.problem.moves), "axes": list(self.axes),
                          "evaluations": self.evaluations,
                          "designs": [{"points": {n: self.points[i, k].tolist()
                                                  for k, n in enumerate(self.problem.moves)},
                                       "values": {m: float(v[i]) for m, v in self.values.items()}}
                                      for i in range(self.points.shape[0])]})

    def to_table(self) -> str:
        """The front as aligned text."""
        a, b = (t.partition(":")[2] for t in self.axes)
        lines = [f"{self.problem.bike.name}: {self.points.shape[0]} non-dominated designs of "
                 f"{self.evaluations} ({self.axes[0]} against {self.axes[1]})",
                 f"  {a:>24} {b:>24}   " + "  ".join(self.problem.moves)]
        for i in range(self.points.shape[0]):
            pts = "  ".join(f"({x:.1f}, {y:.1f})" for x, y in self.points[i])
            lines.append(f"  {self.values[a][i]:>24.4g} {self.values[b][i]:>24.4g}   {pts}")
        return "\n".join(lines) + "\n"

    def plot(self, *, ax=None):
        """The front: one metric against the other; returns the axes."""
        ax = axes_for(ax)
        a, b = (t.partition(":")[2] for t in self.axes)
        ax.plot(self.values[a], self.values[b], "o-", ms=4, label=f"non-dominated designs ({self.points.shape[0]})")
        labels = []
        for t in self.axes:
            sense, _, text = t.partition(":")
            unit = parse_metric(text).unit
            labels.append(f"{text} ({unit or '-'}; {'lower' if sense == 'min' else 'higher'} is better)")
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_title(f"{self.problem.bike.name}: non-dominated designs of {self.evaluations}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        return ax


def non_dominated(f: np.ndarray) -> np.ndarray:
    """Mask of the rows of ``f`` (P, 2), both minimised, that no other row dominates."""
    order = np.lexsort((f[:, 1], f[:, 0]))
    keep = np.zeros(f.shape[0], dtype=bool)
    best = math.inf
    for i in order:
        if f[i, 1] < best:
            keep[i] = True
            best = f[i, 1]
    return keep


def pareto(problem: Problem, bands, axes, *, samples: int = 4096, seed: int = 0, workers: int = 1,
           client=None) -> ParetoResult:
    """The non-dominated designs over two objectives, among ``samples`` quasi-random feasible designs.

    A design :func:`linkage.design_check.check_design` refuses (a
    design-stage bound of the plausibility table, as ``linkage analyze``
    applies it) is left out, and the front is taken again without it: the
    designs it dominated may join.
    """
    from scipy.stats import qmc

    k = len(problem.moves)
    lo = problem.bounds[:, :, 0].reshape(-1)
    hi = problem.bounds[:, :, 1].reshape(-1)
    sobol = qmc.Sobol(2 * k, scramble=True, seed=int(seed))
    m = max(1, int(math.ceil(math.log2(max(int(samples), 2)))))
    u = sobol.random_base2(m)[: int(samples)]
    xy = (lo + u * (hi - lo)).reshape(-1, k, 2)
    xy = np.concatenate([problem.bike.coords[[problem.bike.index(n) for n in problem.moves]][None], xy])
    ev = evaluate_population(problem, xy, workers=workers, client=client)
    ok = ev.feasible.copy()
    for b in bands:
        miss = b.miss(ev.values[b.metric.text])
        ok &= (miss.max(axis=-1) if miss.ndim > 1 else miss) == 0
    cols = []
    for t in axes:
        sense, _, text = t.partition(":")
        v = ev.values[text]
        if v.ndim > 1:
            v = v.max(axis=-1) if sense == "min" else v.min(axis=-1)
        cols.append(v if sense == "min" else -v)
    f = np.stack(cols, axis=-1)
    ok &= np.all(np.isfinite(f), axis=1)
    if not ok.any():
        raise InfeasibleError(f"{problem.bike.name}: among {xy.shape[0]} samples, " + closest_miss(bands, ev))
    idx = np.flatnonzero(ok)
    sizes = np.zeros(xy.shape[0], dtype=int)  # a front's designs keep the drawn shock
    coords = problem.design_coords(xy, sizes)
    verdict: dict = {}  # row -> why linkage analyze refuses it (None: taken)
    while True:  # the front of the designs linkage analyze takes (a refused one may hide others it dominated)
        front = idx[non_dominated(f[idx])]
        for i in front:
            if int(i) not in verdict:
                verdict[int(i)] = refusal(problem, design_of(problem, xy, sizes, coords, int(i)))
        refused = [i for i in front if verdict[int(i)] is not None]
        if not refused:
            break
        idx = idx[~np.isin(idx, refused)]
        if not idx.size:
            raise InfeasibleError(f"{problem.bike.name}: every non-dominated design is refused by the plausibility "
                                  f"table (as linkage analyze would refuse it), e.g. {verdict[int(refused[0])]}")
    front = front[np.argsort(f[front, 0], kind="stable")]
    names = [t.partition(":")[2] for t in axes]
    values = {m: (ev.values[m][front] if ev.values[m].ndim == 1 else ev.values[m][front].max(axis=-1))
              for m in dict.fromkeys([*names, *(b.metric.text for b in bands)])}
    return ParetoResult(problem, tuple(axes), xy[front], values, int(xy.shape[0]))


# ------------------------------------------------------------------ sweeps
@dataclass(frozen=True)
class SweepResult:
    """Metrics of a full-factorial sweep.

    Attributes
    ----------
    problem : Problem
    points : ndarray, shape (M, k, 2)
        The moved points of every combination (mm).
    evaluation : Evaluation
        Every metric (shape (M,) or (M, ncogs)) and feasibility of each combination.
    """

    problem: Problem
    points: np.ndarray
    evaluation: Evaluation

    @property
    def values(self) -> dict:
        """Every metric by name."""
        return self.evaluation.values

    @property
    def feasible(self) -> np.ndarray:
        """Combinations that pass every check, shape (M,)."""
        return self.evaluation.feasible

    def __repr__(self) -> str:
        return f"SweepResult({self.points.shape[0]} combinations, {int(self.feasible.sum())} feasible)"


#: The shares of a sweep each of several workers gets (the next share goes to whichever worker is free).
SHARES_PER_WORKER = 2
#: The most combinations a worker's share evaluates at once: several workers on one machine share its memory
#: bus and cache, and smaller blocks measured faster there (``benchmarks/bench_optimize.py``).
SHARE_CHUNK = 10_000


def _combinations(cands, idx: np.ndarray) -> np.ndarray:
    """The moved points (len(idx), k, 2) of combinations ``idx`` of the full factorial of ``cands`` (C order)."""
    picks = np.unravel_index(idx, tuple(c.shape[0] for c in cands))
    return np.stack([c[i] for c, i in zip(cands, picks)], axis=1)


def _share(problem: Problem, part) -> Evaluation:
    """Combinations ``start, start + step, ...`` of the full factorial ``cands``, in chunks of at most ``chunk``."""
    cands, start, step, chunk = part
    idx = np.arange(start, math.prod(c.shape[0] for c in cands), step)
    return join([evaluate_designs(problem, _combinations(cands, idx[a:a + chunk]))
                 for a in range(0, idx.size, chunk)])


def sweep_designs(problem: Problem, candidates, *, workers: int = 1, client=None, chunk: int = 20_000) -> SweepResult:
    """Every combination of the candidate positions of each moved point (a list of (c_i, 2) arrays).

    One worker evaluates the combinations in order, in chunks of at most
    ``chunk``.  Several workers (threads, or a dask client's workers) take
    :data:`SHARES_PER_WORKER` strided shares each, every ``n``-th
    combination, evaluated :data:`SHARE_CHUNK` at a time: the cost of a
    combination varies along a grid (its corners mostly do not assemble), so
    a strided share costs about the same as any other, and a share is sent as
    the candidate lists and three numbers, not as its points.  Every
    number is the same whichever worker measures it.
    """
    cands = [np.asarray(c, dtype=float).reshape(-1, 2) for c in candidates]
    if len(cands) != len(problem.moves):
        raise UsageError(f"give candidate positions for each of {', '.join(problem.moves)}")
    total = math.prod(c.shape[0] for c in cands)
    n = max(1, workers if client is None else len(client.scheduler_info().get("workers", {})) or 1)
    if n == 1 and client is None:
        xy = _combinations(cands, np.arange(total))
        chunks = [xy[a:a + chunk] for a in range(0, total, chunk)]
        return SweepResult(problem, xy, join(map_chunks(partial(evaluate_designs, problem), chunks)))
    step = min(n * SHARES_PER_WORKER if n > 1 else 1, total)
    parts = map_chunks(partial(_share, problem), [(cands, k, step, min(chunk, SHARE_CHUNK)) for k in range(step)],
                       workers=workers, client=client)
    xy = _combinations(cands, np.arange(total))
    values = {key: np.empty((total,) + v.shape[1:], dtype=v.dtype) for key, v in parts[0].values.items()}
    reason = np.empty(total, dtype=parts[0].reason.dtype)
    for k, part in enumerate(parts):  # share k holds combinations k, k + step, ...
        reason[k::step] = part.reason
        for key, v in part.values.items():
            values[key][k::step] = v
    return SweepResult(problem, xy, Evaluation(values, reason))
