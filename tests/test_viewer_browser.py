"""The viewer in a real browser: Debian's chromium driven by playwright.

Needs ``/usr/bin/chromium`` (``apt-get install chromium``; never
``playwright install``).  Drags a pivot gizmo with the mouse, moves the
stroke slider, types coordinates, traces a photo with the mouse, checks that
another origin or a missing token cannot connect, and takes the README's
picture the way ``python -m linkage.viewer.screenshot`` does (screenshots are
kept as test artifacts in tests/artifacts/).
"""

from __future__ import annotations

import math
import shutil
import tomllib
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
if not CHROMIUM.exists():
    pytest.skip("Debian chromium is not installed at /usr/bin/chromium (apt-get install chromium)",
                allow_module_level=True)
playwright = pytest.importorskip("playwright.sync_api")
pytest.importorskip("viser")

from linkage import Bike, examples, load_bike  # noqa: E402
from linkage.analysis import analyze  # noqa: E402
from linkage.viewer.app import ViewerApp  # noqa: E402
from linkage.viewer.scene import SCALE  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--disable-gpu-sandbox",
        "--headless=new", "--disable-dev-shm-usage", "--hide-scrollbars", "--force-device-scale-factor=1"]
VIEWPORT = {"width": 1600, "height": 1000}


def wait_for(predicate, timeout=30.0, what="condition"):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


class Projector:
    """World (scene units) -> page pixels for the camera a client reports."""

    def __init__(self, camera, box):
        self.pos = np.asarray(camera.position, dtype=float)
        self.look = np.asarray(camera.look_at, dtype=float)
        self.fov = float(camera.fov)  # vertical, radians
        self.box = box

    def __call__(self, xy_mm):
        x0, y0, w, h = self.box["x"], self.box["y"], self.box["width"], self.box["height"]
        d = self.pos[2]
        half_h = d * math.tan(self.fov / 2.0)
        half_w = half_h * w / h
        X, Y = xy_mm[0] * SCALE, xy_mm[1] * SCALE
        return (x0 + (1.0 + (X - self.pos[0]) / half_w) / 2.0 * w,
                y0 + (1.0 - (Y - self.pos[1]) / half_h) / 2.0 * h)

    @property
    def px_per_m(self):
        return self.box["height"] / 2.0 / (self.pos[2] * math.tan(self.fov / 2.0))


@pytest.fixture
def bike_file(tmp_path):
    path = tmp_path / "horst.toml"
    shutil.copy(examples.path("horst"), path)
    return path


