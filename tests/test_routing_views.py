"""The chain run in plots and in the viewer: every span drawn, tangent to its sprockets; idlers draggable."""

from __future__ import annotations

import numpy as np
import pytest

from linkage import examples
from linkage.analysis import analyze
from linkage.chain import sprocket_radius
from linkage.kinematics.solver import solve


def assert_tangent_run(segments, centres, radii):
    """Each span (k-1, 2, 2) starts on sprocket i and ends on sprocket i+1, perpendicular to both radii."""
    for i, (a, b) in enumerate(segments):
        u = (b - a) / np.hypot(*(b - a))
        for p, c, r in ((a, centres[i], radii[i]), (b, centres[i + 1], radii[i + 1])):
            assert np.hypot(*(p - c)) == pytest.approx(r, abs=0.05)
            assert abs(np.dot(p - c, u)) < 0.05


def run_of(bike, stroke, gear):
    pts = solve(bike, [stroke]).points[0]
    d = bike.drivetrain
    centres = [pts[bike.index(d.output)] if d.output else np.zeros(2)]
    centres += [pts[bike.index(i.point)] for i in d.idlers] + [pts[bike.index(bike.wheels.rear_axle)]]
    radii = [sprocket_radius(gear[0])] + [sprocket_radius(i.teeth) for i in d.idlers] + [sprocket_radius(gear[1])]
    return pts, np.array(centres), np.array(radii)


@pytest.mark.parametrize("name", ["high_pivot_idler", "downhill_idler", "gearbox", "horst"])
def test_draw_bike_draws_the_whole_run(name):
    import matplotlib

    matplotlib.use("Agg")
    from linkage.plot import draw_bike

    bike = examples.load(name)
    gear = bike.gear(None)
    pts, centres, radii = run_of(bike, 20.0, gear)
    ax = draw_bike(bike, pts, chain=True)
    k = len(centres)
    spans = [ln for ln in ax.lines if len(ln.get_xdata()) == 2 and ln.get_linestyle() == "-"
             and ln.get_zorder() == 4]
    assert len(spans) == k - 1
    segs = np.array([np.c_[ln.get_xdata(), ln.get_ydata()] for ln in spans])
    assert_tangent_run(segs, centres, radii)
    circles = [(tuple(p.center), p.radius) for p in ax.patches if p.get_zorder() == 2 and p.radius < 200]
    for c, r in zip(centres, radii):
        assert any(np.allclose(cc, c) and abs(rr - r) < 1e-9 for cc, rr in circles)


def test_viewer_draws_the_run_and_drags_an_idler():
    pytest.importorskip("viser")
    from linkage.viewer.app import ViewerApp
    from linkage.viewer.scene import SCALE

    bike = examples.load("downhill_idler")
    app = ViewerApp(bike, port=0)
    try:
        assert "idler" in app.scene.controls  # draggable like any other point
        pos = (-60.0 * SCALE, 350.0 * SCALE, 0.0)
        for phase in ("start", "update", "end"):
            err = app.drag("idler", pos, phase)
        assert err is None
        moved = app.state.bike
        assert np.allclose(moved.point("idler"), (-60.0, 350.0), atol=0.02)
        gear = app.state.gear if hasattr(app.state, "gear") else moved.gear(None)
        pts, centres, radii = run_of(moved, app.state.stroke, moved.gear(gear))
        segs = np.asarray(app.scene.chain.points, dtype=float)[..., :2] / SCALE
        assert segs.shape == (len(centres) - 1, 2, 2)
        assert_tangent_run(segs, centres, radii)
        idl = np.asarray(app.scene.idlers.points, dtype=float)[..., :2] / SCALE
        np.testing.assert_allclose(np.hypot(*(idl[:, 0] - centres[1]).T), radii[1], atol=0.05)
        # the curves follow the library's analysis of the moved bike
        ref = analyze(moved)
        assert app.state.analysis.curves.chain_growth[-1] == pytest.approx(ref.curves.chain_growth[-1], abs=1e-9)
    finally:
        app.stop()
