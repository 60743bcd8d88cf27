"""The viser application of ``linkage view``: GUI wiring around :class:`EditorState`.

Every GUI and scene handle is created at server level, so every browser tab
shows the same bike and stays in step.  Callbacks only translate events into
:class:`~linkage.viewer.state.EditorState` calls and push the result to the
handles (:meth:`ViewerApp.push`); the library does all the computing.  The
panels are built in :mod:`linkage.viewer.panels` (what they show:
:mod:`linkage.viewer.readout`), photo tracing is :mod:`linkage.viewer.tracing`.
"""

from __future__ import annotations

import contextlib
import io
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..cli import main as cli_main
from ..errors import LinkageError, UsageError
from .forces import attach
from .guard import AccessGate, InputGate, PortError, check_port, gated_serve, is_loopback
from .numbers import parse_number
from .page import COMMIT
from .panels import CURVES_WIDTH, LEGEND_PX, PANEL_WIDTH, Panels, curves_width, header_markdown, plot_height
from .readout import PLOTS, plot_axes, plot_data, plot_scales, readout_markdown
from .scene import SCALE, BikeScene, camera_for
from .state import EditorState
from .tracing import PhotoTracing

__all__ = ["ViewerApp", "PLOTS", "run", "main"]


#: A typed field not committed by the page (Enter or leaving it) is applied after this many idle seconds.
FIELD_IDLE_S = 4.0
#: A click on the drawing selects the nearest point within this many CSS px.
SELECT_PX = 60.0
#: A fine drag (Shift, or the checkbox) moves a point by this fraction of the mouse's motion.
FINE = 0.1
#: Seconds the pushing thread yields after sending the panels' update, so that it leaves alone.
SEND_S = 0.002


def _mm_per_px(client) -> float:
    """mm of the bike's plane per CSS px in ``client``'s side-on view (inf when unknown)."""
    try:
        cam = client.camera
        dist = abs(float(cam.position[2]) - float(cam.look_at[2]))
        h = float(cam.image_height)
        return 2.0 * dist * float(np.tan(cam.fov / 2.0)) / SCALE / h if h > 0 else float("inf")
    except (AttributeError, TypeError, ValueError):
        return float("inf")


def _put(handle, attr: str, value) -> None:
    """Set a GUI property only when it changes (each change is a message to every tab)."""
    if getattr(handle, attr) != value:
        setattr(handle, attr, value)


