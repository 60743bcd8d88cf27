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

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, NoReturn

import numpy as np

from . import schema as _schema
from .errors import BikeFileError

__all__ = ["Body", "Shock", "Wheels", "Idler", "Drivetrain", "Fork", "Geometry", "Bike", "load_bike", "parse_gear"]

#: Tables read into :class:`Bike` fields; every other table of the schema is kept in ``Bike.sections``.
_KNOWN_TABLES = ("bike", "points", "frame", "links", "shock", "wheels", "drivetrain", "brake", "mass", "fork",
                 "geometry")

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
        from .errors import UsageError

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
        from .chain import sprocket_radius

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
            "brake": {"link": self.brake_link},
            "mass": {"centre": [float(v) for v in self.mass_centre]},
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
        source = Path(source) if source else None
        _check_counts(data, source)
        bike = _Validator(data, source=source, text=text).bike()
        from .sanity import check_static

        check_static(bike)
        return bike


def load_bike(path: str | Path) -> Bike:
    """Read and validate a bike file (TOML).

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
    from .fileio import read_text

    path = Path(path)
    text = read_text(path, what="bike file", error=BikeFileError, limit=MAX_FILE_BYTES)
    try:
        data = tomllib.loads(text)
    except ValueError as exc:
        if not isinstance(exc, tomllib.TOMLDecodeError):  # an integer beyond Python's digit limit
            raise _huge_integer(path, text) from None
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            msg = msg[: m.start()].strip()
            raise BikeFileError(f"{path}:{m.group(1)}: malformed TOML: {msg} (column {m.group(2)})") from None
        raise BikeFileError(f"{path}: malformed TOML: {msg}") from None
    return Bike.from_dict(data, source=path, text=text)


#: Most points, and most [[links]] bodies, a bike may have (validation grows faster than linearly).
MAX_POINTS = 1000
MAX_LINKS = 1000
#: Largest bike file read (bytes).
MAX_FILE_BYTES = 1 << 20


def _check_counts(data, source) -> None:
    """Refuse bike data with more points or links than :data:`MAX_POINTS` / :data:`MAX_LINKS`."""
    if not isinstance(data, Mapping):
        return
    where = f"{source}: " if source else ""
    for table, limit in (("points", MAX_POINTS), ("links", MAX_LINKS)):
        value = data.get(table)
        if isinstance(value, (Mapping, list)) and len(value) > limit:
            what = "[points]" if table == "points" else "[[links]]"
            raise BikeFileError(f"{where}{what} has {len(value)} entries, more than the {limit} a bike file may have")


def parse_gear(text: str) -> tuple[int, int]:
    """Parse ``"32x24"`` into ``(32, 24)``."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if not m:
        raise BikeFileError(f"gear {text!r} is not CHAINRINGxCOG, e.g. 32x24")
    return int(m.group(1)), int(m.group(2))


# ---------------------------------------------------------------------------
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




