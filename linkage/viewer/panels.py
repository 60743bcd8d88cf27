"""The viewer's panels: the control panel (docked right) and the curves panel (docked left).

:class:`Panels` creates every GUI handle of :class:`~linkage.viewer.app.ViewerApp`
at server level (every browser tab shows the same panels) and wires each
callback to an app method; what the panels show comes from
:mod:`linkage.viewer.readout`.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from .numbers import format_number, parse_number
from .page import FINE_LABEL, page_script_html
from .readout import MARK_STYLE, MARKS, PLOT_CURSOR, PLOT_PADDING, PLOTS, plot_axes, plot_data, plot_scales
from ..errors import LinkageError
from ..options import Attitude, ForkMode
from .scene import colour_bar
from .state import EditorState

if TYPE_CHECKING:
    import viser

    from .scene import BikeScene

__all__ = ["Panels", "PointField", "header_markdown", "compare_name", "compare_legend", "COMPARE_COLOUR",
            "plot_height", "curves_width", "PANEL_WIDTH",
            "CURVES_WIDTH", "PLOT_HEIGHT", "SNAPS", "gearbox_label"]

_FAINT = "rgba(0, 0, 0, 0.28)"
#: The compared bike's curves (``linkage view A.toml B.toml``): one colour no edited curve uses; a plot's
#: second curve of it dotted.
COMPARE_COLOUR = "#17becf"
COMPARE_DASHES = (None, (2, 3))
#: Height (CSS px) the compared bike's legend line takes above the plots.
LEGEND_PX = 26
#: Width (CSS px) of the control panel (docked right) and of the curves panel
#: (docked left): at 1280 px the bike keeps about half the window; both collapse.
PANEL_WIDTH = 310
CURVES_WIDTH = 290
#: Height (CSS px) of each plot before a page reports its size (then :func:`plot_height`).
PLOT_HEIGHT = 120


def plot_height(window_height: int) -> int:
    """Plot height (CSS px) for a page ``window_height`` px tall (110 to 400 px).

    The four plots, their titles and the panel's tab then fill it without scrolling.
    """
    return int(np.clip((window_height - 70) / 4 - 44, 110, 400))


def curves_width(window_width: int) -> int:
    """Width (CSS px) of the curves panel for a page ``window_width`` px wide (290 at 1280, 420 at 1920)."""
    return int(np.clip(290 + (window_width - 1280) * 130 / 640, 290, 560))


#: Snap choices for moved and typed coordinates (mm; None: only the 0.01 mm rounding).
SNAPS = {"off": None, "1 mm": 1.0, "0.5 mm": 0.5}
#: The photo's quarter turns (counter-clockwise, as it is shown).
ROTATIONS = {"0°": 0, "90° left": 1, "180°": 2, "90° right": 3}


def _cb(action) -> Callable[[Any], None]:
    """A GUI callback that runs ``action()`` and drops its result."""

    def callback(_event) -> None:
        action()

    return callback


def gearbox_label(ratio: float) -> str:
    """The gearbox dropdown's text for ``ratio`` (it reads back to the same float)."""
    return repr(float(ratio))


def _save_as_default(bike) -> str:
    src = bike.source
    return "bike_edited.toml" if src is None else f"{src.stem}_edited.toml"


def compare_name(bike) -> str:
    """How the compared bike is labelled: its file's name (or its name, for a bike not read from a file)."""
    return bike.source.name if bike.source is not None else bike.name


def compare_legend(bike) -> str:
    """The curves panel's legend line when a second bike is compared."""
    return (f"<div class='linkage-compare-legend' style='font-size:12px;line-height:16px;white-space:nowrap;"
            f"overflow:hidden;text-overflow:ellipsis'><span style='color:{COMPARE_COLOUR};font-weight:bold'>━━ "
            f"{html.escape(compare_name(bike))}</span> compared, read-only</div>")


def header_markdown(name: str, path) -> str:
    """The panel's first line: the bike's name and the file being edited (the one Save writes)."""
    return f"**{name}**" + (f" · `{Path(path).name}`" if path is not None else "")


