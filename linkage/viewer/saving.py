"""Saving in the viewer: where Save and Save as write, the text they keep, and Reload from disk.

:class:`Saving` is the part of :class:`~linkage.viewer.state.EditorState` that
deals with the bike file on disk; the comment-preserving TOML writing itself
is :mod:`linkage.tomledit`.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..analysis import Analysis
from ..bike import Bike
from ..bikefile import load_bike
from ..errors import UsageError
from .photo import TABLE, photo_table
from .pose import Pose
from ..tomledit import FileChangedError, is_bundled, read_raw_text, resolve_save_as, text_hash, write_bike

__all__ = ["Saving"]


class Saving:
    """Save, Save as and Reload of an :class:`~linkage.viewer.state.EditorState`."""

    # supplied by EditorState
    lock: threading.RLock
    original: Bike
    bike: Bike
    analysis: Analysis
    original_analysis: Analysis
    pose: Pose
    stroke: float
    error: str | None
    revision: int
    undo_stack: list[Bike]
    eye_to_eye_from_drawing: bool
    _analyze: Callable[[Bike], Analysis]
    _pose: Callable[[Bike, Analysis], Pose]

    def _init_saving(self, bike: Bike, *, save_dir: str | Path | None, read_only: bool) -> None:
        """Where Save and Save as write for ``bike`` as loaded, and the text they edit."""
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
            self.template_text = read_raw_text(src)
            self.disk_hash = text_hash(self.template_text)

    def save_as_target(self, name: str | Path) -> Path:
        """The absolute path Save as would write for ``name`` (see :func:`~linkage.tomledit.resolve_save_as`)."""
        return resolve_save_as(str(name), self.save_dir)

    def disk_state(self) -> str:
        """``"same"``, ``"changed"`` or ``"missing"``: the Save file now, against the text loaded or last saved."""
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
        :class:`~linkage.tomledit.FileChangedError`) when that file
        changed on disk since: use Save as, or :meth:`reload`.  A file that
        disappeared is written anew.  Save as writes only a ``.toml`` file
        under :attr:`save_dir` (see :meth:`save_as_target`).  Only the moved
        coordinates change in the text; comments, layout and line endings are
        kept; the text is read back through the loader before it replaces
        anything, atomically.
        """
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
                tables = {TABLE: photo_table(self.photo, folder=target.parent)}
            new = write_bike(self.bike, self.template_text, target, source=str(target), tables=tables)
            self.template_text, self.disk_hash = new, text_hash(new)
            if path is not None:
                self.save_path = target  # Save now writes the copy
            return target

    def reload(self) -> None:
        """Read the Save file again (edits are dropped; the loaded design becomes it)."""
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
