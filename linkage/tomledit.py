"""Writing an edited bike back to its TOML file, keeping comments and layout.

The viewer's Save, ``linkage import`` and ``linkage optimize --out`` write
through it.  Only the coordinates of moved points change (their line keeps
its comment, aligned where it was).  When the file gives no ``[shock] eye_to_eye`` and a
moved shock eye changed the drawn shock length, ``eye_to_eye`` is added so
the file keeps meaning the same shock.  The new text is parsed and checked
against the edited bike before it replaces the file, atomically.
"""

from __future__ import annotations

import hashlib
import math
import os
import stat
import tempfile
from pathlib import Path

import numpy as np

from . import bikefile, examples
from .bike import Bike
from .errors import BikeFileError, LinkageError, UsageError
from .fileio import atomic_write_text

__all__ = ["edited_text", "save_bike", "read_raw_text", "write_bike", "is_bundled", "text_hash", "resolve_save_as",
           "FileChangedError"]


class FileChangedError(UsageError):
    """The file on disk is not the one the viewer loaded (or last saved)."""


def read_raw_text(path: str | Path) -> str:
    """The UTF-8 text of bike file ``path`` exactly as stored (line endings untranslated)."""
    path = Path(path)
    try:
        return path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise BikeFileError(f"{path}: no such bike file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BikeFileError(f"{path}: cannot read bike file ({exc})") from None


def text_hash(text: str) -> str:
    """SHA-256 of ``text`` (UTF-8), hex: how Save tells that a file changed on disk."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def resolve_save_as(name: str, folder: str | Path) -> Path:
    """Where Save as writes ``name``: an absolute path of a ``.toml`` file inside ``folder``.

    ``name`` is a file name or a path relative to ``folder`` (or an absolute
    path inside it).  Refused: an empty name, a NUL byte, a ``..``
    component, a name not ending in ``.toml``, a folder that does not exist,
    anything that resolves (through symlinks) outside ``folder``, and an
    existing file that is not a regular file.

    Raises
    ------
    UsageError
        Naming the path and the reason; nothing is written.
    """
    text = str(name).strip()
    if not text:
        raise UsageError("Save as: type a file name first")
    if "\x00" in text:
        raise UsageError("Save as: the file name holds a NUL byte")
    root = Path(folder).resolve()
    p = Path(text)
    if ".." in p.parts:
        raise UsageError(f"Save as: {text}: no '..' in the path (files are saved under {root})")
    if p.suffix != ".toml":
        raise UsageError(f"Save as: {text}: the file name must end in .toml")
    p = p if p.is_absolute() else root / p
    try:
        parent = p.parent.resolve(strict=True)
    except (OSError, RuntimeError):
        raise UsageError(f"Save as: {p.parent}: no such folder") from None
    if not parent.is_dir():
        raise UsageError(f"Save as: {p.parent}: not a folder")
    target = parent / p.name
    if not target.is_relative_to(root):
        raise UsageError(f"Save as: {p}: outside {root}, the folder files are saved in")
    try:
        st = os.lstat(target)
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise UsageError(f"Save as: {target}: {exc.strerror or exc}") from None
    if stat.S_ISLNK(st.st_mode):
        try:
            real = target.resolve(strict=True)
        except (OSError, RuntimeError):
            raise UsageError(f"Save as: {target}: a symlink to nothing") from None
        if not real.is_relative_to(root):
            raise UsageError(f"Save as: {target}: a symlink out of {root}")
        target, st = real, os.stat(real)
    if not stat.S_ISREG(st.st_mode):
        raise UsageError(f"Save as: {target}: not a regular file")
    return target


def is_bundled(path) -> bool:
    """True for a bike file shipped inside the package (never overwritten)."""
    try:
        return Path(path).resolve().parent == Path(examples.__file__).resolve().parent
    except OSError:
        return False


def edited_text(text: str, bike: Bike, *, source: str = "bike file", tables: dict | None = None) -> str:
    """``text`` (a bike file) with the coordinates of ``bike`` written into it.

    Parameters
    ----------
    text : str
        The file to edit; must list every point of ``bike``.
    bike : Bike
        The edited bike (same point names).
    source : str
        Named in error messages.
    tables : dict, optional
        Top-level tables to write, e.g. ``[photo]`` or ``[design]``: each replaces the table of the same
        name key by key (its comments kept), and the keys it does not have are removed.

    Returns
    -------
    str
        The edited text: identical to ``text`` except the lines of points whose
        coordinates differ (and possibly one added ``eye_to_eye`` line).
    """
    import tomlkit

    try:
        doc = tomlkit.parse(text)
    except Exception as exc:  # tomlkit raises its own ParseError family
        raise BikeFileError(f"{source}: malformed TOML: {exc}") from None
    points = doc.get("points")
    if points is None:
        raise BikeFileError(f"{source}: missing [points] table")
    for name, (x, y) in zip(bike.point_names, bike.coords):
        if name not in points:
            raise BikeFileError(f"{source}: [points] has no point {name!r}")
        item = points[name]
        old = [float(v) for v in item]
        if old == [float(x), float(y)]:
            continue
        before = item.as_string()
        item[0] = float(x)
        item[1] = float(y)
        _keep_comment_column(item, before)
    shock = doc.get("shock")
    if shock is not None and "eye_to_eye" not in shock:
        e1, e2 = (bike.point(e) for e in bike.shock.eyes)
        drawn = float(np.hypot(*(e1 - e2)))
        if not math.isclose(drawn, bike.shock.eye_to_eye, rel_tol=0.0, abs_tol=1e-9):
            shock["eye_to_eye"] = float(bike.shock.eye_to_eye)
    elif shock is not None and float(shock["eye_to_eye"]) != float(bike.shock.eye_to_eye):
        shock["eye_to_eye"] = float(bike.shock.eye_to_eye)
    if shock is not None and "stroke" in shock and float(shock["stroke"]) != float(bike.shock.stroke):
        shock["stroke"] = float(bike.shock.stroke)  # a design of another shock size
    for name, table in (tables or {}).items():
        if name in doc and hasattr(doc[name], "items"):
            old_table = doc[name]
            for key, value in table.items():  # key by key: the table's comments and layout stay
                if key not in old_table or old_table[key] != value:
                    old_table[key] = value
            for key in [k for k in old_table if k not in table]:  # a key the new table no longer has
                del old_table[key]
        elif name in doc:
            doc[name] = table
        else:
            doc.add(tomlkit.nl())
            doc.add(name, table)
    new = tomlkit.dumps(doc)
    if "\r\n" in text and "\n" not in text.replace("\r\n", ""):
        new = new.replace("\r\n", "\n").replace("\n", "\r\n")  # a CRLF file stays CRLF
    return new


def _keep_comment_column(item, before: str) -> None:
    trivia = getattr(item, "trivia", None)
    if trivia is None or not trivia.comment:
        return
    grow = len(item.as_string()) - len(before)
    ws = trivia.comment_ws
    if ws and set(ws) == {" "}:
        trivia.comment_ws = " " * max(1, len(ws) - grow)


def save_bike(bike: Bike, template: str | Path, path: str | Path | None = None) -> Path:
    """Write ``bike`` to ``path`` using the file ``template`` for comments and layout.

    Reads ``template`` and calls :func:`write_bike` (default ``path``: ``template``).
    """
    template = Path(template)
    text = read_raw_text(template)
    target = Path(path) if path is not None else template
    write_bike(bike, text, target, source=str(template))
    return target


def write_bike(bike: Bike, template_text: str, path: str | Path, *, source: str = "bike file",
               tables: dict | None = None) -> str:
    """Write ``bike`` to ``path``, editing ``template_text`` (comments, layout, line endings kept).

    The new text is read back through :func:`linkage.load_bike`, the loader
    every command uses, and must give exactly the edited geometry before it
    replaces ``path`` (atomically).  Bundled examples are never overwritten.

    Returns
    -------
    str
        The text written.

    Raises
    ------
    UsageError, BikeFileError
        Nothing is written; an existing file is untouched.
    """
    path = Path(path)
    if is_bundled(path):
        raise UsageError(f"{path.name} is a bundled example: use Save as to write a copy")
    new = edited_text(template_text, bike, source=source, tables=tables)
    _check_with_loader(new, path, bike)
    try:
        atomic_write_text(path, new)
    except OSError as exc:
        raise UsageError(f"{path}: cannot write ({exc.strerror or exc})") from None
    return new


def _check_with_loader(text: str, path: Path, bike: Bike) -> None:
    """Refuse ``text`` unless the bike loader accepts it as exactly ``bike``'s geometry."""
    with tempfile.TemporaryDirectory(prefix="linkage-save-") as tmp:
        probe = Path(tmp) / path.name
        probe.write_bytes(text.encode("utf-8"))
        try:
            check = bikefile.load_bike(probe)
        except LinkageError as exc:
            msg = str(exc).replace(str(probe), str(path))
            raise BikeFileError(f"not saved: the loader would refuse it: {msg}") from None
    if check.point_names != bike.point_names or not np.array_equal(check.coords, bike.coords) \
            or not math.isclose(check.shock.eye_to_eye, bike.shock.eye_to_eye, rel_tol=1e-12):
        raise BikeFileError(f"{path}: the edited file does not read back as the edited bike")
