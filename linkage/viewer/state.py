"""The viewer's editing model: a bike being edited, with undo, reset and save.

Pure Python and numpy, no viser: every kinematic number comes from the
library (:func:`linkage.analyze`, :func:`linkage.kinematics.solver.solve`,
:func:`linkage.curves.rear_curves`, :mod:`linkage.anti_squat`); this module only decides
which bike is current and keeps the last valid one when an edit fails.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import Analysis, analyze, curves_from_solution
from ..anti_squat import anti_squat_construction
from ..bike import Bike
from ..chain import ChainLine
from ..routing import Run
from ..errors import LinkageError, UsageError
from ..geometry import compressed_front_axle, fork_mode
from ..kinematics.solver import solve

__all__ = ["Pose", "EditorState", "SNAP"]

#: Moved coordinates are rounded to this many decimals of a mm (0.01 mm), so
#: a saved file holds exactly the geometry that was analysed.
SNAP = 2


@dataclass(frozen=True)
class Pose:
    """The bike at one shock stroke, everything the scene draws.

    Attributes
    ----------
    stroke : float
        Shock stroke (mm).
    points : ndarray, shape (n, 2)
        Point positions (mm), in ``bike.point_names`` order.
    values : dict
        Every curve's value at this stroke (see :class:`~linkage.analysis.Curves`).
    chain : ChainLine or Run
        Upper chain run (arrays of shape (2,) / scalars); a
        :class:`~linkage.routing.Run` through the idlers of a routed drivetrain.
    r_ring, r_cog : float
        Sprocket pitch radii (mm).
    rear_contact, front_contact, ground_along : ndarray, shape (2,)
        Ground line through the contact patches (mm) and its direction.
    ic : ndarray, shape (2,)
        Instant centre of the axle body (NaN at infinity).
    squat_point : ndarray, shape (2,)
        Anti-squat construction point: chain line meets line axle-IC.
    squat_end : ndarray, shape (2,)
        Where the anti-squat line (from the rear contact through
        ``squat_point``) is over the front contact patch: its height there
        is ``anti_squat / 100 * h_cg``.
    front_axle : ndarray, shape (2,), optional
        The front axle at the fork's compression (the drawn one in ``points``
        is at top-out).
    """

    stroke: float
    points: np.ndarray
    values: dict
    chain: ChainLine | Run
    r_ring: float
    r_cog: float
    rear_contact: np.ndarray
    front_contact: np.ndarray
    ground_along: np.ndarray
    ground_normal: np.ndarray
    ic: np.ndarray
    squat_point: np.ndarray
    squat_end: np.ndarray
    front_axle: np.ndarray | None = None


class EditorState:
    """A bike being edited in the viewer.

    Parameters
    ----------
    bike : Bike
        The design as loaded (kept for reset and for the faint reference curves).
    steps : int
        Stroke samples of every analysis.
    gear : str or (int, int), optional
    attitude : {"level", "pitch"}

    Attributes
    ----------
    original, bike : Bike
        As loaded / as edited (always a bike that assembles over the stroke).
    analysis, original_analysis : Analysis
        Of ``bike`` / ``original`` with the current gear, attitude and sag.
    error : str or None
        Why the last edit was refused (the library's one-line message).
    """

    def __init__(self, bike: Bike, *, steps: int = 201, gear=None, attitude: str = "level", fork: str | None = None,
                 save_dir: str | Path | None = None, read_only: bool = False):
        self.lock = threading.RLock()
        self.steps = int(steps)
        self.original = bike
        self.bike = bike
        self.gear = bike.gear(gear)
        self.attitude = attitude
        self.fork = fork_mode(bike, fork)
        self.sag = float(bike.shock.sag)
        self.stroke = float(np.clip(_drawn_stroke(bike), 0.0, bike.shock.stroke))
        self.error: str | None = None
        self.undo_stack: list[Bike] = []
        self._group_open = False
        self._group_pushed = False
        self.analysis = self._analyze(bike)  # raises if the loaded bike does not assemble
        self.original_analysis = self.analysis
        self.pose = self._pose(bike, self.analysis)
        self.revision = 0  # bumped on every accepted change
        #: True when the file gives no ``[shock] eye_to_eye``: the top-out
        #: length is then the drawn one, and follows a moved shock eye.
        self.eye_to_eye_from_drawing = not bike.shock.eye_to_eye_given
        self._drag_ref: tuple | None = None
        #: Moved and typed coordinates snap to this grid (mm; None: 0.01 mm only).
        self.snap: float | None = None
        #: The last design without :meth:`warnings` (the loaded one, then the start of each drag).
        self.last_sane: Bike = bike
        self._warnings: tuple[int, list[str]] | None = None
        from .tomlsave import is_bundled, text_hash

        src = bike.source
        #: Where Save writes (None for a bundled example: only Save as).
        self.save_path: Path | None = Path(src) if src is not None and not is_bundled(src) else None
        #: Nothing is written (``--read-only``).
        self.read_only = bool(read_only)
        #: The folder Save as writes under: ``save_dir``, else the loaded file's
        #: folder, else (a bundled example) the current folder.
        if save_dir is not None:
            self.save_dir = Path(save_dir).resolve()
        elif src is not None and not is_bundled(src):
            self.save_dir = Path(src).resolve().parent
        else:
            self.save_dir = Path.cwd().resolve()
        if not self.save_dir.is_dir():
            raise UsageError(f"--save-dir {save_dir}: no such folder")
        #: The traced photo (:class:`~linkage.viewer.photo.Photo`), written to ``[photo]`` on save.
        self.photo: Any = None
        #: The text Save edits (as loaded or last saved) and its hash on disk.
        self.template_text: str | None = None
        self.disk_hash: str | None = None
        if src is not None:
            from .tomlsave import read_raw_text

            self.template_text = read_raw_text(src)
            self.disk_hash = text_hash(self.template_text)

    # ------------------------------------------------------------ settings
    def _with_sag(self, bike: Bike) -> Bike:
        return bike if math.isclose(bike.shock.sag, self.sag) else bike.with_shock(sag=self.sag)

    def _analyze(self, bike: Bike) -> Analysis:
        return analyze(self._with_sag(bike), gear=self.gear, steps=self.steps, attitude=self.attitude,
                       fork=self.fork)

    def _refresh(self) -> None:
        self.analysis = self._analyze(self.bike)
        self.original_analysis = self._analyze(self.original)
        self.pose = self._pose(self.bike, self.analysis)
        self.revision += 1

    def set_gear(self, gear) -> None:
        """Select the gear (``"32x24"`` or ``(32, 24)``)."""
        with self.lock:
            self.gear = self.bike.gear(gear)
            self._refresh()

    def set_attitude(self, attitude: str) -> None:
        """Select ``"level"`` or ``"pitch"``."""
        with self.lock:
            if attitude not in ("level", "pitch"):
                raise UsageError(f"unknown attitude {attitude!r} (choose from level, pitch)")
            self.attitude = attitude
            self._refresh()

    def set_fork(self, fork: str) -> None:
        """Select the fork mode (``"top"``, ``"sag"``, ``"follow"``; see :mod:`linkage.geometry`)."""
        with self.lock:
            self.fork = fork_mode(self.bike, fork)
            self._refresh()

    def set_sag(self, sag: float) -> None:
        """Sag as a fraction of the stroke (a view setting; not written on save)."""
        with self.lock:
            sag = float(sag)
            if not (math.isfinite(sag) and 0.0 < sag < 1.0):
                raise UsageError(f"sag must be a fraction between 0 and 1, not {sag:g}")
            self.sag = sag
            self._refresh()

    def set_stroke(self, stroke: float) -> Pose:
        """Show the bike at shock stroke ``stroke`` (mm, clipped to the stroke); a non-finite one is refused."""
        with self.lock:
            stroke = float(stroke)
            if not math.isfinite(stroke):
                raise UsageError(f"shock stroke must be a finite number, not {stroke!r}")
            self.stroke = float(np.clip(stroke, 0.0, self.bike.shock.stroke))
            self.pose = self._pose(self.bike, self.analysis)
            return self.pose

    # -------------------------------------------------------------- editing
    def begin_edit(self) -> None:
        """Start a group of moves (one drag) that undo restores in one step.

        Shown positions are mapped to drawn ones with the bike as it was when
        the group began, so a drag is a steady function of the mouse.
        """
        with self.lock:
            self._group_open, self._group_pushed = True, False
            self._drag_ref = (self.bike, self.pose)
            if not self.warnings():
                self.last_sane = self.bike

    def end_edit(self) -> None:
        """Close the group opened by :meth:`begin_edit`."""
        with self.lock:
            self._group_open = self._group_pushed = False
            self._drag_ref = None

    def drawn_from_shown(self, name: str, xy) -> np.ndarray:
        """Drawn coordinates (mm) for point ``name`` shown at ``xy`` at the current stroke.

        A frame point is drawn where it is shown.  A moving point keeps its
        place relative to the first body (file order) that carries it: the
        rigid motion of that body from the drawn configuration to the shown
        one is undone.  At the drawn stroke this is the identity; elsewhere a
        joint shared by two moving bodies lands near, not exactly at, ``xy``
        once the mechanism is re-solved.
        """
        with self.lock:
            bike, pose = self._drag_ref or (self.bike, self.pose)
            xy = np.asarray(xy, dtype=float)
            if name in bike.frame.points:
                return xy
            body = next(b for b in bike.links if name in b.points)
            i, j = (bike.index(p) for p in body.points[:2])
            d0 = bike.coords[j] - bike.coords[i]
            d1 = pose.points[j] - pose.points[i]
            turn = math.atan2(d1[1], d1[0]) - math.atan2(d0[1], d0[0])
            c, s = math.cos(-turn), math.sin(-turn)
            rel = xy - pose.points[i]
            return bike.coords[i] + np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]])

    def move_point(self, name: str, xy, *, shown: bool = False) -> str | None:
        """Move point ``name`` to ``xy`` (mm) and re-solve.

        Parameters
        ----------
        name : str
        xy : (float, float)
            Drawn coordinates, or (``shown=True``) where the point is shown at
            the current stroke (see :meth:`drawn_from_shown`).

        Returns
        -------
        str or None
            None when the bike was re-solved; otherwise the reason it was
            refused (also in :attr:`error`), and the last valid geometry stays.

        Notes
        -----
        Coordinates snap to 0.01 mm.  A moved shock eye: when the file gives
        no ``eye_to_eye`` the drawing is at top-out by definition and the
        top-out length follows the eye; when it gives one, the shock stays
        that shock and the bike may end up drawn part-way into the stroke.
        """
        return self.move_points({name: xy}, shown=shown)

    def move_points(self, moved: dict, *, shown: bool = False) -> str | None:
        """Move several points at once; see :meth:`move_point`."""
        with self.lock:
            try:
                target = {}
                for name, xy in moved.items():
                    if name not in self.bike.point_names:
                        raise UsageError(f"unknown point {name!r}")
                    xy = np.asarray(xy, dtype=float).reshape(2)
                    if not np.all(np.isfinite(xy)):
                        raise UsageError(f"point {name!r}: coordinates must be finite")
                    if shown:
                        xy = self.drawn_from_shown(name, xy)
                    if self.snap:
                        xy = np.round(np.asarray(xy) / self.snap) * self.snap
                    target[name] = [round(float(v), SNAP) for v in xy]
                data = self.bike.with_points(target).to_dict()
                if self.eye_to_eye_from_drawing:
                    data["shock"].pop("eye_to_eye", None)  # as the file says: the drawn length
                # re-validate (shock eyes inside the stroke, bodies not collapsed ...)
                candidate = Bike.from_dict(data, source=self.bike.source)
                analysis = self._analyze(candidate)
                pose = self._pose(candidate, analysis)
            except (LinkageError, FloatingPointError, ZeroDivisionError) as exc:
                self.error = _one_line(exc)
                return self.error
            if not (self._group_open and self._group_pushed):
                self.undo_stack.append(self.bike)
                self._group_pushed = self._group_open
            self.bike, self.analysis, self.pose, self.error = candidate, analysis, pose, None
            self.revision += 1
            return None

    def _set_bike(self, bike: Bike) -> None:
        self.bike = bike
        self.error = None
        self.stroke = float(np.clip(self.stroke, 0.0, bike.shock.stroke))
        self.analysis = self._analyze(bike)
        self.pose = self._pose(bike, self.analysis)
        self.revision += 1

    def set_snap(self, snap: float | None) -> None:
        """Snap moved and typed coordinates to ``snap`` mm (None: off)."""
        with self.lock:
            if snap is not None and not (math.isfinite(float(snap)) and float(snap) > 0):
                raise UsageError(f"snap must be a positive number of mm, not {snap!r}")
            self.snap = None if snap is None else float(snap)

    def warnings(self) -> list[str]:
        """Why the edited design looks implausible (see :func:`linkage.viewer.checks.design_warnings`)."""
        from .checks import design_warnings

        with self.lock:
            if self._warnings is None or self._warnings[0] != self.revision:
                self._warnings = (self.revision, design_warnings(self.analysis, self.original_analysis,
                                                                 ring_radius=self.pose.r_ring))
            return list(self._warnings[1])

    def restore(self, bike: Bike) -> None:
        """Make ``bike`` (an earlier design of this session) the edited one; undoable."""
        with self.lock:
            if bike is not self.bike:
                self.undo_stack.append(self.bike)
                self._set_bike(bike)

    def undo(self) -> bool:
        """Go back one edit; False when there is nothing to undo."""
        with self.lock:
            if not self.undo_stack:
                return False
            self._set_bike(self.undo_stack.pop())
            return True

    def reset(self) -> None:
        """Back to the design as loaded (undoable)."""
        with self.lock:
            if self.bike is not self.original:
                self.undo_stack.append(self.bike)
            self._set_bike(self.original)

    @property
    def moved_points(self) -> list[str]:
        """Names of the points whose drawn coordinates differ from the loaded design."""
        return [n for n, a, b in zip(self.bike.point_names, self.bike.coords, self.original.coords)
                if not np.array_equal(a, b)]

    # --------------------------------------------------------- pivot torque
    def torque_map(self, point: str, *, half: float = 150.0, n: int = 41, crank_torque: float = 100.0):
        """Pedalling torque ``M(P)`` over an ``n`` x ``n`` grid of candidate pivots around ``point``.

        Computed by :func:`linkage.pivots.pivot_torque` for the shown stroke,
        gear and attitude; ``half`` (mm) is the half-width of the square.

        Returns
        -------
        PivotTorque
            ``points`` of shape (n, n, 2), ``torque`` (n, n) in N·m.
        """
        from ..pivots import pivot_torque

        with self.lock:
            centre = self.pose.points[self.bike.index(point)]
            t = np.linspace(-half, half, int(n))
            gx, gy = np.meshgrid(centre[0] + t, centre[1] + t)
            return pivot_torque(self.analysis.bike, np.stack([gx, gy], axis=-1), stroke=self.stroke,
                                gear=self.gear, crank_torque=crank_torque, attitude=self.attitude)

    # --------------------------------------------------------------- saving
    def save_as_target(self, name: str | Path) -> Path:
        """The absolute path Save as would write for ``name`` (see :func:`~linkage.viewer.tomlsave.resolve_save_as`)."""
        from .tomlsave import resolve_save_as

        return resolve_save_as(str(name), self.save_dir)

    def disk_state(self) -> str:
        """``"same"``, ``"changed"`` or ``"missing"``: the Save file now, against the text loaded or last saved."""
        from .tomlsave import text_hash

        if self.save_path is None:
            return "missing"
        try:
            now = Path(self.save_path).read_bytes()
        except FileNotFoundError:
            return "missing"
        except OSError:
            return "changed"
        try:
            return "same" if text_hash(now.decode("utf-8")) == self.disk_hash else "changed"
        except UnicodeDecodeError:
            return "changed"

    def save(self, path: str | Path | None = None) -> Path:
        """Save (``path`` None) or Save as ``path``; returns the absolute path written.

        Save writes the file loaded or last saved, and refuses (a
        :class:`~linkage.viewer.tomlsave.FileChangedError`) when that file
        changed on disk since: use Save as, or :meth:`reload`.  A file that
        disappeared is written anew.  Save as writes only a ``.toml`` file
        under :attr:`save_dir` (see :meth:`save_as_target`).  Only the moved
        coordinates change in the text; comments, layout and line endings are
        kept; the text is read back through the loader before it replaces
        anything, atomically.
        """
        from .tomlsave import FileChangedError, text_hash, write_bike

        with self.lock:
            if self.read_only:
                raise UsageError("read-only viewer (--read-only): nothing is saved")
            if self.template_text is None:
                raise UsageError("this bike was not read from a file: nothing to keep the layout of")
            if path is None:
                if self.save_path is None:
                    raise UsageError("no file to save to: use Save as")
                if self.disk_state() == "changed":
                    raise FileChangedError(f"{self.save_path} changed on disk since it was loaded: "
                                           "use Save as for a new file, or Reload it")
                target = Path(self.save_path)
                if target.is_symlink():
                    target = target.resolve()  # write through the link, keep it
            else:
                target = self.save_as_target(path)
            tables = None
            if self.photo is not None:
                from .photo import TABLE, photo_table

                tables = {TABLE: photo_table(self.photo, folder=target.parent)}
            new = write_bike(self.bike, self.template_text, target, source=str(target), tables=tables)
            self.template_text, self.disk_hash = new, text_hash(new)
            if path is not None:
                self.save_path = target  # Save now writes the copy
            return target

    def reload(self) -> None:
        """Read the Save file again (edits are dropped; the loaded design becomes it)."""
        from ..bike import load_bike
        from .tomlsave import read_raw_text, text_hash

        with self.lock:
            if self.save_path is None:
                raise UsageError("nothing to reload: this bike was not read from a file you can save")
            bike = load_bike(self.save_path)
            text = read_raw_text(self.save_path)
            analysis = self._analyze(bike)
            self.original = self.bike = bike
            self.original_analysis = self.analysis = analysis
            self.template_text, self.disk_hash = text, text_hash(text)
            self.eye_to_eye_from_drawing = not bike.shock.eye_to_eye_given
            self.undo_stack.clear()
            self.stroke = float(np.clip(self.stroke, 0.0, bike.shock.stroke))
            self.pose = self._pose(bike, analysis)
            self.error = None
            self.revision += 1

    # ----------------------------------------------------------------- pose
    def _pose(self, bike: Bike, analysis: Analysis) -> Pose:
        bike = analysis.bike
        sol = solve(bike, [self.stroke])
        at = curves_from_solution(bike, sol, gear=self.gear, attitude=self.attitude, topout=analysis.solution,
                                  fork=self.fork, travel=float(analysis.curves.wheel_travel[-1])).take(0)
        values = {k: float(v) for k, v in at.items()}
        line, gr = at.chain, at.ground
        r_ring, r_cog = float(line.r_ring), float(line.r_cog)
        axle = sol[bike.wheels.rear_axle][0]
        ic = np.array([values["ic_x"], values["ic_y"]])
        _, point = anti_squat_construction(axle, ic, line.cog_point, line.direction, gr,
                                           axle_velocity=sol.velocity(bike.wheels.rear_axle)[0])
        height = float(values["anti_squat"]) * float(gr.cg_height) / 100.0
        end = np.asarray(gr.front_contact) + height * np.asarray(gr.normal)
        return Pose(self.stroke, sol.points[0].copy(), values, line, r_ring, r_cog,
                    np.asarray(gr.rear_contact), np.asarray(gr.front_contact), np.asarray(gr.along),
                    np.asarray(gr.normal), ic, np.asarray(point), end,
                    compressed_front_axle(bike, sol[bike.wheels.front_axle][0], values.get("fork_compression")))


def _drawn_stroke(bike: Bike) -> float:
    e1, e2 = (bike.point(e) for e in bike.shock.eyes)
    return bike.shock.eye_to_eye - float(np.hypot(*(e1 - e2)))


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
