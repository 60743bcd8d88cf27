"""The viewer as a designer uses it, in Debian's chromium (playwright; never ``playwright install``).

Each test drives the page as a person does: it finds what to click in the
pixels shown (a photo with coloured markers, the selected point's handle),
types and pastes with the keyboard and the clipboard, and reads values from
the page's text and from uPlot's own scales.  Every test here failed on the
viewer before these fixes (upside-down photo, broken x scale, pasted
numbers multiplied, comments lost, header stale, Save as overwriting).
"""

from __future__ import annotations

import shutil
import tomllib
from io import BytesIO
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
if not CHROMIUM.exists():
    pytest.skip("Debian chromium is not installed at /usr/bin/chromium", allow_module_level=True)
playwright = pytest.importorskip("playwright.sync_api")
pytest.importorskip("viser")

from viewing import marker_photo  # noqa: E402
from linkage import examples, load_bike  # noqa: E402
from linkage.viewer.app import ViewerApp  # noqa: E402
from linkage.viewer.page import FINE_LABEL  # noqa: E402
from linkage.viewer.scene import camera_for  # noqa: E402
from linkage.viewer.screenshot import CHROMIUM_ARGS  # noqa: E402

from test_viewer_browser import Projector, wait_for  # noqa: E402


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


def open_page(browser, app, size):
    context = browser.new_context(viewport={"width": size[0], "height": size[1]})
    context.grant_permissions(["clipboard-read", "clipboard-write"], origin=f"http://127.0.0.1:{app.port}")
    page = context.new_page()
    page.goto(app.url)
    page.get_by_text("Connected", exact=True).wait_for(timeout=60_000)
    wait_for(lambda: len(app.server.get_clients()) >= 1, what="the client")
    client = list(app.server.get_clients().values())[-1]
    wait_for(lambda: client.camera.image_height > 0, what="the camera")
    wait_for(lambda: page.evaluate("() => window.__linkageView?.locked === true"), what="the page script")
    for close in page.locator("button.mantine-Notification-closeButton").all():
        try:
            close.click(timeout=2000)  # the "software WebGL" notice
        except playwright.Error:
            pass

    def settled():  # the panels sized for this window, the bike fitted to the canvas they leave
        box = page.locator("canvas").first.bounding_box()
        return app._sizes.get(client.client_id) == (round(box["width"]), round(box["height"]))

    wait_for(settled, what="the view sized to the window")
    page.wait_for_timeout(1500)
    return context, page, client


def field(page, label):
    """The input of the panel row labelled ``label`` (viser ties text fields to their label by layout only)."""
    return page.get_by_text(label, exact=True).locator(
        "xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input").first


def shot(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(BytesIO(page.screenshot(timeout=120_000))).convert("RGB")).astype(int)


def blob(img, rgb, *, tol=60):
    """Centroid (u, v) of the pixels within ``tol`` of colour ``rgb``, and their mask."""
    mask = np.abs(img - np.asarray(rgb)).max(axis=-1) < tol
    v, u = np.nonzero(mask)
    return (float(u.mean()), float(v.mean()), mask) if len(u) else (None, None, mask)


#: Every uPlot chart's x and y scale and the extent of its finite data, read in the page.
SCALES_JS = """
() => Object.values(window.__viserTestpoints?.uplots ?? {}).map(({chart: u}) => {
    const xs = Array.from(u.data[0]).filter(Number.isFinite);
    const ys = u.data.slice(1).flatMap((s) => Array.from(s)).filter((v) => v != null && Number.isFinite(v));
    const r = u.root.getBoundingClientRect();
    return {x: [u.scales.x.min, u.scales.x.max], y: [u.scales.y.min, u.scales.y.max],
            dx: [Math.min(...xs), Math.max(...xs)], dy: [Math.min(...ys), Math.max(...ys)],
            box: [r.left, r.top, r.right, r.bottom]};
})
"""