def test_drag_a_gizmo_and_the_slider_in_chromium(bike_file):
    from PIL import Image

    app = ViewerApp(load_bike(bike_file), port=0)
    try:
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
            page = browser.new_page(viewport=VIEWPORT)
            page.goto(app.url)
            page.get_by_text("Connected", exact=True).wait_for(timeout=60_000)
            wait_for(lambda: len(app.server.get_clients()) == 1, what="the client")
            client = next(iter(app.server.get_clients().values()))
            # the camera the page really uses: the bike fitted to this page's canvas, at rest
            wait_for(lambda: client.camera.image_height > 0 and app._sizes.get(client.client_id) == (
                client.camera.image_width, client.camera.image_height), what="the page's view fitted")
            page.wait_for_timeout(2500)
            assert client.camera.fov == pytest.approx(app.camera["fov"])
            canvas = page.locator("canvas").first
            box = canvas.bounding_box()
            assert box["width"] == pytest.approx(client.camera.image_width, abs=1)
            project = Projector(client.camera, box)
            for close in page.locator("button.mantine-Notification-closeButton").all():
                close.click()  # the "software WebGL" notice
            page.wait_for_timeout(1500)

            # --- drag the shock eye on the rocker by its x arrow, with the mouse
            name = "shock_rocker"
            start_xy = app.state.bike.point(name)
            lr_before = np.array(app.plots[0].data[1])
            cx, cy = project(start_xy)
            page.mouse.click(cx, cy)  # select the point: its handle appears (80 px arrows)
            wait_for(lambda: app.selected == name, what="the selection")
            page.wait_for_timeout(1200)
            grab = (cx + 40.0, cy)  # on the red arrow
            page.mouse.move(grab[0] - 3, grab[1])
            page.mouse.move(*grab, steps=3)  # hovered: the handle takes the press
            page.wait_for_timeout(500)
            page.mouse.down()
            for k in range(1, 9):
                page.mouse.move(grab[0] + 1.0 * k, grab[1], steps=2)
                page.wait_for_timeout(30)
            page.mouse.up()
            wait_for(lambda: not np.array_equal(app.state.bike.point(name), start_xy), what="the drag callback")
            wait_for(lambda: app._dragging is None, what="the end of the drag")
            moved = app.state.bike.point(name)
            assert moved[0] > start_xy[0] + 5.0  # to the right, as dragged (8 px, about 20 mm)
            assert moved[1] == pytest.approx(start_xy[1], abs=0.5)  # x arrow: y unchanged
            lr_after = np.array(app.plots[0].data[1])
            assert not np.allclose(lr_after, lr_before)
            data = tomllib.loads(bike_file.read_text())  # what the file means with that point moved
            data["points"][name] = [float(v) for v in moved]
            ref = analyze(Bike.from_dict(data))
            np.testing.assert_allclose(lr_after, ref.curves.leverage_ratio, atol=1e-9)

            # --- the stroke slider: End key on its thumb -> full stroke
            axle_before = np.array(app.scene.pivots["rear_axle"].position)
            thumb = page.get_by_role("slider").first
            thumb.focus()
            page.keyboard.press("End")
            full = app.state.bike.shock.stroke
            # wait on the scene's own update (the push that drew the full stroke), not on the state
            wait_for(lambda: app.shown[0] == pytest.approx(full), what="the scene at full stroke")
            axle_after = np.array(app.scene.pivots["rear_axle"].position)
            travel = (axle_after[1] - axle_before[1]) / SCALE
            assert travel == pytest.approx(app.state.analysis.curves.wheel_travel[-1], abs=0.05)

            # --- the construction lines checkbox, and the bike at sag for the picture
            page.get_by_label("Anti-squat construction").check()
            wait_for(lambda: app.scene.squat_lines.visible, what="the construction toggle")
            app.set_stroke(app.state.bike.shock.sag_stroke)
            page.mouse.move(box["x"] + 5, box["y"] + box["height"] - 5)
            page.wait_for_timeout(2500)

            # --- the screenshot: the linkage is drawn where the camera puts it (the page's camera now;
            # no point selected, so no handle or label covers it)
            app.select(None)
            project = Projector(client.camera, box)
            shot = ROOT / "tests" / "artifacts" / "viewer.png"
            shot.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(shot))
            img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
            pts = {n: app.state.pose.points[i] for i, n in enumerate(app.state.bike.point_names)}
            background = img[int(box["y"]) + 5, int(box["x"] + box["width"]) - 5]

            def drawn_near(xy, radius=3):
                u, v = (int(round(c)) for c in project(xy))
                patch = img[v - radius:v + radius + 1, u - radius:u + radius + 1]
                return np.abs(patch - background).sum(axis=-1).max() > 120

            frame = np.asarray(app.scene.bodies[app.state.bike.frame.name].points) / SCALE  # (M, 2, 3)
            assert len(frame) >= 4
            for seg in frame:  # the middle of every frame tube, every pivot, the axle
                assert drawn_near(seg[:, :2].mean(axis=0)), f"no frame drawn at {seg[:, :2].mean(axis=0)}"
            for xy in pts.values():
                assert drawn_near(xy), f"no pivot drawn at {xy}"
            empty = (pts["front_axle"][0], pts["front_axle"][1] + 1.5 * app.state.bike.wheels.front_radius)
            assert not drawn_near(empty, radius=1)
            browser.close()
    finally:
        app.stop()


