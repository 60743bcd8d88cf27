"""Every option of linkage declared once: string choices, numeric bounds and run settings.

- **Choices.** Each string option is an :class:`enum.StrEnum` (a member *is*
  its string, so ``Attitude.LEVEL == "level"``).  :meth:`Choice.parse`
  validates a value with one message for every caller, and
  :meth:`Choice.values` gives argparse its ``choices``.
- **Bounds.** :data:`BOUNDS` holds the range of every count a command or
  function takes (stroke samples, grid cells, designs); :func:`check_count`
  checks a value against its row.
- **Settings.** How the work is done, not what it computes: the solver
  kernel and the folder of compiled kernels.  A function that takes a
  setting takes it as a keyword (``solve(bike, kernel="numba")``); the
  defaults are the current :class:`Settings`, changed for a block by
  :func:`using` (in the style of :class:`numpy.errstate`).  The library never
  reads the environment: the command line reads ``LINKAGE_KERNEL`` and
  ``LINKAGE_CACHE`` once, with :func:`from_environment`, and runs the
  command under :func:`using`.

>>> Attitude.parse("pitch") is Attitude.PITCH
True
>>> Attitude.parse("upside-down")
Traceback (most recent call last):
...
linkage.errors.UsageError: unknown attitude 'upside-down' (choose from level, pitch)
>>> check_count("steps", 201)
201
>>> with using(kernel="numpy"):
...     current().kernel
<Kernel.NUMPY: 'numpy'>
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import os
import re
import threading
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from .errors import UsageError

__all__ = ["Choice", "Attitude", "ForkMode", "SprocketRadius", "Kernel", "Invalid", "ChainSide", "OutputFormat",
           "ImageFormat", "InitialState", "RoadInputs", "Bound", "BOUNDS", "check_count", "Settings", "current",
           "using", "ToleranceDistribution", "from_environment", "wants_default", "default_cache"]

C = TypeVar("C", bound="Choice")


class Choice(enum.StrEnum):
    """A string option: its members are its allowed values."""

    @classmethod
    def label(cls) -> str:
        """What the option is called in messages: ``ForkMode`` -> ``"fork mode"``."""
        return re.sub(r"(?<!^)(?=[A-Z])", " ", cls.__name__).lower()

    @classmethod
    def values(cls) -> tuple[str, ...]:
        """The allowed values, in declaration order (argparse's ``choices``)."""
        return tuple(m.value for m in cls)

    @classmethod
    def parse(cls: type[C], value, *, what: str | None = None) -> C:
        """``value`` as a member, else a one-line :class:`UsageError` naming the option and its values."""
        try:
            return cls(value)
        except ValueError:
            raise UsageError(f"unknown {what or cls.label()} {value!r} (choose from {', '.join(cls.values())})") \
                from None


class Attitude(Choice):
    """Where the ground is (docs/definitions.md, "Attitude")."""

    LEVEL = "level"
    PITCH = "pitch"


class ForkMode(Choice):
    """How the fork compresses over the stroke: held at top-out, at sag, or following the rear."""

    TOP = "top"
    SAG = "sag"
    FOLLOW = "follow"


class SprocketRadius(Choice):
    """The sprockets' radius: exact pitch circle, or the approximation ``teeth * pitch / (2 pi)``."""

    EXACT = "exact"
    APPROX = "approx"


class Kernel(Choice):
    """The solver kernel: numpy (always there) or numba (the ``fast`` extra)."""

    NUMPY = "numpy"
    NUMBA = "numba"


class Invalid(Choice):
    """What a curve stage does with a sample where the linkage does not assemble."""

    RAISE = "raise"
    NAN = "nan"


class ChainSide(Choice):
    """The side of an idler the chain passes."""

    OVER = "over"
    UNDER = "under"


class OutputFormat(Choice):
    """Text outputs of the commands (each command takes a subset)."""

    TABLE = "table"
    JSON = "json"
    CSV = "csv"


class ImageFormat(Choice):
    """Image outputs, by file suffix."""

    PNG = "png"
    SVG = "svg"
    PDF = "pdf"


class CadFormat(Choice):
    """CAD outputs of ``linkage export``: DXF (the ``cad`` extra) or SVG."""

    DXF = "dxf"
    SVG = "svg"


class SketchUnit(Choice):
    """The length unit of a CAD sketch (``linkage import --units``)."""

    MM = "mm"
    CM = "cm"
    M = "m"
    IN = "in"
    FT = "ft"

    @property
    def mm(self) -> float:
        """Millimetres per unit."""
        return {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "ft": 304.8}[self.value]


class InitialState(Choice):
    """How a ride simulation starts: chosen from the road, in steady state, or at static equilibrium."""

    AUTO = "auto"
    STEADY = "steady"
    STATIC = "static"


class ToleranceDistribution(Choice):
    """How a pivot tolerance ``±t`` is sampled: normal with ``±t`` = ±3 sigma, or uniform over ``±t``."""

    NORMAL = "normal"
    UNIFORM = "uniform"


class RoadInputs(Choice):
    """Which wheels a frequency response drives: both (with the wheelbase delay), front or rear."""

    BOTH = "both"
    FRONT = "front"
    REAR = "rear"


@dataclass(frozen=True)
class Bound:
    """An integer count's allowed range ``lo..hi`` (both included) and what it counts."""

    lo: int
    hi: int
    what: str

    def check(self, value, name: str) -> int:
        """``value`` as an int in range, else a one-line :class:`UsageError` naming ``name``."""
        try:
            ok = not isinstance(value, bool) and int(value) == value and self.lo <= int(value) <= self.hi
        except (TypeError, ValueError, OverflowError):
            ok = False
        if not ok:
            raise UsageError(f"{name} must be an integer from {self.lo} to {self.hi}, not {value}")
        return int(value)


#: The range of every count a command or function takes, by name.
BOUNDS: Mapping[str, Bound] = {
    "grid": Bound(2, 1000, "grid nodes along one axis of a pivot map"),
    "steps": Bound(2, 1_000_000, "stroke samples of one analysis"),
    "map_steps": Bound(2, 100_000, "stroke samples per candidate of a sensitivity map, and per analysis of the viewer"),
    "search_steps": Bound(11, 10_000, "stroke samples per candidate design of a search"),
    "search_size": Bound(1, 100_000, "designs kept, population and generations of a search"),
    "samples": Bound(8, 10_000_000, "designs sampled for a Pareto front"),
    "designs": Bound(1, 10_000_000, "designs a command evaluates (--samples, --popsize, --maxiter)"),
    "tolerance_samples": Bound(20, 1_000_000, "random samples of a tolerance analysis"),
    "workers": Bound(1, 256, "threads or dask workers"),
    "islands": Bound(1, 1024, "independent populations of one search"),
    "port": Bound(0, 65535, "TCP port (0: any free port)"),
}


def check_count(kind: str, value, name: str | None = None) -> int:
    """``value`` checked against ``BOUNDS[kind]``; ``name`` (default ``kind``) is what the message calls it."""
    return BOUNDS[kind].check(value, name or kind)


@dataclass(frozen=True)
class Settings:
    """How linkage computes (never what): every setting, with its default.

    Attributes
    ----------
    kernel : Kernel
        The solver kernel (``numpy``, or ``numba`` with the ``fast`` extra).
    cache : Path or None
        linkage's cache folder; the compiled kernels' source and numba's
        cache go in its ``kernels`` folder (None: :func:`default_cache`).
    """

    kernel: Kernel = Kernel.NUMPY
    cache: Path | None = None


_LOCK = threading.Lock()
_current = Settings()


def current() -> Settings:
    """The settings in force (shared by every thread of the process)."""
    return _current


def _settings(base: Settings, kernel=None, cache=None) -> Settings:
    changes: dict = {}
    if kernel is not None:
        changes["kernel"] = Kernel.parse(kernel)
    if cache is not None:
        changes["cache"] = Path(cache)
    return dataclasses.replace(base, **changes)


@contextlib.contextmanager
def using(*, kernel: Kernel | str | None = None, cache: str | Path | None = None) -> Iterator[Settings]:
    """Run a block under changed settings (None: keep the current one), restored after it.

    The settings are the process's (threads started inside the block see
    them), so blocks in concurrent threads should not set different values.
    """
    global _current
    new = _settings(_current, kernel, cache)
    with _LOCK:
        old, _current = _current, new
    try:
        yield new
    finally:
        with _LOCK:
            _current = old


def from_environment(environ: Mapping[str, str] | None = None) -> dict:
    """The settings the environment asks for, as keywords for :func:`using` (the command line's edge).

    ``LINKAGE_KERNEL`` (``numpy`` or ``numba``, default numpy) and
    ``LINKAGE_CACHE`` (a folder) are read; an unknown kernel is a one-line
    :class:`UsageError` naming the variable.
    """
    env = os.environ if environ is None else environ
    out: dict = {}
    kernel = env.get("LINKAGE_KERNEL", "").strip().lower()
    if kernel:
        if kernel not in Kernel.values():
            raise UsageError(f"LINKAGE_KERNEL must be one of {', '.join(Kernel.values())}, not {kernel!r}")
        out["kernel"] = Kernel(kernel)
    if env.get("LINKAGE_CACHE"):
        out["cache"] = Path(env["LINKAGE_CACHE"])
    return out


def wants_default(variable: str, environ: Mapping[str, str] | None = None) -> bool:
    """True if the environment variable ``variable`` is ``default``, False if it is unset or empty.

    For the command line's process-wide switches (``LINKAGE_MALLOC``).

    Raises
    ------
    UsageError
        If it holds anything else.
    """
    env = os.environ if environ is None else environ
    value = env.get(variable, "").strip().lower()
    if value not in ("", "default"):
        raise UsageError(f"{variable} must be 'default' or unset, not {env[variable].strip()!r}")
    return value == "default"


def default_cache() -> Path:
    """linkage's cache folder when :attr:`Settings.cache` is unset: ``$XDG_CACHE_HOME/linkage`` (or ``~/.cache``)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "linkage"
