"""Shared pieces of the viewer tests: a whole drag gesture (the fixtures ``horst_file`` and ``app`` are in conftest)."""

from __future__ import annotations


def drag(app, name, xy_mm):
    """A whole gizmo gesture (start, update, end) to ``xy_mm``; returns the refusal or None."""
    from linkage.viewer.scene import SCALE

    pos = (xy_mm[0] * SCALE, xy_mm[1] * SCALE, 0.0)
    app.drag(name, pos, "start")
    app.drag(name, pos, "update")
    return app.drag(name, pos, "end")