def test_two_tabs_show_the_same_bike(bike_file):
    """Two tabs on one server: an edit made through the drag code path reaches both."""
    from io import BytesIO

    from PIL import Image

    app = ViewerApp(load_bike(bike_file), port=0)
    try:
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
            pages = [browser.new_page(viewport=VIEWPORT) for _ in range(2)]
            for page in pages:
                page.goto(app.url)
                page.get_by_text("Connected", exact=True).wait_for(timeout=60_000)
            wait_for(lambda: len(app.server.get_clients()) == 2, what="two clients")
            for page in pages:
                for close in page.locator("button.mantine-Notification-closeButton").all():
                    close.click()
                page.mouse.move(1, 1)

            def views():
                for page in pages:
                    page.wait_for_timeout(1500)
                return [np.asarray(Image.open(BytesIO(page.locator("canvas").first.screenshot())).convert("L"),
                                   dtype=float) for page in pages]

            before = views()
            name = "rocker_pivot"
            xy = app.state.bike.point(name) + np.array([0.0, 12.0])
            target = np.array([xy[0], xy[1], 0.0]) * SCALE
            for phase in ("start", "update", "end"):
                app.drag(name, target, phase)
            assert np.allclose(app.state.bike.point(name), xy, atol=0.01)
            # both tabs come to show the same picture (each fitted to its own, equal, canvas; a toast
            # or a label drawn a frame apart may differ, and on a busy machine a tab's camera may still
            # be gliding to its fit: the tabs are compared until they agree, for at most 20 s)
            deadline = time.monotonic() + 20.0
            after = views()
            while np.mean(np.abs(after[0] - after[1]) > 40) >= 1e-2 and time.monotonic() < deadline:
                after = views()
            # each tab shows the edit ...
            for b, a in zip(before, after):
                assert np.mean(np.abs(a - b) > 40) > 1e-4
            # ... and both show the same picture
            assert np.mean(np.abs(after[0] - after[1]) > 40) < 1e-2
            browser.close()
    finally:
        app.stop()


PROBE_JS = """
(url) => new Promise((resolve) => {
    let ws;
    try { ws = new WebSocket(url, [PROTOCOL]); } catch (e) { resolve("throws"); return; }
    const done = (what) => { try { ws.close(); } catch (e) {} resolve(what); };
    ws.onopen = () => done("open");
    ws.onerror = () => done("error");
    setTimeout(() => done("timeout"), 10000);
})
"""


def test_another_origin_cannot_connect_and_no_token_is_refused(bike_file):
    """In real chromium: a page served from another local origin, even knowing the token, gets no
    websocket; a page of the viewer's own origin gets none without the token, one with it."""
    import http.server
    import threading

    import viser

    probe = PROBE_JS.replace("PROTOCOL", repr(f"viser-v{viser.__version__}"))

    class Page(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            body = b"<!doctype html><title>another site</title><p>hello"
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    other = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Page)
    threading.Thread(target=other.serve_forever, daemon=True).start()
    app = ViewerApp(load_bike(bike_file), port=0)
    try:
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
            page = browser.new_page(viewport=VIEWPORT)
            ws_url = f"ws://127.0.0.1:{app.port}/{app.gate.token}"
            # --- another origin (another port on this machine), with the token: refused at the handshake
            page.goto(f"http://127.0.0.1:{other.server_address[1]}/")
            refused = app.gate.refused
            assert page.evaluate(probe, ws_url) == "error"
            assert page.evaluate(probe, f"ws://localhost:{app.port}/{app.gate.token}") == "error"
            assert app.gate.refused >= refused + 2
            assert app.server.get_clients() == {}
            # --- the viewer's own origin without the token: the page says so, and no websocket
            response = page.goto(f"http://127.0.0.1:{app.port}/")
            assert response.status == 403 and "access token" in page.content()
            assert page.evaluate(probe, f"ws://127.0.0.1:{app.port}/") == "error"
            assert page.evaluate(probe, f"ws://127.0.0.1:{app.port}/{app.gate.token[:-2]}") == "error"
            # --- with the token, from its own origin: it connects (the check is not refusing everything)
            assert page.evaluate(probe, ws_url) == "open"
            page.goto(app.url)
            page.get_by_text("Connected", exact=True).wait_for(timeout=60_000)
            wait_for(lambda: len(app.server.get_clients()) == 1, what="the client with the token")
            browser.close()
    finally:
        app.stop()
        other.shutdown()


