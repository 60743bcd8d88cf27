"""Bikes: the validated description of a rear suspension.

A :class:`Bike` is an immutable value: named points (mm, BB origin, x towards
the front wheel, y up), the rigid bodies that carry them, the shock, the
wheels, the drivetrain, the brake and the mass centre.  :func:`load_bike`
reads one from a TOML file; :meth:`Bike.from_dict` builds one in code; both
run the same validation, so every bike that exists is well formed.
Kinematic consistency (one degree of freedom, assembly over the stroke) is
checked by the solver in :mod:`linkage.kinematics.solver`.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .errors import BikeFileError

__all__ = ["Body", "Shock", "Wheels", "Drivetrain", "Bike", "load_bike", "parse_gear"]

_KNOWN_TABLES = ("bike", "points", "frame", "links", "shock", "wheels", "drivetrain", "brake", "mass")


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
    """

    eyes: tuple[str, str]
    stroke: float
    eye_to_eye: float
    sag: float = 0.30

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
class Drivetrain:
    """Sprocket tooth counts and chain pitch (mm)."""

    chainrings: tuple[int, ...]
    cogs: tuple[int, ...]
    pitch: float = 12.7

    def default_gear(self) -> tuple[int, int]:
        """The first chainring with the cog nearest the middle of the cassette.

        With the cogs sorted by size, the middle is index ``n // 2`` (for an
        even count, the larger of the two middle cogs).
        """
        cogs = sorted(self.cogs)
        return self.chainrings[0], cogs[len(cogs) // 2]

    def radius(self, teeth: int | np.ndarray) -> np.ndarray:
        """Pitch radius ``p / (2 sin(pi / N))`` (mm) of a sprocket of ``teeth`` teeth."""
        from .chain import sprocket_radius

        return sprocket_radius(teeth, self.pitch)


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
    def with_points(self, moved: Mapping[str, Any]) -> "Bike":
        """A copy with some points moved, e.g. ``bike.with_points({"horst": (-400, 20)})``."""
        coords = self.coords.copy()
        for name, xy in moved.items():
            coords[self.index(name)] = _xy(xy, f"{self._where()}point {name!r}")
        coords.setflags(write=False)
        return replace(self, coords=coords)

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
                      "eye_to_eye": self.shock.eye_to_eye, "sag": self.shock.sag},
            "wheels": {"rear_axle": self.wheels.rear_axle, "front_axle": self.wheels.front_axle,
                       "rear_radius": self.wheels.rear_radius, "front_radius": self.wheels.front_radius},
            "drivetrain": {"chainrings": list(self.drivetrain.chainrings), "cogs": list(self.drivetrain.cogs),
                           "pitch": self.drivetrain.pitch},
            "brake": {"link": self.brake_link},
            "mass": {"centre": [float(v) for v in self.mass_centre]},
        }
        for key, value in self.sections.items():
            data[key] = _thaw(value)
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str | Path | None = None,
                  text: str | None = None) -> "Bike":
        """Build and validate a bike from bike-file data (parsed TOML).

        Parameters
        ----------
        data : mapping
            Tables as in the bike-file schema (see README).
        source : path, optional
            Named in error messages.
        text : str, optional
            The file's text, used to give line numbers in error messages.
        """
        return _Validator(data, source=Path(source) if source else None, text=text).bike()