class PointField:
    """A point's two typed fields (x and y, text, mm) and the note shown under them.

    The page commits a field on Enter or when it loses focus (see
    :mod:`linkage.viewer.page`); the server parses the text with
    :func:`~linkage.viewer.numbers.parse_number`.  :attr:`value` reads the
    shown coordinates; assigning it is what committing both fields does.
    """

    def __init__(self, gui, name: str, xy, apply: Callable[..., Any]):
        self.name = name
        self._apply = apply
        hint = "type or paste a number (decimal point or comma), then Enter: moves the point as a drag does"
        self.x = gui.add_text(f"{name} x (mm)", format_number(xy[0]), hint=hint)
        self.y = gui.add_text(f"{name} y (mm)", format_number(xy[1]), hint=hint)
        self.note = gui.add_markdown("", visible=False)

    @property
    def value(self) -> tuple[float, float]:
        """The coordinates the two fields show (NaN for a field that does not hold a number)."""
        out = []
        for handle in (self.x, self.y):
            try:
                out.append(parse_number(handle.value.rstrip("\u2063")))
            except LinkageError:
                out.append(float("nan"))
        return out[0], out[1]

    @value.setter
    def value(self, xy) -> None:
        self._apply(self.name, texts=(format_number(xy[0]), format_number(xy[1])))

    def show(self, xy) -> None:
        """Show the coordinates ``xy`` (the server's own update: no move)."""
        for handle, v in zip((self.x, self.y), xy):
            text = format_number(v)
            if handle.value != text:
                handle.value = text

    def tell(self, text: str | None) -> None:
        """Show ``text`` under the fields (None hides the note)."""
        content = "" if text is None else text
        if self.note.content != content:
            self.note.content = content
        if self.note.visible != (text is not None):
            self.note.visible = text is not None


