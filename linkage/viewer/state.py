"""The viewer's editing model: a bike being edited, with undo and reset.

Pure Python and numpy, no viser: every kinematic number comes from the
library (:func:`linkage.analyze`, :func:`linkage.kinematics.solver.solve`,
:func:`linkage.curves.rear_curves`, :mod:`linkage.anti_squat`); this module only decides
which bike is current and keeps the last valid one when an edit fails.  The
bike at the shown stroke is a :class:`~linkage.viewer.pose.Pose`; Save, Save as
and Reload are :class:`~linkage.viewer.saving.Saving`.
"""

from __future__ import annotations

import math
import threading
import warnings as _warnings
from pathlib import Path

import numpy as np

from ..analysis import Analysis, analyze
from ..bike import Bike
from ..design_check import check_design
from ..errors import BikeFileError, LinkageError, LinkageWarning, UsageError
from ..options import Attitude
from ..geometry import fork_mode
from ..pivots import pivot_torque
from .checks import design_warnings
from .pose import Pose, pose_at
from .saving import Saving

__all__ = ["Pose", "EditorState", "SNAP"]

#: Moved coordinates are rounded to this many decimals of a mm (0.01 mm), so
#: a saved file holds exactly the geometry that was analysed.
SNAP = 2


class EditorState(Saving):
    """A bike being edited in the viewer.

    Parameters
    ----------
    bike : Bike
        The design as loaded (kept for reset and for the faint reference curves).
    steps : int
        Stroke samples of every analysis.
    gear : str or (int, int), optional
    attitude : {"level", "pitch"}
    gearbox_ratio : float, optional
        One of the bike's ``[drivetrain] gearbox_ratios`` (default the first;
        None without a gearbox).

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
                 gearbox_ratio=None, save_dir: str | Path | None = None, read_only: bool = False,
                 compare: Bike | None = None):
        self.lock = threading.RLock()
        self._caught: dict[int, tuple[object, list[str]]] = {}
        self.steps = int(steps)
        self.original = bike
        self.bike = bike
        self.gear = bike.gear(gear)
        #: The gearbox ratio of the curves (crank turns per output-sprocket turn); None without a gearbox.
        self.gearbox_ratio = _gearbox_ratio(bike, gearbox_ratio)
        self.attitude = attitude
        self.fork = fork_mode(bike, fork)
        self.sag = float(bike.shock.sag)
        self.stroke = float(np.clip(drawn_stroke(bike), 0.0, bike.shock.stroke))
        self.error: str | None = None
        self.undo_stack: list[Bike] = []
        #: ``{undo depth: photo}``: the photo an edit replaced (levelling turns the photo with the bike).
        self._photo_before: dict[int, object] = {}
        self._group_open = False
        self._group_pushed = False
        with _Caught() as caught:  # what the loader warned about this bike, as the command line printed it
            Bike.from_dict(bike.to_dict(), source=bike.source)
        self.analysis = self._analyze(bike)  # raises if the loaded bike does not assemble
        self._remember(self.analysis, caught.messages + self._caught[id(self.analysis)][1])
        self.original_analysis = self.analysis
        #: A second bike shown beside the edited one, read-only (``linkage view A.toml B.toml``), or None.
        self.compare = compare
        self.compare_analysis = self._analyze_compare()  # raises, naming its file, if it does not assemble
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
        self._warnings: tuple[tuple[int, int], list[str]] | None = None
        self._init_saving(bike, save_dir=save_dir, read_only=read_only)

    # ------------------------------------------------------------ settings
    def _with_sag(self, bike: Bike) -> Bike:
        return bike if math.isclose(bike.shock.sag, self.sag) else bike.with_shock(sag=self.sag)

    def _analyze(self, bike: Bike) -> Analysis:
        with _Caught() as caught:
            bike = self._with_sag(bike)
            check_design(bike)  # linkage.plausibility.TABLE's design bounds (static, motion: building, solving)
            analysis = analyze(bike, gear=self.gear, steps=self.steps, attitude=self.attitude,
                               fork=self.fork, gearbox_ratio=self.gearbox_ratio)
        self._remember(analysis, caught.messages)
        return analysis

    def _analyze_compare(self) -> Analysis | None:
        """The compared bike's analysis at the edited one's attitude, sag and fork (its own gear if it lacks ours)."""
        other = self.compare
        if other is None:
            return None
        try:
            fork = fork_mode(other, self.fork if self.fork == "top" or other.fork is not None else None)
            try:
                gear = other.gear(self.gear)
            except LinkageError:
                gear = other.gear(None)
            with _Caught():  # its warnings were printed when it was loaded; the edited bike's are the ones shown
                return analyze(self._with_sag(other), gear=gear, steps=self.steps, attitude=self.attitude, fork=fork,
                               gearbox_ratio=_gearbox_ratio(other, None))
        except (LinkageError, FloatingPointError, ZeroDivisionError) as exc:
            where = f"{other.source}" if other.source else f"the compared bike {other.name!r}"
            text = _one_line(exc)
            raise BikeFileError(text if text.startswith(where) else f"{where}: {text}") from None

    def _remember(self, result, messages: list[str]) -> None:
        """Keep the warnings the library gave while computing ``result`` (the last few results only)."""
        self._caught[id(result)] = (result, messages)
        while len(self._caught) > 16:
            self._caught.pop(next(iter(self._caught)))

    def solve_warnings(self) -> list[str]:
        """Every :class:`~linkage.errors.LinkageWarning` the library gave for the edited design and its pose.

        What the command line prints for the same bike (toggle, clearance,
        plausibility ...), caught while the viewer solved it.
        """
        out: list[str] = []
        for result in (self.analysis, self.pose):
            entry = self._caught.get(id(result))
            if entry is not None and entry[0] is result:
                out += [m for m in entry[1] if m not in out]
        return out

    def _refresh(self) -> None:
        self.analysis = self._analyze(self.bike)
        self.original_analysis = self._analyze(self.original)
        self.compare_analysis = self._analyze_compare()
        self.pose = self._pose(self.bike, self.analysis)
        self.revision += 1

    def set_gear(self, gear) -> None:
        """Select the gear (``"32x24"`` or ``(32, 24)``)."""
        with self.lock:
            self.gear = self.bike.gear(gear)
            self._refresh()

    def set_gearbox_ratio(self, ratio) -> None:
        """Select one of the bike's gearbox ratios (a number, or its text as the dropdown shows it)."""
        with self.lock:
            self.gearbox_ratio = _gearbox_ratio(self.bike, ratio)
            self._refresh()

    def set_attitude(self, attitude: str) -> None:
        """Select ``"level"`` or ``"pitch"``."""
        with self.lock:
            self.attitude = Attitude.parse(attitude).value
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
                data = self.bike.to_dict()  # the moved bike validated once (not by with_points, then again)
                data["points"].update(target)
                if self.eye_to_eye_from_drawing:
                    data["shock"].pop("eye_to_eye", None)  # as the file says: the drawn length
                # validate (shock eyes inside the stroke, bodies not collapsed ...); its warnings are kept
                with _Caught() as caught:
                    candidate = Bike.from_dict(data, source=self.bike.source)
                analysis = self._analyze(candidate)
                pose = self._pose(candidate, analysis)
                self._remember(analysis, caught.messages + self._caught[id(analysis)][1])
            except (LinkageError, FloatingPointError, ZeroDivisionError) as exc:
                self.error = _one_line(exc)
                return self.error
            if not (self._group_open and self._group_pushed):
                self._push_undo()
                self._group_pushed = self._group_open
            self.bike, self.analysis, self.pose, self.error = candidate, analysis, pose, None
            self.revision += 1
            return None

    def _push_undo(self) -> None:
        """Put the current bike on the undo stack (a photo kept for an earlier edit at that depth is dropped)."""
        self.undo_stack.append(self.bike)
        self._photo_before.pop(len(self.undo_stack), None)

    def photo_with_last_edit(self, photo) -> None:
        """The last edit also changed the photo to ``photo`` (levelling turns it with the bike).

        Undoing that edit restores the photo it replaced, as well as the bike.
        """
        with self.lock:
            if self.undo_stack:
                self._photo_before[len(self.undo_stack)] = self.photo
            self.photo = photo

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
        with self.lock:
            key = (self.revision, id(self.pose))
            if self._warnings is None or self._warnings[0] != key:
                found = design_warnings(self.analysis, self.original_analysis, ring_radius=self.pose.r_ring)
                self._warnings = (key, found + [w for w in self.solve_warnings() if w not in found])
            return list(self._warnings[1])

    def restore(self, bike: Bike) -> None:
        """Make ``bike`` (an earlier design of this session) the edited one; undoable."""
        with self.lock:
            if bike is not self.bike:
                self._push_undo()
                self._set_bike(bike)

    def undo(self) -> bool:
        """Go back one edit (and to the photo it replaced, if it changed it); False when there is nothing to undo."""
        with self.lock:
            if not self.undo_stack:
                return False
            photo = self._photo_before.pop(len(self.undo_stack), None)
            self._set_bike(self.undo_stack.pop())
            if photo is not None:
                self.photo = photo
            return True

    def reset(self) -> None:
        """Back to the design as loaded, and the photo as it was before any edit turned it (undoable)."""
        with self.lock:
            depths = [d for d in self._photo_before if d <= len(self.undo_stack)]  # (a reload emptied the stack)
            first = self._photo_before[min(depths)] if depths else None
            if self.bike is not self.original:
                self._push_undo()
                if first is not None and first is not self.photo:
                    self.photo_with_last_edit(first)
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
        with self.lock:
            centre = self.pose.points[self.bike.index(point)]
            t = np.linspace(-half, half, int(n))
            gx, gy = np.meshgrid(centre[0] + t, centre[1] + t)
            return pivot_torque(self.analysis.bike, np.stack([gx, gy], axis=-1), stroke=self.stroke,
                                gear=self.gear, crank_torque=crank_torque, attitude=self.attitude,
                                gearbox_ratio=self.gearbox_ratio, fork=self.fork)

    # ----------------------------------------------------------------- pose
    def _pose(self, bike: Bike, analysis: Analysis) -> Pose:
        with _Caught() as caught:
            pose = pose_at(analysis, stroke=self.stroke, gear=self.gear, attitude=self.attitude, fork=self.fork,
                           gearbox_ratio=self.gearbox_ratio)
        self._remember(pose, caught.messages)
        return pose


