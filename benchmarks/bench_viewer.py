"""Latency of a drag in ``linkage view``: the server's part, and mouse release to the page updated.

First the server alone: the body of a transform control's callback
(:meth:`ViewerApp.drag`), which re-solves the bike with :func:`linkage.analyze`
and pushes every scene handle, the four uPlot plots and the read-out
(target: median under 30 ms for a four-bar at 201 steps).  Then, with
``--browser``, headless Debian chromium at 1280x720: the point is selected by
a click, its x arrow is pressed, moved a few px and released, and the time
from the release to the moment every plot's data and the read-out show the
new design is measured in the page (targets: median under 150 ms, p95 under
300 ms), with the websocket messages the server sent meanwhile.  The machine's
load makes the figures noisy.

Where the browser's time goes (Chrome traces of these drags): not the server
(one ~10 kB message after a release) and hardly the page's scripts, but
drawn frames: with software WebGL (SwiftShader) the GPU process spends about
100-500 ms of CPU per frame of the page, depending on the load, and every
update is shown only after the frames queued before it.

    python benchmarks/bench_viewer.py [--example horst] [--steps 201] [--repeat 60] [--browser 30]
"""

from __future__ import annotations

import argparse
import statistics
import time


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--example", default="horst")
    parser.add_argument("--point", default="horst_pivot")
    parser.add_argument("--steps", type=int, default=201)
    parser.add_argument("--repeat", type=int, default=60)
    parser.add_argument("--browser", type=int, default=0, metavar="N",
                        help="also time N releases in headless chromium (/usr/bin/chromium)")
    args = parser.parse_args(argv)

    from linkage import examples
    from linkage.viewer.app import ViewerApp
    from linkage.viewer.scene import SCALE

    bike = examples.load(args.example)
    app = ViewerApp(bike, port=0, steps=args.steps)
    try:
        x0, y0 = bike.point(args.point)
        app.drag(args.point, (x0 * SCALE, y0 * SCALE, 0.0), "start")
        total, solve_ms, push_ms = [], [], []
        for k in range(args.repeat):
            dx = 3.0 * ((k % 10) - 5)  # wiggle by up to 15 mm
            pos = ((x0 + dx) * SCALE, (y0 + 0.5 * dx) * SCALE, 0.0)
            t0 = time.perf_counter()
            error = app.drag(args.point, pos, "update")
            t1 = time.perf_counter()
            if error:
                raise SystemExit(f"bench_viewer: the drag was refused: {error}")
            total.append(1e3 * (t1 - t0))
            # the same update split into its two halves
            t2 = time.perf_counter()
            app.state.move_point(args.point, ((x0 + dx), (y0 + 0.5 * dx)), shown=True)
            t3 = time.perf_counter()
            app.push(dragging=args.point)
            t4 = time.perf_counter()
            solve_ms.append(1e3 * (t3 - t2))
            push_ms.append(1e3 * (t4 - t3))
        app.drag(args.point, (x0 * SCALE, y0 * SCALE, 0.0), "end")
    finally:
        app.stop()

    def fmt(v):
        v = sorted(v)
        p95 = v[int(0.95 * (len(v) - 1))]
        return f"median {statistics.median(v):6.2f} ms   p95 {p95:6.2f} ms   max {v[-1]:6.2f} ms"

    print(f"linkage view drag latency: {bike.name}, point {args.point}, {args.steps} steps, {args.repeat} updates")
    print(f"  drag update -> scene + plots   {fmt(total)}")
    print(f"    re-solve (analyze + pose)    {fmt(solve_ms)}")
    print(f"    push to handles              {fmt(push_ms)}")
    ok = statistics.median(total) < 30.0
    print(f"  target < 30 ms (median): {'met' if ok else 'NOT met'}")
    if args.browser:
        print(f"  load average before the browser run: {_load()}")
        release, sent = browser_release_ms(args.example, args.point, args.steps, args.browser)
        if not release:
            print("  release -> page updated: no drag reached the page")
            return 1
        v = sorted(release)
        p95 = v[int(0.95 * (len(v) - 1))]
        print(f"  release -> every plot and the read-out updated (chromium 1280x720, {len(v)} drags): {fmt(v)}")
        print(f"    websocket messages sent from the release to the page updated: median "
              f"{statistics.median(n for n, _ in sent):.0f}, {statistics.median(b for _, b in sent) / 1e3:.1f} kB")
        print(f"  target median < 150 ms and p95 < 300 ms: "
              f"{'met' if statistics.median(v) < 150 and p95 < 300 else 'NOT met'}")
        print(f"  load average after: {_load()} (2 cores shared: the figures are noisy)")
    return 0


