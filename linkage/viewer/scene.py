"""Pushing a solved :class:`~linkage.viewer.state.EditorState` to viser scene handles.

The bike lies in the scene's x-y plane at z = 0, one scene unit = 1 m
(:data:`SCALE` converts mm).  The camera looks along -z with y up.  Every
shape is drawn from numbers the library computed (the pose and the curves);
nothing here solves anything.
"""

from __future__ import annotations

import numpy as np

from .readout import ground_captions
from .state import EditorState

__all__ = ["SCALE", "HANDLE_PX", "HANDLE_SCALE", "BikeScene", "scene_image", "add_page_label",
            "camera_for", "circle_segments", "outline_segments",
           "colour_bar"]

#: Scene units per mm (the scene is in metres).
SCALE = 1e-3
#: Size of the selected point's drag handle in screen pixels (the same at every zoom): its
#: arrows are over 30 px long at any window size.  Only one point's handle is shown at a
#: time (a click on the drawing selects the nearest point), so handles never overlap.
HANDLE_PX = 80.0
#: Kept for callers of earlier versions: the handle's size is now :data:`HANDLE_PX` pixels.
HANDLE_SCALE = HANDLE_PX

BODY_COLOURS = [(60, 60, 60), (214, 39, 40), (31, 119, 180), (44, 160, 44), (148, 103, 189),
                (255, 127, 14), (140, 86, 75), (227, 119, 194), (23, 190, 207)]
SHOCK_COLOUR = (230, 170, 0)
CHAIN_COLOUR = (90, 90, 90)
WHEEL_COLOUR = (120, 120, 120)
GROUND_COLOUR = (110, 80, 50)
#: The ground the geometry is measured on, where it is not the force metrics' one (level attitude).
GEOMETRY_GROUND_COLOUR = (215, 150, 40)
IC_COLOUR = (200, 0, 200)
PATH_COLOUR = (31, 119, 180)
SQUAT_COLOUR = (0, 150, 136)
#: The compared bike (``linkage view A.toml B.toml``), drawn faint behind the edited one: the plots'
#: colour for it (:data:`linkage.viewer.panels.COMPARE_COLOUR`), lightened.
COMPARE_COLOUR = (120, 215, 225)


def scene_image(photo) -> np.ndarray:
    """The pixels to give viser's ``add_image`` so that ``photo`` is shown upright, at its opacity.

    viser draws an image's row 0 at its bottom edge (-y) while a photo's row 0
    is its top (:class:`~linkage.viewer.photo.Photo` puts it at +y): the rows
    are sent bottom first.  RGBA, alpha from the photo's opacity.
    """
    img = np.ascontiguousarray(photo.shown[::-1])
    alpha = np.full(img.shape[:2] + (1,), int(round(255 * float(photo.opacity))), np.uint8)
    return np.concatenate([img, alpha], axis=-1)


def add_page_label(scene, name: str, text: str, **options):
    """A label node the page script draws as page text (see :mod:`linkage.viewer.page`): the GPU draws it at zero size.

    Its text, anchor, visibility, position and ``font_screen_scale`` are what
    the page shows; the page lays every such label out so that none overlaps
    another (viser's own labels can cover each other) and shows a point's name
    on hover.
    """
    return scene.add_label(name, text, font_size_mode="scene", font_scene_height=0.0, **options)


def _xyz(xy) -> np.ndarray:
    """mm (..., 2) -> scene (..., 3) at z = 0, float32."""
    xy = np.asarray(xy, dtype=float) * SCALE
    return np.concatenate([xy, np.zeros(xy.shape[:-1] + (1,))], axis=-1).astype(np.float32)


def polyline_segments(xy) -> np.ndarray:
    """Segments (M, 2, 3) joining consecutive finite points of ``xy`` (N, 2) mm."""
    xy = np.asarray(xy, dtype=float)
    seg = np.stack([xy[:-1], xy[1:]], axis=1)
    keep = np.all(np.isfinite(seg), axis=(1, 2))
    seg = seg[keep]
    if len(seg) == 0:  # viser needs at least one segment: a degenerate one at the origin
        seg = np.zeros((1, 2, 2))
    return _xyz(seg)


def circle_segments(centre, radius: float, n: int = 72) -> np.ndarray:
    """A circle (mm) as ``n`` segments, shape (n, 2, 3)."""
    t = np.linspace(0.0, 2.0 * np.pi, n + 1)
    xy = np.asarray(centre, dtype=float) + radius * np.stack([np.cos(t), np.sin(t)], axis=-1)
    return polyline_segments(xy)