def assert_plots_fit(page, app):
    """Every plot's axes span its data: x exactly the travel, y around every finite value."""
    def fitted():
        got = page.evaluate(SCALES_JS)
        if len(got) != len(app.plots):
            return None
        x_max = float(np.nanmax(np.asarray(app.plots[0].data[0], dtype=float)))
        for c in got:
            if abs(c["dx"][1] - x_max) > 1e-6:
                return None  # the page does not show the server's latest data yet
            if c["x"][0] is None or c["y"][0] is None:
                return None
            if abs(c["x"][0] - c["dx"][0]) > 1e-6 or abs(c["x"][1] - c["dx"][1]) > 1e-6:
                return None
            if not (c["y"][0] <= c["dy"][0] and c["dy"][1] <= c["y"][1]):
                return None
            if (c["dy"][1] - c["dy"][0]) < 0.5 * (c["y"][1] - c["y"][0]) - 1e-9:
                return None  # fitted: the data fill most of the range
        return got
    try:
        wait_for(lambda: fitted() is not None, timeout=15.0, what="every plot fitted to its data")
    except AssertionError:
        raise AssertionError(f"plots not fitted to their data: {page.evaluate(SCALES_JS)}") from None
    return page.evaluate(SCALES_JS)


def select_and_find_handle(page, app, client, name):
    """Click where the page draws ``name`` (its own camera's projection); find its handle's arrows in the pixels.

    The handle is what the click added to the picture: the changed pixels on the horizontal line through
    the point, to its right, are the x arrow; those on the vertical line above it the y arrow.  Returns
    the point (u, v) and the two arrows' pixel extents ((u0, u1), (v0, v1)).
    """
    box = page.locator("canvas").first.bounding_box()
    project = Projector(client.camera, box)
    u, v = project(app.state.pose.points[app.state.bike.index(name)])
    page.mouse.move(u + 150, v + 150)
    page.wait_for_timeout(300)
    before = shot(page)
    page.mouse.click(u, v)
    wait_for(lambda: app.selected == name, what=f"{name} selected")
    page.mouse.move(u + 150, v + 150)  # off the handle (a hovered arrow changes colour)
    page.wait_for_timeout(1200)
    after = shot(page)
    artifacts = Path(__file__).resolve().parent / "artifacts"
    artifacts.mkdir(exist_ok=True)
    from PIL import Image

    Image.fromarray(after.astype(np.uint8)).save(artifacts / f"viewer-selected-{name}.png")
    changed = np.abs(after - before).sum(axis=-1) > 80
    vv, uu = np.mgrid[:changed.shape[0], :changed.shape[1]]
    x_arrow = changed & (np.abs(vv - v) <= 3) & (uu > u + 6) & (uu < u + 200)
    y_arrow = changed & (np.abs(uu - u) <= 3) & (vv < v - 6) & (vv > v - 200)
    assert x_arrow.any() and y_arrow.any(), "no handle drawn at the selected point"
    return (u, v), (float(uu[x_arrow].min()), float(uu[x_arrow].max())), (float(vv[y_arrow].min()),
                                                                           float(vv[y_arrow].max()))


