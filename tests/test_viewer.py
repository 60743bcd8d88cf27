"""The viewer without a browser: a real viser server, driven through the drag code path."""

from __future__ import annotations

import difflib
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from linkage import examples, load_bike
from linkage.analysis import analyze
from linkage.errors import LinkageError
from linkage.kinematics.solver import solve

pytest.importorskip("viser")

from linkage.viewer.app import PLOTS, ViewerApp
from linkage.viewer.scene import SCALE
from viewing import drag
from linkage.viewer.state import EditorState


#: A Horst four-bar with comments (a frozen copy, so the text checks do not follow the examples).
HORST_TOML = """# Horst four-bar: chainstay pinned to the frame just above the BB, the Horst
# pivot ahead of and below the rear axle, the seatstay (carrying the axle)
# driving a rocker pinned to the seat tube; the rocker compresses the shock
# against the down tube. 29" wheels, 145 mm travel, 210 x 55 shock.
# Drawn at top-out.
# Coordinates in mm, BB at the origin, x forward, y up.

[bike]
name = "Horst four-bar 145"

[points]
main_pivot = [-14.8, 69.8]      # chainstay to frame
horst_pivot = [-402.4, -8.0]    # chainstay to seatstay (Horst pivot)
rear_axle = [-435.0, 30.0]      # on the seatstay
rocker_stay = [-182.8, 355.0]   # seatstay to rocker
rocker_pivot = [-81.0, 312.0]   # rocker to frame (seat tube)
shock_rocker = [-50.0, 358.6]   # shock eye on the rocker
shock_frame = [58.0, 178.5]     # shock eye on the frame (down-tube mount)
front_axle = [805.0, 30.0]      # front axle (fork at its sag)

[frame]
points = ["main_pivot", "rocker_pivot", "shock_frame", "front_axle"]

[[links]]
name = "seatstay"
points = ["horst_pivot", "rear_axle", "rocker_stay"]

[[links]]
name = "chainstay"
points = ["main_pivot", "horst_pivot"]

[[links]]
name = "rocker"
points = ["rocker_pivot", "rocker_stay", "shock_rocker"]

[shock]
eyes = ["shock_frame", "shock_rocker"]
stroke = 55.0
sag = 0.30

[wheels]
rear_axle = "rear_axle"
front_axle = "front_axle"
rear_radius = 372.0
front_radius = 372.0

[drivetrain]
chainrings = [30, 32, 34]
cogs = [10, 12, 14, 16, 18, 21, 24, 28, 33, 39, 45, 51]

[brake]
link = "seatstay"

[mass]                           # bike + rider, seated: about 1240 mm above the ground
centre = [330.0, 900.0]
"""


@pytest.fixture
def horst_file(tmp_path):
    path = tmp_path / "horst.toml"
    path.write_text(HORST_TOML)
    return path


def assert_shows(app, bike, *, gear=None, attitude="level"):
    """Scene handles and plot data hold the library's values for ``bike``."""
    ref = analyze(bike, gear=gear, attitude=attitude)
    c = ref.curves
    order = np.argsort(c.wheel_travel, kind="stable")
    for (title, series), handle in zip(PLOTS, app.plots):
        np.testing.assert_allclose(handle.data[0], c.wheel_travel[order], rtol=0, atol=1e-9, err_msg=title)
        for k, (name, _, _) in enumerate(series):
            np.testing.assert_allclose(handle.data[1 + k], getattr(c, name)[order], rtol=0, atol=1e-9,
                                       equal_nan=True, err_msg=f"{title}: {name}")
    pts = solve(bike, [app.state.stroke]).points[0]
    for i, name in enumerate(bike.point_names):
        np.testing.assert_allclose(app.scene.pivots[name].position, [*(pts[i] * SCALE), 0.0], atol=1e-6)
        np.testing.assert_allclose(app.scene.controls[name].position, [*(pts[i] * SCALE), 0.0], atol=1e-6)
    path = app.scene.axle_path.points  # (N-1, 2, 3) segments along the axle path
    np.testing.assert_allclose(path[:, 0, 0] / SCALE, c.axle_x[:-1], atol=0.05)  # float32 metres
    np.testing.assert_allclose(path[:, 0, 1] / SCALE, c.axle_y[:-1], atol=0.05)
    return ref


