"""Regenerate the README's picture of the viewer from a bundled example.

    python -m linkage.viewer.screenshot docs/viewer.png [--example horst] [--size 1280x720]

Serves the example (nothing is edited or saved), opens it in Debian's
chromium (``/usr/bin/chromium``) through playwright, shows it at sag with the
anti-squat construction, and writes the page as a PNG.  Needs the ``dev``
extra (playwright) and ``apt-get install chromium``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from .. import examples
from .app import ViewerApp

__all__ = ["CHROMIUM", "CHROMIUM_ARGS", "take", "main"]

CHROMIUM = Path("/usr/bin/chromium")
#: Headless software rendering, one CSS pixel per device pixel.
CHROMIUM_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--disable-gpu-sandbox",
                 "--headless=new", "--disable-dev-shm-usage", "--hide-scrollbars", "--force-device-scale-factor=1"]


def _wait(predicate, timeout: float, what: str) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise TimeoutError(f"timed out waiting for {what}")


def take(app, out: str | Path, *, width: int = 1280, height: int = 720, construction: bool = True,
         page_hook=None) -> Path:
    """Screenshot the running viewer ``app`` in chromium at ``width`` x ``height`` into ``out``.

    ``page_hook(page)``, when given, runs on the settled page just before the picture.
    """
    from playwright.sync_api import sync_playwright

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True)
        try:
            # the view is set before the page connects, so that its first replay of the scene shows it
            if construction:
                app.construction_box.value = True
                app.scene.set_construction_visible(True)
            app.set_stroke(app.state.bike.shock.sag_stroke)
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(app.url)
            page.get_by_text("Connected", exact=True).wait_for(timeout=60_000)
            _wait(lambda: len(app.server.get_clients()) >= 1, 30, "the page to connect")
            for close in page.locator("button.mantine-Notification-closeButton").all():
                close.click()  # the "software WebGL" notice
            page.mouse.move(1, height - 2)
            page.wait_for_timeout(2500)
            if page_hook is not None:
                page_hook(page)
            page.screenshot(path=str(out))
        finally:
            browser.close()
    return out


def main(argv=None) -> int:
    """``python -m linkage.viewer.screenshot OUT.png``: write the README's picture."""
    parser = argparse.ArgumentParser(description="Regenerate the README's viewer picture from a bundled example.")
    parser.add_argument("out", help="PNG to write (the README's is docs/viewer.png)")
    parser.add_argument("--example", default="horst", help="bundled example (default horst)")
    parser.add_argument("--size", default="1280x720", help="browser viewport WIDTHxHEIGHT (default 1280x720)")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))
    app = ViewerApp(examples.load(args.example), port=0, read_only=True)
    try:
        take(app, args.out, width=width, height=height)
    finally:
        app.stop()
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