def open_viewer(browser, app, viewport):
    page = browser.new_page(viewport=viewport)
    page.goto(app.url)
    page.get_by_text("Connected", exact=True).wait_for(timeout=60_000)
    wait_for(lambda: len(app.server.get_clients()) >= 1, what="the client")
    for close in page.locator("button.mantine-Notification-closeButton").all():
        close.click()
    return page


def type_point(page, name, x=None, y=None):
    """Type a point's coordinates into the points panel, as a user does (then Enter)."""
    def row(label):  # viser ties a text field to its label by layout only
        return page.get_by_text(label, exact=True).locator(
            "xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input").first

    xfield, yfield = row(f"{name} x (mm)"), row(f"{name} y (mm)")
    for field, value in ((xfield, x), (yfield, y)):
        if value is not None:
            field.fill(str(value))
            field.press("Enter")


def test_typed_coordinates_refusals_and_warnings_in_chromium(bike_file):
    app = ViewerApp(load_bike(bike_file), port=0)
    try:
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
            page = open_viewer(browser, app, {"width": 1280, "height": 720})
            page.get_by_text("Points (mm, as drawn)").click()
            # --- typing a coordinate moves the point and updates the curves
            type_point(page, "horst_pivot", x=-395.5)
            wait_for(lambda: app.state.bike.point("horst_pivot")[0] == -395.5, what="the typed x")
            data = tomllib.loads(bike_file.read_text())
            data["points"]["horst_pivot"] = [-395.5, -8.0]
            ref = analyze(Bike.from_dict(data))
            wait_for(lambda: np.allclose(app.plots[0].data[1], ref.curves.leverage_ratio, atol=1e-9),
                     what="the plots")
            travel = f"travel {ref.summary['wheel_travel']:.1f} mm"
            page.get_by_text(travel).wait_for(timeout=10_000)  # the page's own read-out
            values = page.get_by_text("at sag (").locator("xpath=ancestor::table[1]")
            # --- a refused move leaves every read-out unchanged
            before_page, before_plots = values.inner_text(), [np.array(d) for d in app.plots[0].data]
            before_bike = app.state.bike
            type_point(page, "rocker_stay", x=400)
            page.get_by_text("Refused:", exact=False).first.wait_for(timeout=10_000)
            page.wait_for_timeout(500)
            assert app.state.bike is before_bike
            assert values.inner_text() == before_page
            for a, b in zip(app.plots[0].data, before_plots):
                np.testing.assert_array_equal(np.array(a), b)
            shown_x = page.get_by_text("rocker_stay x (mm)", exact=True).locator(
                "xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input").first.input_value()
            assert float(shown_x) == before_bike.point("rocker_stay")[0]
            # --- an implausible design that assembles: the warning appears in the panel
            # (a long chainstay: the loader's plausibility warning, as the command line prints it)
            type_point(page, "rear_axle", x=-530)
            page.get_by_text("Warning:", exact=False).first.wait_for(timeout=10_000)
            assert "BB-to-rear-axle" in page.get_by_text("Warning:", exact=False).first.locator(
                "xpath=..").inner_text()
            page.get_by_role("button", name="Back to the last design without warnings").click()
            wait_for(lambda: app.state.bike.point("rear_axle")[0] == before_bike.point("rear_axle")[0],
                     what="the way back")
            browser.close()
    finally:
        app.stop()


