"""Shared pieces of the viewer tests: a whole drag gesture (the fixtures ``horst_file`` and ``app`` are in conftest)."""

from __future__ import annotations


def drag(app, name, xy_mm):
    """A whole gizmo gesture (start, update, end) to ``xy_mm``; returns the refusal or None."""
    from linkage.viewer.scene import SCALE

    pos = (xy_mm[0] * SCALE, xy_mm[1] * SCALE, 0.0)
    app.drag(name, pos, "start")
    app.drag(name, pos, "update")
    return app.drag(name, pos, "end")


def marker_photo(path, markers: dict):
    """A 1200 x 800 white PNG at ``path`` with a 44 px disc per marker, ``{name: ((u, v), (r, g, b))}``."""
    from PIL import Image, ImageDraw

    im = Image.new("RGB", (1200, 800), (255, 255, 255))
    draw = ImageDraw.Draw(im)
    for (u, v), colour in markers.values():
        draw.ellipse([u - 22, v - 22, u + 22, v + 22], fill=colour)
    im.save(path)
    return path
