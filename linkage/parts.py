"""The parts of a :class:`~linkage.bike.Bike`: bodies, the shock, the wheels, the drivetrain, the front end.

Immutable values, built by :class:`linkage.validate.Validator` from the
tables of a bike file.  Units: mm, degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .chain import sprocket_radius
from .errors import UsageError

__all__ = ["TOPOUT_TOLERANCE", "Body", "Shock", "Wheels", "Idler", "Drivetrain", "Fork", "Geometry"]

#: A drawn shock length up to this much (mm) longer than ``eye_to_eye`` is taken as top-out.
TOPOUT_TOLERANCE = 0.05


@dataclass(frozen=True)
class Body:
    """A rigid body: a name and the names of the points it carries."""

    name: str
    points: tuple[str, ...]


@dataclass(frozen=True)
class Shock:
    """The shock: a variable distance between two eyes.

    Attributes
    ----------
    eyes : tuple of str
        The two eye points.
    stroke : float
        Usable stroke (mm).
    eye_to_eye : float
        Eye-to-eye length at top-out (mm).
    sag : float
        Sag as a fraction of the stroke.
    eye_to_eye_given : bool
        Whether the file gives ``eye_to_eye``; when it does not, the
        top-out length is the drawn length and follows a moved shock eye.
    """

    eyes: tuple[str, str]
    stroke: float
    eye_to_eye: float
    sag: float = 0.30
    eye_to_eye_given: bool = True

    @property
    def sag_stroke(self) -> float:
        """Shock stroke at sag (mm)."""
        return self.sag * self.stroke


@dataclass(frozen=True)
class Wheels:
    """Wheel axles (point names) and tyre radii (mm)."""

    rear_axle: str
    front_axle: str
    rear_radius: float
    front_radius: float


@dataclass(frozen=True)
class Idler:
    """A free-turning sprocket on the tension run.

    Attributes
    ----------
    point : str
        Its centre: a named point, moving with the body (or bodies) listing it.
    teeth : int
    side : {"over", "under"}
        ``"over"``: the chain passes over it (the idler pushes the chain up);
        ``"under"``: the chain passes beneath it.
    """

    point: str
    teeth: int
    side: str = "over"


@dataclass(frozen=True)
class Drivetrain:
    """Sprocket tooth counts, chain pitch (mm), idlers and gearbox.

    Attributes
    ----------
    chainrings : tuple of int
        Front sprocket tooth counts (chainrings, or a gearbox's output sprocket).
    cogs : tuple of int
    pitch : float
    idlers : tuple of Idler
        In order along the tension run from the front sprocket to the cog.
    output : str or None
        Frame point where the front sprocket turns (None: the BB, the origin).
    gearbox_ratios : tuple of float
        Crank turns per output-sprocket turn (empty: no gearbox, ratio 1).
    """

    chainrings: tuple[int, ...]
    cogs: tuple[int, ...]
    pitch: float = 12.7
    idlers: tuple[Idler, ...] = ()
    output: str | None = None
    gearbox_ratios: tuple[float, ...] = ()

    @property
    def routed(self) -> bool:
        """Whether the chain needs the routing stage (idlers, or a front sprocket off the BB)."""
        return bool(self.idlers) or self.output is not None

    def gearbox_ratio(self, ratio=None) -> float:
        """Validate a gearbox ratio (None: the first listed, or 1 without a gearbox)."""
        if ratio is None:
            return float(self.gearbox_ratios[0]) if self.gearbox_ratios else 1.0
        try:
            value = float(ratio)
        except (TypeError, ValueError):
            raise UsageError(f"gearbox ratio must be a number, not {ratio!r}") from None
        if not self.gearbox_ratios:
            if value != 1.0:
                raise UsageError(f"gearbox ratio {ratio}: the bike has no gearbox ([drivetrain] gearbox_ratios)")
            return 1.0
        for r in self.gearbox_ratios:
            if abs(r - value) <= 1e-9 * max(1.0, abs(r)):
                return float(r)
        raise UsageError(f"gearbox ratio {ratio}: not one of the bike's ratios "
                         f"{', '.join(f'{r:g}' for r in self.gearbox_ratios)}")

    def default_gear(self) -> tuple[int, int]:
        """The first chainring with the cog nearest the middle of the cassette.

        With the cogs sorted by size, the middle is index ``n // 2`` (for an
        even count, the larger of the two middle cogs).
        """
        cogs = sorted(self.cogs)
        return self.chainrings[0], cogs[len(cogs) // 2]

    def radius(self, teeth: int | np.ndarray) -> np.ndarray:
        """Pitch radius ``p / (2 sin(pi / N))`` (mm) of a sprocket of ``teeth`` teeth."""
        return sprocket_radius(teeth, self.pitch)


@dataclass(frozen=True)
class Fork:
    """The suspension fork: travel (mm, along the steering axis) and sag (fraction of the travel)."""

    travel: float
    sag: float = 0.20

    @property
    def sag_compression(self) -> float:
        """Fork compression at sag (mm)."""
        return self.sag * self.travel


@dataclass(frozen=True)
class Geometry:
    """Frame points of the geometry: the steering axis (``head_top``, ``head_bottom``) and the saddle."""

    head_top: str
    head_bottom: str
    saddle: str