@pytest.mark.parametrize("size", [(1280, 720), (1920, 1080)])
def test_readme_screenshot_shows_both_wheels(size):
    """What ``python -m linkage.viewer.screenshot docs/viewer.png [--size WxH]`` does, checked at 1280x720 and
    1920x1080: both whole wheels are in the picture, between the two side panels."""
    from PIL import Image

    from linkage.viewer.screenshot import take

    app = ViewerApp(examples.load("horst"), port=0, read_only=True)
    seen = {}

    bike = app.state.bike
    w = bike.wheels

    def tyre_points():
        for axle, r in ((w.rear_axle, w.rear_radius), (w.front_axle, w.front_radius)):
            pose = app.state.pose
            centre = pose.points[bike.index(axle)]
            if axle == w.front_axle and pose.front_axle is not None:
                centre = pose.front_axle  # the fork compressed (the example's fork mode is "sag")
            for angle in np.radians([0, 60, 120, 180, 240, 300]):
                yield axle, angle, centre + r * np.array([np.cos(angle), np.sin(angle)])

    def measure(page):
        client = next(iter(app.server.get_clients().values()))
        seen["project"] = project = Projector(client.camera, page.locator("canvas").first.bounding_box())
        seen["box"] = page.locator("canvas").first.bounding_box()
        # what is on top at each tyre point: the 3D canvas, not a panel over it
        seen["on_top"] = [page.evaluate("([u, v]) => document.elementFromPoint(u, v)?.tagName ?? null",
                                        list(project(xy))) for _, _, xy in tyre_points()]

    try:
        shot = take(app, ROOT / "tests" / "artifacts" / f"viewer-{size[0]}x{size[1]}.png", width=size[0],
                    height=size[1], page_hook=measure)
    finally:
        app.stop()
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert img.shape[:2] == (size[1], size[0])
    project, box = seen["project"], seen["box"]
    for (axle, angle, xy), on_top in zip(tyre_points(), seen["on_top"], strict=True):
        u, v = project(xy)
        assert box["x"] + 2 <= u <= box["x"] + box["width"] - 2 and 2 <= v < size[1] - 2, (axle, angle, u, v)
        assert on_top == "CANVAS", f"{axle} tyre at {np.degrees(angle):.0f} deg is under a {on_top}, not in view"
        patch = img[int(v) - 3:int(v) + 4, int(u) - 3:int(u) + 4]
        assert (255 * 3 - patch.sum(axis=-1)).max() > 150, f"no tyre drawn at {axle} {np.degrees(angle):.0f}"


def test_photo_tracing_with_the_mouse_recovers_the_points_within_2_mm(tmp_path):
    from test_viewer_photo import render_side_view, true_px

    truth = examples.load("horst")
    photo = render_side_view(truth, tmp_path / "horst_side.png")
    text = examples.path("horst").read_text()
    for name, (x, y) in tomllib.loads(text)["points"].items():
        text = text.replace(f"{name} = [{x}, {y}]", f"{name} = [{x + 12.0}, {y - 9.0}]", 1)
    start = tmp_path / "start.toml"
    start.write_text(text)
    app = ViewerApp(load_bike(start), port=0)
    try:
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
            page = open_viewer(browser, app, VIEWPORT)
            client = next(iter(app.server.get_clients().values()))
            wait_for(lambda: client.camera.image_height > 0, what="the camera")
            page.get_by_text("Photo tracing").click()
            field = page.get_by_text("Photo file", exact=True).locator(
                "xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input")
            field.fill(str(photo))
            field.press("Enter")
            page.get_by_role("button", name="Load photo").click()
            wait_for(lambda: app.state.photo is not None, what="the photo")
            page.wait_for_timeout(1500)

            def settled_projector():  # the camera as the client reports it once it stops moving (a fit glides)
                last = None
                for _ in range(50):
                    now = (tuple(client.camera.position), float(client.camera.fov))
                    if now == last:
                        break
                    last = now
                    page.wait_for_timeout(200)
                return Projector(client.camera, page.locator("canvas").first.bounding_box())

            def click_true(xy):  # click where the photo now shows the true point xy
                n = len(app._click_mode[1]) if app._click_mode else None
                u, v = settled_projector()(app.state.photo.to_mm(true_px(xy)))
                for _ in range(3):  # a click the page sends before it has entered click mode is not taken
                    page.mouse.click(u, v)
                    try:
                        wait_for(lambda: app._click_mode is None or len(app._click_mode[1]) != n, timeout=5.0,
                                 what="the click")
                        return
                    except AssertionError:
                        continue
                raise AssertionError(f"the click at {xy} was never taken")

            w = truth.wheels
            wheelbase = float(np.hypot(*(truth.point(w.front_axle) - truth.point(w.rear_axle))))
            app.photo_distance.value = round(wheelbase, 1)
            page.get_by_role("button", name="Scale: click 2 points").click()
            wait_for(lambda: app._click_mode is not None, what="scale mode")
            page.wait_for_timeout(1200)
            click_true(truth.point(w.rear_axle))
            click_true(truth.point(w.front_axle))
            assert app.state.photo.scale == pytest.approx(0.9, rel=2e-3)
            page.get_by_role("button", name="Origin: click the BB").click()
            wait_for(lambda: app._click_mode is not None, what="origin mode")
            page.wait_for_timeout(1200)
            click_true((0.0, 0.0))
            page.get_by_role("button", name="Trace: click each point").click()
            wait_for(lambda: app._click_mode is not None, what="trace mode")
            page.wait_for_timeout(1200)
            for name in truth.point_names:
                click_true(truth.point(name))
            wait_for(lambda: app._click_mode is None and "Traced" in app.photo_status.content,
                     what="the end of tracing")
            assert app.state.error is None, app.state.error
            err = np.hypot(*(app.state.bike.coords - truth.coords).T)
            assert err.max() < 2.0, dict(zip(truth.point_names, np.round(err, 2)))
            browser.close()
    finally:
        app.stop()