def outline_segments(xy) -> np.ndarray:
    """A body outline: its points joined in order of angle about their centroid, closed.

    Two points give one segment.  Shape (M, 2, 3).
    """
    xy = np.asarray(xy, dtype=float)
    if len(xy) == 2:
        return polyline_segments(xy)
    c = xy.mean(axis=0)
    order = np.argsort(np.arctan2(xy[:, 1] - c[1], xy[:, 0] - c[0]))
    loop = xy[np.append(order, order[0])]
    return polyline_segments(loop)


def diverging_colours(v) -> np.ndarray:
    """RGB uint8 (N, 3) for values in [-1, 1]: blue (-1), white (0), red (+1); grey for NaN."""
    v = np.clip(np.asarray(v, dtype=float), -1.0, 1.0)
    pos = np.where(v > 0, v, 0.0)[:, None]
    neg = np.where(v < 0, -v, 0.0)[:, None]
    white = np.array([255.0, 255.0, 255.0])
    rgb = white - pos * (white - [214.0, 39.0, 40.0]) - neg * (white - [31.0, 119.0, 180.0])
    rgb[~np.isfinite(v)] = 200.0
    return rgb.astype(np.uint8)


def colour_bar(width: int = 256, height: int = 14) -> np.ndarray:
    """The heatmap's colour scale as an RGB image (height, width, 3): -1 (blue) on the left to +1 (red)."""
    return np.repeat(diverging_colours(np.linspace(-1.0, 1.0, width))[None], height, axis=0)


def _line_through(a, b, extend: float = 0.0) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return polyline_segments(np.full((2, 2), np.nan))
    d = b - a
    return polyline_segments(np.stack([a - extend * d, b + extend * d]))


def _ground_ends(rear_contact, front_contact, along) -> tuple[np.ndarray, np.ndarray]:
    """The drawn ground segment: the contact patches' line, 15 % of their distance beyond each."""
    rear_contact, front_contact, along = (np.asarray(v, dtype=float) for v in (rear_contact, front_contact, along))
    span = max(1.0, float(np.hypot(*(front_contact - rear_contact))))
    return rear_contact - 0.15 * span * along, front_contact + 0.15 * span * along


