"""Writing an edited bike back to its TOML file, keeping comments and layout.

Only the coordinates of moved points change (their line keeps its comment,
aligned where it was).  When the file gives no ``[shock] eye_to_eye`` and a
moved shock eye changed the drawn shock length, ``eye_to_eye`` is added so
the file keeps meaning the same shock.  The new text is parsed and checked
against the edited bike before it replaces the file, atomically.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from ..bike import Bike
from ..errors import BikeFileError, UsageError
from ..fileio import atomic_write_text, read_text

__all__ = ["edited_text", "save_bike", "is_bundled"]


def is_bundled(path) -> bool:
    """True for a bike file shipped inside the package (never overwritten)."""
    from .. import examples

    try:
        return Path(path).resolve().parent == Path(examples.__file__).resolve().parent
    except OSError:
        return False


def edited_text(text: str, bike: Bike, *, source: str = "bike file") -> str:
    """``text`` (a bike file) with the coordinates of ``bike`` written into it.

    Parameters
    ----------
    text : str
        The file to edit; must list every point of ``bike``.
    bike : Bike
        The edited bike (same point names).
    source : str
        Named in error messages.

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
    return tomlkit.dumps(doc)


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

    Parameters
    ----------
    bike : Bike
        The edited bike.
    template : path
        The bike file whose text is edited (usually the one the bike came from).
    path : path, optional
        Where to write (default: ``template``).  Bundled examples are never
        overwritten.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    UsageError, BikeFileError
        Nothing is written; an existing file is untouched.
    """
    template = Path(template)
    path = Path(path) if path is not None else template
    if is_bundled(path):
        raise UsageError(f"{path.name} is a bundled example: use Save as to write a copy")
    text = read_text(template, what="bike file")
    new = edited_text(text, bike, source=str(template))
    # check the round trip before touching the file
    check = Bike.from_dict(tomllib.loads(new), source=path)
    if check.point_names != bike.point_names or not np.array_equal(check.coords, bike.coords) \
            or not math.isclose(check.shock.eye_to_eye, bike.shock.eye_to_eye, rel_tol=1e-12):
        raise BikeFileError(f"{path}: the edited file does not read back as the edited bike")
    try:
        return atomic_write_text(path, new)
    except OSError as exc:
        raise UsageError(f"{path}: cannot write ({exc.strerror or exc})") from None