def _load() -> str:
    import os

    return ", ".join(f"{v:.2f}" for v in os.getloadavg())


#: In the page: a signature of every plot's data and of the read-out, and the time it last changed.
_WATCH_JS = """
() => {
  const sig = () => Object.values(window.__viserTestpoints?.uplots ?? {}).map(({chart: u}) =>
      Array.from(u.data[1]).reduce((a, b) => a + (Number.isFinite(b) ? b : 0), 0)).join(",")
      + "|" + (document.querySelector("table")?.innerText ?? "");
  const w = window.__bench = {before: sig(), plots: Object.values(window.__viserTestpoints?.uplots ?? {})
      .map(({chart: u}) => Array.from(u.data[1]).join(",")), done: null, up: null};
  const tick = () => {
    if (w.up !== null) {
      const now = Object.values(window.__viserTestpoints.uplots).map(({chart: u}) => Array.from(u.data[1]).join(","));
      const table = document.querySelector("table")?.innerText ?? "";
      if (now.every((d, i) => d !== w.plots[i]) && table !== w.table) { w.done = performance.now(); return; }
    }
    requestAnimationFrame(tick);
  };
  w.table = document.querySelector("table")?.innerText ?? "";
  requestAnimationFrame(tick);
}
"""


def browser_release_ms(example: str, point: str, steps: int, n: int) -> tuple[list[float], list[tuple[int, int]]]:
    """Release-to-updated times (ms) of ``n`` small drags of ``point``'s x arrow, measured in chromium.

    Also, per counted drag, the websocket messages the server sent from the
    release to the page updated: (how many, bytes).
    """
    import math

    import websockets.asyncio.connection as ws_connection
    from playwright.sync_api import sync_playwright

    from linkage import examples
    from linkage.viewer.app import ViewerApp
    from linkage.viewer.scene import SCALE
    from linkage.viewer.screenshot import CHROMIUM, CHROMIUM_ARGS

    log: list[int] = []
    real_send = ws_connection.Connection.send

    async def send(self, message, *args, **kwargs):  # the server's outgoing messages, counted (this process only)
        log.append(len(message) if hasattr(message, "__len__") else 0)
        return await real_send(self, message, *args, **kwargs)

    ws_connection.Connection.send = send  # type: ignore[method-assign]
    app = ViewerApp(examples.load(example), port=0, steps=steps, read_only=True)
    out, sent = [], []
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True)
            page = browser.new_page(viewport={"width": 1280, "height": 720})
            page.goto(app.url)
            page.get_by_text("Connected", exact=True).wait_for(timeout=60_000)
            while not app.server.get_clients():
                time.sleep(0.05)
            client = next(iter(app.server.get_clients().values()))
            while app._sizes.get(client.client_id) is None:
                time.sleep(0.05)
            page.wait_for_timeout(3000)  # the bike fitted to the canvas, at rest
            box = page.locator("canvas").first.bounding_box()

            def project(xy):  # the side-on camera's picture of the bike's plane (z = 0)
                cam = client.camera
                half_h = cam.position[2] * math.tan(cam.fov / 2.0)
                half_w = half_h * box["width"] / box["height"]
                return (box["x"] + (1 + (xy[0] * SCALE - cam.position[0]) / half_w) / 2 * box["width"],
                        box["y"] + (1 - (xy[1] * SCALE - cam.position[1]) / half_h) / 2 * box["height"])

            for k in range(n):
                u, v = project(app.state.pose.points[app.state.bike.index(point)])
                page.mouse.click(u, v)
                page.wait_for_timeout(400)
                page.evaluate(_WATCH_JS)
                page.mouse.move(u + 37, v)
                page.mouse.move(u + 40, v, steps=3)  # hovered: the handle takes the press
                page.wait_for_timeout(400)
                page.mouse.down()
                page.mouse.move(u + 40 + (3 if k % 2 == 0 else -3), v, steps=2)
                page.evaluate("() => { window.__bench.up = performance.now(); }")
                del log[:]
                page.mouse.up()
                try:
                    page.wait_for_function("() => window.__bench.done !== null", timeout=10_000)
                except Exception:  # playwright's TimeoutError: a press that missed the handle
                    print("  (a drag that did not reach the page: not counted)")
                    continue
                sent.append((len(log), sum(log)))
                out.append(page.evaluate("() => window.__bench.done - window.__bench.up"))
                page.wait_for_timeout(200)
            browser.close()
    finally:
        app.stop()
        ws_connection.Connection.send = real_send  # type: ignore[method-assign]
    return out, sent


if __name__ == "__main__":
    raise SystemExit(main())