#: Every axis value label of every uPlot chart on the page: its text, where uPlot's placement
#: rules put it (CSS px in its canvas; its width measured with the axis font), and the chart's
#: canvas and panel boxes; plus whether any pixel of the canvas's 1-px border is painted.
LABELS_JS = """
() => Object.entries(window.__viserTestpoints?.uplots ?? {}).map(([uuid, {chart: u}]) => {
    const r = uPlotRatio(u), ctx = u.ctx;
    const L = u.bbox.left / r, T = u.bbox.top / r, W = u.bbox.width / r, H = u.bbox.height / r;
    const labels = [];
    u.axes.forEach((a, i) => {
        if (!a.show) return;
        ctx.save(); ctx.font = a.font[0];
        (a._splits ?? []).forEach((v, k) => {
            const text = String(a._values[k] ?? "");
            if (text === "") return;
            const w = ctx.measureText(text).width / r, fs = a.font[1] / r, off = a.ticks.size / r + a.gap;
            const p = u.valToPos(v, a.scale);
            const box = a.side === 3 ? [L - off - w, T + p - fs / 2, L - off, T + p + fs / 2]
                                     : [L + p - w / 2, T + H + off, L + p + w / 2, T + H + off + fs];
            labels.push({axis: i, text, size: a._size, box});
        });
        ctx.restore();
    });
    const c = ctx.canvas, img = ctx.getImageData(0, 0, c.width, c.height).data;
    let edge = 0;
    for (let y = 0; y < c.height; y++) for (let x = 0; x < c.width; x++) {
        if (x > 0 && y > 0 && x < c.width - 1 && y < c.height - 1) { x = c.width - 2; continue; }
        if (img[4 * (y * c.width + x) + 3] > 40) edge++;
    }
    const cr = c.getBoundingClientRect(), pr = u.root.closest(".uplot-container").getBoundingClientRect();
    return {uuid, width: u.width, height: u.height, labels, edge,
            canvas: [cr.left, cr.top, cr.right, cr.bottom], panel: [pr.left, pr.top, pr.right, pr.bottom]};
})
""".replace("uPlotRatio(u)", "(u.pxRatio ?? window.devicePixelRatio ?? 1)")


def unclipped(page, app, expected=None):
    """Assert that every tick label of every plot lies inside its canvas and its panel, and that nothing
    is drawn on the canvas's border (where a clipped label would be cut).

    ``expected`` ({plot uuid: y labels}) waits until the page draws those labels first.
    """
    uuids = {h._impl.uuid for h in app.plots}

    def charts():
        got = {c["uuid"]: c for c in page.evaluate(LABELS_JS)}
        if set(got) != uuids:
            return None
        for uuid, labels in (expected or {}).items():
            if [lab["text"] for lab in got[uuid]["labels"] if lab["axis"] == 1] != list(labels):
                return None
        return got

    wait_for(lambda: charts() is not None, what="every plot drawn with its labels")
    page.wait_for_timeout(300)
    got = charts()
    for c in got.values():
        assert c["labels"], c
        for lab in c["labels"]:
            x0, y0, x1, y1 = lab["box"]
            assert 0 <= x0 and x1 <= c["width"] and 0 <= y0 and y1 <= c["height"], (lab, c["width"], c["height"])
            # ... and inside its panel (within the panel's 1 px border)
            (cx0, cy0, _, _), (px0, py0, px1, py1) = c["canvas"], c["panel"]
            assert px0 + 1 <= cx0 + x0 and cx0 + x1 <= px1 - 1 and py0 + 1 <= cy0 + y0 and cy0 + y1 <= py1 - 1, \
                (lab, c["canvas"], c["panel"])
        assert c["edge"] == 0, f"a plot paints its canvas border (something is clipped): {c['labels']}"
    return got


