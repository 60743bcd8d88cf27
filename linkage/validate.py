"""Validating bike-file data (parsed TOML) into a :class:`~linkage.bike.Bike`.

Validation runs in three stages, each naming the file, line and key of the
first problem: :func:`linkage.schema.validate` checks types, ranges and
unknown names; the :class:`Validator` here checks what the data alone cannot
say (names that must exist, bodies, the shock's and the front end's geometry)
and builds the objects; :func:`linkage.plausibility.check_static` refuses what
is not a suspension.  :meth:`Bike.from_dict <linkage.bike.Bike.from_dict>` runs them in order,
for the tables of a file (:func:`linkage.bikefile.load_bike`) or built in
code.
"""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Mapping, NoReturn

import numpy as np

from . import schema as _schema
from .parts import TOPOUT_TOLERANCE, Body, Drivetrain, Fork, Geometry, Idler, Shock, Wheels
from .errors import BikeFileError
from .terminal import MAX_ARGUMENT_CHARS

if TYPE_CHECKING:
    from .bike import Bike

__all__ = ["check_counts", "check_text", "MAX_POINTS", "MAX_LINKS", "MAX_FILE_BYTES"]

#: Tables read into :class:`Bike` fields; every other table of the schema is kept in ``Bike.sections``.
_KNOWN_TABLES = ("bike", "points", "frame", "links", "shock", "wheels", "drivetrain", "brake", "mass", "fork",
                 "geometry")


#: Most points, and most [[links]] bodies, a bike may have (validation grows faster than linearly).
MAX_POINTS = 1000
MAX_LINKS = 1000
#: Largest bike file read (bytes).
MAX_FILE_BYTES = 1 << 20


def check_counts(data, source) -> None:
    """Refuse bike data with more points or links than :data:`MAX_POINTS` / :data:`MAX_LINKS`."""
    if not isinstance(data, Mapping):
        return
    where = f"{source}: " if source else ""
    for table, limit in (("points", MAX_POINTS), ("links", MAX_LINKS)):
        value = data.get(table)
        if isinstance(value, (Mapping, list)) and len(value) > limit:
            what = "[points]" if table == "points" else "[[links]]"
            raise BikeFileError(f"{where}{what} has {len(value)} entries, more than the {limit} a bike file may have")


def check_text(data, source) -> None:
    """Refuse any name or text of the bike data longer than :data:`MAX_TEXT` characters (keys included).

    A 200 000-character bike name would take minutes to lay out in a plot's
    legend; nothing in a bike file needs more than a path's length.
    """
    where = f"{source}: " if source else ""
    stack = [(data, "")]
    while stack:
        value, at = stack.pop()
        if isinstance(value, str) and len(value) > MAX_ARGUMENT_CHARS:
            raise BikeFileError(f"{where}{at or 'a value'} is a text of {len(value):,} characters; "
                                f"at most {MAX_ARGUMENT_CHARS:,}")
        if isinstance(value, Mapping):
            for k, v in value.items():
                if isinstance(k, str) and len(k) > MAX_ARGUMENT_CHARS:
                    raise BikeFileError(f"{where}a key of {len(k):,} characters in {at or 'the file'}; "
                                        f"at most {MAX_ARGUMENT_CHARS:,}")
                stack.append((v, f"{at}.{k}" if at else str(k)))
        elif isinstance(value, list):
            stack.extend((v, at) for v in value)


def _freeze(value):
    if isinstance(value, Mapping):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(_freeze(v) for v in value)
    return value


class Validator:
    """Turns parsed TOML into a Bike, naming file, line and key on every error.

    Types, ranges and unknown names are checked by :func:`linkage.schema.validate`
    first; this class checks what the data alone cannot say (names that must
    exist, bodies, the shock's geometry) and builds the objects.
    """

    def __init__(self, data, *, source: Path | None, text: str | None):
        self.data = data
        self.source = source
        self.text = text
        self.lines = _schema.SourceLines(text)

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
    def bike(self, cls: type[Bike]) -> Bike:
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
        for key in ("rear_radius", "front_radius"):
            if key not in wheels_t:
                self.fail(f"[wheels] {key} is missing (a number; or give [chart] {key.split('_')[0]}_wheel and "
                          f"{key.split('_')[0]}_tyre)", "wheels")
        wheels = Wheels(rear, front, self.num("wheels", wheels_t, "rear_radius"),
                        self.num("wheels", wheels_t, "front_radius"))

        drivetrain = self.drivetrain(data["drivetrain"], points_t, frame, bodies)

        brake = data.get("brake", {}).get("link")
        axle_body = next(b for b in links if rear in b.points)
        if brake is None:
            brake = axle_body.name
        elif brake not in {b.name for b in links}:
            self.fail(f"[brake] link {brake!r} is not a [[links]] body", "brake", "link")
        caliper = data.get("brake", {}).get("caliper")
        if caliper is not None and caliper not in next(b for b in links if b.name == brake).points:
            self.fail(f"[brake] caliper {caliper!r} is not a point of the caliper's body {brake!r}", "brake",
                      "caliper")
        rotor = data.get("brake", {}).get("rotor_radius")
        if rotor is not None and caliper is None:
            self.fail("[brake] rotor_radius needs [brake] caliper (the point at the pads)", "brake", "rotor_radius")
        total = data["mass"].get("total")

        centre = np.array([float(v) for v in data["mass"]["centre"]])
        centre.setflags(write=False)

        fork, geometry = self.front_end(data, points_t, names, coords, frame, wheels)
        extra = {k: _freeze(v) for k, v in data.items() if k not in _KNOWN_TABLES}
        return cls(name=name, point_names=tuple(names), coords=coords, frame=frame, links=tuple(links),
                    shock=shock, wheels=wheels, drivetrain=drivetrain, brake_link=brake,
                    mass_centre=centre, sections=MappingProxyType(extra), source=self.source,
                    brake_caliper=caliper, brake_rotor_radius=None if rotor is None else float(rotor),
                    mass_total=None if total is None else float(total),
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
