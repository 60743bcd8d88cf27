"""Photo tracing in the viewer: a photo laid behind the bike, scaled, placed and traced by clicks.

:class:`PhotoTracing` is the part of :class:`~linkage.viewer.app.ViewerApp`
behind the "Photo tracing" folder; reading, scaling and placing the photo
itself is :mod:`linkage.viewer.photo`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from ..errors import LinkageError, UsageError
from .scene import SCALE, BikeScene
from .state import EditorState, _drawn_stroke as _drawn

if TYPE_CHECKING:
    import viser

__all__ = ["PhotoTracing"]


class PhotoTracing:
    """Loading, scaling, placing and tracing a photo (a part of :class:`~linkage.viewer.app.ViewerApp`)."""

    # supplied by ViewerApp
    server: viser.ViserServer
    state: EditorState
    scene: BikeScene
    lock: Any
    photo_status: Any
    photo_distance: Any
    photo_image: Any
    _click_mode: tuple | None
    _click_hooked: bool
    set_stroke: Callable[[float], None]
    move_points: Callable[..., str | None]
    _offer_back: Callable[[str | None], None]
    push: Callable[..., None]

    def _load_initial_photo(self, photo) -> None:
        from .photo import photo_from_table

        try:
            if photo is not None:
                self.load_photo(photo)
            else:
                placed = photo_from_table(self.state.bike)
                if placed is not None:
                    self._show_photo(placed, f"Photo `{placed.file.name}` from the bike file's [photo] table.")
        except LinkageError as exc:
            self.photo_status.content = f"**No photo:** {exc}"

    def load_photo(self, path) -> bool:
        """Read a local PNG/JPEG and lay it behind the bike (about the bike's size until it is scaled)."""
        from .photo import read_photo

        with self.lock:
            text = str(path).strip()
            try:
                if not text or "\x00" in text:
                    raise UsageError("type the photo's file name first")
                p = Path(text)
                if not p.is_absolute():
                    p = self.state.save_dir / p
                bike = self.state.bike
                w = bike.wheels
                rear, front = bike.point(w.rear_axle), bike.point(w.front_axle)
                box = ((rear[0] - w.rear_radius, min(rear[1], front[1]) - w.rear_radius),
                       (front[0] + w.front_radius, max(bike.mass_centre[1], rear[1] + w.rear_radius)))
                photo = read_photo(p, fit_to=box)
            except LinkageError as exc:
                self.photo_status.content = f"**No photo:** {exc}"
                return False
            self._show_photo(photo, f"Loaded `{photo.file}` ({photo.size[0]} x {photo.size[1]} px). "
                                    "Next: Scale, then Origin, then Trace.")
            return True

    def _show_photo(self, photo, message: str) -> None:
        from .scene import SCALE

        self.state.photo = photo
        w, h = photo.size
        c = photo.centre()
        if self.photo_image is not None:
            self.photo_image.remove()
        self.photo_image = self.server.scene.add_image(
            "/photo", photo.pixels, render_width=w * photo.scale * SCALE, render_height=h * photo.scale * SCALE,
            position=(float(c[0]) * SCALE, float(c[1]) * SCALE, -0.004), cast_shadow=False, receive_shadow=False)
        self.photo_status.content = message + f"  \nScale {photo.scale:.4f} mm/px."

    def start_clicks(self, mode: str) -> None:
        """Start taking scene clicks: ``"scale"`` (two points), ``"bb"`` (one) or ``"trace"`` (each named point)."""
        with self.lock:
            if self.state.photo is None:
                self.photo_status.content = "**Load a photo first.**"
                return
            if mode == "trace":
                self.set_stroke(float(np.clip(_drawn(self.state.bike), 0.0, self.state.bike.shock.stroke)))
            self._click_mode = (mode, [])
            for handle in self.scene.controls.values():
                handle.visible = False  # so that a click on a point is a click, not a drag
            if not self._click_hooked:  # registered once: removing and re-adding loses clicks
                self._click_hooked = True

                @self.server.scene.on_click()
                def _(event) -> None:
                    o, d = np.asarray(event.ray_origin, float), np.asarray(event.ray_direction, float)
                    if abs(d[2]) < 1e-12 or self._click_mode is None:
                        return
                    p = o - o[2] / d[2] * d
                    self.photo_click(p[:2] / SCALE)

            self._prompt()

    def _prompt(self) -> None:
        assert self._click_mode is not None
        mode, got = self._click_mode
        if mode == "scale":
            what = ["the first point (rear axle centre, or a rim edge)",
                    "the second point (front axle centre, or the opposite rim edge)"][len(got)]
        elif mode == "bb":
            what = "the bottom bracket centre"
        else:
            names = self.state.bike.point_names
            what = f"`{names[len(got)]}` ({len(got) + 1} of {len(names)})"
        self.photo_status.content = f"**Click {what}.**"

    def photo_click(self, xy_mm) -> None:
        """One click on the photo at ``xy_mm`` (scene position, mm); None skips the point being traced."""
        from .photo import scale_from_points

        with self.lock:
            if self._click_mode is None:
                return
            mode, got = self._click_mode
            photo = self.state.photo
            if xy_mm is not None:
                xy_mm = np.asarray(xy_mm, dtype=float)
                if not np.all(np.isfinite(xy_mm)):
                    return
            elif mode != "trace":
                return
            got.append(xy_mm)
            try:
                if mode == "scale" and len(got) == 2:
                    p1, p2 = photo.to_px(got[0]), photo.to_px(got[1])
                    scale = scale_from_points(p1, p2, self.photo_distance.value)
                    self._end_clicks()
                    self._show_photo(photo.rescaled(scale, keep_px=p1), "Scaled. Next: Origin (click the BB).")
                elif mode == "bb":
                    self._end_clicks()
                    self._show_photo(photo.moved(photo.to_px(got[0]), (0.0, 0.0)), "BB at the origin. Next: Trace.")
                elif mode == "trace" and len(got) == len(self.state.bike.point_names):
                    moved = {n: tuple(xy) for n, xy in zip(self.state.bike.point_names, got) if xy is not None}
                    error = self.move_points(moved, shown=False) if moved else None
                    self._end_clicks()  # only now: tracing is over once the points are where they were clicked
                    self._offer_back(error)
                    self.photo_status.content = (f"**Traced points refused:** {error}" if error else
                                                 f"Traced {len(moved)} points: adjust them, then Save as.")
                    self.push()
                else:
                    self._prompt()
            except LinkageError as exc:
                self._end_clicks()
                self.photo_status.content = f"**Refused:** {exc}"

    def _end_clicks(self) -> None:
        self._click_mode = None
        for handle in self.scene.controls.values():
            handle.visible = True
