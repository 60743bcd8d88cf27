"""Differential evolution over whole populations: one batch per generation.

:func:`evolve` is the search algorithm of :func:`linkage.optimize`; the
objective it calls (a vectorised score of a batch of candidates) is
:mod:`linkage.synthesis.search`'s, kept apart from it.  It is the classic
scheme of Storn & Price (1997) as scipy's
:func:`~scipy.optimize.differential_evolution` runs it with
``strategy="best1bin"``, ``updating="deferred"`` and ``vectorized=True``, and
every step is an array operation over the population:

* the first population is a scrambled Sobol' sequence
  (:class:`scipy.stats.qmc.Sobol`) of ``popsize * D`` rounded up to a power
  of two, its first member replaced by ``x0``;
* each generation draws a dithered mutation factor ``F`` in ``mutation`` and,
  for every member ``i``, two other distinct members ``r1 != r2``: the mutant
  is ``best + F * (r1 - r2)``;
* binomial crossover takes each coordinate from the mutant with probability
  ``recombination``, and one chosen coordinate always;
* a trial outside the bounds has that coordinate drawn again uniformly;
  integer coordinates are rounded;
* a trial replaces its member when its score is not higher; the search stops
  after ``maxiter`` generations, when the scores' spread falls below
  ``atol + tol * |mean|``, or when ``callback`` returns True.

scipy draws the members of each mutation one candidate at a time (a shuffle
of the whole population each), which costs more than evaluating a compiled
design and grows with the population; here the draws are exact too (uniform
over the other members, without replacement) and take one call per
generation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["evolve", "Evolution", "other_two"]


@dataclass(frozen=True)
class Evolution:
    """The end of a search.

    Attributes
    ----------
    x : ndarray, shape (D,)
        The best member (in the bounds' units).
    fun : float
        Its score.
    generations : int
        Generations run (the first population not counted).
    evaluations : int
        Candidates scored, the first population included.
    """

    x: np.ndarray
    fun: float
    generations: int
    evaluations: int


def other_two(rng: np.random.Generator, S: int) -> tuple[np.ndarray, np.ndarray]:
    """For each member ``i`` of S, two other members ``r1 != r2`` (both != i), uniform over such pairs.

    ``r1 = i + a`` and ``r2 = i + b`` (mod S), ``a`` uniform in 1..S-1 and
    ``b`` uniform in 1..S-1 without ``a``.  Returns two int arrays of shape (S,).
    """
    idx = np.arange(S)
    a = rng.integers(1, S, size=S)
    b = rng.integers(1, S - 1, size=S)
    b = b + (b >= a)
    return (idx + a) % S, (idx + b) % S


def _population_size(popsize: int, dims: int) -> int:
    """``popsize * dims`` rounded up to a power of two (a balanced Sobol' sample), at least 5."""
    n = max(5, int(popsize) * int(dims))
    return 1 << math.ceil(math.log2(n))


def evolve(fn, bounds, *, seed: int = 0, popsize: int = 24, maxiter: int = 60, islands: int = 1, x0=None,
           integrality=None, mutation: tuple[float, float] = (0.5, 1.0), recombination: float = 0.7,
           tol: float = 1e-8, atol: float = 0.0, callback=None) -> Evolution:
    """Minimise ``fn`` over the box ``bounds`` by differential evolution (see the module docstring).

    Parameters
    ----------
    fn : callable
        ``fn(X)`` with ``X`` of shape (D, S) (one candidate per column, as
        scipy's ``vectorized=True``) returns the S scores.
    bounds : sequence of (float, float)
        Lower and upper bound of each of the D coordinates.
    seed : int
        The same seed gives the same search.
    popsize, maxiter : int
        Population per coordinate, and the most generations.
    islands : int
        Independent populations evolved side by side, each as a search of
        its own (island 0 is the search of ``seed`` alone; island ``k`` draws
        from the random seed ``(seed, k)``), their trials scored in one batch per
        generation.  The result is the best of all.
    x0 : array_like, shape (D,), optional
        A member of the first population (of island 0).
    integrality : sequence of bool, optional
        Coordinates that take whole numbers only.
    callback : callable, optional
        Called after each generation; a True return stops the search.

    Returns
    -------
    Evolution
    """
    from scipy.stats import qmc

    lo = np.array([b[0] for b in bounds], dtype=float)
    hi = np.array([b[1] for b in bounds], dtype=float)
    D = lo.size
    whole = np.zeros(D, bool) if integrality is None else np.asarray(integrality, dtype=bool)
    span = hi - lo
    K = int(islands)
    rngs = [np.random.default_rng(seed if k == 0 else [seed, k]) for k in range(K)]
    S = _population_size(popsize, D)

    def scaled(unit):
        x = lo + unit * span
        x[..., whole] = np.round(x[..., whole])
        return x

    def score(unit):  # (k, S, D) -> (k, S): one call
        return np.asarray(fn(scaled(unit).reshape(-1, D).T), dtype=float).reshape(unit.shape[:2])

    pop = np.stack([qmc.Sobol(d=D, scramble=True, seed=rng).random(S) for rng in rngs])
    if x0 is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            pop[0, 0] = np.where(span > 0, (np.asarray(x0, dtype=float) - lo) / span, 0.5)
    energies = score(pop)
    evaluations = K * S
    idx = np.arange(S)
    generations = 0
    live = np.ones(K, dtype=bool)  # islands not yet converged
    for _ in range(int(maxiter)):
        trial = pop.copy()
        for k in np.flatnonzero(live):
            rng, p = rngs[k], pop[k]
            F = rng.uniform(*mutation)
            r1, r2 = other_two(rng, S)
            mutant = p[int(np.argmin(energies[k]))] + F * (p[r1] - p[r2])
            cross = rng.uniform(size=(S, D)) < recombination
            cross[idx, rng.integers(0, D, size=S)] = True
            t = np.where(cross, mutant, p)
            out = (t < 0) | (t > 1)
            if out.any():
                t[out] = rng.uniform(size=int(out.sum()))
            trial[k] = t
        f = np.full_like(energies, np.inf)
        f[live] = score(trial[live])
        evaluations += int(live.sum()) * S
        generations += 1
        take = (f <= energies) & live[:, None]
        pop = np.where(take[..., None], trial, pop)
        energies = np.where(take, f, energies)
        if callback is not None and callback():
            break
        for k in np.flatnonzero(live):
            e = energies[k]
            if np.all(np.isfinite(e)) and np.std(e) <= atol + tol * abs(np.mean(e)):
                live[k] = False
        if not live.any():
            break
    k, i = np.unravel_index(int(np.argmin(energies)), energies.shape)
    return Evolution(scaled(pop[k, i][None])[0], float(energies[k, i]), generations, evaluations)