class Panels:
    """The GUI panels of the viewer (a part of :class:`~linkage.viewer.app.ViewerApp`)."""

    # supplied by ViewerApp
    server: viser.ViserServer
    state: EditorState
    scene: BikeScene
    _guard: Callable[[Callable[[], Any]], None]
    _marks: Callable[[], dict]
    _typed_fields: Callable[..., str | None]
    set_stroke: Callable[[float], None]
    toggle_play: Callable[[], None]
    back_to_sane: Callable[[], None]
    undo: Callable[[], bool]
    reset: Callable[[], None]
    save: Callable[..., Path | None]
    reload: Callable[[], bool]
    show_save_as_target: Callable[[], Path | None]
    fit_view: Callable[[], None]
    _field_changed: Callable[[str, Any], None]
    transform_photo: Callable[[], None]
    load_photo: Callable[[Any], bool]
    start_clicks: Callable[[str], None]
    photo_click: Callable[[Any], None]

    def _build_gui(self) -> None:
        gui, st = self.server.gui, self.state
        bike = st.bike
        self.page_script = gui.add_html(page_script_html())
        self.header = gui.add_markdown(header_markdown(bike.name, st.save_path or bike.source))
        self.status = gui.add_markdown("Click a point to select it, then drag its arrows.")
        self.warnings_md = gui.add_markdown("")
        with gui.add_folder("View"):
            self.fit_button = gui.add_button("Fit", hint="frame the whole bike (drag the background to pan, "
                                                         "the wheel zooms about the cursor)")
            self.fine_box = gui.add_checkbox(FINE_LABEL, False,
                                             hint="a drag moves the point by a tenth of the mouse's motion")
            self.labels_box = gui.add_checkbox("Label every point", False)
        self.back_button = gui.add_button("Back to the last design without warnings", visible=False, color="orange")
        with gui.add_folder("Travel"):
            self.stroke_slider = gui.add_slider("Shock stroke (mm)", 0.0, float(bike.shock.stroke), 0.1,
                                                round(st.stroke, 1))
            self.play_button = gui.add_button("Play")
            self.sag_slider = gui.add_slider("Sag (%)", 5.0, 60.0, 1.0, round(100 * st.sag))
        with gui.add_folder("Values"):
            self.readout = gui.add_markdown("")
        with gui.add_folder("Points (mm, as drawn)", expand_by_default=False):
            self.snap_dropdown = gui.add_dropdown("Snap", list(SNAPS), initial_value="off",
                                                  hint="round moved and typed coordinates to this grid")
            self.point_inputs = {name: PointField(gui, name, bike.coords[i], self._typed_fields)
                                 for i, name in enumerate(bike.point_names)}
        with gui.add_folder("Drivetrain and ground"):
            gears = [f"{r}x{c}" for r in bike.drivetrain.chainrings for c in sorted(bike.drivetrain.cogs)]
            self.gear_dropdown = gui.add_dropdown("Gear", gears, initial_value=f"{st.gear[0]}x{st.gear[1]}")
            self.gearbox_dropdown: Any = None
            if bike.drivetrain.gearbox_ratios:
                self.gearbox_dropdown = gui.add_dropdown(
                    "Gearbox ratio", [gearbox_label(r) for r in bike.drivetrain.gearbox_ratios],
                    initial_value=gearbox_label(bike.drivetrain.gearbox_ratio(st.gearbox_ratio)),
                    hint="crank turns per output-sprocket turn: scales pedal kickback and the chain force "
                         "(as linkage analyze --gearbox-ratio)")
            self.attitude_dropdown = gui.add_dropdown("Attitude", list(Attitude.values()), initial_value=st.attitude)
            forks = list(ForkMode.values()) if bike.fork is not None else [ForkMode.TOP.value]
            self.fork_dropdown = gui.add_dropdown("Fork", forks, initial_value=st.fork,
                                                  hint="fork compression: top-out, held at sag, or following the "
                                                       "rear travel (pitch attitude and geometry)")
            self.construction_box = gui.add_checkbox("Anti-squat construction", False)
        with gui.add_folder("Pivot torque"):
            self.torque_box = gui.add_checkbox("Torque heatmap", False,
                                               hint="M(P) of the pedalling forces (100 N·m at the crank) about "
                                                    "candidate pivots: red compresses, blue extends; black: M = 0 "
                                                    "(100 % anti-squat)")
            self.torque_point = gui.add_dropdown("Around point", list(bike.point_names),
                                                 initial_value=bike.point_names[0])
            self.torque_readout = gui.add_markdown("")
            self.torque_bar = gui.add_image(colour_bar(), label="M (N·m)", visible=False)
            self.torque_scale = gui.add_markdown("", visible=False)
        with gui.add_folder("Photo tracing", expand_by_default=False):
            table: Any = bike.sections.get("photo") if hasattr(bike.sections, "get") else None
            self.photo_path = gui.add_text("Photo file", str(table.get("file", "")) if hasattr(table, "get") else "",
                                           hint="a PNG or JPEG on this machine (read here, never uploaded)")
            self.photo_load = gui.add_button("Load photo")
            self.photo_flip_box = gui.add_checkbox("Mirror the photo", False,
                                                   hint="for a photo of the bike's other side (front to the left)")
            self.photo_rotate_dropdown = gui.add_dropdown("Turn the photo", list(ROTATIONS), initial_value="0°")
            self.photo_opacity_slider = gui.add_slider("Photo opacity", 0.1, 1.0, 0.05, 0.6)
            w = bike.wheels
            wheelbase = float(np.hypot(*(bike.point(w.front_axle) - bike.point(w.rear_axle))))
            self.photo_distance = gui.add_number("Distance (mm)", round(wheelbase, 1), min=1.0, max=10000.0,
                                                 step=0.1, hint="between the two clicks: the wheelbase (axle "
                                                                "centres) or a wheel's rim diameter (rim edges)")
            self.photo_scale_button = gui.add_button("Scale: click 2 points")
            self.photo_bb_button = gui.add_button("Origin: click the BB")
            self.photo_trace_button = gui.add_button("Trace: click each point")
            self.photo_skip_button = gui.add_button("Skip this point")
            self.photo_status = gui.add_markdown("")
        with gui.add_folder("Edit"):
            self.undo_button = gui.add_button("Undo")
            self.reset_button = gui.add_button("Reset")
            self.save_button: Any = None
            self.save_as_path: Any = None
            self.save_as_button: Any = None
            self.reload_button: Any = None
            if st.read_only:
                gui.add_markdown("Read-only viewer: nothing is saved.")
            else:
                self.save_button = gui.add_button("Save", disabled=st.save_path is None)
                self.reload_button = gui.add_button("Reload from disk", disabled=st.save_path is None)
                self.save_as_path = gui.add_text("Save as", _save_as_default(bike),
                                                 hint=f"a .toml file name, saved under {st.save_dir}")
                self.save_as_where = gui.add_markdown("")
                self.save_as_button = gui.add_button("Save as")
                self.replace_button = gui.add_button("Replace it", color="red", visible=False)
                self.cancel_replace_button = gui.add_button("Keep it (do not save)", visible=False)
        self.plots = []
        self.curves_panel = gui.add_panel()
        with self.curves_panel.add_tab("Curves vs travel"):
            if st.compare is not None:
                self.compare_legend = gui.add_html(compare_legend(st.compare))
            for (title, series), data in zip(PLOTS, plot_data(st.analysis, st.original_analysis, self._marks(),
                                                              compare=st.compare_analysis)):
                cfg: list[Any] = [{"label": "wheel travel (mm)"}]
                cfg += [{"label": label, "stroke": colour, "width": 2} for _, label, colour in series]
                cfg += [{"label": f"{label} (loaded)", "stroke": _FAINT, "width": 1.5, "dash": (6, 4)}
                        for _, label, _ in series]
                if st.compare is not None:
                    cfg += [{"label": f"{label} ({compare_name(st.compare)})", "stroke": COMPARE_COLOUR, "width": 2,
                             **({"dash": dash} if dash else {})}
                            for (_, label, _), dash in zip(series, COMPARE_DASHES)]
                cfg += [{"label": f"{label} ({mark})", "stroke": colour, "width": 0,
                         "points": {"show": True, "size": MARK_STYLE[mark]["size"],
                                    "width": MARK_STYLE[mark]["width"], "stroke": colour,
                                    "fill": colour if MARK_STYLE[mark]["filled"] else "rgba(0, 0, 0, 0)"}}
                        for mark in MARKS for _, label, colour in series]
                scales = plot_scales(data)
                self.plots.append(gui.add_uplot(
                    data, tuple(cfg), title=title, height=PLOT_HEIGHT, legend={"show": False},
                    scales=scales, axes=plot_axes(scales), padding=PLOT_PADDING, cursor=PLOT_CURSOR))
        self.curves_panel.dock_left()
        self.curves_panel.set_width(CURVES_WIDTH)

        self.stroke_slider.on_update(lambda _e: self._guard(lambda: self.set_stroke(self.stroke_slider.value)))
        self.sag_slider.on_update(lambda _e: self._guard(lambda: self.state.set_sag(self.sag_slider.value / 100)))
        self.gear_dropdown.on_update(lambda _e: self._guard(lambda: self.state.set_gear(self.gear_dropdown.value)))
        if self.gearbox_dropdown is not None:
            self.gearbox_dropdown.on_update(
                lambda _e: self._guard(lambda: self.state.set_gearbox_ratio(self.gearbox_dropdown.value)))
        self.attitude_dropdown.on_update(
            lambda _e: self._guard(lambda: self.state.set_attitude(self.attitude_dropdown.value)))
        self.fork_dropdown.on_update(lambda _e: self._guard(lambda: self.state.set_fork(self.fork_dropdown.value)))
        self.construction_box.on_update(
            lambda _e: self.scene.set_construction_visible(self.construction_box.value))
        self.torque_box.on_update(lambda _e: self._guard(lambda: None))
        self.torque_point.on_update(lambda _e: self._guard(lambda: None))
        self.play_button.on_click(lambda _e: self.toggle_play())
        self.back_button.on_click(lambda _e: self.back_to_sane())
        self.photo_load.on_click(_cb(lambda: self.load_photo(self.photo_path.value)))
        self.photo_scale_button.on_click(lambda _e: self.start_clicks("scale"))
        self.photo_bb_button.on_click(lambda _e: self.start_clicks("bb"))
        self.photo_trace_button.on_click(lambda _e: self.start_clicks("trace"))
        self.photo_skip_button.on_click(lambda _e: self.photo_click(None))
        self.snap_dropdown.on_update(lambda _e: self.state.set_snap(SNAPS[self.snap_dropdown.value]))
        for name, field in self.point_inputs.items():
            for handle in (field.x, field.y):
                handle.on_update(lambda event, name=name: self._field_changed(name, event))
        self.fit_button.on_click(lambda _e: self.fit_view())
        self.labels_box.on_update(lambda _e: self.scene.show_all_labels(self.labels_box.value))
        self.photo_flip_box.on_update(lambda _e: self.transform_photo())
        self.photo_rotate_dropdown.on_update(lambda _e: self.transform_photo())
        self.photo_opacity_slider.on_update(lambda _e: self.transform_photo())
        self.undo_button.on_click(lambda _e: self.undo())  # type: ignore[type-var]  # result unused
        self.reset_button.on_click(lambda _e: self.reset())
        if self.save_button is not None:
            self.save_button.on_click(lambda _e: self.save())
            self.reload_button.on_click(_cb(self.reload))
            self.save_as_button.on_click(lambda _e: self.save(self.save_as_path.value))
            self.save_as_path.on_update(_cb(self.show_save_as_target))
            self.replace_button.on_click(_cb(lambda: self.save(self.save_as_path.value, replace=True)))
            self.cancel_replace_button.on_click(_cb(self.show_save_as_target))
            self.show_save_as_target()
