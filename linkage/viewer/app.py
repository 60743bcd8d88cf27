"""The viser application of ``linkage view``: GUI wiring around :class:`EditorState`.

Every GUI and scene handle is created at server level, so every browser tab
shows the same bike and stays in step.  Callbacks only translate events into
:class:`~linkage.viewer.state.EditorState` calls and push the result to the
handles (:meth:`ViewerApp.push`); the library does all the computing.
"""

from __future__ import annotations

import contextlib
import io
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from ..errors import LinkageError, UsageError
from .scene import SCALE, BikeScene, camera_for
from .state import EditorState, _drawn_stroke as _drawn

if TYPE_CHECKING:
    from viser import uplot

__all__ = ["ViewerApp", "PLOTS", "run", "main"]

#: The plots: title, then (curve name, label, colour) per series, all against wheel travel.
PLOTS = (
    ("Leverage ratio", (("leverage_ratio", "leverage ratio", "#d62728"),)),
    ("Anti-squat (blue) / anti-rise (orange) (%)", (("anti_squat", "anti-squat", "#1f77b4"),
                                    ("anti_rise", "anti-rise", "#ff7f0e"))),
    ("Chain growth (mm)", (("chain_growth", "chain growth", "#2ca02c"),)),
    ("Pedal kickback (deg)", (("pedal_kickback", "kickback", "#9467bd"),)),
)

_FAINT = "rgba(0, 0, 0, 0.28)"
#: Width (CSS px) of the control panel (docked right) and of the curves panel
#: (docked left): at 1280 px the bike keeps about half the window; both collapse.
PANEL_WIDTH = 310
CURVES_WIDTH = 290
#: Height (CSS px) of each plot.
PLOT_HEIGHT = 165
#: Snap choices for moved and typed coordinates (mm; None: only the 0.01 mm rounding).
SNAPS = {"off": None, "1 mm": 1.0, "0.5 mm": 0.5}


def plot_data(analysis, original, marks=None) -> list[tuple[np.ndarray, ...]]:
    """uPlot data for :data:`PLOTS`: x = the edited design's wheel travel (mm).

    Each plot holds, per curve, the edited design's values (exactly the
    library's samples) and the loaded design's curve at the same travel
    (NaN outside its range).  Samples are sorted by travel, as uPlot needs.
    ``marks`` (``{"shown": values, "sag": values}``, curve values at one
    stroke each) adds, per mark and curve, a series that is NaN except at
    the sample nearest that stroke's wheel travel, where it holds the exact
    value at that stroke: the cursor dots.
    """
    c = analysis.curves.as_dict()
    o = original.curves.as_dict()
    order = np.argsort(c["wheel_travel"], kind="stable")
    x = c["wheel_travel"][order]
    o_order = np.argsort(o["wheel_travel"], kind="stable")
    ox = o["wheel_travel"][o_order]
    out = []
    for _, series in PLOTS:
        arrays = [x]
        for name, _, _ in series:
            arrays.append(c[name][order])
        for name, _, _ in series:
            oy = o[name][o_order]
            ok = np.isfinite(oy)
            if ok.sum() >= 2:
                arrays.append(np.interp(x, ox[ok], oy[ok], left=np.nan, right=np.nan))
            else:
                arrays.append(np.full_like(x, np.nan))
        for values in (marks or {}).values():
            k = int(np.nanargmin(np.abs(x - float(values["wheel_travel"])))) if np.isfinite(
                values["wheel_travel"]) else None
            for name, _, _ in series:
                dot = np.full_like(x, np.nan)
                if k is not None:
                    dot[k] = float(values[name]) if values[name] is not None else np.nan
                arrays.append(dot)
        out.append(tuple(np.asarray(a, dtype=float) for a in arrays))
    return out


def _cb(action) -> Callable[[Any], None]:
    """A GUI callback that runs ``action()`` and drops its result."""

    def callback(_event) -> None:
        action()

    return callback


def _put(handle, attr: str, value) -> None:
    """Set a GUI property only when it changes (each change is a message to every tab)."""
    if getattr(handle, attr) != value:
        setattr(handle, attr, value)