class ViewerApp(Panels, PhotoTracing):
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
    compare : Bike, optional
        A second bike shown read-only beside the edited one: its curves in the
        plots (labelled by its file name) and its bodies drawn faint.
    """

    def __init__(self, bike, *, host: str = "127.0.0.1", port: int = 8080, steps: int = 201,
                 verbose: bool = False, read_only: bool = False, save_dir=None, photo=None,
                 fork: str | None = None, compare=None):
        import viser

        self.state = EditorState(bike, steps=steps, read_only=read_only, save_dir=save_dir, fork=fork, compare=compare)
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
        #: The positions the current drag last solved (an end at one of them is not solved again).
        self._solved: dict[str, tuple] = {}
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
        # a flat drawing: no environment map and no shadow maps (with software WebGL each drawn frame
        # cost about 4x as much with them, and every update waits for frames)
        self.server.scene.configure_environment_map(None)
        self.server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        self.scene = BikeScene(self.server.scene, self.state)
        self.photo_image: Any = None
        self._click_mode: tuple | None = None
        self._click_hooked = False
        #: The point whose handle is shown (a click on the drawing selects the nearest point).
        self.selected: str | None = None
        self._drag_origin: np.ndarray | None = None
        #: Refusals and warnings on show: ``{point or None: [(title, text), ...]}``, until the design changes.
        self.notes: dict[str | None, list[tuple[str, str]]] = {}
        self._toasts: list = []
        self._warned: set = set()
        self._note_revision = -1
        self._error_point: str | None = None
        self._field_timers: dict[str, threading.Timer] = {}
        self._sizes: dict[int, tuple[int, int]] = {}
        self._camera_set: dict[int, float] = {}
        self.curves_width = CURVES_WIDTH
        #: Called as ``hook(app)`` at the end of every :meth:`push`, under the lock: the seam for
        #: extra drawings of the shown state (a module adds its hook; it reads ``app.state``).
        self.push_hooks: list = []
        self._build_gui()
        self._load_initial_photo(photo)
        for name, handle in self.scene.controls.items():
            self._wire_control(name, handle)
        self._hook_clicks()
        self.server.on_client_connect(self._on_connect)
        attach(self)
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
        ``"update"`` re-solves, ``"end"`` re-solves (unless the last update
        already solved this very position) and snaps the gizmo to the solved
        point.  Updates arriving while one is being solved are coalesced:
        only the latest position is solved.  Returns the error of the last
        solve (None when it was accepted, or when coalesced).
        """
        xy = (float(position[0]) / SCALE, float(position[1]) / SCALE)
        if phase == "start":
            with self.lock:
                self.state.begin_edit()
                self._dragging = name
                self._drag_origin = np.asarray(xy, dtype=float)
                self._solved = {}
            return None
        if self._drag_origin is not None and self.fine_box.value:  # fine drag: a tenth of the mouse's motion
            xy = tuple(self._drag_origin + FINE * (np.asarray(xy, dtype=float) - self._drag_origin))
        error = None
        with self._pending_lock:
            if phase == "end" and not self._busy and not self._pending and self._solved.get(name) == xy:
                error = self.state.error  # released where the last update was solved: nothing new to solve
            else:
                self._pending[name] = xy
                if self._busy:
                    if phase != "end":
                        return None
                self._busy = True
        try:
            while self._busy:
                with self._pending_lock:
                    if not self._pending:
                        self._busy = False
                        break
                    moved = dict(self._pending)
                    self._pending.clear()
                with self.lock:
                    error = self.move_points(moved, dragging=None if phase == "end" else name)
                    self._solved.update(moved)
        except BaseException:
            with self._pending_lock:
                self._busy = False
            raise
        if phase == "end":
            with self.lock:
                self.state.end_edit()
                self._dragging = None
                self._drag_origin = None
                self._error_point = name
                self._offer_back(error)
                self.push()  # snap the gizmo onto the solved point
        return error

    def _field_changed(self, name: str, event) -> None:
        """A typed field's text changed in a page: applied when the page commits it (Enter, or leaving the field).

        A field left uncommitted for :data:`FIELD_IDLE_S` is applied too (a page without the page script).
        """
        if event.client is None or self._syncing:
            return  # the server's own update of the field
        old = self._field_timers.pop(name, None)
        if old is not None:
            old.cancel()
        if str(event.target.value).endswith(COMMIT):
            self._typed_fields(name)
            return
        timer = threading.Timer(FIELD_IDLE_S, self._typed_fields, args=(name,))
        timer.daemon = True
        self._field_timers[name] = timer
        timer.start()

    def _typed_fields(self, name: str, *, texts: tuple[str, str] | None = None) -> str | None:
        """A point's typed x and y (text): parsed, then moved exactly as a drag moves it (one undo step).

        Text that is not a finite number is refused, and the fields show the
        point's coordinates again; so does a move the library refuses.
        Returns the refusal, or None.
        """
        with self.lock:
            timer = self._field_timers.pop(name, None)
            if timer is not None:
                timer.cancel()
            field = self.point_inputs[name]
            if texts is None:
                texts = (field.x.value, field.y.value)
            try:
                xy = tuple(parse_number(str(t).replace(COMMIT, ""), what=f"{name} {axis}")
                           for t, axis in zip(texts, "xy"))
            except LinkageError as exc:
                refusal = str(exc)
                self.state.error, self._error_point = refusal, name
                self._warned.discard(("Refused", refusal))  # the same mistake twice is told twice
                self.push(plots=False)
                self.state.error = None
                return refusal
            if tuple(float(v) for v in self.state.bike.point(name)) == xy:
                self.push(plots=False)
                return None
            if self.state.warnings() == []:
                self.state.last_sane = self.state.bike
            self.select(name)
            self._error_point = name
            error = self.move_points({name: xy}, shown=False)
            self._offer_back(error)
            self.push()
            return error

    # ------------------------------------------------------------ workspace
    def select(self, name: str | None) -> None:
        """Show the handle of point ``name`` (None: no handle), and its label."""
        with self.lock:
            if name is not None and name not in self.state.bike.point_names:
                raise UsageError(f"unknown point {name!r}")
            self.selected = name
            self.scene.select(None if self._click_mode is not None else name)

    def nearest_point(self, xy_mm, *, within_mm: float = float("inf")) -> str | None:
        """The point shown nearest ``xy_mm`` (at the shown stroke), if it is within ``within_mm``."""
        pts = self.state.pose.points
        d = np.hypot(*(pts - np.asarray(xy_mm, dtype=float)).T)
        k = int(np.argmin(d))
        return self.state.bike.point_names[k] if d[k] <= within_mm else None

    def _hook_clicks(self) -> None:
        """One scene click handler: a photo click while tracing, else the selection of the nearest point."""
        self._click_hooked = True

        @self.server.scene.on_click()
        def _(event) -> None:
            o, d = np.asarray(event.ray_origin, float), np.asarray(event.ray_direction, float)
            if abs(d[2]) < 1e-12:
                return
            xy = (o - o[2] / d[2] * d)[:2] / SCALE
            if self._click_mode is not None:
                self.photo_click(xy)
                return
            within = SELECT_PX * _mm_per_px(event.client)
            with self.lock:
                self.select(self.nearest_point(xy, within_mm=within))

    def _on_connect(self, client) -> None:
        @client.camera.on_update
        def _(_camera) -> None:
            self._camera_moved(client)

    def _camera_moved(self, client) -> None:
        """Refit the bike when a page's view changes size (a window resized, a panel collapsed).

        The page script keeps the view side-on (see :mod:`linkage.viewer.page`).
        """
        cam = client.camera
        size = (int(cam.image_width), int(cam.image_height))
        if size[0] <= 0 or size[1] <= 0:
            return
        if self._sizes.get(client.client_id) != size:
            self._sizes[client.client_id] = size
            self.fit_client(client)
            self._size_plots(size)
            return

    def _set_camera(self, client, centre, dist: float) -> None:
        """Look side-on at ``centre`` (scene units) from ``dist`` away."""
        self._camera_set[client.client_id] = time.monotonic()
        cam = client.camera
        with client.atomic():
            cam.up_direction = (0.0, 1.0, 0.0)
            cam.look_at = (float(centre[0]), float(centre[1]), 0.0)
            cam.position = (float(centre[0]), float(centre[1]), float(dist))

    def fit_client(self, client) -> None:
        """Frame the whole bike, side-on, in one page's view (the canvas between its side panels)."""
        cam = client.camera
        w, h = max(int(cam.image_width), 1), max(int(cam.image_height), 1)
        frame = camera_for(self.state.bike, aspect=w / h, fov_deg=float(np.degrees(cam.fov)))
        x, y, z = frame["position"]
        self._set_camera(client, (x, y), z)

    def fit_view(self) -> None:
        """The Fit button: every page frames the whole bike."""
        for client in self.server.get_clients().values():
            self.fit_client(client)

    def _size_plots(self, size: tuple[int, int]) -> None:
        """Plots as tall as four fit in the page's height, the curves panel wider on a wide page."""
        legend = LEGEND_PX if self.state.compare is not None else 0  # the compared bike's legend line
        height, width = plot_height(size[1] - legend), curves_width(size[0])
        with self.lock:
            for handle in self.plots:
                _put(handle, "height", height)
            if width != self.curves_width:
                self.curves_width = width
                self.curves_panel.set_width(width)

    def tell(self, text: str, *, point: str | None = None, colour: str = "red", title: str = "Refused") -> None:
        """Show ``text`` next to ``point``'s field and handle, and as a toast in every page."""
        with self.lock:
            self.notes.setdefault(point, []).append((title, text))
            for client in self.server.get_clients().values():
                with contextlib.suppress(Exception):  # a page that is going
                    self._toasts.append(client.add_notification(title, text, color=colour,  # type: ignore[call-overload]
                                                                with_close_button=True, auto_close_seconds=None))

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

    def _marks(self) -> dict:
        """Curve values at sag and at the shown stroke, for the plots' cursor dots (see :data:`MARKS`)."""
        return {"sag": self.state.analysis.at_sag, "shown": self.state.pose.values}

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
            self.show_photo_of_state()
            self.push()
            return done

    def reset(self) -> None:
        """Go back to the bike as loaded."""
        with self.lock:
            self.state.reset()
            self.show_photo_of_state()
            self.push()

    def show_save_as_target(self) -> Path | None:
        """Show where Save as would write the typed name (resolved by the server), or why it would not."""
        self._ask_replace(None)
        try:
            target = self.state.save_as_target(self.save_as_path.value)
        except LinkageError as exc:
            self.save_as_where.content = f"→ {exc}"
            return None
        exists = " (it exists: Save as asks before replacing it)" if target.exists() else ""
        self.save_as_where.content = f"→ `{target}`{exists}"
        return target

    def save(self, path: str | None = None, *, replace: bool = False) -> Path | None:
        """Save (or Save as ``path``, a name under the save folder); errors go to the status line, files stay intact.

        Save as an existing file other than the one being edited asks first:
        nothing is written, and the "Replace it" button (``replace=True``) writes it.
        """
        with self.lock:
            self._ask_replace(None)
            try:
                if path is not None and not replace:
                    target = self.state.save_as_target(str(path))
                    if target.exists() and target != (self.state.save_path and Path(self.state.save_path).resolve()):
                        self._ask_replace(target)
                        return None
                written = self.state.save(None if path is None else str(path))
            except LinkageError as exc:
                self.state.error = f"not saved: {exc}"
                self.push(plots=False)
                return None
            self.state.error = None
            if self.save_button is not None:
                self.save_button.disabled = self.reload_button.disabled = False
            _put(self.header, "content", header_markdown(self.state.bike.name, self.state.save_path or written))
            self.push(plots=False, message=f"Saved `{written}`.")
            return written

    def _ask_replace(self, target: Path | None) -> None:
        """Ask whether to replace ``target`` (None: stop asking)."""
        if self.save_as_button is None:
            return
        asking = target is not None
        if target is not None:
            self.save_as_where.content = f"**`{target.name}` already exists** in `{target.parent}`: replace it?"
            _put(self.status, "content", f"**Not saved yet:** `{target}` already exists: replace it, or keep it "
                                         "and type another name.")
        _put(self.replace_button, "visible", asking)
        _put(self.cancel_replace_button, "visible", asking)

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
        """Push the state to the plots, the read-out and the status line, then to the scene.

        The panels go first, as one websocket message: a page applies a batch
        of panel updates at once, while a batch with scene updates waits for
        the next drawn frame.  The scene follows, then is sent at once.
        """
        with self.lock:
            st = self.state
            with self.server.atomic():
                self._push_panels(plots=plots, message=message)
            self._send_now()
            self.scene.update(st, dragging=dragging or self._dragging)
            try:
                self.push_torque_map()
            except (LinkageError, ValueError, KeyError, FloatingPointError) as exc:
                # the heatmap's own failure: shown there, every other update still happens
                self.scene.show_torque_map(None)
                self.torque_map = None
                self.torque_bar.visible = self.torque_scale.visible = False
                self.torque_readout.content = f"**No heatmap:** {exc}"
            for hook in self.push_hooks:  # extra drawings (for example pivot force arrows)
                hook(self)
            self.server.flush()
            #: What the scene handles now show: (stroke, revision) of the last push.
            self.shown = (st.pose.stroke, st.revision)

    def _send_now(self) -> None:
        """Send the queued messages now, as one websocket message, before any queued later joins them."""
        self.server.flush()
        time.sleep(SEND_S)  # the server's event loop takes the window (it needs the GIL)

    def _push_panels(self, *, plots: bool, message: str | None) -> None:
        """The panels' part of :meth:`push`: plots, read-out, typed fields, warnings, notes, status."""
        with self.lock:
            st = self.state
            if plots:
                for handle, data in zip(self.plots, plot_data(st.analysis, st.original_analysis, self._marks(),
                                                              compare=st.compare_analysis)):
                    self.show_plot(handle, data)
            _put(self.readout, "content", readout_markdown(st))
            self._syncing = True
            try:
                for i, name in enumerate(st.bike.point_names):
                    if name not in self._field_timers:  # a field being typed in keeps its text
                        self.point_inputs[name].show(st.bike.coords[i])
            finally:
                self._syncing = False
            warnings = st.warnings()
            _put(self.warnings_md, "content", "  \n".join(["**Warning:** " + w for w in warnings]))
            if not warnings and not st.error and self._dragging is None:
                _put(self.back_button, "visible", False)
            self._show_notes(warnings)
            if st.error:
                _put(self.status, "content", f"**Refused:** {st.error}  \n(last valid geometry kept)")
            elif message:
                _put(self.status, "content", message)
            else:
                moved = st.moved_points
                _put(self.status, "content", f"Moved: {', '.join(moved)}." if moved
                     else "Click a point to select it, then drag its arrows (Shift: fine).")

    def _show_notes(self, warnings: list[str]) -> None:
        """Refusals and warnings next to the field and the handle of the point concerned, and as toasts.

        They stay until the design changes (its revision): then every note and toast goes.
        """
        st = self.state
        if st.revision != self._note_revision:
            self._note_revision = st.revision
            self.notes, self._warned = {}, set()
            for toast in self._toasts:
                with contextlib.suppress(Exception):  # a page that has gone
                    toast.remove()
            self._toasts = []
        if st.error and self._dragging is None and ("Refused", st.error) not in self._warned:
            self._warned.add(("Refused", st.error))
            self.tell(f"{st.error} (last valid geometry kept)", point=self._error_point or self.selected)
        if self._dragging is None:
            for w in warnings:
                if ("Warning", w) not in self._warned:
                    self._warned.add(("Warning", w))
                    self.tell(w, point=self._error_point or self.selected, colour="orange", title="Warning")
        for name, field in self.point_inputs.items():
            texts = self.notes.get(name, [])
            field.tell("  \n".join(f"**{title}:** {t}" for title, t in texts) if texts else None)
        near = self.selected if self.selected in self.notes else next((k for k in self.notes if k), None)
        self.scene.show_note(near, "; ".join(f"{title}: {t}" for title, t in self.notes[near]) if near else None,
                             st)

    @staticmethod
    def show_plot(handle, data) -> None:
        """Send one plot its data, scales and axes, each only when it changes (each change redraws it)."""
        scales = plot_scales(data, keep=handle.scales)
        if scales != handle.scales:
            handle.scales = scales
            handle.axes = plot_axes(scales)
        old = handle.data
        if len(old) != len(data) or not all(np.array_equal(a, b, equal_nan=True) for a, b in zip(old, data)):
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


def run(bike, *, host: str = "127.0.0.1", port: int = 8080, block: bool = True, steps: int = 201,
        read_only: bool = False, save_dir=None, photo=None, fork: str | None = None, compare=None) -> ViewerApp:
    """Serve the viewer for ``bike`` and print its address; with ``block``, until Ctrl-C."""
    app = ViewerApp(bike, host=host, port=port, steps=steps, read_only=read_only, save_dir=save_dir, photo=photo,
                    fork=fork, compare=compare)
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
    return cli_main(["view", *(argv or [])])