@pytest.mark.parametrize("size", [(1280, 720), (1920, 1080)])
def test_no_plot_clips_a_tick_label(size):
    """The loaded bike's plots, then wide labels (−1,000 and −100,000 anti-squat), a tick at the very top
    and tiny decimals: every value label is inside its canvas, in real chromium at both window sizes."""
    from linkage.viewer.readout import plot_axes, plot_scales

    app = ViewerApp(examples.load("horst"), port=0, read_only=True)
    try:
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
            page = open_viewer(browser, app, {"width": size[0], "height": size[1]})
            unclipped(page, app)
            x = np.asarray(app.plots[0].data[0])
            ramp = np.linspace(0.0, 1.0, x.size)
            cases = ((1, -1040.0 + 1200.0 * ramp), (1, -118_000.0 + 118_160.0 * ramp),
                     (2, 141.5 * ramp), (0, 0.0011 + 0.002 * ramp))
            for k, y in cases:
                handle = app.plots[k]
                data = list(handle.data)
                data[1] = y
                with app.lock:
                    app.show_plot(handle, tuple(data))
                labels = plot_axes(plot_scales(tuple(data)))[1]["values"]
                got = unclipped(page, app, expected={handle._impl.uuid: labels})
                drawn = [lab for lab in got[handle._impl.uuid]["labels"] if lab["axis"] == 1]
                if k == 1:  # the widest labels are there, at the bottom of the y axis
                    assert drawn[0]["text"] in ("\u22121,000", "\u2212100,000")
                if k == 2:  # a tick at the very top of the y range: its label needs the top padding
                    assert handle.scales["y"]["range"][1] == 150.0 and drawn[-1]["text"] == "150"
            browser.close()
    finally:
        app.stop()


CURSORS_JS = """
() => Object.entries(window.__viserTestpoints?.uplots ?? {}).map(([uuid, {chart: u}]) => {
    const r = u.pxRatio ?? window.devicePixelRatio ?? 1, c = u.over.getBoundingClientRect();
    return {uuid, left: u.cursor.left, over: [c.left, c.top, c.width, c.height],
            x: [u.scales.x.min, u.scales.x.max], idx: u.cursor.idx};
})
"""