def test_server_serves_the_page_on_localhost(app):
    assert app.host == "127.0.0.1"
    with urllib.request.urlopen(app.url, timeout=10) as resp:
        assert resp.status == 200
        assert b"<html" in resp.read(2000).lower()


def test_drag_resolves_and_pushes_the_library_values(app, horst_file):
    before = [np.array(h.data[1]) for h in app.plots]
    assert drag(app, "horst_pivot", (-395.0, 5.0)) is None
    moved = load_bike(horst_file).with_points({"horst_pivot": (-395.0, 5.0)})
    np.testing.assert_array_equal(app.state.bike.coords, moved.coords)
    assert_shows(app, moved)
    assert not np.allclose(app.plots[0].data[1], before[0])  # the leverage ratio really changed
    assert app.state.error is None and "horst_pivot" in app.status.content


def test_shown_geometry_is_a_closed_mechanism_at_the_shown_stroke(app):
    # independent of the solver: link lengths from the file, shock length from the stroke
    bike = app.state.bike
    app.set_stroke(33.0)
    p = {n: np.array(app.scene.pivots[n].position[:2]) / SCALE for n in bike.point_names}
    for body in bike.bodies:
        for a in body.points:
            for b in body.points:
                assert np.hypot(*(p[a] - p[b])) == pytest.approx(np.hypot(*(bike.point(a) - bike.point(b))),
                                                                 abs=0.01)
    e1, e2 = bike.shock.eyes
    assert np.hypot(*(p[e1] - p[e2])) == pytest.approx(bike.shock.eye_to_eye - 33.0, abs=0.01)
    assert app.stroke_slider.value == pytest.approx(33.0)


def test_drag_at_a_stroke_moves_the_point_where_it_is_shown(app):
    # the axle is on one body and no joint: after re-solving it sits exactly where it was dropped
    app.set_stroke(40.0)
    shown = np.array(app.scene.pivots["rear_axle"].position[:2]) / SCALE
    target = shown + [-12.0, 7.0]
    assert drag(app, "rear_axle", target) is None
    now = np.array(app.scene.pivots["rear_axle"].position[:2]) / SCALE
    np.testing.assert_allclose(now, target, atol=0.02)  # 0.01 mm snapping of the drawn point
    assert_shows(app, app.state.bike)


def test_impossible_drag_keeps_the_last_valid_geometry(app):
    assert drag(app, "rear_axle", (-440.0, 30.0)) is None
    good = app.state.bike
    plots = [tuple(np.array(a) for a in h.data) for h in app.plots]
    # the rocker pivot 80 mm up: the rocker and the shock cannot close the loop inside the stroke
    bad = tuple(good.point("rocker_pivot") + [0.0, 80.0])
    error = drag(app, "rocker_pivot", bad)
    assert error and "cannot assemble" in error and "'rocker'" in error
    with pytest.raises(LinkageError, match="cannot assemble"):
        analyze(good.with_points({"rocker_pivot": bad}))
    assert app.state.bike is good
    assert "Refused" in app.status.content and error in app.status.content
    for h, old in zip(app.plots, plots):
        for a, b in zip(h.data, old):
            np.testing.assert_array_equal(a, b)
    assert_shows(app, good)  # the gizmo snapped back onto the valid geometry
    # a shock eye dragged so far that the shock would be longer than the shock
    error = drag(app, "shock_frame", (500.0, 900.0))
    assert error and "rocker" in error or "stroke" in error
    assert app.state.bike is good
    # and the server still works
    assert drag(app, "rear_axle", (-445.0, 30.0)) is None
    assert app.state.error is None and "Refused" not in app.status.content