class _Validator:
    """Turns parsed TOML into a Bike, naming file, line and key on every error.

    Types, ranges and unknown names are checked by :func:`linkage.schema.validate`
    first; this class checks what the data alone cannot say (names that must
    exist, bodies, the shock's geometry) and builds the objects.
    """

    def __init__(self, data, *, source: Path | None, text: str | None):
        self.data = data
        self.source = source
        self.text = text
        self.lines = _schema._Lines(text)

    # -- error helpers
    def where(self, table: str | None = None, key: str | None = None, index: int | None = None) -> str:
        prefix = f"{self.source}" if self.source else ""
        line = self.line_of(table, key, index)
        if prefix and line:
            return f"{prefix}:{line}: "
        return f"{prefix}: " if prefix else ""

    def line_of(self, table: str | None, key: str | None, index: int | None = None) -> int | None:
        """Line of ``key`` inside ``[table]`` (entry ``index`` of ``[[table]]``), or of its header."""
        if table is None:
            return None
        return self.lines.find((table,) if index is None else (table, index), key)

    def fail(self, message: str, table: str | None = None, key: str | None = None,
             index: int | None = None) -> NoReturn:
        raise BikeFileError(f"{self.where(table, key, index)}{message}")

    def num(self, table: str, mapping: Mapping, key: str) -> float:
        """A number the schema has checked, or its default."""
        value = mapping.get(key, _schema.default(table, key))
        return float(value)

    def name_list(self, table: str, mapping: Mapping, key: str, points: Mapping, *,
                  index: int | None = None, what: str | None = None) -> tuple[str, ...]:
        what = what or f"[{table}]"
        value = mapping[key]
        for v in value:
            if v not in points:
                self.fail(f"{what} names unknown point {v!r}", table, key, index)
        if len(set(value)) != len(value):
            self.fail(f"{what} lists a point twice", table, key, index)
        return tuple(value)

    def point_name(self, table: str, mapping: Mapping, key: str, points: Mapping) -> str:
        value = mapping[key]
        if value not in points:
            self.fail(f"[{table}] {key} names unknown point {value!r}", table, key)
        return value

    # -- the checks the schema cannot make
    def bike(self) -> Bike:
        _schema.validate(self.data, source=self.source, text=self.text)
        data = self.data
        name = data["bike"]["name"]

        points_t = data["points"]
        if not points_t:
            self.fail("[points] is empty", "points")
        names = list(points_t)
        coords = np.array([[float(v) for v in xy] for xy in points_t.values()], dtype=float).reshape(-1, 2)
        coords.setflags(write=False)

        frame_t = data["frame"]
        frame = Body("frame", self.name_list("frame", frame_t, "points", points_t))

        links = []
        seen = {"frame"}
        for i, link in enumerate(data["links"]):
            lname = link["name"]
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
        idler_points = [e.get("point") for e in data["drivetrain"].get("idlers", ())]
        for i, pname in enumerate(idler_points):  # an idler's point first: its error names the idler
            if pname in points_t and pname not in carried:
                raise BikeFileError(f"{self.where_path(('drivetrain', 'idlers', i), 'point')}[[drivetrain.idlers]] "
                                    f"idler {pname!r} is in no body (list its point in [frame] or a [[links]] entry)")
        for pname in names:
            if pname not in carried:
                self.fail(f"point {pname!r} is in no body (list it in [frame] or a [[links]] entry)",
                          "points", pname)

        shock = self.shock(data["shock"], points_t, names, coords, bodies)

        wheels_t = data["wheels"]
        rear = self.point_name("wheels", wheels_t, "rear_axle", points_t)
        front = self.point_name("wheels", wheels_t, "front_axle", points_t)
        if front not in frame.points:
            self.fail(f"front axle {front!r} must be a [frame] point", "wheels", "front_axle")
        if not any(rear in b.points for b in links):
            self.fail(f"rear axle {rear!r} must be on a moving body", "wheels", "rear_axle")
        wheels = Wheels(rear, front, self.num("wheels", wheels_t, "rear_radius"),
                        self.num("wheels", wheels_t, "front_radius"))

        drivetrain = self.drivetrain(data["drivetrain"], points_t, frame, bodies)

        brake = data.get("brake", {}).get("link")
        axle_body = next(b for b in links if rear in b.points)
        if brake is None:
            brake = axle_body.name
        elif brake not in {b.name for b in links}:
            self.fail(f"[brake] link {brake!r} is not a [[links]] body", "brake", "link")

        centre = np.array([float(v) for v in data["mass"]["centre"]])
        centre.setflags(write=False)

        fork, geometry = self.front_end(data, points_t, names, coords, frame, wheels)
        extra = {k: _freeze(v) for k, v in data.items() if k not in _KNOWN_TABLES}
        return Bike(name=name, point_names=tuple(names), coords=coords, frame=frame, links=tuple(links),
                    shock=shock, wheels=wheels, drivetrain=drivetrain, brake_link=brake,
                    mass_centre=centre, sections=MappingProxyType(extra), source=self.source,
                    fork=fork, geometry=geometry)

    def front_end(self, data, points_t, names, coords, frame, wheels) -> tuple[Fork | None, Geometry | None]:
        """The ``[fork]`` and ``[geometry]`` tables: what the schema cannot check about them."""
        fork_t, geo_t = data.get("fork"), data.get("geometry")
        if fork_t is not None and geo_t is None:
            self.fail("[fork] needs a [geometry] table: the fork slides along the steering axis through "
                      "[geometry] head_tube", "fork")
        if geo_t is None:
            return None, None
        top, bottom = geo_t["head_tube"]
        for p in (top, bottom):
            if p not in points_t:
                self.fail(f"[geometry] head_tube names unknown point {p!r}", "geometry", "head_tube")
            if p not in frame.points:
                self.fail(f"[geometry] head_tube point {p!r} must be a [frame] point", "geometry", "head_tube")
        saddle = self.point_name("geometry", geo_t, "saddle", points_t)
        if saddle not in frame.points:
            self.fail(f"[geometry] saddle {saddle!r} must be a [frame] point", "geometry", "saddle")
        xy = {p: coords[names.index(p)] for p in (top, bottom, saddle, wheels.front_axle)}
        axis = xy[top] - xy[bottom]
        length = float(np.hypot(*axis))
        if top == bottom or length < 1e-6:
            self.fail(f"[geometry] head_tube points {top!r} and {bottom!r} are drawn at the same place",
                      "geometry", "head_tube")
        if axis[1] <= 0.0:
            self.fail(f"[geometry] head_tube lists the top point first: {top!r} is drawn no higher than "
                      f"{bottom!r}", "geometry", "head_tube")
        if float(np.hypot(*xy[saddle])) < 1e-6:
            self.fail(f"[geometry] saddle {saddle!r} is drawn at the BB: the seat angle is undefined",
                      "geometry", "saddle")
        # how far the drawn (top-out) front axle sits below the head tube's bottom, along the axis
        below = -float((xy[wheels.front_axle] - xy[bottom]) @ axis) / length
        if below <= 0.0:
            self.fail(f"[geometry] the front axle {wheels.front_axle!r} is drawn {-below:.1f} mm above the "
                      f"head tube's bottom {bottom!r} along the steering axis", "geometry", "head_tube")
        geometry = Geometry(top, bottom, saddle)
        if fork_t is None:
            return None, geometry
        travel = self.num("fork", fork_t, "travel")
        if travel >= below:
            self.fail(f"[fork] travel {travel:g} mm would move the front axle past the crown: the axle is "
                      f"drawn {below:.1f} mm below the head tube's bottom {bottom!r} along the steering axis",
                      "fork", "travel")
        return Fork(travel, self.num("fork", fork_t, "sag")), geometry

    def drivetrain(self, drive_t, points_t, frame, bodies) -> Drivetrain:
        """Sprockets, idlers and gearbox (the schema has checked types, teeth >= 6, sides, ratios > 0)."""
        output = drive_t.get("output")
        if output is not None:
            output = self.point_name("drivetrain", drive_t, "output", points_t)
            if output not in frame.points:
                self.fail(f"[drivetrain] output {output!r} must be a [frame] point (the gearbox turns "
                          "the front sprocket about a point fixed to the frame)", "drivetrain", "output")
        idlers: list[Idler] = []
        for i, entry in enumerate(drive_t.get("idlers", ())):
            path = ("drivetrain", "idlers", i)
            point = entry["point"]
            if point not in points_t:
                raise BikeFileError(f"{self.where_path(path, 'point')}[[drivetrain.idlers]] idler {i + 1} "
                                    f"names unknown point {point!r}")
            if any(point == other.point for other in idlers):
                raise BikeFileError(f"{self.where_path(path, 'point')}[[drivetrain.idlers]] idler {point!r} "
                                    "is listed twice")
            idlers.append(Idler(point, int(entry["teeth"]), entry.get("side", "over")))
        ratios = tuple(float(r) for r in drive_t.get("gearbox_ratios", ()))
        return Drivetrain(tuple(drive_t["chainrings"]), tuple(drive_t["cogs"]),
                          self.num("drivetrain", drive_t, "pitch"), idlers=tuple(idlers), output=output,
                          gearbox_ratios=ratios)

    def where_path(self, path: tuple, key: str | None) -> str:
        prefix = f"{self.source}" if self.source else ""
        line = self.lines.find(path, key) if self.text else None
        if prefix and line:
            return f"{prefix}:{line}: "
        return f"{prefix}: " if prefix else ""

    def shock(self, shock_t, points_t, names, coords, bodies) -> Shock:
        eyes = shock_t["eyes"]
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
        stroke = self.num("shock", shock_t, "stroke")
        given = "eye_to_eye" in shock_t
        e2e = float(shock_t["eye_to_eye"]) if given else drawn
        sag = self.num("shock", shock_t, "sag")
        if stroke >= e2e:
            self.fail(f"[shock] stroke {stroke:g} mm is not shorter than the eye-to-eye length "
                      f"{e2e:g} mm", "shock", "stroke")
        drawn_s = e2e - drawn
        if drawn_s < -TOPOUT_TOLERANCE - 1e-9 or drawn_s > stroke + 1e-6 * e2e:
            self.fail(f"[shock] the drawn eye-to-eye {drawn:.3f} mm is outside the stroke "
                      f"({e2e - stroke:g} to {e2e:g} mm; up to {TOPOUT_TOLERANCE:g} mm longer than "
                      "eye_to_eye is taken as top-out)", "shock", "eye_to_eye")
        return Shock((eyes[0], eyes[1]), stroke, e2e, sag, eye_to_eye_given=given)
