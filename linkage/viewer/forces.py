"""Pivot force arrows in the viewer: a load case's joint and hub forces at the shown stroke.

:class:`ForceArrows` owns one scene handle (line segments) and, optionally,
a dropdown choosing the case (``off`` hides the arrows).  :meth:`ForceArrows.update`
takes the viewer's solved state (the edited bike and the shown stroke), asks
:func:`linkage.loads` for the case's forces and pushes the arrows of
:func:`linkage.statics.arrows.force_arrows`.  :func:`attach` adds it to a
running :class:`~linkage.viewer.app.ViewerApp` as one of its push hooks, so
the arrows follow every drag.  The scale (mm per N) is fixed when a case is
chosen, so arrows grow and shrink while dragging.  Nothing here computes a
force.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import LinkageError
from ..statics import loads
from ..statics.arrows import auto_scale, force_arrows
from .scene import SCALE

__all__ = ["ForceArrows", "FORCE_COLOUR", "CASE_CHOICES", "arrow_points", "attach"]

#: Colour of the force arrows.
FORCE_COLOUR = (220, 20, 60)
#: The dropdown's choices: off, then the standard cases.
CASE_CHOICES = ("off", "static", "pedal", "brake", "bump", "landing")
#: Length (mm) of the largest force over the travel when a case is chosen.
ARROW_LENGTH = 150.0
#: Stroke samples of the case's statics (the shown stroke and sag are added).
STEPS = 21


def arrow_points(segments_mm: np.ndarray) -> np.ndarray:
    """Arrow segments (M, 2, 2) mm as scene points (M, 2, 3), float32; one degenerate segment when empty."""
    seg = np.asarray(segments_mm, dtype=float)
    if seg.size == 0:
        return np.zeros((1, 2, 3), np.float32)
    xyz = np.concatenate([seg * SCALE, np.zeros(seg.shape[:-1] + (1,))], axis=-1)
    return xyz.astype(np.float32)


class ForceArrows:
    """Scaled force arrows of a load case on the viewer's scene.

    Parameters
    ----------
    scene : viser.SceneApi
        ``server.scene``.
    gui : viser.GuiApi, optional
        ``server.gui``: adds a "Pivot forces" dropdown (off and the standard cases).
    on_change : callable, optional
        Called with no argument after the dropdown changes (the app re-pushes its state).
    case : str, optional
        The case shown at start (default: off).
    """

    def __init__(self, scene, *, gui=None, on_change=None, case: str | None = None):
        self.handle = scene.add_line_segments("/bike/loads/arrows", np.zeros((1, 2, 3), np.float32), FORCE_COLOUR,
                                              thickness=4.0, thickness_units="screen")
        self.handle.visible = False
        self.case: str | None = None if case in (None, "off") else case
        self.scale: float | None = None
        self.arrows: Any = None
        self.error: str | None = None
        self.dropdown: Any = None
        if gui is not None:
            dropdown = gui.add_dropdown("Pivot forces", CASE_CHOICES, initial_value=self.case or "off")
            self.dropdown = dropdown

            @dropdown.on_update
            def _(_event) -> None:
                self.set_case(dropdown.value)
                if on_change is not None:
                    on_change()

    def set_case(self, case: str | None) -> None:
        """Show ``case`` (None or ``"off"``: hide the arrows); the next :meth:`update` fixes the scale."""
        self.case = None if case in (None, "off") else str(case)
        self.scale = None

    def update(self, state) -> None:
        """Push the arrows of the current case for ``state.bike`` at ``state.stroke``."""
        if self.case is None:
            self.handle.visible = False
            return
        bike = state.bike
        stroke = min(max(float(state.stroke), 0.0), bike.shock.stroke)
        try:
            result = loads(bike, case=self.case, steps=STEPS, strokes=[stroke], gear=getattr(state, "gear", None),
                           gearbox_ratio=getattr(state, "gearbox_ratio", None),
                           attitude=str(getattr(state, "attitude", "level")))
        except LinkageError as exc:  # a case the design cannot take (the wheel lifts ...): no arrows, the reason kept
            self.error = str(exc)
            self.handle.visible = False
            return
        self.error = None
        if self.scale is None:
            self.scale = auto_scale(result, length=ARROW_LENGTH)
        k = int(np.argmin(np.abs(result.stroke - stroke)))
        self.arrows = force_arrows(result, k, scale=self.scale)
        self.handle.points = arrow_points(self.arrows.segments)
        self.handle.visible = True


def attach(app, *, case: str | None = None) -> ForceArrows:
    """Add pivot force arrows (and their dropdown, in a collapsed "Pivot forces" folder) to a running viewer ``app``.

    The arrows are redrawn at the end of every push of the app (its ``push_hooks``).  Attaching again
    chooses ``case`` on the arrows already there.
    """
    existing = getattr(app, "force_arrows", None)
    if isinstance(existing, ForceArrows):
        existing.set_case(case)
        if existing.dropdown is not None:
            existing.dropdown.value = case or "off"
        return existing
    with app.server.gui.add_folder("Pivot forces", expand_by_default=False):
        arrows = ForceArrows(app.server.scene, gui=app.server.gui, on_change=app.push, case=case)
    app.push_hooks.append(lambda a: arrows.update(a.state))
    app.force_arrows = arrows
    return arrows
