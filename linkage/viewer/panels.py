"""The viewer's panels: the control panel (docked right) and the curves panel (docked left).

:class:`Panels` creates every GUI handle of :class:`~linkage.viewer.app.ViewerApp`
at server level (every browser tab shows the same panels) and wires each
callback to an app method; what the panels show comes from
:mod:`linkage.viewer.readout`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from .readout import PLOT_CURSOR, PLOT_PADDING, PLOTS, plot_axes, plot_data, plot_scales
from .state import EditorState

if TYPE_CHECKING:
    import viser

    from .scene import BikeScene

__all__ = ["Panels", "PANEL_WIDTH", "CURVES_WIDTH", "PLOT_HEIGHT", "SNAPS"]

_FAINT = "rgba(0, 0, 0, 0.28)"
#: Width (CSS px) of the control panel (docked right) and of the curves panel
#: (docked left): at 1280 px the bike keeps about half the window; both collapse.
PANEL_WIDTH = 310
CURVES_WIDTH = 290
#: Height (CSS px) of each plot.
PLOT_HEIGHT = 165
#: Snap choices for moved and typed coordinates (mm; None: only the 0.01 mm rounding).
SNAPS = {"off": None, "1 mm": 1.0, "0.5 mm": 0.5}

def _cb(action) -> Callable[[Any], None]:
    """A GUI callback that runs ``action()`` and drops its result."""

    def callback(_event) -> None:
        action()

    return callback


def _save_as_default(bike) -> str:
    src = bike.source
    return "bike_edited.toml" if src is None else f"{src.stem}_edited.toml"


class Panels:
    """The GUI panels of the viewer (a part of :class:`~linkage.viewer.app.ViewerApp`)."""

    # supplied by ViewerApp
    server: viser.ViserServer
    state: EditorState
    scene: BikeScene
    _guard: Callable[[Callable[[], Any]], None]
    _marks: Callable[[], dict]
    _typed: Callable[[str, Any], str | None]
    set_stroke: Callable[[float], None]
    toggle_play: Callable[[], None]
    back_to_sane: Callable[[], None]
    undo: Callable[[], bool]
    reset: Callable[[], None]
    save: Callable[..., Path | None]
    reload: Callable[[], bool]
    show_save_as_target: Callable[[], Path | None]
    load_photo: Callable[[Any], bool]
    start_clicks: Callable[[str], None]
    photo_click: Callable[[Any], None]

    def _build_gui(self) -> None:
        gui, st = self.server.gui, self.state
        bike = st.bike
        src = f" · `{bike.source.name}`" if bike.source else ""
        gui.add_markdown(f"**{bike.name}**{src}")
        self.status = gui.add_markdown("Drag a pivot, shock eye or axle gizmo.")
        self.warnings_md = gui.add_markdown("")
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
            self.point_inputs = {}
            for i, name in enumerate(bike.point_names):
                self.point_inputs[name] = gui.add_vector2(
                    name, (round(float(bike.coords[i, 0]), 2), round(float(bike.coords[i, 1]), 2)), step=0.01,
                    hint="type x, y (mm): moves the point as a drag does")
        with gui.add_folder("Drivetrain and ground"):
            gears = [f"{r}x{c}" for r in bike.drivetrain.chainrings for c in sorted(bike.drivetrain.cogs)]
            self.gear_dropdown = gui.add_dropdown("Gear", gears, initial_value=f"{st.gear[0]}x{st.gear[1]}")
            self.attitude_dropdown = gui.add_dropdown("Attitude", ["level", "pitch"], initial_value=st.attitude)
            forks = ["top", "sag", "follow"] if bike.fork is not None else ["top"]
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
            from .scene import colour_bar

            self.torque_bar = gui.add_image(colour_bar(), label="M (N·m)", visible=False)
            self.torque_scale = gui.add_markdown("", visible=False)
        with gui.add_folder("Photo tracing", expand_by_default=False):
            table: Any = bike.sections.get("photo") if hasattr(bike.sections, "get") else None
            self.photo_path = gui.add_text("Photo file", str(table.get("file", "")) if hasattr(table, "get") else "",
                                           hint="a PNG or JPEG on this machine (read here, never uploaded)")
            self.photo_load = gui.add_button("Load photo")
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
        self.plots = []
        self.curves_panel = gui.add_panel()
        with self.curves_panel.add_tab("Curves vs wheel travel (mm)"):
            for (title, series), data in zip(PLOTS, plot_data(st.analysis, st.original_analysis, self._marks())):
                cfg: list[Any] = [{"label": "wheel travel (mm)"}]
                cfg += [{"label": label, "stroke": colour, "width": 2} for _, label, colour in series]
                cfg += [{"label": f"{label} (loaded)", "stroke": _FAINT, "width": 1.5, "dash": (6, 4)}
                        for _, label, _ in series]
                cfg += [{"label": f"{label} ({mark})", "stroke": colour, "width": 0,
                         "points": {"show": True, "size": 10 if mark == "shown" else 8, "width": 2,
                                    "fill": colour if mark == "shown" else "#ffffff", "stroke": colour}}
                        for mark in ("shown", "sag") for _, label, colour in series]
                scales = plot_scales(data)
                self.plots.append(gui.add_uplot(
                    data, tuple(cfg), title=title, height=PLOT_HEIGHT, legend={"show": False},
                    scales=scales, axes=plot_axes(scales), padding=PLOT_PADDING, cursor=PLOT_CURSOR))
        self.curves_panel.dock_left()
        self.curves_panel.set_width(CURVES_WIDTH)

        self.stroke_slider.on_update(lambda _e: self._guard(lambda: self.set_stroke(self.stroke_slider.value)))
        self.sag_slider.on_update(lambda _e: self._guard(lambda: self.state.set_sag(self.sag_slider.value / 100)))
        self.gear_dropdown.on_update(lambda _e: self._guard(lambda: self.state.set_gear(self.gear_dropdown.value)))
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
        for name, handle in self.point_inputs.items():
            handle.on_update(_cb(lambda name=name, handle=handle: self._typed(name, handle)))
        self.undo_button.on_click(lambda _e: self.undo())  # type: ignore[type-var]  # result unused
        self.reset_button.on_click(lambda _e: self.reset())
        if self.save_button is not None:
            self.save_button.on_click(lambda _e: self.save())
            self.reload_button.on_click(_cb(self.reload))
            self.save_as_button.on_click(lambda _e: self.save(self.save_as_path.value))
            self.save_as_path.on_update(_cb(self.show_save_as_target))
            self.show_save_as_target()