def plot_scales(data, keep=None) -> dict:
    """uPlot scales for one plot's ``data``: x fits the travel, y a fixed range around every finite value.

    The range is set here because uPlot's own autoscale does not skip the
    NaN gaps of the loaded-design and cursor-dot series.  ``keep`` (the
    scales in use) is returned unchanged while its range holds the data and
    the data fill at least half of it, so a drag does not rescale every frame.
    """
    ys = np.concatenate([np.asarray(a, dtype=float) for a in data[1:]]) if len(data) > 1 else np.zeros(1)
    ys = ys[np.isfinite(ys)]
    lo, hi = (float(ys.min()), float(ys.max())) if ys.size else (0.0, 1.0)
    try:
        k_lo, k_hi = keep["y"]["range"]
        if k_lo <= lo and hi <= k_hi and (hi - lo) >= 0.5 * (k_hi - k_lo):
            return keep
    except (TypeError, KeyError, ValueError):
        pass
    pad = max(0.06 * (hi - lo), 1e-3 * max(abs(lo), abs(hi)), 1e-6)
    nice = 10.0 ** np.floor(np.log10(pad))
    lo, hi = np.floor((lo - pad) / nice) * nice, np.ceil((hi + pad) / nice) * nice
    return {"x": {"time": False, "auto": True}, "y": {"auto": False, "range": [float(lo), float(hi)]}}


#: uPlot's axis geometry (CSS px): tick length and the gap between tick and value, its value
#: font size, and the least y-axis width (so the plots' left edges line up for usual values).
TICK_PX, GAP_PX, FONT_PX, Y_AXIS_MIN = 10, 5, 12, 62
#: Plot padding (top, right, bottom, left; CSS px): room for half a value label above the top
#: tick and beyond the last travel value.
PLOT_PADDING = (8, 24, 0, 0)
#: The plots' cursor: hovering one plot shows the same wheel travel on all of them (in the
#: browser only: viser's uPlot sends no cursor events back, so the shown stroke moves with
#: the stroke slider, and each plot marks it with a dot).
PLOT_CURSOR: "uplot.Cursor" = {"sync": {"key": "linkage-wheel-travel"}}
#: Advance widths (em) of the characters of a tick value in DejaVu Sans, the widest of the
#: fonts uPlot's axis font list falls back to (Segoe UI, Roboto, Arial, Noto Sans are narrower).
_ADVANCE_EM = {**dict.fromkeys("0123456789", 0.637), ",": 0.318, ".": 0.318, "\u2212": 0.838}
#: Most y ticks on a plot of :data:`PLOT_HEIGHT` (uPlot's default spacing is 30 px).
Y_TICKS = 4


def y_ticks(lo: float, hi: float, *, most: int = Y_TICKS) -> tuple[list[float], list[str]]:
    """Tick values in ``[lo, hi]`` at a 1-2-5 step (at most ``most`` of them, at least one) and their labels.

    Labels use a thousands comma, as many decimals as the step needs and the
    minus sign U+2212.
    """
    span = max(hi - lo, 1e-12)
    step = 10.0 ** np.floor(np.log10(span / most))
    for m in (1.0, 2.0, 5.0, 10.0, 20.0):
        if np.floor(hi / (m * step) + 1e-9) - np.ceil(lo / (m * step) - 1e-9) + 1 <= most:
            step *= m
            break
    first, last = int(np.ceil(lo / step - 1e-9)), int(np.floor(hi / step + 1e-9))
    values = [k * step for k in range(first, last + 1)] or [0.5 * (lo + hi)]
    digits = max(0, -int(np.floor(np.log10(step) + 1e-9)))
    labels = [f"{v:,.{digits}f}".replace("-", "\u2212") for v in values]
    return [float(v) for v in values], labels


def label_width(text: str, *, font_px: float = FONT_PX) -> float:
    """Width (CSS px) of a tick label at ``font_px``: an upper bound over the fonts uPlot may use."""
    return font_px * sum(_ADVANCE_EM.get(ch, 1.0) for ch in text)


def plot_axes(scales: dict) -> tuple["uplot.Axis", "uplot.Axis"]:
    """uPlot axes for a plot with y scale ``scales``: the ticks set here, and a y axis wide enough for them.

    The y axis is ``max(Y_AXIS_MIN, tick + gap + widest label)`` px wide, so
    no value label is clipped (uPlot does not size axes to their labels).
    """
    ticks, labels = y_ticks(*scales["y"]["range"])
    need = TICK_PX + GAP_PX + max(label_width(t) for t in labels)
    size = float(max(Y_AXIS_MIN, int(np.ceil(need)) + 2))
    return ({"label": "wheel travel (mm)", "size": 36, "labelSize": 18},
            {"size": size, "splits": tuple(ticks), "values": tuple(labels)})