def test_a_drag_a_refusal_and_undo_keep_every_plot_fitted_and_typed_numbers_are_never_multiplied(browser, tmp_path):
    path = tmp_path / "horst.toml"
    shutil.copy(examples.path("horst"), path)
    app = ViewerApp(load_bike(path), port=0)
    try:
        context, page, client = open_page(browser, app, (1280, 720))
        assert_plots_fit(page, app)
        # --- select a point by clicking it: its handle, large, the only one
        name = "shock_rocker"
        (cu, cv), (x0, x1), (y0, y1) = select_and_find_handle(page, app, client, name)
        assert x1 - cu >= 30, f"the x arrow reaches {x1 - cu:.0f} px from the point, under 30"
        assert cv - y0 >= 30, f"the y arrow reaches {cv - y0:.0f} px from the point, under 30"
        assert [n for n, h in app.scene.controls.items() if h.visible] == [name]  # handles never overlap
        assert app.scene.labels[name].visible  # labelled when selected
        # --- drag its x arrow 5 px (as found in the pixels): the plots rescale, x stays the travel
        revision = app.state.revision
        xu, xv = (cu + x1) / 2.0, cv  # the middle of the x arrow
        page.mouse.move(xu, xv)
        page.wait_for_timeout(300)
        page.mouse.down()
        for k in range(1, 6):
            page.mouse.move(xu + k, xv, steps=2)
            page.wait_for_timeout(40)
        page.mouse.up()
        wait_for(lambda: app._dragging is None and (app.state.revision != revision or app.state.error),
                 what="the end of the drag")
        assert app.state.bike.point(name)[0] != load_bike(path).point(name)[0] or app.state.error
        assert_plots_fit(page, app)
        # --- Undo (the button): the axes follow the data back
        page.get_by_role("button", name="Undo", exact=True).click()
        wait_for(lambda: np.array_equal(app.state.bike.coords, load_bike(path).coords), what="the undo")
        assert_plots_fit(page, app)

        # --- typed and pasted numbers, in the Points folder
        page.get_by_text("Points (mm, as drawn)").click()
        x_field = field(page, "front_axle x (mm)")
        x_field.scroll_into_view_if_needed()
        x0 = float(app.state.bike.point("front_axle")[0])

        def paste(text):
            page.evaluate("(t) => navigator.clipboard.writeText(t)", text)
            x_field.click()
            page.keyboard.press("Control+A")
            page.keyboard.press("Control+V")
            page.keyboard.press("Enter")

        whole = int(np.floor(x0))
        paste(f"{whole},5")  # a decimal comma: 1 234,5 is never 12 345
        wait_for(lambda: app.state.bike.point("front_axle")[0] == whole + 0.5, what="the pasted decimal comma")
        wait_for(lambda: x_field.input_value() == f"{whole}.5", what="the field showing the accepted value")
        values = page.get_by_text("at sag (").locator("xpath=ancestor::table[1]")
        assert_plots_fit(page, app)
        for bad, why in (("1e9", "Refused"), ("abc", "not a number"), ("NaN", "not a number")):
            before = values.inner_text()
            paste(bad)
            wait_for(lambda: x_field.input_value() == f"{whole}.5", what=f"{bad!r} refused, the old value shown")
            note = page.get_by_text(why, exact=False).first
            note.wait_for(timeout=10_000)  # next to the field (and as a toast)
            assert app.state.bike.point("front_axle")[0] == whole + 0.5
            assert values.inner_text() == before
        # the refusal is next to the field: its note sits just under the field in the panel
        fbox = x_field.bounding_box()
        notes = [b for b in (loc.bounding_box() for loc in page.get_by_text("not a number", exact=False).all())
                 if b is not None]
        assert any(0 <= b["y"] - fbox["y"] < 120 and abs(b["x"] - fbox["x"]) < 200 for b in notes), (fbox, notes)
        # ... and as a toast, visible wherever the panel is scrolled
        assert page.locator(".mantine-Notification-root").filter(has_text="not a number").count() >= 1
        context.close()
    finally:
        app.stop()


def test_shift_held_drags_a_pivot_a_tenth_as_far(browser, tmp_path):
    """The same 10 px drag of main_pivot's x arrow (found in the pixels) without and with Shift: the x field
    shows the point moved by the mouse's motion in mm (the camera's own scale), then by a tenth of it."""
    path = tmp_path / "horst.toml"
    shutil.copy(examples.path("horst"), path)
    app = ViewerApp(load_bike(path), port=0)
    try:
        context, page, client = open_page(browser, app, (1280, 720))
        name, px = "main_pivot", 10.0
        (cu, cv), (x0, x1), _ = select_and_find_handle(page, app, client, name)
        box = page.locator("canvas").first.bounding_box()
        mm_per_px = 1e3 / Projector(client.camera, box).px_per_m
        page.get_by_text("Points (mm, as drawn)").click()
        x_field = field(page, f"{name} x (mm)")
        x_field.scroll_into_view_if_needed()
        start = float(x_field.input_value())
        assert start == float(load_bike(path).point(name)[0])
        fine_box = page.get_by_label(FINE_LABEL)

        def drag(shift):
            revision = app.state.revision
            xu, xv = (cu + x1) / 2.0, cv  # the middle of the x arrow, as drawn
            page.mouse.move(xu, xv - 20)
            page.mouse.move(xu, xv, steps=3)  # hovered: the handle takes the press
            page.wait_for_timeout(300)
            if shift:
                page.keyboard.down("Shift")
                wait_for(lambda: fine_box.is_checked() and app.fine_box.value, what="the fine drag on")
            page.mouse.down()
            for k in range(1, 7):
                page.mouse.move(xu + px * k / 6, xv, steps=2)
                page.wait_for_timeout(30)
            page.mouse.up()
            if shift:
                page.keyboard.up("Shift")
                wait_for(lambda: not fine_box.is_checked() and not app.fine_box.value, what="the fine drag off")
            wait_for(lambda: app._dragging is None and app.state.revision != revision, what="the end of the drag")
            assert app.state.error is None, app.state.error
            wait_for(lambda: float(x_field.input_value()) != start, what="the field showing the moved point")
            return float(x_field.input_value()) - start

        full = drag(shift=False)
        assert abs(full - px * mm_per_px) < 0.1 * px * mm_per_px, (full, px * mm_per_px)
        page.get_by_role("button", name="Undo", exact=True).click()
        wait_for(lambda: float(x_field.input_value()) == start, what="the undo shown in the field")
        page.wait_for_timeout(500)
        fine = drag(shift=True)
        assert abs(fine - 0.1 * full) <= 0.05 * 0.1 * full + 0.02, (fine, full)
        context.close()
    finally:
        app.stop()