def test_one_drag_is_one_undo_step_and_reset(app, horst_file):
    original = load_bike(horst_file)
    pos = lambda xy: (xy[0] * SCALE, xy[1] * SCALE, 0.0)
    app.drag("horst_pivot", pos((-390, 10)), "start")
    for x in (-388.0, -386.0, -384.0):
        app.drag("horst_pivot", pos((x, 12.0)), "update")
    app.drag("horst_pivot", pos((-384.0, 12.0)), "end")
    drag(app, "rear_axle", (-440.0, 20.0))
    assert app.state.moved_points == ["horst_pivot", "rear_axle"]
    assert app.undo()
    np.testing.assert_array_equal(app.state.bike.coords,
                                  original.with_points({"horst_pivot": (-384.0, 12.0)}).coords)
    assert app.undo()
    np.testing.assert_array_equal(app.state.bike.coords, original.coords)
    assert not app.undo() and "nothing to undo" in app.status.content
    drag(app, "rear_axle", (-440.0, 20.0))
    app.reset()
    np.testing.assert_array_equal(app.state.bike.coords, original.coords)
    assert_shows(app, original)
    assert app.undo()  # reset is undoable
    assert app.state.moved_points == ["rear_axle"]


def test_gear_attitude_and_sag_selectors(app, horst_file):
    bike = load_bike(horst_file)
    app.gear_dropdown.value = "34x51"
    app.attitude_dropdown.value = "pitch"
    assert_shows(app, bike, gear="34x51", attitude="pitch")
    app.sag_slider.value = 25.0
    ref = analyze(bike.with_shock(sag=0.25), gear="34x51", attitude="pitch")
    assert app.state.analysis.at_sag["anti_squat"] == pytest.approx(ref.at_sag["anti_squat"], rel=1e-12)
    assert f"{ref.at_sag['anti_squat']:.1f}" in app.readout.content
    assert f"{ref.at_sag['leverage_ratio']:.3f}" in app.readout.content


def test_loaded_design_is_drawn_faintly_behind(app, horst_file):
    original = analyze(load_bike(horst_file))
    drag(app, "rear_axle", (-445.0, 35.0))
    lr = app.plots[0].data
    # the faint series is the loaded design's leverage ratio at the edited travel values
    x, faint = lr[0], lr[2]
    ok = np.isfinite(faint)
    assert ok.sum() > 100
    np.testing.assert_allclose(faint[ok], np.interp(x[ok], original.curves.wheel_travel,
                                                    original.curves.leverage_ratio), atol=1e-12)
    assert not np.allclose(lr[1][ok], faint[ok])


def test_save_changes_only_the_moved_coordinates(app, horst_file):
    text = horst_file.read_text()
    drag(app, "horst_pivot", (-401.5, -12.25))
    drag(app, "rear_axle", (-441.0, 27.0))
    assert app.save() == horst_file
    new = horst_file.read_text()
    diff = [line for line in difflib.ndiff(text.splitlines(), new.splitlines()) if line[:1] in "+-"]
    assert sorted(diff) == sorted(["- horst_pivot = [-402.4, -8.0]    # chainstay to seatstay (Horst pivot)",
                                   "+ horst_pivot = [-401.5, -12.25]  # chainstay to seatstay (Horst pivot)",
                                   "- rear_axle = [-435.0, 30.0]      # on the seatstay",
                                   "+ rear_axle = [-441.0, 27.0]      # on the seatstay"])
    again = load_bike(horst_file)
    np.testing.assert_array_equal(again.coords, app.state.bike.coords)
    assert "Saved" in app.status.content


