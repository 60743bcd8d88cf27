"""Bike files in: a TOML file read and validated into a :class:`~linkage.bike.Bike`.

:func:`load_bike` reads a file (bounded, with line numbers in every
message) and builds it with :meth:`Bike.from_dict
<linkage.bike.Bike.from_dict>`, which resolves a ``[chart]`` and
``[sizes]`` (:mod:`linkage.chart`), checks the data
(:mod:`linkage.validate`) and refuses what is not a suspension
(:func:`linkage.plausibility.check_static`).
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from .bike import Bike
from .chart import size_names
from .errors import BikeFileError
from .fileio import loads_nested, read_text
from .levelling import warn_if_inclined
from .validate import MAX_FILE_BYTES

__all__ = ["load_bike", "load_sizes", "size_names_of"]


def load_bike(path: str | Path, *, size: str | None = None) -> Bike:
    """Read and validate a bike file (TOML).

    A file with a ``[chart]`` has its front points built from it, and
    ``size`` picks one of its ``[sizes.NAME]`` tables (see
    :mod:`linkage.chart`).  A drawing whose ground is inclined to its x axis
    by more than :data:`linkage.levelling.LEVEL_TOLERANCE_DEG` gets a
    :class:`~linkage.errors.LinkageWarning` saying how to level it.

    Raises
    ------
    BikeFileError
        With the file name (and line, where known) for any malformed input.

    Examples
    --------
    >>> from linkage import examples, load_bike
    >>> bike = load_bike(examples.path("horst"))
    >>> bike.name
    'Horst four-bar 145'
    >>> bike.point_names[:3]
    ('main_pivot', 'horst_pivot', 'rear_axle')
    """
    path = Path(path)
    text = read_text(path, what="bike file", error=BikeFileError, limit=MAX_FILE_BYTES)
    try:
        data = loads_nested(tomllib.loads, text, where=path, error=BikeFileError)
    except ValueError as exc:
        if isinstance(exc, BikeFileError):
            raise
        if not isinstance(exc, tomllib.TOMLDecodeError):  # an integer beyond Python's digit limit
            raise _huge_integer(path, text) from None
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            msg = msg[: m.start()].strip()
            raise BikeFileError(f"{path}:{m.group(1)}: malformed TOML: {msg} (column {m.group(2)})") from None
        raise BikeFileError(f"{path}: malformed TOML: {msg}") from None
    bike = Bike.from_dict(data, source=path, text=text, size=size)
    warn_if_inclined(bike, size=size)
    return bike


def size_names_of(path: str | Path) -> list[str]:
    """The frame sizes of a bike file (its ``[sizes.NAME]`` tables, in file order).

    Raises
    ------
    BikeFileError
        As :func:`load_bike`, or when the file has no ``[sizes]`` tables.
    """
    path = Path(path)
    text = read_text(path, what="bike file", error=BikeFileError, limit=MAX_FILE_BYTES)
    try:
        names = size_names(tomllib.loads(text))
    except ValueError:  # load_bike names the malformed line
        load_bike(path)
        raise
    if not names:
        raise BikeFileError(f"{path}: no [sizes.NAME] tables (add one per frame size; an empty [sizes.M] "
                            "stands for the file's own numbers)")
    return names


def load_sizes(path: str | Path) -> dict[str, Bike]:
    """Every frame size of a bike file: ``{name: bike}`` for each ``[sizes.NAME]``, in file order."""
    return {name: load_bike(path, size=name) for name in size_names_of(path)}


def _huge_integer(path: Path, text: str) -> BikeFileError:
    """The error for an integer literal too long to convert (Python's digit limit)."""
    for i, line in enumerate(text.splitlines(), 1):
        m = re.search(r"\d[\d_]{999,}", line)
        if m:
            k = re.match(r"\s*([^=\s]+)\s*=", line)
            name = f"key {k.group(1)!r}: " if k else ""
            digits = sum(c.isdigit() for c in m.group(0))
            return BikeFileError(f"{path}:{i}: {name}an integer of {digits} digits is too large for a number")
    return BikeFileError(f"{path}: an integer is too large for a number")
