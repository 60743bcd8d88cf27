"""Photo tracing in the viewer: a photo laid behind the bike, scaled, placed and traced by clicks.

:class:`PhotoTracing` is the part of :class:`~linkage.viewer.app.ViewerApp`
behind the "Photo tracing" folder; reading, scaling and placing the photo
itself is :mod:`linkage.viewer.photo`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from ..errors import LinkageError, UsageError
from ..levelling import levelling_angle, rotate_points
from .panels import ROTATIONS
from .photo import photo_from_table, read_photo, scale_from_points
from .scene import SCALE, BikeScene, scene_image
from .state import EditorState, drawn_stroke as _drawn

if TYPE_CHECKING:
    import viser

__all__ = ["PhotoTracing", "MIN_SCALE_PX", "PLAUSIBLE_MM"]

#: The two scale clicks must be at least this far apart on the photo (px).
MIN_SCALE_PX = 20.0
#: A typed distance between the scale clicks must lie in this range (mm): a rim diameter to a long wheelbase.
PLAUSIBLE_MM = (300.0, 2000.0)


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
    #: The photo the scene shows (the state's photo may change under it: an undone levelling).
    _photo_shown: Any = None
    photo_flip_box: Any
    photo_rotate_dropdown: Any
    photo_opacity_slider: Any
    selected: str | None
    _click_mode: tuple | None
    _click_hooked: bool
    set_stroke: Callable[[float], None]
    move_points: Callable[..., str | None]
    _offer_back: Callable[[str | None], None]
    push: Callable[..., None]

    def _load_initial_photo(self, photo) -> None:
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
        self.state.photo = self._photo_shown = photo
        w, h = photo.size
        c = photo.centre()
        if self.photo_image is not None:
            self.photo_image.remove()
        half = np.radians(photo.angle) / 2.0
        self.photo_image = self.server.scene.add_image(
            "/photo", scene_image(photo), render_width=w * photo.scale * SCALE,
            render_height=h * photo.scale * SCALE, position=(float(c[0]) * SCALE, float(c[1]) * SCALE, -0.004),
            wxyz=(float(np.cos(half)), 0.0, 0.0, float(np.sin(half))), cast_shadow=False, receive_shadow=False)
        self._syncing_photo = True
        try:  # the controls show the photo's transform (as read from [photo], too)
            self.photo_flip_box.value = bool(photo.mirror)
            self.photo_rotate_dropdown.value = next(k for k, v in ROTATIONS.items() if v == photo.turns % 4)
            self.photo_opacity_slider.value = round(float(photo.opacity), 2)
        finally:
            self._syncing_photo = False
        self.photo_status.content = message + f"  \nScale {photo.scale:.4f} mm/px."

    def show_photo_of_state(self) -> None:
        """Show the state's photo when an undo or reset changed it (the photo an undone levelling turned)."""
        with self.lock:
            photo = self.state.photo
            if photo is not None and photo is not self._photo_shown:
                self._show_photo(photo, f"Photo `{photo.file.name}` as it was before the undone edit.")

    def transform_photo(self) -> None:
        """Mirror, turn or fade the photo as its controls say (its centre stays where it is)."""
        with self.lock:
            if self.state.photo is None or getattr(self, "_syncing_photo", False):
                return
            photo = self.state.photo.transformed(mirror=self.photo_flip_box.value,
                                                 turns=ROTATIONS[self.photo_rotate_dropdown.value],
                                                 opacity=self.photo_opacity_slider.value)
            self._show_photo(photo, f"Photo `{photo.file.name}`.")

    def start_clicks(self, mode: str) -> None:
        """Start taking scene clicks: ``"scale"`` (two points), ``"bb"`` (one) or ``"trace"`` (each named point)."""
        with self.lock:
            if self.state.photo is None:
                self.photo_status.content = "**Load a photo first.**"
                return
            if mode == "trace":
                self.set_stroke(float(np.clip(_drawn(self.state.bike), 0.0, self.state.bike.shock.stroke)))
            self._click_mode = (mode, [])
            self.scene.select(None)  # no handle: a click on a point is a click, not a drag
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
            what = f"`{names[len(got)]}` ({len(got) + 1} of {len(names)}; ringed on the drawing)"
        self.scene.highlight(self.state.bike.point_names[len(got)] if mode == "trace" else None, self.state)
        self.photo_status.content = f"**Click {what}.**"

    def photo_click(self, xy_mm) -> None:
        """One click on the photo at ``xy_mm`` (scene position, mm); None skips the point being traced."""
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
                    apart = float(np.hypot(*(p2 - p1)))
                    if apart < MIN_SCALE_PX:
                        raise UsageError(f"the two clicks are {apart:.0f} px apart on the photo: click points at "
                                         f"least {MIN_SCALE_PX:.0f} px apart (the axle centres)")
                    distance = float(self.photo_distance.value)
                    if not PLAUSIBLE_MM[0] <= distance <= PLAUSIBLE_MM[1]:
                        raise UsageError(f"a distance of {distance:g} mm between the two clicks is not a bike's "
                                         f"wheelbase or rim diameter ({PLAUSIBLE_MM[0]:g} to {PLAUSIBLE_MM[1]:g} mm)")
                    scale = scale_from_points(p1, p2, distance)
                    self._end_clicks()
                    self._show_photo(photo.rescaled(scale, keep_px=p1), "Scaled. Next: Origin (click the BB).")
                elif mode == "bb":
                    self._end_clicks()
                    self._show_photo(photo.moved(photo.to_px(got[0]), (0.0, 0.0)), "BB at the origin. Next: Trace.")
                elif mode == "trace" and len(got) == len(self.state.bike.point_names):
                    moved = {n: tuple(xy) for n, xy in zip(self.state.bike.point_names, got) if xy is not None}
                    error = self.move_points(moved, shown=False) if moved else None
                    self._end_clicks()  # only now: tracing is over once the points are where they were clicked
                    turned = None if error else self.level_traced()
                    self._offer_back(error)
                    self.photo_status.content = (f"**Traced points refused:** {error}" if error else
                                                 f"Traced {len(moved)} points and levelled the bike "
                                                 f"({turned:+.2f}° about the BB, the photo with it): "
                                                 "adjust them, then Save as.")
                    self.push()
                else:
                    self._prompt()
            except LinkageError as exc:
                self._end_clicks()
                self.photo_status.content = f"**Refused:** {exc}"

    def _end_clicks(self) -> None:
        self._click_mode = None
        self.scene.highlight(None, self.state)
        self.scene.select(self.selected)

    def level_traced(self) -> float:
        """Level the traced bike: every point turned about the BB so both tyres touch one horizontal line.

        The turn is :func:`linkage.levelling.levelling_angle` of the axles and
        tyre radii; the photo is turned with the bike (its placement in
        ``[photo]`` keeps the quarter turns only, so a photo that needed a
        small turn is shown as it was taken and the bike no longer lies on it
        exactly).  Returns the turn (deg); the move is undoable.
        """
        with self.lock:
            bike = self.state.bike
            w = bike.wheels
            angle = levelling_angle(bike.point(w.rear_axle), bike.point(w.front_axle), w.rear_radius,
                                    w.front_radius)
            if abs(angle) < 1e-9:
                return 0.0
            turned = rotate_points({n: tuple(bike.point(n)) for n in bike.point_names}, angle)
            error = self.move_points(turned, shown=False)
            if error:
                raise UsageError(f"the traced bike cannot be levelled: {error}")
            if self.state.photo is not None:  # turned with the bike: undoing the levelling turns it back
                self.state.photo_with_last_edit(self.state.photo.turned(math.degrees(angle)))
                self._show_photo(self.state.photo, "Levelled.")
            return math.degrees(angle)
