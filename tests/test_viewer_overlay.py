"""The viewer's comparison bike, its labels and the photo's undo, in Debian's chromium (playwright).

As a person uses the page: the pivot to hover is found in the screenshot (a
dark round marker), labels are read from the page's text and boxes, the
compared bike's curves from uPlot's own series and scales, the photo's place
from coloured markers found in the pixels.  Each test failed on the viewer
before (no second bike, labels drawn only on the GPU and never on hover, the
two ground captions on top of each other, Undo leaving the photo turned).
"""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest

from viewing import marker_photo
from linkage import analyze, examples, load_bike
from linkage.cli import main as cli_main

CHROMIUM = Path("/usr/bin/chromium")


# ------------------------------------------------------------------ no browser
def test_a_bad_second_bike_is_one_line_and_exit_2_before_any_server(tmp_path, capsys):
    bad = tmp_path / "b.toml"
    bad.write_text("[points]\nmain_pivot = [1, 2, 3]\n")
    # the server would block (it serves until Ctrl-C): returning at all means it never started
    assert cli_main(["view", str(examples.path("horst")), str(bad), "--port", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("linkage: error: ") and "b.toml" in err[0], err
    assert cli_main(["view", str(examples.path("horst")), str(tmp_path / "missing.toml"), "--port", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.toml" in err[0], err


def test_a_second_bike_that_does_not_assemble_is_refused_naming_its_file(tmp_path):
    from linkage.errors import BikeFileError
    from linkage.viewer.state import EditorState

    path = tmp_path / "b.toml"
    shutil.copy(examples.path("horst"), path)
    other = load_bike(path)
    p = other.point("rocker_pivot")
    broken = other.with_points({"rocker_pivot": [float(p[0]), float(p[1]) + 300.0]})  # the rocker cannot reach
    with pytest.raises(BikeFileError, match=r"b\.toml: .*cannot assemble"):
        EditorState(examples.load("horst"), compare=broken)


def test_plot_data_holds_the_compared_bikes_own_samples_and_the_edited_ones_untouched():
    from linkage.viewer.readout import PLOTS, plot_data

    a, b = analyze(examples.load("horst")), analyze(examples.load("single_pivot"))
    ca, cb = a.curves.as_dict(), b.curves.as_dict()
    assert cb["wheel_travel"].max() > ca["wheel_travel"].max()  # the second bike travels further
    for (_, series), data in zip(PLOTS, plot_data(a, a, compare=b)):
        x, k = data[0], len(series)
        assert np.all(np.diff(x) > 0)  # sorted, as uPlot needs
        mine = np.isin(x, ca["wheel_travel"])
        for j, (name, _, _) in enumerate(series):
            edited, compared = data[1 + j], data[1 + 2 * k + j]
            # the edited curve is exactly the library's samples at its travel, NaN beyond it
            assert np.array_equal(edited[mine], ca[name][np.argsort(ca["wheel_travel"])])
            assert np.all(np.isnan(edited[~mine]))
            # beyond the edited travel x is the second bike's own samples: its values exactly
            for t, v in zip(cb["wheel_travel"], cb[name]):
                if t > ca["wheel_travel"].max():
                    assert compared[np.flatnonzero(x == t)[0]] == v
            # inside, a straight line between its two neighbouring samples (computed here by hand)
            t = x[len(x) // 3]
            i = np.searchsorted(cb["wheel_travel"], t)
            t0, t1, v0, v1 = cb["wheel_travel"][i - 1], cb["wheel_travel"][i], cb[name][i - 1], cb[name][i]
            assert compared[len(x) // 3] == pytest.approx(v0 + (v1 - v0) * (t - t0) / (t1 - t0), rel=1e-12, abs=1e-12)


def test_undo_after_levelling_restores_the_photo_it_turned(tmp_path):
    """The editing model: levelling turns bike and photo in one edit; Undo turns both back; Reset too."""
    pytest.importorskip("PIL")
    from PIL import Image

    from linkage.viewer.photo import read_photo
    from linkage.viewer.state import EditorState

    Image.new("RGB", (200, 100), (255, 255, 255)).save(tmp_path / "p.png")
    st = EditorState(examples.load("horst"))
    st.photo = photo = read_photo(tmp_path / "p.png", fit_to=((-700.0, -350.0), (800.0, 700.0)))
    assert st.move_point("front_axle", st.bike.point("front_axle") + [0.0, 40.0]) is None  # "traced"
    traced = st.bike
    assert st.move_points({n: st.bike.point(n) * 0.999 for n in st.bike.point_names}) is None  # "levelled"
    st.photo_with_last_edit(turned := photo.turned(2.0))
    assert st.photo is turned
    assert st.undo() and st.bike is traced and st.photo is photo
    assert st.undo() and st.photo is photo  # an edit that did not change the photo leaves it
    # reset: back to the photo before the first edit that turned it, undoably
    assert st.move_points({n: st.bike.point(n) * 0.999 for n in st.bike.point_names}) is None
    st.photo_with_last_edit(turned)
    st.reset()
    assert st.photo is photo and st.bike is st.original
    assert st.undo() and st.photo is turned


# ------------------------------------------------------------------ chromium
def _browser_modules():
    if not CHROMIUM.exists():
        pytest.skip("Debian chromium is not installed at /usr/bin/chromium")
    pytest.importorskip("viser")
    return pytest.importorskip("playwright.sync_api")


@pytest.fixture(scope="module")
def browser():
    pw_api = _browser_modules()
    from linkage.viewer.screenshot import CHROMIUM_ARGS

    with pw_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


def _page_helpers():
    from test_viewer_browser import wait_for
    from test_viewer_workspace import blob, field, open_page, shot

    return open_page, shot, blob, field, wait_for


#: The page's labels: text, shown or not, box (left, top, right, bottom), and the node each is of.
LABELS_JS = """
() => Array.from(document.querySelectorAll('.linkage-label')).map((e) => {
    const r = e.getBoundingClientRect();
    return {text: e.textContent, shown: e.style.display !== 'none' && r.width > 0, node: e.dataset.node,
            box: [r.left, r.top, r.right, r.bottom]};
})
"""


def _canvas(page):
    box = page.locator("canvas").first.bounding_box()
    return box


def _still_shot(page, shot, box, *, timeout=20.0):
    """A screenshot of a drawing at rest (the scene fades in, and follows a fit, for a while)."""
    import time

    x0, x1 = int(box["x"]), int(box["x"] + box["width"])
    deadline, last = time.time() + timeout, shot(page)
    while time.time() < deadline:
        page.wait_for_timeout(500)
        img = shot(page)
        if np.abs(img[:, x0:x1] - last[:, x0:x1]).max() <= 8:
            return img
        last = img
    raise AssertionError("the drawing never came to rest")


def _dark_markers(img, box):
    """Centroids (u, v) of the round dark markers drawn in the canvas (pivots, BB, mass centre).

    Darker than the frame's lines (the commonest dark grey of the drawing; the markers' colour is darker)
    and round: a patch 4 to 14 px wide and tall, about as wide as tall, with a solid 3 x 3 core (no text
    stroke has one).
    """
    from scipy import ndimage

    x0, x1 = int(box["x"]) + 2, int(box["x"] + box["width"]) - 2
    drawing = img[:, x0:x1].reshape(-1, 3)
    grey = drawing[(np.ptp(drawing, axis=1) <= 3) & (drawing.max(axis=1) < 160)].max(axis=1)
    frame = int(np.bincount(grey).argmax())
    dark = img.max(axis=-1) < frame - 5
    dark[:, :x0] = dark[:, x1:] = False
    core = ndimage.binary_erosion(dark, structure=np.ones((3, 3), bool))
    lab, n = ndimage.label(dark)
    out = []
    for k, (sv, su) in enumerate(ndimage.find_objects(lab), start=1):
        h, w = sv.stop - sv.start, su.stop - su.start
        if 4 <= h <= 14 and 4 <= w <= 14 and max(h, w) <= 1.6 * min(h, w) and core[lab == k].any():
            v, u = ndimage.center_of_mass(lab == k)
            out.append((float(u), float(v)))
    return out


def test_a_pivot_is_named_on_hover_and_when_selected(browser, tmp_path):
    open_page, shot, _, _, wait_for = _page_helpers()
    from linkage.viewer.app import ViewerApp

    path = tmp_path / "horst.toml"
    shutil.copy(examples.path("horst"), path)
    points = tomllib.loads(path.read_text())["points"]
    rightmost = max(points, key=lambda n: points[n][0])  # the file's own numbers: the front axle
    app = ViewerApp(load_bike(path), port=0)
    try:
        context, page, client = open_page(browser, app, (1280, 720))
        box = _canvas(page)
        page.mouse.move(box["x"] + 5, box["y"] + box["height"] - 5)
        markers = _dark_markers(_still_shot(page, shot, box), box)
        assert len(markers) >= 5, markers
        u, v = max(markers)  # the rightmost marker drawn
        assert not any(lab["shown"] and lab["text"] == rightmost for lab in page.evaluate(LABELS_JS))
        page.mouse.move(u, v)

        def label_of(name):
            return next((lab for lab in page.evaluate(LABELS_JS) if lab["shown"] and lab["text"] == name), None)

        wait_for(lambda: label_of(rightmost) is not None, timeout=10.0, what=f"{rightmost}'s name on hover")
        lab = label_of(rightmost)
        l, t, r, b = lab["box"]
        assert np.hypot(max(l - u, 0, u - r), max(t - v, 0, v - b)) < 40, (lab, u, v)  # next to the marker
        assert page.get_by_text(rightmost, exact=True).first.is_visible()
        # the pointer goes away: the name goes; a click selects the point: the name stays
        page.mouse.move(box["x"] + 5, box["y"] + box["height"] - 5)
        wait_for(lambda: label_of(rightmost) is None, timeout=10.0, what="the name gone with the pointer")
        page.mouse.click(u, v)
        wait_for(lambda: app.selected == rightmost, what="the click selecting it")
        page.mouse.move(box["x"] + 5, box["y"] + box["height"] - 5)
        page.wait_for_timeout(600)
        wait_for(lambda: label_of(rightmost) is not None, timeout=10.0, what="the selected point's name")
        context.close()
    finally:
        app.stop()


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


@pytest.mark.parametrize("size", [(1280, 720), (1920, 1080)])
def test_the_two_ground_captions_never_overlap(browser, size):
    open_page, _, _, _, wait_for = _page_helpers()
    from linkage.viewer.app import ViewerApp

    app = ViewerApp(examples.load("horst"), port=0, read_only=True)
    try:
        context, page, client = open_page(browser, app, size)
        box = _canvas(page)

        def captions():
            got = {lab["node"]: lab for lab in page.evaluate(LABELS_JS) if lab["shown"]}
            a, b = got.get("/bike/ground/label"), got.get("/bike/geometry_ground/label")
            return None if a is None or b is None else (a, b)

        wait_for(lambda: captions() is not None, timeout=10.0, what="both ground captions on the page")
        for zoom in (0, 300, 300, -1500):  # as fitted, zoomed out twice (the captions run into each other), in
            if zoom:
                page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
                page.mouse.wheel(0, zoom)
                page.wait_for_timeout(1200)
            a, b = captions()
            assert a["text"].startswith("ground: ") and b["text"].startswith("geometry ground: ")
            assert not _overlap(a["box"], b["box"]), (zoom, a, b)
            # every shown label clear of every other
            shown = [lab for lab in page.evaluate(LABELS_JS) if lab["shown"]]
            for i, p in enumerate(shown):
                for q in shown[i + 1:]:
                    assert not _overlap(p["box"], q["box"]), (zoom, p, q)
        context.close()
    finally:
        app.stop()


def test_a_second_bike_in_the_plots_and_the_drawing(browser, tmp_path):
    open_page, shot, blob, _, wait_for = _page_helpers()
    from linkage.viewer.app import ViewerApp
    from linkage.viewer.scene import COMPARE_COLOUR

    a_path, b_path = tmp_path / "horst.toml", tmp_path / "single.toml"
    shutil.copy(examples.path("horst"), a_path)
    shutil.copy(examples.path("single_pivot"), b_path)
    other = analyze(load_bike(b_path))  # the library's own curves of the second bike
    travel_b = other.curves.as_dict()["wheel_travel"]
    app = ViewerApp(load_bike(a_path), port=0, compare=load_bike(b_path))
    try:
        context, page, client = open_page(browser, app, (1280, 720))
        series_js = """() => Object.values(window.__viserTestpoints?.uplots ?? {}).map(({chart: u}) => ({
            title: u.root.querySelector('.u-title')?.textContent, labels: u.series.map((s) => s.label),
            strokes: u.series.map((s) => s._stroke ?? null),
            data: u.data.map((d) => Array.from(d, (v) => v ?? NaN)), x: [u.scales.x.min, u.scales.x.max],
            y: [u.scales.y.min, u.scales.y.max], bottom: u.root.getBoundingClientRect().bottom}))"""
        from linkage.viewer.readout import PLOTS

        def plots():  # by title (the page's own order of its charts changes as they are updated)
            return {got["title"]: got for got in page.evaluate(series_js)}

        wait_for(lambda: set(plots()) == {title for title, _ in PLOTS}, what="the four plots")
        curves = other.curves.as_dict()
        for title, series in PLOTS:
            got = plots()[title]
            edited_strokes = set(got["strokes"][1:1 + len(series)])
            x = np.asarray(got["data"][0], float)
            assert got["x"] == pytest.approx([0.0, travel_b.max()], abs=1e-6)  # the x axis spans both bikes
            assert got["bottom"] <= 720.5  # all four still in view
            for _, label, _ in series:
                k = got["labels"].index(f"{label} (single.toml)")  # labelled by its file name
                assert got["strokes"][k] not in edited_strokes and got["strokes"][k] != "rgba(0, 0, 0, 0.28)"
                ys = np.asarray(got["data"][k], float)
                name = next(n for n, lab, _ in series if lab == label)
                for t, v in zip(travel_b, curves[name]):  # the second bike's own samples, as the library gives them
                    hit = np.flatnonzero(np.abs(x - t) < 1e-9)
                    if len(hit):
                        assert ys[hit[0]] == pytest.approx(v, rel=1e-9, abs=1e-9)
                finite = ys[np.isfinite(ys)]
                assert got["y"][0] <= finite.min() and finite.max() <= got["y"][1]  # inside the y axis
        legend = page.get_by_text("compared, read-only", exact=False).first  # the legend names it, in its colour
        assert legend.is_visible() and "single.toml" in legend.inner_text()
        assert legend.evaluate("(e) => getComputedStyle(e.querySelector('span')).color") == "rgb(23, 190, 207)"
        # the drawing: the second bike's lines in their own faint colour; no handle of its own
        img = shot(page)
        box = _canvas(page)
        img[:, :int(box["x"]) + 2] = img[:, int(box["x"] + box["width"]) - 2:] = 255  # the drawing only
        r, g, bl = img[..., 0], img[..., 1], img[..., 2]
        faint = (r > 120) & (r < 235) & (g - r > 30) & (bl - r > 30)  # light cyan: no body of the edited bike's
        assert faint.sum() > 1000, faint.sum()
        assert COMPARE_COLOUR[1] - COMPARE_COLOUR[0] > 30 and COMPARE_COLOUR[2] - COMPARE_COLOUR[0] > 30
        assert set(app.scene.controls) == set(app.state.bike.point_names)
        named = [lab for lab in page.evaluate(LABELS_JS) if lab["shown"] and lab["text"] == "single.toml (compared)"]
        assert len(named) == 1, page.evaluate(LABELS_JS)  # named in the drawing, too
        l, _, r, bottom = (int(round(c)) for c in named[0]["box"])
        assert faint[bottom + 1:bottom + 40, l:r].any()  # just above its (faint) front tyre
        # the edited bike changes; the compared one never does
        lever = PLOTS[0][0]
        before = plots()[lever]
        k = before["labels"].index("leverage ratio (single.toml)")
        app.move_point("rocker_pivot", app.state.bike.point("rocker_pivot") + [3.0, 0.0], shown=False)
        wait_for(lambda: plots()[lever]["data"][1] != before["data"][1], what="the edited curve")
        after = plots()[lever]
        assert after["labels"] == before["labels"]
        x, ys = np.asarray(after["data"][0], float), np.asarray(after["data"][k], float)
        tb, lr = travel_b, curves["leverage_ratio"]
        for j in range(0, len(x), 7):  # still the second bike's own curve, read between its samples by hand
            i = min(max(int(np.searchsorted(tb, x[j])), 1), len(tb) - 1)
            want = lr[i - 1] + (lr[i] - lr[i - 1]) * (x[j] - tb[i - 1]) / (tb[i] - tb[i - 1])
            assert ys[j] == pytest.approx(want, rel=1e-9), (j, x[j])
        context.close()
    finally:
        app.stop()


#: Markers of colours the drawing never uses (photo pixel, RGB).
MARKERS = {"red": ((300, 200), (0, 200, 255)), "blue": ((900, 600), (150, 255, 0))}


def test_undo_after_levelling_turns_the_photo_back_in_chromium(browser, tmp_path):
    """Trace a photo (one point clicked off its place, so the bike needs levelling), level, Undo: the photo's
    markers, found in the screenshot, turn by the printed angle, then come back to where they were."""
    open_page, shot, blob, field, wait_for = _page_helpers()
    from linkage.viewer.app import ViewerApp

    marker_photo(tmp_path / "markers.png", MARKERS)
    path = tmp_path / "horst.toml"
    shutil.copy(examples.path("horst"), path)
    app = ViewerApp(load_bike(path), port=0)
    try:
        context, page, client = open_page(browser, app, (1280, 720))
        box = _canvas(page)
        page.mouse.move(box["x"] + 5, box["y"] + box["height"] - 5)
        front = max(_dark_markers(_still_shot(page, shot, box), box))  # the front axle: the rightmost marker drawn
        page.get_by_text("Photo tracing").click()
        field(page, "Photo file").fill(str(tmp_path / "markers.png"))
        page.get_by_role("button", name="Load photo").click()
        wait_for(lambda: app.state.photo is not None, what="the photo")
        page.wait_for_timeout(1500)

        def find():
            img = shot(page)
            img[:, :int(box["x"]) + 2] = img[:, int(box["x"] + box["width"]) - 2:] = 255
            alpha = app.state.photo.opacity
            return {k: blob(img, alpha * np.asarray(c) + (1 - alpha) * 255.0, tol=25)[:2]
                    for k, (_, c) in MARKERS.items()}

        def still():  # the same markers in two screenshots 0.7 s apart
            a = find()
            page.wait_for_timeout(700)
            b = find()
            if any(p[0] is None for p in (*a.values(), *b.values())):
                return None
            return b if all(np.hypot(a[k][0] - b[k][0], a[k][1] - b[k][1]) < 0.7 for k in a) else None

        wait_for(lambda: still() is not None, what="the photo on the page")
        start = still()
        # --- trace: every point skipped but the front axle, clicked 25 px above where it is drawn
        page.get_by_role("button", name="Trace: click each point").click()
        wait_for(lambda: app._click_mode is not None, what="trace mode")
        page.wait_for_timeout(800)
        for k, name in enumerate(app.state.bike.point_names):
            if name == "front_axle":
                page.mouse.click(front[0], front[1] - 25)
            else:
                page.get_by_role("button", name="Skip this point").click()
            wait_for(lambda: app._click_mode is None or len(app._click_mode[1]) > k, what=f"{name} taken")
        status = page.get_by_text("levelled the bike", exact=False).first
        status.wait_for(timeout=20_000)
        import re

        turned = float(re.search(r"\(([+-][0-9.]+)°", status.inner_text()).group(1))
        assert abs(turned) > 1.0, turned
        wait_for(lambda: (s := still()) is not None and np.hypot(s["blue"][0] - start["blue"][0],
                                                                 s["blue"][1] - start["blue"][1]) > 3,
                 what="the photo turned with the bike")
        level = still()

        def heading(at):  # red -> blue on the page, degrees counter-clockwise (the page's y runs down)
            return np.degrees(np.arctan2(-(at["blue"][1] - at["red"][1]), at["blue"][0] - at["red"][0]))

        assert heading(level) - heading(start) == pytest.approx(turned, abs=0.3)
        # --- Undo: the levelling is undone, the photo back where it was
        page.get_by_role("button", name="Undo", exact=True).click()
        wait_for(lambda: (s := still()) is not None and all(
            np.hypot(s[k][0] - start[k][0], s[k][1] - start[k][1]) < 1.5 for k in s), timeout=20.0,
            what="the photo back where it was before the levelling")
        assert app.state.photo.angle == pytest.approx(0.0, abs=1e-9)
        assert app.state.bike.point("front_axle")[1] > load_bike(path).point("front_axle")[1] + 20  # still traced
        context.close()
    finally:
        app.stop()