def readout_markdown(state: EditorState) -> str:
    """The read-out: values at sag and at the shown stroke (markdown table)."""
    a = state.analysis
    s, p = a.at_sag, state.pose.values
    summary = a.summary

    def f(v, digits=1):
        return "–" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"

    rows = [("shock stroke (mm)", f(s["shock_stroke"]), f(p["shock_stroke"])),
            ("wheel travel (mm)", f(s["wheel_travel"]), f(p["wheel_travel"])),
            ("leverage ratio", f(s["leverage_ratio"], 3), f(p["leverage_ratio"], 3)),
            ("anti-squat (%)", f(s["anti_squat"]), f(p["anti_squat"])),
            ("anti-rise (%)", f(s["anti_rise"]), f(p["anti_rise"])),
            ("chain growth (mm)", f(s["chain_growth"], 2), f(p["chain_growth"], 2)),
            ("kickback (deg)", f(s["pedal_kickback"], 2), f(p["pedal_kickback"], 2)),
            ("IC x, y (mm)", f"{f(s['ic_x'], 0)}, {f(s['ic_y'], 0)}", f"{f(p['ic_x'], 0)}, {f(p['ic_y'], 0)}")]
    ring, cog = state.gear
    lines = [f"**{ring}x{cog}, {state.attitude}** · travel {summary['wheel_travel']:.1f} mm · "
             f"progression {summary['progression']:.1f} %", "",
             f"| | at sag ({100 * state.sag:.0f} %) | shown |", "|---|---:|---:|"]
    lines += [f"| {a_} | {b} | {c} |" for a_, b, c in rows]
    lines += _geometry_rows(state, f)
    return "\n".join(lines)


#: Geometry read-out rows: curve, label, digits.
_GEOMETRY_ROWS = (("head_angle", "head angle (deg)", 2), ("seat_angle", "seat angle (deg)", 2),
                  ("bb_height", "BB height (mm)", 1), ("bb_drop", "BB drop (mm)", 1),
                  ("wheelbase", "wheelbase (mm)", 1), ("reach", "reach (mm)", 1), ("stack", "stack (mm)", 1),
                  ("trail", "trail (mm)", 1), ("fork_compression", "fork compression (mm)", 1))


def _geometry_rows(state: EditorState, f) -> list[str]:
    """Geometry at sag and at the shown stroke (pitch attitude, fork mode), when the bike has [geometry]."""
    s, p = state.analysis.at_sag, state.pose.values
    if "head_angle" not in s:
        return []
    rows = [f"| **geometry**, fork {state.fork} | | |"]
    rows += [f"| {label} | {f(s[k], d)} | {f(p[k], d)} |" for k, label, d in _GEOMETRY_ROWS]
    return rows