def camera_for(bike, *, fov_deg: float = 40.0, margin: float = 1.08, aspect: float = 0.8) -> dict:
    """A deterministic side-on camera framing ``bike``: position, look_at, up (scene units), fov (rad).

    The camera looks along -z (from +z), y up, centred on the box around the
    points, the tyres and the mass centre, far enough for the box to fit a
    view of ``aspect`` (width / height) or wider; ``fov`` is vertical.
    """
    w = bike.wheels
    pts = np.vstack([bike.coords, bike.point(w.rear_axle) + [[-w.rear_radius, -w.rear_radius]],
                     bike.point(w.front_axle) + [[w.front_radius, w.front_radius]]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    lo[1] = min(lo[1], bike.point(w.rear_axle)[1] - w.rear_radius)
    hi[1] = max(hi[1], bike.mass_centre[1])
    centre = (lo + hi) / 2.0 * SCALE
    half_w, half_h = (hi - lo) / 2.0 * SCALE * margin
    fov = np.radians(fov_deg)
    dist = max(half_h, half_w / aspect) / np.tan(fov / 2.0)
    return {"position": (float(centre[0]), float(centre[1]), float(dist)),
            "look_at": (float(centre[0]), float(centre[1]), 0.0),
            "up": (0.0, 1.0, 0.0), "fov": float(fov)}


class BikeScene:
    """Server-level scene handles for one bike, shared by every browser tab.

    Parameters
    ----------
    scene : viser.SceneApi
        ``server.scene`` (server level, so all clients see the same bike).
    state : EditorState
    """

    def __init__(self, scene, state: EditorState):
        self.scene = scene
        bike = state.bike
        scene.set_up_direction("+y")
        self.bodies = {}
        for k, body in enumerate(bike.bodies):
            self.bodies[body.name] = scene.add_line_segments(
                f"/bike/bodies/{body.name}", np.zeros((1, 2, 3), np.float32),
                BODY_COLOURS[k % len(BODY_COLOURS)], thickness=6.0 if k else 8.0, thickness_units="screen")
        self.shock = scene.add_line_segments("/bike/shock", np.zeros((1, 2, 3), np.float32), SHOCK_COLOUR,
                                             thickness=12.0, thickness_units="screen")
        self.pivots = {name: scene.add_icosphere(f"/bike/points/{name}", radius=12.0 * SCALE,
                                                 color=(20, 20, 20), subdivisions=2, cast_shadow=False,
                                                 receive_shadow=False)
                       for name in bike.point_names}
        self.bb = scene.add_icosphere("/bike/bb", radius=7.0 * SCALE, color=(20, 20, 20), subdivisions=2,
                                      cast_shadow=False, receive_shadow=False)
        thin = dict(thickness=2.0, thickness_units="screen")
        z = np.zeros((1, 2, 3), np.float32)
        self.rear_wheel = scene.add_line_segments("/bike/wheels/rear", z, WHEEL_COLOUR, **thin)
        self.front_wheel = scene.add_line_segments("/bike/wheels/front", z, WHEEL_COLOUR, **thin)
        self.ring = scene.add_line_segments("/bike/drivetrain/chainring", z, CHAIN_COLOUR, **thin)
        self.cog = scene.add_line_segments("/bike/drivetrain/cog", z, CHAIN_COLOUR, **thin)
        self.chain = scene.add_line_segments("/bike/drivetrain/chain", z, CHAIN_COLOUR,
                                             thickness=3.0, thickness_units="screen")
        self.idlers = scene.add_line_segments("/bike/drivetrain/idlers", z, CHAIN_COLOUR, **thin)
        self.ground = scene.add_line_segments("/bike/ground", z, GROUND_COLOUR, **thin)
        self.ground_label = add_page_label(scene, "/bike/ground/label", "", anchor="bottom-left", font_screen_scale=0.8)
        self.geometry_ground = scene.add_line_segments("/bike/geometry_ground", z, GEOMETRY_GROUND_COLOUR, **thin,
                                                       visible=False)
        self.geometry_ground_label = add_page_label(scene, "/bike/geometry_ground/label", "", anchor="top-right",
                                                     font_screen_scale=0.8, visible=False)
        self.fork = scene.add_line_segments("/bike/fork", z, SHOCK_COLOUR, thickness=6.0, thickness_units="screen",
                                            visible=bike.geometry is not None)
        self.axle_path = scene.add_line_segments("/bike/axle_path", z, PATH_COLOUR, **thin)
        self.original_axle_path = scene.add_line_segments("/bike/axle_path_loaded", z, (170, 190, 215),
                                                          thickness=1.5, thickness_units="screen")
        self.ic_trace = scene.add_line_segments("/bike/ic_trace", z, IC_COLOUR, **thin)
        self.ic = scene.add_icosphere("/bike/ic", radius=8.0 * SCALE, color=IC_COLOUR, subdivisions=2,
                                      cast_shadow=False, receive_shadow=False)
        self.cg = scene.add_icosphere("/bike/cg", radius=12.0 * SCALE, color=(0, 0, 0), subdivisions=2,
                                      cast_shadow=False, receive_shadow=False)
        self.cg_label = add_page_label(scene, "/bike/cg/label", "centre of mass", position=(0.02, 0.0, 0.0),
                                        anchor="center-left", font_screen_scale=0.9)
        self.squat_lines = scene.add_line_segments("/bike/construction/anti_squat", z, SQUAT_COLOUR,
                                                   thickness=1.5, thickness_units="screen", visible=False)
        self.torque_cloud = scene.add_point_cloud("/bike/pivot_torque", np.zeros((1, 3), np.float32),
                                                  (255, 255, 255), point_size=8.0 * SCALE, precision="float32",
                                                  point_shape="square", point_shading="flat", visible=False)
        self.zero_line = scene.add_line_segments("/bike/pivot_torque_zero", z, (0, 0, 0),
                                                 thickness=2.0, thickness_units="screen", visible=False)
        self._construction_wanted = False
        self._construction_holds = True
        self.controls = {}
        for name in bike.point_names:
            self.controls[name] = scene.add_transform_controls(
                f"/controls/{name}", scale=HANDLE_PX, fixed=True, active_axes=(True, True, False),
                disable_rotations=True, depth_test=False, line_width=4.0, visible=False)
        #: Each point's name, shown when it is selected (or all, with :attr:`all_labels`).
        self.labels = {name: add_page_label(scene, f"/bike/labels/{name}", name, anchor="top-right",
                                             font_screen_scale=0.9, visible=False)
                       for name in bike.point_names}
        self.selected: str | None = None
        self.all_labels = False
        self.next_ring = scene.add_line_segments("/bike/next_point", z, (255, 0, 160), thickness=4.0,
                                            thickness_units="screen", visible=False)
        self.note = add_page_label(scene, "/bike/note", "", anchor="top-left", font_screen_scale=0.9, visible=False)
        self._ringed: str | None = None
        self.compare = None if state.compare is None else self._draw_compared(state.compare)
        self.update(state)

    def _draw_compared(self, other):
        """The compared bike as drawn in its file, faint and just behind the edited one (it never moves)."""
        bodies = []
        for body in other.bodies:
            xy = other.coords[[other.index(p) for p in body.points]]
            if body is other.frame:
                xy = np.vstack([[0.0, 0.0], xy])  # the BB is on the frame
            bodies.append(outline_segments(xy))
        w = other.wheels
        e1, e2 = (other.point(e) for e in other.shock.eyes)
        segments = np.concatenate(bodies + [_line_through(e1, e2), circle_segments(other.point(w.rear_axle),
                                                                                   w.rear_radius),
                                            circle_segments(other.point(w.front_axle), w.front_radius)])
        segments[..., 2] = -0.001
        front = other.point(w.front_axle) + np.array([0.0, w.front_radius + 10.0])
        name = other.source.name if other.source is not None else other.name
        #: The compared bike's name, above its front tyre.
        self.compare_label = add_page_label(self.scene, "/bike/compared/label", f"{name} (compared)",
                                            position=tuple(map(float, _xyz(front))), anchor="bottom-center",
                                            font_screen_scale=0.8)
        return self.scene.add_line_segments("/compare/bike", segments, COMPARE_COLOUR, thickness=4.0,
                                            thickness_units="screen")

    def select(self, name: str | None) -> None:
        """Show only ``name``'s handle and label (None: no handle)."""
        self.selected = name
        for n, handle in self.controls.items():
            if handle.visible != (n == name):
                handle.visible = n == name
        self._show_labels()

    def show_all_labels(self, on: bool) -> None:
        """Label every point (or only the selected one)."""
        self.all_labels = bool(on)
        self._show_labels()

    def _show_labels(self) -> None:
        for n, label in self.labels.items():
            want = self.all_labels or n == self.selected or n == self._ringed
            if label.visible != want:
                label.visible = want

    def highlight(self, name: str | None, state: EditorState) -> None:
        """Ring point ``name`` (the next to click when tracing a photo); None removes the ring."""
        self._ringed = name
        if name is not None:
            xy = state.pose.points[state.bike.index(name)]
            self.next_ring.points = np.concatenate([circle_segments(xy, 28.0, 36), circle_segments(xy, 32.0, 36)])
        self.next_ring.visible = name is not None
        self._show_labels()

    def show_note(self, name: str | None, text: str | None, state: EditorState) -> None:
        """Write ``text`` (a refusal or warning) in the drawing next to point ``name``; None hides it."""
        if name is None or text is None:
            if self.note.visible:
                self.note.visible = False
            return
        xy = state.pose.points[state.bike.index(name)] + np.array([25.0, -25.0])
        self.note.position = tuple(map(float, _xyz(xy)))
        if self.note.text != text:
            self.note.text = text
        if not self.note.visible:
            self.note.visible = True

    # ----------------------------------------------------------------- push
    def set_construction_visible(self, visible: bool) -> None:
        """Show or hide the anti-squat construction lines (never shown where the construction does not hold)."""
        self._construction_wanted = bool(visible)
        self.squat_lines.visible = self._construction_wanted and self._construction_holds

    def show_torque_map(self, result) -> None:
        """Draw a :class:`~linkage.pivots.PivotTorque` grid (blue < 0 < red, N·m) and its zero line.

        None hides it.
        """
        if result is None:
            self.torque_cloud.visible = self.zero_line.visible = False
            return
        pts = np.asarray(result.points, dtype=float).reshape(-1, 2)
        m = np.asarray(result.torque, dtype=float).reshape(-1)
        scale = np.nanmax(np.abs(m)) if np.any(np.isfinite(m)) else 1.0
        self.torque_cloud.points = _xyz(pts) - np.array([0.0, 0.0, 0.002], np.float32)  # just behind the bike
        self.torque_cloud.colors = diverging_colours(m / (scale or 1.0))
        step = float(np.hypot(*(pts[1] - pts[0]))) if len(pts) > 1 else 8.0
        self.torque_cloud.point_size = step * SCALE
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        seg = result.zero_line.segment(lo[0], hi[0], lo[1], hi[1])
        self.zero_line.points = _line_through(*seg) if seg is not None else polyline_segments(np.full((2, 2), np.nan))
        self.torque_cloud.visible = self.zero_line.visible = True

    def update(self, state: EditorState, *, dragging: str | None = None) -> None:
        """Push ``state`` (its pose and curves) to every handle.

        ``dragging``: the point whose transform control a user holds; its
        gizmo is left where the user put it.
        """
        bike, pose = state.analysis.bike, state.pose
        pts = pose.points
        for body in bike.bodies:
            xy = pts[[bike.index(p) for p in body.points]]
            if body is bike.frame or body.name == bike.frame.name:
                xy = np.vstack([[0.0, 0.0], xy])  # the BB is on the frame
                if pose.front_axle is not None:  # the front axle where the fork's compression puts it
                    xy[1 + body.points.index(bike.wheels.front_axle)] = pose.front_axle
            self.bodies[body.name].points = outline_segments(xy)
        e1, e2 = (pts[bike.index(e)] for e in bike.shock.eyes)
        self.shock.points = _line_through(e1, e2)
        for name, handle in self.pivots.items():
            handle.position = tuple(map(float, _xyz(pts[bike.index(name)])))
        w = bike.wheels
        axle = pts[bike.index(w.rear_axle)]
        self.rear_wheel.points = circle_segments(axle, w.rear_radius)
        front = pts[bike.index(w.front_axle)] if pose.front_axle is None else pose.front_axle
        self.front_wheel.points = circle_segments(front, w.front_radius)
        if bike.geometry is not None:  # the fork, from the head tube's bottom to the axle at its compression
            self.fork.points = _line_through(pts[bike.index(bike.geometry.head_bottom)], front)
        centres, radii = pose.chain.sprockets()  # front sprocket, idlers, cog
        self.ring.points = circle_segments(centres[0], pose.r_ring, 48)
        self.cog.points = circle_segments(axle, pose.r_cog, 32)
        self.chain.points = _xyz(pose.chain.segments())  # every span of the tension run
        self.idlers.points = (np.concatenate([circle_segments(c, r, 32) for c, r in zip(centres[1:-1], radii[1:-1])])
                              if len(centres) > 2 else polyline_segments(np.full((2, 2), np.nan)))
        caption, geo_caption = ground_captions(state)
        caption = f"ground: {caption}"
        geo_caption = None if geo_caption is None else f"geometry ground: {geo_caption}"
        a, b = _ground_ends(pose.rear_contact, pose.front_contact, pose.ground_along)
        self.ground.points = _line_through(a, b)
        self.ground_label.position = tuple(map(float, _xyz(a + 12.0 * pose.ground_normal)))
        if self.ground_label.text != caption:
            self.ground_label.text = caption
        geo = pose.geometry_ground
        if geo is not None and geo_caption is not None:
            ga, gb = _ground_ends(geo.rear_contact, geo.front_contact, geo.along)
            self.geometry_ground.points = _line_through(ga, gb)
            self.geometry_ground_label.position = tuple(map(float, _xyz(gb - 12.0 * np.asarray(geo.normal))))
            if self.geometry_ground_label.text != geo_caption:
                self.geometry_ground_label.text = geo_caption
        for handle in (self.geometry_ground, self.geometry_ground_label):
            if handle.visible != (geo_caption is not None):
                handle.visible = geo_caption is not None
        c = state.analysis.curves
        self.axle_path.points = polyline_segments(np.stack([c.axle_x, c.axle_y], axis=-1))
        oc = state.original_analysis.curves
        self.original_axle_path.points = polyline_segments(np.stack([oc.axle_x, oc.axle_y], axis=-1))
        self.ic_trace.points = polyline_segments(np.stack([c.ic_x, c.ic_y], axis=-1))
        if np.all(np.isfinite(pose.ic)):
            self.ic.position = tuple(map(float, _xyz(pose.ic)))
            self.ic.visible = True
        else:
            self.ic.visible = False
        self.cg.position = tuple(map(float, _xyz(bike.mass_centre)))
        self._construction_holds = pose.squat_note is None
        if self._construction_holds:
            self.squat_lines.points = np.concatenate([
                _line_through(pose.rear_contact, pose.squat_end),     # the anti-squat line
                _line_through(axle, pose.ic) if np.all(np.isfinite(pose.ic)) else _line_through(axle, axle),
                _line_through(pose.chain.cog_point, pose.squat_point),  # chain line to the construction point
            ])
        else:  # an idler on a moving body: no line construction is the pipeline's anti-squat
            self.squat_lines.points = polyline_segments(np.full((2, 2), np.nan))
        self.set_construction_visible(self._construction_wanted)
        for name, handle in self.controls.items():
            if name != dragging:
                handle.position = tuple(map(float, _xyz(pts[bike.index(name)])))
        for name, label in self.labels.items():
            # below left of the point: clear of its handle's arrows (+x, +y)
            label.position = tuple(map(float, _xyz(pts[bike.index(name)] + np.array([-10.0, -10.0]))))
