"""The viser application of ``linkage view``: GUI wiring around :class:`EditorState`.

Every GUI and scene handle is created at server level, so every browser tab
shows the same bike and stays in step.  Callbacks only translate events into
:class:`~linkage.viewer.state.EditorState` calls and push the result to the
handles (:meth:`ViewerApp.push`); the library does all the computing.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import LinkageError
from .scene import SCALE, BikeScene, camera_for
from .state import EditorState

__all__ = ["ViewerApp", "PLOTS", "run", "main"]

#: The plots: title, then (curve name, label, colour) per series, all against wheel travel.
PLOTS = (
    ("Leverage ratio", (("leverage_ratio", "leverage ratio", "#d62728"),)),
    ("Anti-squat / anti-rise (%)", (("anti_squat", "anti-squat", "#1f77b4"),
                                    ("anti_rise", "anti-rise", "#ff7f0e"))),
    ("Chain growth (mm)", (("chain_growth", "chain growth", "#2ca02c"),)),
    ("Pedal kickback (deg)", (("pedal_kickback", "kickback", "#9467bd"),)),
)

_FAINT = "rgba(0, 0, 0, 0.28)"
#: Width (CSS px) of the control panel (docked right) and the curves panel (docked left).
PANEL_WIDTH = 400
#: Height (CSS px) of each plot.
PLOT_HEIGHT = 190


def plot_data(analysis, original) -> list[tuple[np.ndarray, ...]]:
    """uPlot data for :data:`PLOTS`: x = the edited design's wheel travel (mm).

    Each plot holds, per curve, the edited design's values (exactly the
    library's samples) and the loaded design's curve at the same travel
    (NaN outside its range).  Samples are sorted by travel, as uPlot needs.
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
        out.append(tuple(np.asarray(a, dtype=float) for a in arrays))
    return out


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
                 verbose: bool = False, fork: str | None = None):
        import viser

        self.state = EditorState(bike, steps=steps, fork=fork)
        if port == 0:
            port = _free_port(host)
        self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        self.host, self.port = host, self.server.get_port()
        self.lock = self.state.lock
        self._pending: dict[str, tuple] = {}
        self._pending_lock = threading.Lock()
        self._busy = False
        self._dragging: str | None = None
        self._play_stop: threading.Event | None = None
        self.torque_map = None
        self.last_push_ms = 0.0
        cam = camera_for(bike)
        self.camera = cam
        ic = self.server.initial_camera
        ic.position, ic.look_at, ic.up, ic.fov = cam["position"], cam["look_at"], cam["up"], cam["fov"]
        ic.near, ic.far = 0.01, 100.0
        self.server.gui.configure_theme(control_width="large", show_share_button=False)
        self.server.gui.main_panel.dock_right()
        self.server.gui.main_panel.set_width(PANEL_WIDTH)
        self.scene = BikeScene(self.server.scene, self.state)
        self._build_gui()
        for name, handle in self.scene.controls.items():
            self._wire_control(name, handle)
        self.push()

    @property
    def url(self) -> str:
        """The address the server listens on."""
        return f"http://{self.host}:{self.port}"

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui, st = self.server.gui, self.state
        bike = st.bike
        src = f" · `{bike.source.name}`" if bike.source else ""
        gui.add_markdown(f"**{bike.name}**{src}")
        self.status = gui.add_markdown("Drag a pivot, shock eye or axle gizmo.")
        with gui.add_folder("Travel"):
            self.stroke_slider = gui.add_slider("Shock stroke (mm)", 0.0, float(bike.shock.stroke), 0.1,
                                                round(st.stroke, 1))
            self.play_button = gui.add_button("Play")
            self.sag_slider = gui.add_slider("Sag (%)", 5.0, 60.0, 1.0, round(100 * st.sag))
        with gui.add_folder("Values"):
            self.readout = gui.add_markdown("")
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
        with gui.add_folder("Edit"):
            self.undo_button = gui.add_button("Undo")
            self.reset_button = gui.add_button("Reset")
            self.save_button = gui.add_button("Save", disabled=st.save_path is None)
            self.save_as_path = gui.add_text("Save as path", _save_as_default(bike))
            self.save_as_button = gui.add_button("Save as")
        self.plots = []
        self.curves_panel = gui.add_panel()
        with self.curves_panel.add_tab("Curves vs wheel travel (mm)"):
            for (title, series), data in zip(PLOTS, plot_data(st.analysis, st.original_analysis)):
                cfg: list[Any] = [{"label": "wheel travel (mm)"}]
                cfg += [{"label": label, "stroke": colour, "width": 2} for _, label, colour in series]
                cfg += [{"label": f"{label} (loaded)", "stroke": _FAINT, "width": 1.5, "dash": (6, 4)}
                        for _, label, _ in series]
                self.plots.append(gui.add_uplot(
                    data, tuple(cfg), title=title, height=PLOT_HEIGHT, legend={"show": len(series) > 1},
                    scales={"x": {"time": False, "auto": True}, "y": {"auto": True}},
                    axes=({"label": "wheel travel (mm)", "size": 36, "labelSize": 18}, {"size": 48})))
        self.curves_panel.dock_left()
        self.curves_panel.set_width(PANEL_WIDTH)

        self.stroke_slider.on_update(lambda _e: self.set_stroke(self.stroke_slider.value))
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
        self.undo_button.on_click(lambda _e: self.undo())  # type: ignore[type-var]  # result unused
        self.reset_button.on_click(lambda _e: self.reset())
        self.save_button.on_click(lambda _e: self.save())  # type: ignore[type-var]  # result unused
        self.save_as_button.on_click(lambda _e: self.save(self.save_as_path.value))  # type: ignore[type-var]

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
                self.push()  # snap the gizmo onto the solved point
        return error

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
            self.push(plots=False)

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

    def save(self, path: str | Path | None = None) -> Path | None:
        """Save (or Save as ``path``); errors go to the status line, the file stays intact."""
        with self.lock:
            try:
                if path is not None and not str(path).strip():
                    raise LinkageError("Save as: type a file path first")
                written = self.state.save(Path(str(path).strip()) if path is not None else None)
            except LinkageError as exc:
                self.state.error = f"not saved: {exc}"
                self.push(plots=False)
                return None
            self.state.error = None
            self.save_button.disabled = False
            self.push(plots=False, message=f"Saved `{written}`.")
            return written

    # ------------------------------------------------------------------ push
    def push(self, *, dragging: str | None = None, plots: bool = True, message: str | None = None) -> None:
        """Push the state to the scene, the plots, the read-out and the status line."""
        with self.lock:
            st = self.state
            self.scene.update(st, dragging=dragging or self._dragging)
            self.push_torque_map()
            if plots:
                for handle, data in zip(self.plots, plot_data(st.analysis, st.original_analysis)):
                    handle.data = data
            self.readout.content = readout_markdown(st)
            if st.error:
                self.status.content = f"**Refused:** {st.error}  \n(last valid geometry kept)"
            elif message:
                self.status.content = message
            else:
                moved = st.moved_points
                self.status.content = (f"Moved: {', '.join(moved)}." if moved
                                       else "Drag a pivot, shock eye or axle gizmo.")

    def push_torque_map(self):
        """Recompute and draw the pivot-torque heatmap when it is switched on; returns it (or None)."""
        with self.lock:
            if not self.torque_box.value:
                self.scene.show_torque_map(None)
                self.torque_readout.content = ""
                self.torque_map = None
                return None
            name = self.torque_point.value
            result = self.state.torque_map(name)
            self.scene.show_torque_map(result)
            here = result.torque[result.torque.shape[0] // 2, result.torque.shape[1] // 2]
            self.torque_readout.content = (f"M at `{name}`: **{here:.1f} N·m** "
                                           f"(range {np.nanmin(result.torque):.0f} to "
                                           f"{np.nanmax(result.torque):.0f} N·m over ±150 mm)")
            self.torque_map = result
            return result

    def stop(self) -> None:
        """Stop the animation and the server."""
        if self._play_stop is not None:
            self._play_stop.set()
        self.server.stop()


def _save_as_default(bike) -> str:
    from .tomlsave import is_bundled

    src = bike.source
    if src is None:
        return "bike_edited.toml"
    folder = Path.cwd() if is_bundled(src) else src.parent
    return str(folder / f"{src.stem}_edited.toml")


def _free_port(host: str) -> int:
    import socket

    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def run(bike, *, host: str = "127.0.0.1", port: int = 8080, block: bool = True, steps: int = 201,
        fork: str | None = None) -> ViewerApp:
    """Serve the viewer for ``bike`` and print its address; with ``block``, until Ctrl-C."""
    app = ViewerApp(bike, host=host, port=port, steps=steps, fork=fork)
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