def test_saving_keeps_comments_in_photo_names_the_file_and_asks_before_replacing(browser, tmp_path):
    from PIL import Image

    Image.new("RGB", (120, 80), (255, 255, 255)).save(tmp_path / "side.png")
    text = examples.path("horst").read_text().rstrip("\n") + (
        "\n\n[photo]\n# traced from the shop's photo\nfile = \"side.png\"   # the left side\n"
        "scale = 9.0\noffset = [-600.0, 700.0]\n\n# a note after the photo table\n")
    path = tmp_path / "horst.toml"
    path.write_text(text)
    taken = tmp_path / "taken.toml"
    taken.write_text("# keep me\n")
    app = ViewerApp(load_bike(path), port=0)
    try:
        context, page, client = open_page(browser, app, (1280, 720))
        page.get_by_text("Points (mm, as drawn)").click()
        pivot_y = field(page, "horst_pivot y (mm)")
        pivot_y.fill("-7.5")
        pivot_y.press("Enter")
        wait_for(lambda: app.state.bike.point("horst_pivot")[1] == -7.5, what="the typed move")
        page.get_by_role("button", name="Save", exact=True).click()
        wait_for(lambda: "-7.5" in path.read_text(), what="the save")
        saved = path.read_text()
        for comment in ("# traced from the shop's photo", "# the left side", "# a note after the photo table"):
            assert comment in saved, comment
        assert tomllib.loads(saved)["points"]["horst_pivot"] == [-402.4, -7.5]
        # --- Save as a new name: the header names the file now edited
        where = field(page, "Save as")
        where.fill("copy.toml")
        page.get_by_role("button", name="Save as", exact=True).click()
        wait_for(lambda: (tmp_path / "copy.toml").exists(), what="the copy")
        page.get_by_text("copy.toml", exact=True).first.wait_for(timeout=10_000)  # the header's file name
        assert "copy.toml" in app.header.content
        # --- Save as an existing file: asks first, writes only on "Replace it"
        where.fill("taken.toml")
        page.get_by_role("button", name="Save as", exact=True).click()
        page.get_by_text("already exists", exact=False).first.wait_for(timeout=10_000)
        page.wait_for_timeout(500)
        assert taken.read_text() == "# keep me\n"
        page.get_by_role("button", name="Replace it").click()
        wait_for(lambda: "[points]" in taken.read_text(), what="the replaced file")
        assert tomllib.loads(taken.read_text())["points"]["horst_pivot"] == [-402.4, -7.5]
        context.close()
    finally:
        app.stop()


#: Markers of colours the drawing never uses (photo pixel, RGB).
MARKERS = {"red": ((300, 200), (0, 200, 255)), "green": ((600, 500), (250, 240, 0)),
           "blue": ((900, 600), (150, 255, 0))}