def test_hovering_a_plot_shows_that_wheel_travel_on_every_plot():
    """The mouse over one plot: every plot's cursor stands at the wheel travel under the mouse (uPlot's
    cursor sync, in the page only); the shown stroke does not move (viser sends no plot events back).
    A drag across a plot zooms in on that travel and a double-click zooms back out, as the README says."""
    app = ViewerApp(examples.load("horst"), port=0, read_only=True)
    try:
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
            page = open_viewer(browser, app, {"width": 1280, "height": 720})
            wait_for(lambda: len(page.evaluate(CURSORS_JS)) == len(app.plots), what="the plots")
            page.wait_for_timeout(500)
            first = {c["uuid"]: c for c in page.evaluate(CURSORS_JS)}[app.plots[0]._impl.uuid]
            x0, y0, w, h = first["over"]
            stroke = app.state.stroke
            for frac in (0.3, 0.8):
                mx = x0 + frac * w
                page.mouse.move(mx, y0 + 0.5 * h, steps=4)
                lo, hi = first["x"]
                travel = lo + (mx - x0) / w * (hi - lo)  # the travel under the mouse, from the plot's x range

                def synced():
                    cs = page.evaluate(CURSORS_JS)
                    return all(c["left"] is not None and c["left"] >= 0 and abs(
                        c["x"][0] + c["left"] / c["over"][2] * (c["x"][1] - c["x"][0]) - travel) < 1.0 for c in cs)

                wait_for(synced, timeout=10.0, what=f"every plot's cursor at {travel:.1f} mm")
            assert app.state.stroke == stroke
            # drag across the plot: it zooms in on that travel; a double-click zooms back out
            lo, hi = first["x"]
            a, b = (lo + f * (hi - lo) for f in (0.3, 0.6))
            page.mouse.move(x0 + 0.3 * w, y0 + 0.5 * h)
            page.mouse.down()
            page.mouse.move(x0 + 0.6 * w, y0 + 0.5 * h, steps=6)
            page.mouse.up()

            def x_range():
                return {c["uuid"]: c for c in page.evaluate(CURSORS_JS)}[app.plots[0]._impl.uuid]["x"]

            wait_for(lambda: np.allclose(x_range(), (a, b), atol=0.02 * (hi - lo)), timeout=10.0, what="the zoom")
            page.mouse.dblclick(x0 + 0.5 * w, y0 + 0.5 * h)
            wait_for(lambda: np.allclose(x_range(), (lo, hi), atol=1e-6 * (hi - lo)), timeout=10.0,
                     what="the zoom back out")
            browser.close()
    finally:
        app.stop()


#: The pixels of one uPlot chart on a circle of ``radius`` CSS px (16 directions) about a data point,
#: read from its canvas.
DOT_PIXELS_JS = """
([uuid, x, y, radius]) => {
    const u = window.__viserTestpoints.uplots[uuid].chart, r = u.pxRatio ?? window.devicePixelRatio ?? 1;
    const px = u.valToPos(x, "x", true), py = u.valToPos(y, "y", true), ring = [];
    for (let k = 0; k < 16; k++) {
        const dx = radius * Math.cos(k * Math.PI / 8), dy = radius * Math.sin(k * Math.PI / 8);
        ring.push(Array.from(u.ctx.getImageData(Math.round(px + dx * r), Math.round(py + dy * r), 1, 1).data));
    }
    return ring;
}
"""


def test_at_sag_the_shown_stroke_dot_stays_visible_inside_the_sag_ring():
    """At sag the two marks sit on one sample: the filled shown-stroke dot is seen whole (its colour all
    round a circle inside it, where the curve line alone covers two directions), and so is the sag ring
    around it (its colour all round the ring's middle circle)."""
    from linkage.viewer.readout import MARK_STYLE, PLOTS

    app = ViewerApp(examples.load("horst"), port=0, read_only=True)
    try:
        app.set_stroke(app.state.bike.shock.sag_stroke)
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
            page = open_viewer(browser, app, {"width": 1280, "height": 720})
            uuids = {h._impl.uuid for h in app.plots}
            wait_for(lambda: set(page.evaluate("() => Object.keys(window.__viserTestpoints?.uplots ?? {})")) == uuids,
                     what="the plots")
            ring = MARK_STYLE["sag"]
            for (title, series), handle in zip(PLOTS, app.plots):
                data, m = handle.data, len(series)
                for j, (name, _, colour) in enumerate(series):
                    rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])
                    shown = np.asarray(data[1 + 3 * m + j], dtype=float)
                    k = int(np.flatnonzero(np.isfinite(shown))[0])
                    assert np.isfinite(data[1 + 2 * m + j][k])  # the sag mark is on the same sample

                    def hits(radius):
                        got = page.evaluate(DOT_PIXELS_JS, [handle._impl.uuid, float(data[0][k]), float(shown[k]),
                                                            radius])
                        return sum(1 for p in got if p[3] > 100 and np.abs(np.array(p[:3]) - rgb).max() < 110)

                    # the dot (radius 5 px) is filled where the ring (its middle 7 px out) is not
                    wait_for(lambda: hits(3.0) == 16 and hits((ring["size"] - ring["width"]) / 2) >= 13,
                             timeout=15.0, what=f"{title}: the {name} dot inside the sag ring")
            browser.close()
    finally:
        app.stop()