def test_save_as_after_moving_a_shock_eye(app, horst_file, tmp_path):
    # no eye_to_eye in the file: drawn at top-out, so the top-out length follows the eye
    drag(app, "shock_frame", (56.0, 176.5))
    eyes = [app.state.bike.point(e) for e in app.state.bike.shock.eyes]
    assert app.state.bike.shock.eye_to_eye == pytest.approx(np.hypot(*(eyes[0] - eyes[1])), abs=1e-9)
    assert app.state.analysis.curves.shock_stroke[0] == 0.0
    out = tmp_path / "copy.toml"
    app.save_as_path.value = str(out)
    app.save_as_button._impl.update_cb[0](None)  # the Save as button's click
    diff = [line for line in difflib.ndiff(horst_file.read_text().splitlines(), out.read_text().splitlines())
            if line[:1] in "+-"]
    assert sorted(diff) == ["+ shock_frame = [56.0, 176.5]     # shock eye on the frame (down-tube mount)",
                            "- shock_frame = [58.0, 178.5]     # shock eye on the frame (down-tube mount)"]
    again = load_bike(out)
    assert again.shock.eye_to_eye == app.state.bike.shock.eye_to_eye
    np.testing.assert_array_equal(again.coords, app.state.bike.coords)
    assert app.state.save_path == out  # Save now writes the copy


def test_shock_eye_with_a_given_eye_to_eye_keeps_the_shock(tmp_path):
    path = tmp_path / "fixed.toml"
    path.write_text(HORST_TOML.replace("stroke = 55.0\n", "stroke = 55.0\neye_to_eye = 210.0  # a 210 x 55 shock\n"))
    viewer = ViewerApp(load_bike(path), port=0)
    try:
        assert drag(viewer, "shock_frame", (55.0, 183.5)) is None  # 5.8 mm shorter: drawn part-way in
        assert viewer.state.bike.shock.eye_to_eye == 210.0
        moved = load_bike(path).with_points({"shock_frame": (55.0, 183.5)})
        assert viewer.state.analysis.solution.stroke[0] == 0.0  # solved from top-out
        assert_shows(viewer, moved)
        text = path.read_text()
        viewer.save()
        diff = [line for line in difflib.ndiff(text.splitlines(), path.read_text().splitlines())
                if line[:1] in "+-"]
        assert len(diff) == 2 and all("shock_frame" in line for line in diff)
        assert load_bike(path).shock.eye_to_eye == 210.0
    finally:
        viewer.stop()


def test_save_adds_eye_to_eye_only_when_the_text_would_change_the_shock(horst_file):
    from linkage.tomledit import edited_text

    bike = load_bike(horst_file)
    # a bike whose shock is not the drawn length, written into a file that leaves it to the drawing
    fixed = bike.with_shock(eye_to_eye=211.0)
    new = edited_text(HORST_TOML, fixed)
    assert new.replace("eye_to_eye = 211.0\n", "") == HORST_TOML
    assert edited_text(HORST_TOML, bike) == HORST_TOML


def test_failed_save_never_loses_the_original(app, horst_file, monkeypatch, tmp_path):
    text = horst_file.read_text()
    drag(app, "rear_axle", (-441.0, 27.0))
    import linkage.fileio as fileio

    def boom(fd, *a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(fileio.os, "fsync", boom)
    assert app.save() is None
    assert "not saved" in app.status.content and "No space left" in app.status.content
    assert horst_file.read_text() == text
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []
    monkeypatch.undo()
    assert app.save(tmp_path / "missing" / "x.toml") is None
    assert "no such folder" in app.status.content


def test_bundled_example_is_never_overwritten():
    path = examples.path("horst")
    text = path.read_text()
    viewer = ViewerApp(examples.load("horst"), port=0)
    try:
        drag(viewer, "rear_axle", (-441.0, 27.0))
        assert viewer.save_button.disabled
        assert viewer.save() is None and "Save as" in viewer.status.content
        assert viewer.save(path) is None
        assert path.read_text() == text
    finally:
        viewer.stop()


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(["main_pivot", "horst_pivot", "rear_axle", "rocker_stay", "rocker_pivot",
                             "shock_rocker", "shock_frame"]),
       dx=st.floats(-150, 150), dy=st.floats(-150, 150))
