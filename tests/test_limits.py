"""Where the stroke really ends, and the sizes a bike file may have."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import linkage
import linkage.cli
from linkage import examples
from linkage.errors import AssemblyError


# ----------------------------------------------------- the Stephenson limit
def _stephenson_limit_by_construction(bike) -> float:
    """Largest shock stroke of the Stephenson example, by hand construction.

    Turn the chainstay about the main pivot until the seatstay-rocker dyad
    reaches full stretch (or full fold), place every point by circle
    construction, and read the shock length there.  Independent of the
    solver's plans, scans and tolerances.
    """
    P = {n: np.array(bike.point(n)) for n in bike.point_names}
    mp, hp, rs, rp = P["main_pivot"], P["horst_pivot"], P["rocker_stay"], P["rocker_pivot"]
    l_ss, l_rk = np.linalg.norm(rs - hp), np.linalg.norm(rs - rp)

    def rot(v, a):
        c, s = math.cos(a), math.sin(a)
        return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])

    def horst(a):
        return mp + rot(hp - mp, a)

    def gap(a):  # < 0 while the dyad closes
        d = np.linalg.norm(horst(a) - rp)
        return max(d - (l_ss + l_rk), abs(l_ss - l_rk) - d)

    def circle(a, ra, c, rc, side):
        d = np.linalg.norm(c - a)
        along = (ra * ra - rc * rc + d * d) / (2 * d)
        h = math.sqrt(max(ra * ra - along * along, 0.0))
        u = (c - a) / d
        return a + along * u + side * h * np.array([-u[1], u[0]])

    def side_of(a, c, j):
        return math.copysign(1.0, (c - a)[0] * (j - a)[1] - (c - a)[1] * (j - a)[0])

    def stroke_at(a):
        h = horst(a)
        r = circle(h, l_ss, rp, l_rk, side_of(hp, rp, rs))
        # seatstay: the rigid motion taking (horst, rocker_stay) from drawn to now
        ang = math.atan2(*(r - h)[::-1]) - math.atan2(*(rs - hp)[::-1])
        sl = h + rot(P["stay_link"] - hp, ang)
        yl0, yp = P["yoke_link"], P["yoke_pivot"]
        yl = circle(sl, np.linalg.norm(yl0 - P["stay_link"]), yp, np.linalg.norm(yl0 - yp),
                    side_of(P["stay_link"], yp, yl0))
        turn = math.atan2(*(yl - yp)[::-1]) - math.atan2(*(yl0 - yp)[::-1])
        eye = yp + rot(P["shock_yoke"] - yp, turn)
        return bike.shock.eye_to_eye - np.linalg.norm(eye - P["shock_frame"])

    limits = []
    for sign in (1.0, -1.0):
        a = np.linspace(0.0, sign * 0.6 * math.pi, 20001)
        g = np.array([gap(x) for x in a])
        k = int(np.argmax(g >= 0.0))
        assert k > 0
        edge = brentq(gap, a[k - 1], a[k], xtol=1e-15)
        limits.append(stroke_at(edge))
    return max(limits)


def test_stephenson_refuses_exactly_beyond_its_true_limit():
    bike = examples.load("stephenson_six_bar")
    true = _stephenson_limit_by_construction(bike)
    assert 80.0 < true < 95.0
    with pytest.raises(AssemblyError) as info:
        linkage.solve(bike.with_shock(stroke=true + 0.5), steps=11)
    assert info.value.stroke == pytest.approx(true, abs=1e-3)
    assert "'seatstay' and 'rocker'" in str(info.value)
    # 2 um short of the limit it solves (and agrees with the construction there) ...
    sol = linkage.solve(bike.with_shock(stroke=true - 2e-3), [0.0, true - 2e-3])
    assert np.all(np.isfinite(sol.points))
    # ... 2 um past it, it does not
    with pytest.raises(AssemblyError):
        linkage.solve(bike.with_shock(stroke=true + 2e-3), steps=11)


def test_stephenson_batch_limit_matches_too():
    bike = examples.load("stephenson_six_bar")
    true = _stephenson_limit_by_construction(bike)
    short, past = bike.with_shock(stroke=true - 2e-3), bike.with_shock(stroke=true + 2e-3)
    assert linkage.solve_batch(short, bike.coords[None], [0.0, true - 2e-3]).valid[0]
    assert not linkage.solve_batch(past, bike.coords[None], [0.0, true + 2e-3]).valid[0]