class _Caught:
    """Catch the :class:`~linkage.errors.LinkageWarning` s of a block as one-line messages (others pass on)."""

    def __enter__(self) -> "_Caught":
        self.messages: list[str] = []
        self._ctx = _warnings.catch_warnings(record=True)
        self._records = self._ctx.__enter__()
        _warnings.simplefilter("always", LinkageWarning)
        return self

    def __exit__(self, *exc) -> None:
        self._ctx.__exit__(*exc)
        for w in self._records or ():
            if issubclass(w.category, LinkageWarning):
                text = _one_line(w.message) if isinstance(w.message, BaseException) else str(w.message)
                if text not in self.messages:
                    self.messages.append(text)
            else:
                _warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def _gearbox_ratio(bike: Bike, ratio) -> float | None:
    """``ratio`` checked against the bike's gearbox ratios (None: the first); None without a gearbox."""
    checked = bike.drivetrain.gearbox_ratio(ratio)
    return checked if bike.drivetrain.gearbox_ratios else None


def drawn_stroke(bike: Bike) -> float:
    """The shock stroke (mm) at which ``bike`` is drawn: top-out length less the drawn eye-to-eye."""
    e1, e2 = (bike.point(e) for e in bike.shock.eyes)
    return bike.shock.eye_to_eye - float(np.hypot(*(e1 - e2)))


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