class ViewerApp:
    """A running viewer: a viser server, its scene and GUI, and the editing state.

    Parameters
    ----------
    bike : Bike
    host : str
        Interface to bind (127.0.0.1 unless asked otherwise).
    port : int
        TCP port (0: any free port).
    steps : int
        Stroke samples of each analysis.
    verbose : bool
        Let viser log to the terminal.
    """

    def __init__(self, bike, *, host: str = "127.0.0.1", port: int = 8080, steps: int = 201,
                 verbose: bool = False, read_only: bool = False, save_dir=None, photo=None,
                 fork: str | None = None):
        import viser

        from .guard import AccessGate, InputGate, PortError, check_port, gated_serve

        self.state = EditorState(bike, steps=steps, read_only=read_only, save_dir=save_dir, fork=fork)
        check_port(host, port)
        self.gate = AccessGate(host, port)
        with gated_serve(self.gate), contextlib.redirect_stdout(io.StringIO()):
            # viser's banner shows the address without the token: only ours is printed
            self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        if not self.gate.installed or self.gate.fell_through is not None:
            self.server.stop()
            if not self.gate.installed:
                raise UsageError("cannot guard this viser version's server (no handshake hook): not serving")
            raise PortError(f"port {port} on {host} is busy (use --port 0 for any free port)")
        self.gate.port = self.server.get_port()
        self.host, self.port = host, self.gate.port
        self.input_gate = InputGate(self.server, on_refused=self._tell_refused)
        self.lock = self.state.lock
        self._pending: dict[str, tuple] = {}
        self._pending_lock = threading.Lock()
        self._busy = False
        self._dragging: str | None = None
        self._play_stop: threading.Event | None = None
        self.torque_map = None
        self.last_push_ms = 0.0
        self.shown = (float("nan"), -1)
        self._syncing = False
        cam = camera_for(bike)
        self.camera = cam
        ic = self.server.initial_camera
        ic.position, ic.look_at, ic.up, ic.fov = cam["position"], cam["look_at"], cam["up"], cam["fov"]
        ic.near, ic.far = 0.01, 100.0
        self.server.gui.configure_theme(control_width="large", show_share_button=False)
        self.server.gui.main_panel.dock_right()
        self.server.gui.main_panel.set_width(PANEL_WIDTH)
        self.scene = BikeScene(self.server.scene, self.state)
        self.photo_image: Any = None
        self._click_mode: tuple | None = None
        self._click_hooked = False
        self._build_gui()
        self._load_initial_photo(photo)
        for name, handle in self.scene.controls.items():
            self._wire_control(name, handle)
        self.push()

    @property
    def url(self) -> str:
        """The address to open: it carries the access token every connection must present."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}{self.gate.path}"

    def _tell_refused(self, client_id, reason: str) -> None:
        """Tell only the client whose input the :class:`~linkage.viewer.guard.InputGate` refused."""
        client = self.server.get_clients().get(client_id)
        if client is not None:
            client.add_notification("Refused", reason, color="red", auto_close_seconds=8.0)

    # ------------------------------------------------------------------ GUI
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

    def _wire_control(self, name: str, handle) -> None:
        @handle.on_update
        def _(event) -> None:  # the drag path: everything happens in self.drag
            self.drag(name, event.target.position, event.phase)

    def _guard(self, action) -> None:
        with self.lock:
            try:
                action()
            except LinkageError as exc:
                self.state.error = str(exc)
            self.push()

    # -------------------------------------------------------------- actions
    def drag(self, name: str, position, phase: str = "update") -> str | None:
        """What a transform control's callback does: move ``name`` to ``position`` (scene units).

        ``phase`` is viser's drag phase: ``"start"`` opens an undo group,
        ``"update"`` re-solves, ``"end"`` re-solves and snaps the gizmo to the
        solved point.  Updates arriving while one is being solved are
        coalesced: only the latest position is solved.  Returns the error of
        the last solve (None when it was accepted, or when coalesced).
        """
        xy = (float(position[0]) / SCALE, float(position[1]) / SCALE)
        if phase == "start":
            with self.lock:
                self.state.begin_edit()
                self._dragging = name
            return None
        with self._pending_lock:
            self._pending[name] = xy
            if self._busy:
                if phase != "end":
                    return None
            self._busy = True
        error = None
        try:
            while True:
                with self._pending_lock:
                    if not self._pending:
                        self._busy = False
                        break
                    moved = dict(self._pending)
                    self._pending.clear()
                with self.lock:
                    error = self.move_points(moved, dragging=None if phase == "end" else name)
        except BaseException:
            with self._pending_lock:
                self._busy = False
            raise
        if phase == "end":
            with self.lock:
                self.state.end_edit()
                self._dragging = None
                self._offer_back(error)
                self.push()  # snap the gizmo onto the solved point
        return error

    def _typed(self, name: str, handle) -> str | None:
        """A point's x, y typed in the points panel: moved exactly as a drag moves it (one undo step)."""
        if self._syncing:
            return None
        with self.lock:
            sane = self.state.warnings() == []
            if sane:
                self.state.last_sane = self.state.bike
            error = self.move_points({name: tuple(map(float, handle.value))}, shown=False)
            self._offer_back(error)
            self.push()
            return error

    def _offer_back(self, error: str | None) -> None:
        """Show the one-click way back when an edit ended refused or in a design with warnings."""
        st = self.state
        self.back_button.visible = bool(error or st.warnings()) and st.bike is not st.last_sane

    def back_to_sane(self) -> None:
        """Back to the last design that passed the checks (by default the start of the last drag); undoable."""
        with self.lock:
            self.state.restore(self.state.last_sane)
            self.back_button.visible = False
            self.push(message="Back to the last design without warnings.")

    # --------------------------------------------------------- photo tracing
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

    def _marks(self) -> dict:
        """Curve values at the shown stroke and at sag, for the plots' cursor dots."""
        return {"shown": self.state.pose.values, "sag": self.state.analysis.at_sag}

    def move_points(self, moved: dict, *, dragging: str | None = None, shown: bool = True) -> str | None:
        """Move points (mm, as shown at the current stroke) and push the result."""
        with self.lock:
            t0 = time.perf_counter()
            error = self.state.move_points(moved, shown=shown)
            self.push(dragging=dragging)
            self.last_push_ms = 1e3 * (time.perf_counter() - t0)
            return error

    def move_point(self, name: str, xy, *, shown: bool = True) -> str | None:
        """Move one point (mm) and push; see :meth:`EditorState.move_point`."""
        return self.move_points({name: xy}, shown=shown)

    def set_stroke(self, stroke: float) -> None:
        """Show the bike at shock stroke ``stroke`` (mm)."""
        with self.lock:
            self.state.set_stroke(stroke)
            if abs(self.stroke_slider.value - self.state.stroke) > 1e-9:
                self.stroke_slider.value = round(self.state.stroke, 1)  # type: ignore[misc]  # settable at run time
            self.push()  # the plots' cursor dots follow

    def toggle_play(self, *, seconds: float = 2.0) -> None:
        """Animate the stroke slider down and back up through the travel (or stop)."""
        if self._play_stop is not None:
            self._play_stop.set()
            return
        stop = self._play_stop = threading.Event()
        self.play_button.label = "Stop"
        full = self.state.bike.shock.stroke
        frames = np.concatenate([np.linspace(0.0, full, 60), np.linspace(full, 0.0, 60)])

        def loop():
            try:
                for s in frames:
                    if stop.is_set():
                        break
                    self.stroke_slider.value = round(float(s), 1)
                    time.sleep(seconds / 60)
            finally:
                self._play_stop = None
                self.play_button.label = "Play"

        threading.Thread(target=loop, daemon=True, name="linkage-view-play").start()

    def undo(self) -> bool:
        """Undo the last edit; False if there is none."""
        with self.lock:
            done = self.state.undo()
            if not done:
                self.state.error = "nothing to undo"
            self.push()
            return done

    def reset(self) -> None:
        """Go back to the bike as loaded."""
        with self.lock:
            self.state.reset()
            self.push()

    def show_save_as_target(self) -> Path | None:
        """Show where Save as would write the typed name (resolved by the server), or why it would not."""
        try:
            target = self.state.save_as_target(self.save_as_path.value)
        except LinkageError as exc:
            self.save_as_where.content = f"→ {exc}"
            return None
        self.save_as_where.content = f"→ `{target}`"
        return target

    def save(self, path: str | None = None) -> Path | None:
        """Save (or Save as ``path``, a name under the save folder); errors go to the status line, files stay intact."""
        with self.lock:
            try:
                written = self.state.save(None if path is None else str(path))
            except LinkageError as exc:
                self.state.error = f"not saved: {exc}"
                self.push(plots=False)
                return None
            self.state.error = None
            if self.save_button is not None:
                self.save_button.disabled = self.reload_button.disabled = False
            self.push(plots=False, message=f"Saved `{written}`.")
            return written

    def reload(self) -> bool:
        """Read the Save file again from disk (the edits are dropped)."""
        with self.lock:
            try:
                self.state.reload()
            except LinkageError as exc:
                self.state.error = f"not reloaded: {exc}"
                self.push()
                return False
            self.push(message=f"Reloaded `{self.state.save_path}`.")
            return True

    # ------------------------------------------------------------------ push
    def push(self, *, dragging: str | None = None, plots: bool = True, message: str | None = None) -> None:
        """Push the state to the scene, the plots, the read-out and the status line."""
        with self.lock:
            st = self.state
            self.scene.update(st, dragging=dragging or self._dragging)
            try:
                self.push_torque_map()
            except (LinkageError, ValueError, KeyError, FloatingPointError) as exc:
                # the heatmap's own failure: shown there, every other update still happens
                self.scene.show_torque_map(None)
                self.torque_map = None
                self.torque_bar.visible = self.torque_scale.visible = False
                self.torque_readout.content = f"**No heatmap:** {exc}"
            if plots:
                for handle, data in zip(self.plots, plot_data(st.analysis, st.original_analysis, self._marks())):
                    self.show_plot(handle, data)
            _put(self.readout, "content", readout_markdown(st))
            self._syncing = True
            try:
                for i, name in enumerate(st.bike.point_names):
                    value = (round(float(st.bike.coords[i, 0]), 2), round(float(st.bike.coords[i, 1]), 2))
                    if self.point_inputs[name].value != value:
                        self.point_inputs[name].value = value  # type: ignore[misc]  # settable at run time
            finally:
                self._syncing = False
            warnings = st.warnings()
            _put(self.warnings_md, "content", "  \n".join(["**Warning:** " + w for w in warnings]))
            if not warnings and not st.error and self._dragging is None:
                _put(self.back_button, "visible", False)
            if st.error:
                _put(self.status, "content", f"**Refused:** {st.error}  \n(last valid geometry kept)")
            elif message:
                _put(self.status, "content", message)
            else:
                moved = st.moved_points
                _put(self.status, "content", f"Moved: {', '.join(moved)}." if moved
                     else "Drag a pivot, shock eye or axle gizmo.")
            #: What the scene handles now show: (stroke, revision) of the last push.
            self.shown = (st.pose.stroke, st.revision)

    @staticmethod
    def show_plot(handle, data) -> None:
        """Send one plot its data, and its scales and axes when they change (each change redraws it)."""
        scales = plot_scales(data, keep=handle.scales)
        if scales != handle.scales:
            handle.scales = scales
            handle.axes = plot_axes(scales)
        handle.data = data

    def push_torque_map(self):
        """Recompute and draw the pivot-torque heatmap when it is switched on; returns it (or None)."""
        with self.lock:
            if not self.torque_box.value:
                self.scene.show_torque_map(None)
                self.torque_readout.content = ""
                self.torque_bar.visible = self.torque_scale.visible = False
                self.torque_map = None
                return None
            name = self.torque_point.value
            result = self.state.torque_map(name)
            self.scene.show_torque_map(result)
            here = result.torque[result.torque.shape[0] // 2, result.torque.shape[1] // 2]
            self.torque_readout.content = (f"M at `{name}`: **{here:.1f} N·m** "
                                           f"(range {np.nanmin(result.torque):.0f} to "
                                           f"{np.nanmax(result.torque):.0f} N·m over ±150 mm)")
            span = float(np.nanmax(np.abs(result.torque))) if np.any(np.isfinite(result.torque)) else 0.0
            self.torque_scale.content = (f"<div style='display:flex;justify-content:space-between'><span>"
                                         f"−{span:.0f} N·m</span><span>0</span><span>+{span:.0f} N·m</span></div>"
                                         "blue extends, red compresses; black line: M = 0")
            self.torque_bar.visible = self.torque_scale.visible = True
            self.torque_map = result
            return result

    def stop(self) -> None:
        """Stop the animation and the server."""
        if self._play_stop is not None:
            self._play_stop.set()
        self.server.stop()


def _save_as_default(bike) -> str:
    src = bike.source
    return "bike_edited.toml" if src is None else f"{src.stem}_edited.toml"


def run(bike, *, host: str = "127.0.0.1", port: int = 8080, block: bool = True, steps: int = 201,
        read_only: bool = False, save_dir=None, photo=None, fork: str | None = None) -> ViewerApp:
    """Serve the viewer for ``bike`` and print its address; with ``block``, until Ctrl-C."""
    import sys

    from .guard import is_loopback

    app = ViewerApp(bike, host=host, port=port, steps=steps, read_only=read_only, save_dir=save_dir, photo=photo,
                    fork=fork)
    if not is_loopback(host):
        what = "see the bike" if read_only else f"edit it and save .toml files under {app.state.save_dir}"
        print(f"linkage view: warning: --host {host} is reachable from other machines: anyone who has the "
              f"URL (it holds the access token) can {what}; the traffic is not encrypted "
              f"(use --read-only, or keep the default 127.0.0.1)", file=sys.stderr, flush=True)
    print(f"linkage view: {bike.name} at {app.url} (Ctrl-C to stop)", flush=True)
    if block:
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            pass
        finally:
            app.stop()
    return app


def main(argv=None) -> int:
    """``python -m linkage.viewer.app [BIKE.toml]`` (same as ``linkage view``)."""
    from ..cli import main as cli_main

    return cli_main(["view", *(argv or [])])
