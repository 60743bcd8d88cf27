"""Response surfaces (linkage.ride.response_surface) and eq. (5)/(6) of Bu et al. (2010)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from linkage.errors import UsageError
from linkage.ride.response_surface import (BU2010_BOUNDS, design_points, fit_response_surface, minimise_surface,
                                           bu2010_equation_5, bu2010_equation_6, study)


def test_bu2010_equation_6_optimum_via_response_surface():
    """Bu et al. (2010): for m = 75 kg the optimum is l_AB = 117 mm, l_BC = 350 mm (a_v 4218.67 mm/s^2 as printed)."""
    res = study(lambda x: bu2010_equation_6(*x), BU2010_BOUNDS, names=("l_AB", "l_BC"))
    assert res.surface.r_squared == pytest.approx(1.0, abs=1e-12)
    x = res.surface_optimum.x
    assert x[0] == pytest.approx(117, abs=0.5)
    assert x[1] == pytest.approx(350, abs=0.5)
    assert not any(res.surface_optimum.on_bound)
    # the closed-form stationary point of eq. (6), by hand: grad = 0
    H = np.array([[2 * 0.1434, 0.06432], [0.06432, 2 * 0.1148]])
    g = np.array([-56.2089, -87.9722])
    np.testing.assert_allclose(x, np.linalg.solve(H, -g), atol=1e-4)
    np.testing.assert_allclose(res.direct_optimum.x, x, atol=1e-3)
    # the value: 4222.9 from the printed coefficients, 0.1 % above the printed 4218.67
    assert res.surface_optimum.value == pytest.approx(4218.67, rel=2e-3)


def test_bu2010_equation_5_at_75_kg_is_equation_6():
    a, b = np.meshgrid(np.linspace(90, 130, 5), np.linspace(310, 380, 5))
    np.testing.assert_allclose(bu2010_equation_5(75, a, b), bu2010_equation_6(a, b), rtol=2e-4)


def test_three_variable_surface_over_bu2010_equation_5():
    bounds = [(50, 100), *BU2010_BOUNDS]
    res = study(lambda x: bu2010_equation_5(*x), bounds, names=("m", "l_AB", "l_BC"))
    assert res.surface.r_squared == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(res.surface_optimum.x, res.direct_optimum.x, atol=1e-2)


@settings(max_examples=30, deadline=None)
@given(coef=st.lists(st.floats(-5, 5), min_size=6, max_size=6))
def test_fit_recovers_any_quadratic(coef):
    c0, c1, c2, c11, c12, c22 = coef
    f = lambda x: c0 + c1 * x[0] + c2 * x[1] + c11 * x[0] ** 2 + c12 * x[0] * x[1] + c22 * x[1] ** 2
    bounds = [(-3.0, 7.0), (10.0, 14.0)]
    X = design_points(bounds)
    surf = fit_response_surface(X, [f(x) for x in X], bounds=bounds)
    np.testing.assert_allclose(surf.coefficients, [c0, c1, c2, c11, c12, c22],
                               atol=1e-7 * (1 + max(map(abs, coef))) * 200)
    opt = minimise_surface(surf)
    # no design point is lower than the constrained optimum
    grid = design_points(bounds, kind="grid", levels=21)
    assert opt.value <= min(f(x) for x in grid) + 1e-6


def test_surface_versus_direct_on_a_non_quadratic_metric():
    f = lambda x: (x[0] - 1.2) ** 4 + np.cosh(x[1] - 0.4) + 0.3 * x[0] * x[1]
    res = study(f, [(-2, 3), (-2, 3)], design="grid", levels=5)
    assert res.direct_optimum.value <= res.true_value_at_surface_optimum + 1e-9
    assert res.surface.r_squared < 1.0


def test_bad_bounds():
    with pytest.raises(UsageError, match="lower < upper"):
        design_points([(1, 1), (0, 2)])
    with pytest.raises(UsageError, match="2 or 3"):
        design_points([(0, 1)])
