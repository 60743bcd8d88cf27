"""Bikes: the validated description of a rear suspension.

A :class:`Bike` is an immutable value: named points (mm, BB origin, x towards
the front wheel, y up), the rigid bodies that carry them, the shock, the
wheels, the drivetrain, the brake and the mass centre (its parts are in
:mod:`linkage.parts`).  :meth:`Bike.from_dict` builds one from the tables of
a bike file, and :func:`linkage.load_bike` reads one from the file; both run
the same validation (:mod:`linkage.chart` for a ``[chart]``,
:mod:`linkage.validate`, then :func:`linkage.plausibility.check_static`), so
every bike that exists is well formed.
Kinematic consistency (one degree of freedom, assembly over the stroke) is
checked by the solver in :mod:`linkage.kinematics.solver`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .chart import resolve
from .errors import BikeFileError
from .parts import TOPOUT_TOLERANCE, Body, Drivetrain, Fork, Geometry, Idler, Shock, Wheels
from .plausibility import check_static
from .validate import Validator, check_counts, check_text

__all__ = ["Bike", "parse_gear", "TOPOUT_TOLERANCE", "Body", "Shock", "Wheels", "Idler", "Drivetrain", "Fork",
           "Geometry"]


@dataclass(frozen=True, eq=False)
class Bike:
    """A validated rear-suspension description.

    Attributes
    ----------
    name : str
    point_names : tuple of str, length n
    coords : ndarray, shape (n, 2)
        Drawn coordinates of the points (mm), in ``point_names`` order.
    frame : Body
        The fixed front triangle.
    links : tuple of Body
        Every other rigid body, in file order.
    shock, wheels, drivetrain : Shock, Wheels, Drivetrain
    brake_link : str
        Body carrying the rear brake caliper.
    mass_centre : ndarray, shape (2,)
        Bike + rider centre of mass (mm), fixed to the frame.
    sections : mapping
        Extra top-level TOML tables (for example ``[ride]``), as plain data.
    source : Path or None
        File the bike was read from.
    fork : Fork or None
        The ``[fork]`` table (the front axle is drawn with the fork at top-out).
    geometry : Geometry or None
        The ``[geometry]`` table (steering axis and saddle points).

    Bikes compare by identity; the solver keeps its derived data for each
    live bike itself (nothing is stored on the bike).
    """

    name: str
    point_names: tuple[str, ...]
    coords: np.ndarray
    frame: Body
    links: tuple[Body, ...]
    shock: Shock
    wheels: Wheels
    drivetrain: Drivetrain
    brake_link: str
    mass_centre: np.ndarray
    sections: Mapping[str, Any] = field(default_factory=dict)
    source: Path | None = None
    fork: Fork | None = None
    geometry: Geometry | None = None
    brake_caliper: str | None = None
    brake_rotor_radius: float | None = None
    mass_total: float | None = None

    def __repr__(self) -> str:
        s = self.shock
        src = f", source={str(self.source)!r}" if self.source else ""
        return (f"Bike({self.name!r}, {len(self.point_names)} points, {len(self.links)} links, "
                f"shock {s.eye_to_eye:g} x {s.stroke:g} mm{src})")

    # ------------------------------------------------------------------ access
    @property
    def bodies(self) -> tuple[Body, ...]:
        """The frame followed by the links."""
        return (self.frame, *self.links)

    def index(self, name: str) -> int:
        """Index of point ``name`` in :attr:`coords`."""
        try:
            return self.point_names.index(name)
        except ValueError:
            raise BikeFileError(f"{self._where()}unknown point {name!r}") from None

    def point(self, name: str) -> np.ndarray:
        """Drawn coordinates (mm) of point ``name``, shape (2,)."""
        return self.coords[self.index(name)].copy()

    @property
    def axle_body(self) -> Body:
        """The body carrying the rear axle: the first link, in file order, that lists it."""
        for body in self.links:
            if self.wheels.rear_axle in body.points:
                return body
        raise BikeFileError(f"{self._where()}rear axle {self.wheels.rear_axle!r} is on no link")

    def body(self, name: str) -> Body:
        """The body called ``name``."""
        for body in self.bodies:
            if body.name == name:
                return body
        raise BikeFileError(f"{self._where()}unknown body {name!r}")

    def gear(self, gear: str | tuple[int, int] | None = None) -> tuple[int, int]:
        """Validate a gear (``"32x24"`` or ``(32, 24)``; None: the default gear)."""
        if gear is None:
            return self.drivetrain.default_gear()
        ring, cog = parse_gear(gear) if isinstance(gear, str) else (int(gear[0]), int(gear[1]))
        if ring not in self.drivetrain.chainrings:
            raise BikeFileError(f"{self._where()}gear {ring}x{cog}: no {ring}-tooth chainring "
                                f"(the file lists {list(self.drivetrain.chainrings)})")
        if cog not in self.drivetrain.cogs:
            raise BikeFileError(f"{self._where()}gear {ring}x{cog}: no {cog}-tooth cog "
                                f"(the file lists {list(self.drivetrain.cogs)})")
        return ring, cog

    def _where(self) -> str:
        return f"{self.source}: " if self.source else ""

    # --------------------------------------------------------------- building
    def with_points(self, moved: Mapping[str, Any], *, eye_to_eye: float | None = None) -> "Bike":
        """A validated copy with some points moved, e.g. ``bike.with_points({"horst": (-400, 20)})``.

        The copy goes through the same validation as :meth:`from_dict`.  When
        the file gave no ``eye_to_eye``, the top-out length stays the drawn
        one (it follows a moved shock eye); ``eye_to_eye`` sets it instead.
        """
        data = self.to_dict()
        for name, xy in moved.items():
            self.index(name)
            data["points"][name] = xy.tolist() if isinstance(xy, np.ndarray) else list(xy) \
                if isinstance(xy, (list, tuple)) else xy
        if eye_to_eye is not None:
            data["shock"]["eye_to_eye"] = eye_to_eye
        return Bike.from_dict(data, source=self.source)

    def with_shock(self, **changes) -> "Bike":
        """A validated copy with shock fields replaced (``stroke``, ``eye_to_eye``, ``sag``)."""
        data = self.to_dict()
        data["shock"].update(changes)
        return Bike.from_dict(data, source=self.source)

    def to_dict(self) -> dict:
        """Plain data in the bike-file schema (round-trips through :meth:`from_dict`)."""
        data = {
            "bike": {"name": self.name},
            "points": {n: [float(x), float(y)] for n, (x, y) in zip(self.point_names, self.coords)},
            "frame": {"points": list(self.frame.points)},
            "links": [{"name": b.name, "points": list(b.points)} for b in self.links],
            "shock": {"eyes": list(self.shock.eyes), "stroke": self.shock.stroke,
                      **({"eye_to_eye": self.shock.eye_to_eye} if self.shock.eye_to_eye_given else {}),
                      "sag": self.shock.sag},
            "wheels": {"rear_axle": self.wheels.rear_axle, "front_axle": self.wheels.front_axle,
                       "rear_radius": self.wheels.rear_radius, "front_radius": self.wheels.front_radius},
            "drivetrain": self._drivetrain_dict(),
            "brake": {"link": self.brake_link,
                      **({"caliper": self.brake_caliper} if self.brake_caliper is not None else {}),
                      **({"rotor_radius": self.brake_rotor_radius} if self.brake_rotor_radius is not None else {})},
            "mass": {"centre": [float(v) for v in self.mass_centre],
                     **({"total": self.mass_total} if self.mass_total is not None else {})},
        }
        if self.fork is not None:
            data["fork"] = {"travel": self.fork.travel, "sag": self.fork.sag}
        if self.geometry is not None:
            g = self.geometry
            data["geometry"] = {"head_tube": [g.head_top, g.head_bottom], "saddle": g.saddle}
        for key, value in self.sections.items():
            data[key] = _thaw(value)
        return data

    def _drivetrain_dict(self) -> dict:
        d = self.drivetrain
        out = {"chainrings": list(d.chainrings), "cogs": list(d.cogs), "pitch": d.pitch}
        if d.output is not None:
            out["output"] = d.output
        if d.gearbox_ratios:
            out["gearbox_ratios"] = list(d.gearbox_ratios)
        if d.idlers:
            out["idlers"] = [{"point": i.point, "teeth": i.teeth, "side": i.side} for i in d.idlers]
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str | Path | None = None,
                  text: str | None = None, size: str | None = None) -> "Bike":
        """Build and validate a bike from bike-file data (parsed TOML).

        Parameters
        ----------
        data : mapping
            Tables as in the bike-file schema (see README).
        source : path, optional
            Named in error messages.
        text : str, optional
            The file's text, used to give line numbers in error messages.
        size : str, optional
            One of the data's ``[sizes.NAME]`` tables (see :mod:`linkage.chart`).
        """
        where = Path(source) if source else None
        data = resolve(data, size=size, source=where, text=text, build=cls._unchecked)
        check_counts(data, where)
        check_text(data, where)
        bike = Validator(data, source=where, text=text).bike(cls)
        check_static(bike)
        return bike

    @classmethod
    def _unchecked(cls, data: Mapping[str, Any]) -> "Bike":
        """A bike from already-resolved data, validated but not judged for plausibility (a chart's probe)."""
        return Validator(data, source=None, text=None).bike(cls)


def parse_gear(text: str) -> tuple[int, int]:
    """Parse ``"32x24"`` into ``(32, 24)`` (at most 6 digits each: the digits are counted before ``int()``)."""
    text = str(text)
    m = re.fullmatch(r"\s*(\d{1,6})\s*[xX]\s*(\d{1,6})\s*", text) if len(text) <= 40 else None
    if not m:
        shown = repr(text) if len(text) <= 40 else f"{text[:20]!r}... ({len(text)} characters)"
        raise BikeFileError(f"gear {shown} is not CHAINRINGxCOG, e.g. 32x24")
    return int(m.group(1)), int(m.group(2))


def _thaw(value):
    if isinstance(value, Mapping):
        return {k: _thaw(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_thaw(v) for v in value]
    return value