def test_a_photo_is_shown_upright_and_traced_where_it_is_shown(browser, tmp_path):
    """A photo with three coloured markers at known pixels: the page shows red top-left of green, blue at the
    bottom right; scaling and placing by clicking the markers *found in the screenshot* gives the exact
    placement; two clicks under 20 px apart are refused."""
    marker_photo(tmp_path / "markers.png", MARKERS)
    path = tmp_path / "horst.toml"
    shutil.copy(examples.path("horst"), path)
    app = ViewerApp(load_bike(path), port=0)
    try:
        context, page, client = open_page(browser, app, (1280, 720))
        page.get_by_text("Photo tracing").click()
        photo_field = field(page, "Photo file")
        photo_field.fill(str(tmp_path / "markers.png"))
        page.get_by_role("button", name="Load photo").click()
        wait_for(lambda: app.state.photo is not None, what="the photo")
        page.wait_for_timeout(1500)

        def find():
            img = shot(page)
            box = page.locator("canvas").first.bounding_box()  # only the drawing, not the plots
            img[:, :int(box["x"]) + 2] = img[:, int(box["x"] + box["width"]) - 2:] = 255
            alpha = app.state.photo.opacity  # drawn over the white background at the photo's opacity
            return {k: blob(img, alpha * np.asarray(colour) + (1 - alpha) * 255.0, tol=25)[:2]
                    for k, (_, colour) in MARKERS.items()}

        wait_for(lambda: all(v[0] is not None for v in find().values()), what="the markers on the page")
        at = find()
        from PIL import Image

        Image.fromarray(shot(page).astype(np.uint8)).save(Path(__file__).resolve().parent / "artifacts" /
                                                           "viewer-photo-markers.png")
        assert at["red"][1] < at["green"][1] < at["blue"][1], f"the photo is not upright: {at}"
        assert at["red"][0] < at["green"][0] < at["blue"][0], f"the photo is mirrored: {at}"

        def click(uv):
            n = len(app._click_mode[1]) if app._click_mode else None
            for _ in range(3):
                page.mouse.click(*uv)
                try:
                    wait_for(lambda: app._click_mode is None or len(app._click_mode[1]) != n, timeout=5.0)
                    return
                except AssertionError:
                    continue
            raise AssertionError(f"the click at {uv} was never taken")

        # --- two clicks 2 px apart: refused
        page.get_by_role("button", name="Scale: click 2 points").click()
        wait_for(lambda: app._click_mode is not None, what="scale mode")
        page.wait_for_timeout(800)
        click(at["red"])
        click((at["red"][0] + 2, at["red"][1]))
        wait_for(lambda: "px apart" in app.photo_status.content, what="the refusal")
        page.get_by_text("px apart", exact=False).first.wait_for(timeout=10_000)
        # --- red to blue is 721.1 px: typed as 649 mm, 0.9 mm/px
        apart = float(np.hypot(600, 400))
        distance = field(page, "Distance (mm)")
        distance.fill(f"{0.9 * apart:.1f}")
        distance.press("Enter")
        wait_for(lambda: abs(app.photo_distance.value - 0.9 * apart) < 0.06, what="the typed distance")
        page.get_by_role("button", name="Scale: click 2 points").click()
        wait_for(lambda: app._click_mode is not None, what="scale mode")
        page.wait_for_timeout(800)
        click(at["red"])
        click(at["blue"])
        assert app.state.photo.scale == pytest.approx(0.9, rel=0.02), at
        old = at

        def moved_and_still():  # the page shows the rescaled photo (the markers moved, then stay put)
            a = find()
            page.wait_for_timeout(700)
            b = find()
            if any(v[0] is None for v in (*a.values(), *b.values())):
                return None
            same = all(np.hypot(a[k][0] - b[k][0], a[k][1] - b[k][1]) < 1.0 for k in a)
            moved = np.hypot(a["blue"][0] - old["blue"][0], a["blue"][1] - old["blue"][1]) > 5.0
            return b if same and moved else None

        wait_for(lambda: moved_and_still() is not None, what="the rescaled photo on the page")
        at = moved_and_still() or find()
        page.get_by_role("button", name="Origin: click the BB").click()
        wait_for(lambda: app._click_mode is not None, what="origin mode")
        page.wait_for_timeout(800)
        click(at["green"])  # the green marker is where the BB is
        u, v = app.state.photo.to_px((0.0, 0.0))
        assert abs(u - 600) < 8 and abs(v - 500) < 8, (u, v, at, old)
        # --- the next point to trace is ringed on the drawing
        page.get_by_role("button", name="Trace: click each point").click()
        wait_for(lambda: app.scene.next_ring.visible, what="the ring on the next point")
        context.close()
    finally:
        app.stop()