def test_move_is_accepted_exactly_when_the_library_solves_it(name, dx, dy):
    import tomllib

    from linkage.bike import Bike

    state = EditorState(examples.load("horst"))
    bike = state.bike
    xy = np.round(bike.point(name) + [dx, dy], 2)
    error = state.move_point(name, xy)
    # what the bike file would mean with that one coordinate edited
    data = tomllib.loads(examples.path("horst").read_text())
    data["points"][name] = [float(v) for v in xy]
    try:
        ref = analyze(Bike.from_dict(data, source=bike.source))
    except LinkageError as exc:
        assert error == str(exc)
        assert state.bike is bike
    else:
        assert error is None
        np.testing.assert_allclose(state.analysis.curves.leverage_ratio, ref.curves.leverage_ratio, atol=1e-12)
        np.testing.assert_allclose(state.analysis.curves.anti_squat, ref.curves.anti_squat, atol=1e-9)


def test_command_is_registered_with_stdlib_imports_only():
    code = ("import sys, linkage.commands.view as v; "
            "print(sorted(m for m in ('viser', 'numpy', 'tomlkit') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "viser" not in out.stdout and "tomlkit" not in out.stdout
    from linkage.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["view", "--help"])
    assert exc.value.code == 0
    assert main(["view", "--port", "70000"]) == 2


def test_linkage_view_prints_the_address_and_serves(horst_file):
    proc = subprocess.Popen([sys.executable, "-m", "linkage", "view", str(horst_file), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        line = ""
        while time.time() < deadline:
            line = proc.stdout.readline()
            if "http://" in line:
                break
        url = line[line.index("http://"):].split()[0]
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as resp:
            assert resp.status == 200
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def test_bad_bike_file_is_a_one_line_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[bike]\nname = 3\n")
    out = subprocess.run([sys.executable, "-m", "linkage", "view", str(bad), "--port", "0"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.startswith("linkage: error: ") and out.stderr.count("\n") == 1


def test_pivot_torque_heatmap_is_the_moment_of_the_pedalling_forces(app):
    app.set_stroke(app.state.bike.shock.sag_stroke)
    app.torque_point.value = "main_pivot"
    app.torque_box.value = True
    res = app.torque_map
    assert res is not None and app.scene.torque_cloud.visible and app.scene.zero_line.visible
    st_ = res.state
    g = st_.ground
    # by hand: M(P) = -(z-moment about P) of chain tension, traction and load transfer, in N*m
    forces = [(st_.cog_point, st_.chain_tension * np.asarray(st_.chain_direction)),
              (g.rear_contact, st_.traction * np.asarray(g.along)),
              (g.rear_contact, st_.load_transfer * np.asarray(g.normal))]
    P = res.points.reshape(-1, 2)
    hand = np.zeros(len(P))
    for at, f in forces:
        r = np.asarray(at) - P
        hand -= (r[:, 0] * f[1] - r[:, 1] * f[0]) / 1000.0
    np.testing.assert_allclose(res.torque.reshape(-1), hand, rtol=1e-9, atol=1e-9)
    centre = app.state.pose.points[app.state.bike.index("main_pivot")]
    np.testing.assert_allclose(res.points[20, 20], centre, atol=1e-9)
    colours = np.asarray(app.scene.torque_cloud.colors).reshape(-1, 3).astype(int)
    m = res.torque.reshape(-1)
    big = 0.1 * np.abs(m).max()
    assert np.all(colours[m > big, 0] > colours[m > big, 2])  # red where it compresses
    assert np.all(colours[m < -big, 2] > colours[m < -big, 0])  # blue where it extends
    app.torque_box.value = False
    assert not app.scene.torque_cloud.visible