def load_bike(path: str | Path) -> Bike:
    """Read and validate a bike file (TOML).

    Raises
    ------
    BikeFileError
        With the file name (and line, where known) for any malformed input.
    """
    from .fileio import read_text

    path = Path(path)
    text = read_text(path, what="bike file", error=BikeFileError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            msg = msg[: m.start()].strip()
            raise BikeFileError(f"{path}:{m.group(1)}: malformed TOML: {msg} (column {m.group(2)})") from None
        raise BikeFileError(f"{path}: malformed TOML: {msg}") from None
    return Bike.from_dict(data, source=path, text=text)


def parse_gear(text: str) -> tuple[int, int]:
    """Parse ``"32x24"`` into ``(32, 24)``."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if not m:
        raise BikeFileError(f"gear {text!r} is not CHAINRINGxCOG, e.g. 32x24")
    return int(m.group(1)), int(m.group(2))


# ---------------------------------------------------------------------------
def _thaw(value):
    if isinstance(value, Mapping):
        return {k: _thaw(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_thaw(v) for v in value]
    return value


def _freeze(value):
    if isinstance(value, Mapping):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(_freeze(v) for v in value)
    return value


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BikeFileError(f"{what} must be a number, not {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise BikeFileError(f"{what} must be finite, not {value}")
    return value


def _xy(value, what: str) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise BikeFileError(f"{what} must be [x, y], not {value!r}")
    return np.array([_number(value[0], f"{what} x"), _number(value[1], f"{what} y")])


class _Validator:
    """Turns parsed TOML into a Bike, naming file, line and key on every error."""

    def __init__(self, data, *, source: Path | None, text: str | None):
        self.data = data
        self.source = source
        self.lines = text.splitlines() if text else None

    # -- error helpers
    def where(self, table: str | None = None, key: str | None = None, index: int | None = None) -> str:
        prefix = f"{self.source}" if self.source else ""
        line = self.line_of(table, key, index)
        if prefix and line:
            return f"{prefix}:{line}: "
        return f"{prefix}: " if prefix else ""

    def line_of(self, table: str | None, key: str | None, index: int | None = None) -> int | None:
        """Line of ``key`` inside ``[table]`` (entry ``index`` of ``[[table]]``), or of its header."""
        if not self.lines or table is None:
            return None
        header = re.compile(r"^\s*\[\[?\s*" + re.escape(table) + r"\s*\]\]?\s*(#.*)?$")
        any_header = re.compile(r"^\s*\[")
        inside, found, seen = False, None, -1
        keyre = re.compile(r"^\s*[\"']?" + re.escape(key) + r"[\"']?\s*=") if key else None
        for i, line in enumerate(self.lines, 1):
            if header.match(line):
                seen += 1
                inside = index is None or seen == index
                if inside:
                    found = found or i
                continue
            if inside and any_header.match(line):
                inside = False
            if inside and keyre is not None and keyre.match(line):
                return i
        if key is not None and found is None:
            dotted = re.compile(r"^\s*" + re.escape(table) + r"\s*\.\s*[\"']?" + re.escape(key) + r"[\"']?\s*=")
            for i, line in enumerate(self.lines, 1):
                if dotted.match(line):
                    return i
        return found

    def fail(self, message: str, table: str | None = None, key: str | None = None, index: int | None = None):
        raise BikeFileError(f"{self.where(table, key, index)}{message}")

    def table(self, name: str, *, required: bool = True) -> Mapping:
        value = self.data.get(name)
        if value is None:
            if required:
                self.fail(f"missing [{name}] table")
            return {}
        if not isinstance(value, Mapping):
            self.fail(f"[{name}] must be a table", name)
        return value

    def num(self, table: str, mapping: Mapping, key: str, *, default=None, positive=False) -> float:
        if key not in mapping:
            if default is None:
                self.fail(f"[{table}] is missing {key!r}", table)
            return default
        try:
            value = _number(mapping[key], f"[{table}] {key}")
        except BikeFileError as exc:
            self.fail(str(exc), table, key)
        if positive and value <= 0:
            self.fail(f"[{table}] {key} must be positive, not {value:g}", table, key)
        return value

    def name_list(self, table: str, mapping: Mapping, key: str, points: Mapping, *,
                  index: int | None = None, what: str | None = None) -> tuple[str, ...]:
        what = what or f"[{table}]"
        value = mapping.get(key)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self.fail(f"{what} {key} must be a list of point names", table, key, index)
        for v in value:
            if v not in points:
                self.fail(f"{what} names unknown point {v!r}", table, key, index)
        if len(set(value)) != len(value):
            self.fail(f"{what} lists a point twice", table, key, index)
        return tuple(value)

    def point_name(self, table: str, mapping: Mapping, key: str, points: Mapping) -> str:
        value = mapping.get(key)
        if not isinstance(value, str):
            self.fail(f"[{table}] {key} must be a point name", table, key)
        if value not in points:
            self.fail(f"[{table}] {key} names unknown point {value!r}", table, key)
        return value

    # -- the schema
    def bike(self) -> Bike:
        if not isinstance(self.data, Mapping):
            self.fail("bike data must be a table")
        bike_t = self.table("bike")
        name = bike_t.get("name")
        if not isinstance(name, str) or not name.strip():
            self.fail("[bike] name must be a non-empty string", "bike", "name")

        points_t = self.table("points")
        if not points_t:
            self.fail("[points] is empty", "points")
        names, coords = [], []
        for pname, value in points_t.items():
            try:
                coords.append(_xy(value, f"point {pname!r}"))
            except BikeFileError as exc:
                self.fail(str(exc), "points", pname)
            names.append(pname)
        coords = np.array(coords, dtype=float).reshape(-1, 2)
        coords.setflags(write=False)

        frame_t = self.table("frame")
        frame = Body("frame", self.name_list("frame", frame_t, "points", points_t))
        if len(frame.points) < 1:
            self.fail("[frame] must list at least one point", "frame", "points")

        links_v = self.data.get("links")
        if not isinstance(links_v, list) or not links_v:
            self.fail("missing [[links]]: a suspension needs at least one moving body")
        links = []
        seen = {"frame"}
        for i, link in enumerate(links_v):
            if not isinstance(link, Mapping):
                self.fail(f"[[links]] entry {i + 1} must be a table", "links", None, i)
            lname = link.get("name")
            if not isinstance(lname, str) or not lname:
                self.fail(f"[[links]] entry {i + 1} needs a name", "links", None, i)
            if lname in seen:
                self.fail(f"body name {lname!r} is used twice", "links", "name", i)
            seen.add(lname)
            pts = self.name_list("links", link, "points", points_t, index=i, what=f"[[links]] body {lname!r}")
            if len(pts) < 2:
                self.fail(f"body {lname!r} has fewer than two points", "links", "points", i)
            links.append(Body(lname, pts))
        bodies = [frame, *links]
        for i, body in enumerate(bodies):
            xy = coords[[names.index(p) for p in body.points]]
            if len(body.points) >= 2 and np.ptp(xy, axis=0).max() < 1e-9:
                self.fail(f"body {body.name!r} has all its points at one place",
                          "links" if i else "frame", "points", i - 1 if i else None)
        carried = {p for b in bodies for p in b.points}
        for pname in names:
            if pname not in carried:
                self.fail(f"point {pname!r} is in no body (list it in [frame] or a [[links]] entry)",
                          "points", pname)

        shock_t = self.table("shock")
        eyes = shock_t.get("eyes")
        if (not isinstance(eyes, list) or len(eyes) != 2 or not all(isinstance(e, str) for e in eyes)):
            self.fail("[shock] eyes must be two point names", "shock", "eyes")
        for e in eyes:
            if e not in points_t:
                self.fail(f"[shock] eyes names unknown point {e!r}", "shock", "eyes")
        if eyes[0] == eyes[1]:
            self.fail("[shock] eyes are the same point", "shock", "eyes")
        for body in bodies:
            if eyes[0] in body.points and eyes[1] in body.points:
                self.fail(f"both shock eyes are on body {body.name!r}: the shock could never move",
                          "shock", "eyes")
        drawn = float(np.hypot(*(coords[names.index(eyes[0])] - coords[names.index(eyes[1])])))
        if drawn < 1e-6:
            self.fail("[shock] eyes are drawn at the same place", "shock", "eyes")
        stroke = self.num("shock", shock_t, "stroke", positive=True)
        e2e = self.num("shock", shock_t, "eye_to_eye", default=drawn, positive=True)
        sag = self.num("shock", shock_t, "sag", default=0.30)
        if not 0.0 < sag < 1.0:
            self.fail(f"[shock] sag must be a fraction of the stroke between 0 and 1, not {sag:g}",
                      "shock", "sag")
        if stroke >= e2e:
            self.fail(f"[shock] stroke {stroke:g} mm is not shorter than the eye-to-eye length "
                      f"{e2e:g} mm", "shock", "stroke")
        drawn_s = e2e - drawn
        tol = 1e-6 * e2e
        if drawn_s < -tol or drawn_s > stroke + tol:
            self.fail(f"[shock] the drawn eye-to-eye {drawn:.3f} mm is outside the stroke "
                      f"({e2e - stroke:g} to {e2e:g} mm)", "shock", "eye_to_eye")
        shock = Shock((eyes[0], eyes[1]), stroke, e2e, sag)

        wheels_t = self.table("wheels")
        rear = self.point_name("wheels", wheels_t, "rear_axle", points_t)
        front = self.point_name("wheels", wheels_t, "front_axle", points_t)
        if front not in frame.points:
            self.fail(f"front axle {front!r} must be a [frame] point", "wheels", "front_axle")
        if not any(rear in b.points for b in links):
            self.fail(f"rear axle {rear!r} must be on a moving body", "wheels", "rear_axle")
        wheels = Wheels(rear, front, self.num("wheels", wheels_t, "rear_radius", positive=True),
                        self.num("wheels", wheels_t, "front_radius", positive=True))

        drive_t = self.table("drivetrain")
        teeth = {}
        for key in ("chainrings", "cogs"):
            value = drive_t.get(key)
            if (not isinstance(value, list) or not value
                    or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 3 for v in value)):
                self.fail(f"[drivetrain] {key} must be a non-empty list of tooth counts (>= 3)",
                          "drivetrain", key)
            teeth[key] = tuple(value)
        drivetrain = Drivetrain(teeth["chainrings"], teeth["cogs"],
                                self.num("drivetrain", drive_t, "pitch", default=12.7, positive=True))

        brake_t = self.table("brake", required=False)
        brake = brake_t.get("link")
        axle_body = next(b for b in links if rear in b.points)
        if brake is None:
            brake = axle_body.name
        elif not isinstance(brake, str) or brake not in {b.name for b in links}:
            self.fail(f"[brake] link {brake!r} is not a [[links]] body", "brake", "link")

        mass_t = self.table("mass")
        try:
            centre = _xy(mass_t.get("centre"), "[mass] centre")
        except BikeFileError as exc:
            self.fail(str(exc), "mass", "centre")
        centre.setflags(write=False)

        extra = {k: _freeze(v) for k, v in self.data.items() if k not in _KNOWN_TABLES}
        return Bike(name=name, point_names=tuple(names), coords=coords, frame=frame, links=tuple(links),
                    shock=shock, wheels=wheels, drivetrain=drivetrain, brake_link=brake,
                    mass_centre=centre, sections=MappingProxyType(extra), source=self.source)