@pytest.mark.parametrize("size", [(1280, 720), (1920, 1080)])
def test_a_2d_workspace_pan_zoom_fit_and_plots_in_view(browser, size):
    app = ViewerApp(examples.load("horst"), port=0, read_only=True)
    try:
        context, page, client = open_page(browser, app, size)
        box = page.locator("canvas").first.bounding_box()

        def view():
            cam = client.camera
            return np.asarray(cam.position, float), np.asarray(cam.look_at, float)

        def steady():  # the camera at rest (a fit after the panels took their size glides there)
            a = view()
            page.wait_for_timeout(700)
            b = view()
            return b if all(np.allclose(x, y, atol=1e-7) for x, y in zip(a, b)) else None

        wait_for(lambda: steady() is not None, what="the camera at rest")
        pos0, look0 = view()
        box = page.locator("canvas").first.bounding_box()
        assert np.allclose(pos0[:2], look0[:2], atol=1e-6) and pos0[2] > look0[2]  # side-on
        # the whole bike is in the canvas (both tyres)
        project = Projector(client.camera, box)
        bike, w = app.state.bike, app.state.bike.wheels
        for axle, r in ((w.rear_axle, w.rear_radius), (w.front_axle, w.front_radius)):
            for dx, dy in ((-r, 0), (r, 0), (0, r), (0, -r)):
                u, v = project(bike.point(axle) + [dx, dy])
                assert box["x"] <= u <= box["x"] + box["width"] and 0 <= v <= box["height"], (axle, u, v)
        # --- a left drag on the background pans; nothing tilts
        start = (box["x"] + 0.8 * box["width"], box["y"] + 0.12 * box["height"])  # empty drawing, no toast
        assert page.evaluate("([u, v]) => document.elementFromPoint(u, v)?.tagName", list(start)) == "CANVAS"
        page.mouse.move(*start)
        page.mouse.down()
        page.mouse.move(start[0] - 120, start[1] + 60, steps=10)
        page.mouse.up()
        wait_for(lambda: view()[1][0] > look0[0] + 1e-3, what="the pan")

        def side_on():
            p, q = view()
            return np.allclose(p[:2], q[:2], atol=1e-3 * np.linalg.norm(p - q))

        wait_for(side_on, timeout=8.0, what=f"the view side-on after the pan (it tilted: {view()}, {size})")
        wait_for(lambda: steady() is not None, what="the camera at rest after the pan")  # before reading the point
        pos, look = view()
        assert look[0] > look0[0]  # the drawing followed the mouse to the left
        # --- the wheel zooms in about the cursor (off the centre): the drawing's point under it stays there

        def under(uv):  # the bike's plane (z = 0) under page pixel uv, for the camera the page reports
            p = view()[0]
            half_h = p[2] * np.tan(client.camera.fov / 2.0)
            half_w = half_h * box["width"] / box["height"]
            return np.array([p[0] + ((uv[0] - box["x"]) / box["width"] * 2.0 - 1.0) * half_w,
                             p[1] + (1.0 - (uv[1] - box["y"]) / box["height"] * 2.0) * half_h]), half_h

        at = (box["x"] + 0.3 * box["width"], box["y"] + 0.7 * box["height"])
        point, _ = under(at)
        page.mouse.move(*at)
        page.mouse.wheel(0, -400)
        wait_for(lambda: view()[0][2] < 0.95 * pos[2], what="the zoom")
        wait_for(lambda: steady() is not None, what="the camera at rest after the zoom")
        wait_for(side_on, timeout=8.0, what="the view side-on after the zoom (it tilted)")
        now, half_h = under(at)
        px = np.linalg.norm(now - point) * box["height"] / (2.0 * half_h)
        assert px < 2.0, f"the point under the cursor moved {px:.1f} px in the zoom"
        # --- Fit frames the bike again
        page.get_by_role("button", name="Fit", exact=True).click()
        cam = client.camera
        fit = camera_for(app.state.bike, aspect=cam.image_width / cam.image_height,
                         fov_deg=float(np.degrees(cam.fov)))["position"]
        wait_for(lambda: np.allclose(view()[0], fit, atol=1e-4), what="the fit")
        # --- four plots in view without scrolling; taller on the larger window
        plots = page.evaluate(SCALES_JS)
        assert len(plots) == 4 and all(c["box"][3] <= size[1] + 0.5 for c in plots), plots
        heights = [c["box"][3] - c["box"][1] for c in plots]
        assert min(heights) >= (130 if size[1] <= 720 else 200), heights
        context.close()
    finally:
        app.stop()
