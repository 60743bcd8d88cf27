"""The search algorithm of ``linkage optimize``: differential evolution over whole populations.

Checked against what differential evolution must do, not against itself:
the mutation's members are drawn uniformly among the other distinct ones
(counted over many draws), every candidate stays in its bounds and integer
coordinates are whole, known minima are found (the sphere, Rosenbrock's
valley, Rastrigin's many local minima), as well as scipy's own
``differential_evolution`` finds them, and one batch is one call.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import differential_evolution

from linkage.synthesis.evolution import _population_size, evolve, other_two


def test_the_two_other_members_are_distinct_and_uniform():
    rng = np.random.default_rng(3)
    S, draws = 8, 20_000
    counts = np.zeros((S, S, S))
    for _ in range(draws // S):
        r1, r2 = other_two(rng, S)
        i = np.arange(S)
        assert np.all(r1 != i) and np.all(r2 != i) and np.all(r1 != r2)
        np.add.at(counts, (i, r1, r2), 1)
    # every ordered pair of two other members, (S - 1)(S - 2) of them, equally likely for each member
    for i in range(S):
        allowed = np.array([[a != i and b != i and a != b for b in range(S)] for a in range(S)])
        assert counts[i][~allowed].sum() == 0
        cells = counts[i][allowed]
        expected = draws / S / allowed.sum()
        chi2 = float(((cells - expected) ** 2 / expected).sum())
        assert chi2 < 2.0 * allowed.sum(), chi2  # dof 41: a fair draw is far below this


def _sphere(X):
    return np.sum((X - 0.3) ** 2, axis=0)


def _rosenbrock(X):
    x, y = X
    return (1 - x) ** 2 + 100 * (y - x * x) ** 2


def _rastrigin(X):
    return 10 * X.shape[0] + np.sum(X ** 2 - 10 * np.cos(2 * np.pi * X), axis=0)


@pytest.mark.parametrize("fn, bounds, at", [
    (_sphere, [(-2, 2)] * 4, [0.3] * 4),
    (_rosenbrock, [(-2, 2), (-1, 3)], [1.0, 1.0]),
    (_rastrigin, [(-5.12, 5.12)] * 2, [0.0, 0.0]),
])
def test_known_minima_are_found_as_well_as_scipy_finds_them(fn, bounds, at):
    ours = evolve(fn, bounds, seed=1, popsize=24, maxiter=300)
    theirs = differential_evolution(fn, bounds, vectorized=True, updating="deferred", seed=1, popsize=24,
                                    maxiter=300, polish=False, init="sobol")
    np.testing.assert_allclose(ours.x, at, atol=2e-3)
    assert ours.fun <= max(theirs.fun, 0.0) + 1e-5


def test_every_candidate_is_in_bounds_whole_where_asked_and_one_batch_is_one_call():
    bounds = [(-1.0, 2.0), (10.0, 11.0), (0.0, 4.0)]
    calls = []

    def fn(X):
        calls.append(X.copy())
        return (X[0] - 1.7) ** 2 + (X[1] - 10.2) ** 2 + (X[2] - 2.6) ** 2

    res = evolve(fn, bounds, seed=5, popsize=10, maxiter=40, integrality=[False, False, True])
    S = _population_size(10, 3)
    assert S == 32 and all(X.shape == (3, S) for X in calls)
    assert len(calls) == res.generations + 1 and res.evaluations == S * len(calls)
    every = np.concatenate(calls, axis=1)
    lo, hi = np.array(bounds).T
    assert np.all(every >= lo[:, None]) and np.all(every <= hi[:, None])
    assert np.all(every[2] == np.round(every[2]))
    assert res.x[2] == 3.0  # the whole number nearest 2.6
    np.testing.assert_allclose(res.x[:2], [1.7, 10.2], atol=1e-3)


def test_same_seed_same_search_x0_is_a_member_and_a_callback_stops_it():
    first = []

    def fn(X):
        if not first:
            first.append(X.copy())
        return _sphere(X)

    a = evolve(fn, [(-2, 2)] * 3, seed=7, popsize=8, maxiter=30, x0=[1.5, -1.5, 0.25])
    b = evolve(_sphere, [(-2, 2)] * 3, seed=7, popsize=8, maxiter=30)
    c = evolve(_sphere, [(-2, 2)] * 3, seed=7, popsize=8, maxiter=30)
    np.testing.assert_array_equal(b.x, c.x)
    np.testing.assert_allclose(first[0][:, 0], [1.5, -1.5, 0.25])
    assert a.generations == 30
    seen = []
    stopped = evolve(_sphere, [(-2, 2)] * 3, seed=7, popsize=8, maxiter=30, callback=lambda: seen.append(1) or
                     len(seen) == 4)
    assert stopped.generations == 4


def test_a_flat_score_converges_at_once():
    res = evolve(lambda X: np.full(X.shape[1], 5.0), [(0, 1)] * 2, seed=0, popsize=5, maxiter=50)
    assert res.generations == 1 and res.fun == 5.0


def test_islands_are_independent_searches_the_first_is_the_seed_alone_and_each_generation_is_one_batch():
    bounds = [(-5.12, 5.12)] * 2
    alone, together = [], []

    def recorder(calls):
        def fn(X):
            calls.append(X.copy())
            return _rastrigin(X)
        return fn

    one = evolve(recorder(alone), bounds, seed=11, popsize=6, maxiter=25)
    many = evolve(recorder(together), bounds, seed=11, popsize=6, maxiter=25, islands=5)
    S = _population_size(6, 2)
    assert len(together) == len(alone) == 26 and all(X.shape == (2, 5 * S) for X in together)
    for a, b in zip(alone, together):  # island 0's candidates, call by call: the search of seed 11 alone
        np.testing.assert_array_equal(b[:, :S], a)
    assert not np.array_equal(together[3][:, S:2 * S], together[3][:, 2 * S:3 * S])  # the others differ
    assert many.fun <= one.fun and many.evaluations == 5 * one.evaluations
    every = np.concatenate(together, axis=1)
    assert many.fun == pytest.approx(float(_rastrigin(every).min()))  # the best of every island
