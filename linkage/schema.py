"""The bike file's schema: every table and key, as data.

:data:`SCHEMA` lists every table a bike file may hold, and every key of each
table with its type, unit, default, allowed range and a one-line
description.  The same data drives

* :func:`validate`: structure, types and ranges of parsed TOML, and the
  one-line errors naming file, line and key (an unknown table or key is an
  error, with the closest valid name: ``unknown key 'sagg' in [shock] (did you
  mean 'sag'?)``);
* :meth:`linkage.bike.Bike.from_dict`, which calls :func:`validate` and then
  checks what data alone cannot say (that a point name exists, that the shock
  eyes sit on two bodies, ...), reading defaults with :func:`default`;
* :func:`reference_markdown`, the bike-file reference page.

Adding a table or a key
-----------------------
Append a :class:`Table` to :data:`SCHEMA` (or a :class:`Key` to a table's
``keys``)::

    Table("fork", "The suspension fork.", keys=(
        Key("travel", NUMBER, "Fork travel.", unit="mm", required=True, min=0, min_open=True, max=400),
        Key("sag", NUMBER, "Sag as a fraction of the travel.", default=0.2, min=0, max=1,
            min_open=True, max_open=True),
    )),

* ``path`` is the table's dotted name: ``"drivetrain.idlers"`` is a table
  inside ``[drivetrain]``; ``array=True`` makes it an array of tables
  (``[[drivetrain.idlers]]``); a ``*`` component (``"regions.*"``) stands
  for any name.  A parent's keys and its sub-tables share one namespace.
* ``type`` is one of :data:`TYPES`; ``min``/``max`` bound a number (each
  element of a list, both coordinates of a point); ``choices`` restrict a
  string; ``length``/``min_length`` a list.
* A key is required (``required=True``), has a ``default``, or is optional
  with a ``default_text`` saying what its absence means.

Nothing else is needed for the key to be type- and range-checked, refused
when misspelt, listed on the reference page and covered by the test that
misspells a key of every table.  Read the value in :mod:`linkage.bike` (or
wherever it is used) and add any cross-reference check there.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from typing import Any, Mapping, NoReturn, Sequence

import numpy as np

from .errors import BikeFileError
from .options import BOUNDS, Attitude, ChainSide, ForkMode

__all__ = ["COORDINATE_LIMIT", "TYPES", "Key", "Table", "SCHEMA", "table", "key", "default", "validate",
           "locate", "reference_markdown", "validate_table"]

#: Largest absolute coordinate (mm) of any point in a bike file.
COORDINATE_LIMIT = 1.0e5

#: Longest fork travel (mm) a bike file may give.
FORK_TRAVEL_LIMIT = 300.0

STRING = "string"
NUMBER = "number"
INTEGER = "integer"
INTEGERS = "integers"
NUMBERS = "numbers"
POINT = "point"
POINT_NAME = "point name"
POINT_NAMES = "point names"
STRINGS = "strings"
BODY_NAME = "body name"
POLYGON = "polygon"
POLYGONS = "polygons"
RANGES = "length ranges"

#: Value types, with how the reference page describes them.
TYPES = {
    STRING: "string",
    NUMBER: "number (an integer or a float)",
    INTEGER: "integer",
    INTEGERS: "list of integers",
    NUMBERS: "list of numbers",
    POINT: "`[x, y]`, two numbers",
    POINT_NAME: "string: the name of a point of `[points]`",
    POINT_NAMES: "list of point names",
    STRINGS: "list of strings",
    BODY_NAME: "string: the name of a `[[links]]` body",
    POLYGON: "list of at least three `[x, y]` vertices (mm)",
    POLYGONS: "list of polygons",
    RANGES: "inline table `point = [min, max]` (mm)",
}

_NOUN = {STRING: "a string", NUMBER: "a number", INTEGER: "an integer", INTEGERS: "a list of integers",
         NUMBERS: "a list of numbers", POINT: "[x, y]", POINT_NAME: "a point name",
         POINT_NAMES: "a list of point names", BODY_NAME: "a body name", POLYGON: "a polygon",
         POLYGONS: "a list of polygons", RANGES: "a table of point = [min, max]", STRINGS: "a list of strings"}


@dataclass(frozen=True)
class Key:
    """One key of a table.

    Attributes
    ----------
    name : str
    type : str
        One of :data:`TYPES`.
    description : str
        One line, for the reference page.
    unit : str
        ``"mm"``, ``"kg"``, ... or ``""``.
    default : object or None
        Value when the key is absent (None: none, see ``required`` and ``default_text``).
    required : bool
    default_text : str
        What an absent optional key without a plain default means.
    min, max : float or None
        Bounds of a number (of each element of a list, of each coordinate).
    min_open, max_open : bool
        Whether the bounds are excluded.
    choices : tuple of str
        Allowed strings.
    length, min_length : int or None
        Exact and least length of a list.
    """

    name: str
    type: str
    description: str
    unit: str = ""
    default: Any = None
    required: bool = False
    default_text: str = ""
    min: float | None = None
    max: float | None = None
    min_open: bool = False
    max_open: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None
    min_length: int | None = None

    def range_text(self, symbol: str = "x") -> str:
        """The allowed range in words ("x > 0", "0 < x < 1", ...); "" when unbounded."""
        lo = None if self.min is None else f"{symbol} {'>' if self.min_open else '>='} {self.min:g}"
        hi = None if self.max is None else f"{symbol} {'<' if self.max_open else '<='} {self.max:g}"
        if lo and hi:
            return (f"{self.min:g} {'<' if self.min_open else '<='} {symbol} "
                    f"{'<' if self.max_open else '<='} {self.max:g}")
        return lo or hi or ""


@dataclass(frozen=True)
class Table:
    """One table of the bike file.

    Attributes
    ----------
    path : str
        Dotted name (``"shock"``, ``"drivetrain.idlers"``, ``"regions.*"``).
    description : str
    keys : tuple of Key
    array : bool
        An array of tables (``[[links]]``).
    required : bool
    free : Key or None
        A table of free-form names, each holding a value of this key's type
        (``[points]``: any name = ``[x, y]``); its ``name`` is how the
        reference page shows the names.
    """

    path: str
    description: str
    keys: tuple[Key, ...] = ()
    array: bool = False
    required: bool = False
    free: Key | None = None

    @property
    def header(self) -> str:
        """``[shock]``, ``[[links]]``, ``[regions.NAME]``."""
        name = self.path.replace("*", "NAME")
        return f"[[{name}]]" if self.array else f"[{name}]"

    def key(self, name: str) -> Key:
        """The key called ``name``."""
        for k in self.keys:
            if k.name == name:
                return k
        raise KeyError(f"{self.header} has no key {name!r}")


_POS: dict[str, Any] = dict(min=0.0, min_open=True)
_NONNEG: dict[str, Any] = dict(min=0.0)
_FRACTION: dict[str, Any] = dict(min=0.0, max=1.0, min_open=True, max_open=True)
_LENGTH: dict[str, Any] = dict(min=0.0, max=COORDINATE_LIMIT, min_open=True)


def _ride(name, description, unit, default, **bounds) -> Key:
    return Key(name, NUMBER, description, unit=unit, default=default, **bounds)


def _ride_position(name, description) -> Key:
    return Key(name, NUMBER, description, unit="mm", default_text="from the bike",
               min=-COORDINATE_LIMIT, max=COORDINATE_LIMIT)


_ANGLE: dict[str, Any] = dict(min=0.0, max=90.0, min_open=True, max_open=True)
_SIGNED: dict[str, Any] = dict(min=-COORDINATE_LIMIT, max=COORDINATE_LIMIT)
_RIMS = ("29", "700c", "27.5", "650b", "26", "24", "20")


def _chart_keys() -> tuple[Key, ...]:
    """The numbers of a geometry chart (``[chart]``, and the overrides of ``[sizes.NAME]``); see linkage.chart."""
    def mm(name, description, bounds=_LENGTH, **kw):
        return Key(name, NUMBER, description, unit="mm", **{"default_text": "not given", **kw}, **bounds)

    return (
        mm("reach", "Head tube's top point ahead of the BB, along the ground (required).", _SIGNED),
        mm("stack", "Head tube's top point above the BB, perpendicular to the ground (required).", _SIGNED),
        Key("head_angle", NUMBER, "Head angle with the ground (required).", unit="deg", default_text="not given",
            **_ANGLE),
        Key("seat_angle", NUMBER, "Effective seat angle with the ground (required).", unit="deg",
            default_text="not given", **_ANGLE),
        mm("saddle_height", "BB to the saddle along the effective seat line (or give seat_tube)."),
        mm("seat_tube", "Seat-tube length, placing the saddle point on the effective seat line (or give "
           "saddle_height)."),
        mm("head_tube", "Head-tube length, top to bottom along the steering axis (needed with axle_to_crown).",
           default_text="100"),
        mm("lower_stack", "The fork crown below the head tube's bottom, along the axis.", _NONNEG,
           default_text="0"),
        mm("axle_to_crown", "Fork axle-to-crown, along the axis from the offset's foot to the crown (or give "
           "bb_drop or bb_height)."),
        mm("offset", "Fork offset, perpendicular to the steering axis (or give trail).", _SIGNED),
        mm("trail", "Trail (or give offset).", _SIGNED),
        mm("bb_drop", "Mean axle height minus BB height (or bb_height, or the fork's axle_to_crown).", _SIGNED),
        mm("bb_height", "BB above the ground (or bb_drop, or the fork's axle_to_crown).", _SIGNED),
        mm("chainstay", "Direct BB-to-rear-axle distance: checked against the drawn rear axle."),
        mm("rear_centre", "BB to rear axle along the ground: checked against the drawn rear axle."),
        mm("wheelbase", "Axle to axle along the ground: checked."),
        mm("front_centre", "BB to front axle along the ground: checked."),
        Key("fork_travel", NUMBER, "Fork travel (sets `[fork] travel`).", unit="mm", default_text="not given",
            min=0.0, max=FORK_TRAVEL_LIMIT, min_open=True),
        Key("front_wheel", STRING, "Front rim (ETRTO bead-seat diameter 622, 584, 559, 507 or 406 mm).",
            default_text="`[wheels] front_radius`", choices=_RIMS),
        Key("rear_wheel", STRING, "Rear rim.", default_text="`[wheels] rear_radius`", choices=_RIMS),
        Key("front_tyre", NUMBER, "Front tyre width.", unit="in", default_text="not given", min=0.0, max=10.0,
            min_open=True),
        Key("rear_tyre", NUMBER, "Rear tyre width.", unit="in", default_text="not given", min=0.0, max=10.0,
            min_open=True),
        mm("front_tyre_height", "Front tyre height above the bead seat.", default_text="the tyre's width"),
        mm("rear_tyre_height", "Rear tyre height above the bead seat.", default_text="the tyre's width"),
        mm("tolerance", "How far a quantity given twice (or checked against the drawing) may disagree.",
           _POS, default_text="1"),
    )


#: Every table of the bike file, in the order the reference page lists them.
SCHEMA: tuple[Table, ...] = (
    Table("bike", "What the bike is called.", required=True, keys=(
        Key("name", STRING, "Name shown in tables, plots and the viewer.", required=True),
    )),
    Table("points", "Every named point, in frame coordinates: BB at the origin, x towards the front "
          "wheel, y up, drive side in view.", required=True,
          free=Key("NAME", POINT, "A point's drawn position.", unit="mm",
                   min=-COORDINATE_LIMIT, max=COORDINATE_LIMIT)),
    Table("frame", "The front triangle: the fixed body.", required=True, keys=(
        Key("points", POINT_NAMES, "Points fixed to the frame (the front axle is one of them).",
            required=True, min_length=1),
    )),
    Table("links", "Every other rigid body; a point listed by two bodies is a revolute joint between "
          "them. The first link that lists the rear axle carries it.", array=True, required=True, keys=(
        Key("name", STRING, "The body's name (unique; not `frame`).", required=True),
        Key("points", POINT_NAMES, "Points fixed to the body (at least two).", required=True),
    )),
    Table("shock", "The shock: a variable distance between two eyes, on any two bodies.", required=True, keys=(
        Key("eyes", POINT_NAMES, "The two eye points.", required=True, length=2),
        Key("stroke", NUMBER, "Usable stroke.", unit="mm", required=True, **_LENGTH),
        Key("eye_to_eye", NUMBER, "Eye-to-eye length at top-out; a drawn length up to 0.05 mm longer "
            "is taken as top-out.", unit="mm", default_text="the drawn length (drawn at top-out)",
            **_LENGTH),
        Key("sag", NUMBER, "Sag as a fraction of the stroke.", default=0.30, **_FRACTION),
    )),
    Table("wheels", "Axles and tyre radii.", required=True, keys=(
        Key("rear_axle", POINT_NAME, "The rear axle (on a moving body).", required=True),
        Key("front_axle", POINT_NAME, "The front axle (a frame point).", required=True),
        Key("rear_radius", NUMBER, "Rear tyre radius (overrides `[chart]` rear_wheel and rear_tyre).", unit="mm",
            default_text="required unless `[chart]` gives rear_wheel and rear_tyre", **_LENGTH),
        Key("front_radius", NUMBER, "Front tyre radius (overrides `[chart]` front_wheel and front_tyre).",
            unit="mm", default_text="required unless `[chart]` gives front_wheel and front_tyre", **_LENGTH),
    )),
    Table("drivetrain", "Sprockets and chain.", required=True, keys=(
        Key("chainrings", INTEGERS, "Chainring tooth counts; the first is the default gear's.",
            unit="teeth", required=True, min=3, max=1000, min_length=1),
        Key("cogs", INTEGERS, "Cassette tooth counts.", unit="teeth", required=True, min=3, max=1000,
            min_length=1),
        Key("pitch", NUMBER, "Chain pitch.", unit="mm", default=12.7, min=0.0, max=1000.0, min_open=True),
        Key("output", POINT_NAME, "Frame point where the front sprocket turns (a gearbox's output sprocket; "
            "`chainrings` are then its tooth counts).", default_text="the BB (the origin)"),
        Key("gearbox_ratios", NUMBERS, "Gearbox ratios, crank turns per output-sprocket turn; the first is "
            "the default (`--gearbox-ratio`).", default_text="no gearbox (ratio 1)", min_length=1, **_POS),
    )),
    Table("drivetrain.idlers", "Idlers, in order along the tension run from the front sprocket to the cog; "
          "any number, each on any body (the frame, the axle-carrying body, another link, or concentric "
          "with a pivot).", array=True, keys=(
        Key("point", POINT_NAME, "The idler's centre; it moves with the body (or bodies) listing the point.",
            required=True),
        Key("teeth", INTEGER, "Tooth count.", unit="teeth", required=True, min=6, max=1000),
        Key("side", STRING, "`over`: the chain passes over the idler (it pushes the chain up); `under`: the "
            "chain passes beneath it.", required=True, choices=ChainSide.values()),
    )),
    Table("brake", "The rear brake.", keys=(
        Key("link", BODY_NAME, "Body carrying the rear caliper (anti-rise locks the wheel to it).",
            default_text="the body carrying the rear axle"),
        Key("caliper", POINT_NAME, "A point of the caliper's body at the pads (`linkage loads`: the rotor's "
            "reaction is the tangential pad force there).",
            default_text="none: the rotor's reaction is a pure couple on the caliper's body"),
        Key("rotor_radius", NUMBER, "Radius at which the pads grip the rotor (with `caliper`).", unit="mm",
            default_text="the distance from the rear axle to `caliper`", min=0.0, max=1000.0, min_open=True),
    )),
    Table("mass", "Bike + rider.", required=True, keys=(
        Key("centre", POINT, "Centre of mass, fixed to the frame.", unit="mm", required=True,
            min=-COORDINATE_LIMIT, max=COORDINATE_LIMIT),
        Key("total", NUMBER, "Bike + rider mass (`linkage loads`: the weight on the tyres).", unit="kg",
            default_text="100 kg", min=0.0, max=10000.0, min_open=True),
    )),
    Table("fork", "The suspension fork. The front axle in `[points]` is drawn with the fork at top-out; "
          "a compression f moves it by f along the steering axis towards the head tube. Needs `[geometry]`.",
          keys=(
        Key("travel", NUMBER, "Fork travel, along the steering axis.", unit="mm", required=True,
            min=0.0, max=FORK_TRAVEL_LIMIT, min_open=True),
        Key("sag", NUMBER, "Sag as a fraction of the travel.", default=0.20, **_FRACTION),
    )),
    Table("geometry", "Frame points of the geometry through the travel (`linkage geometry`).", keys=(
        Key("head_tube", POINT_NAMES, "Two `[frame]` points on the steering axis, top first.", required=True,
            length=2),
        Key("saddle", POINT_NAME, "A `[frame]` point at the saddle: the effective seat angle is the line "
            "from the BB to it.", required=True),
    )),
    Table("ride", "Bike-rider model parameters of `linkage ride` and `linkage spring` (SI units).", keys=(
        _ride("rider_mass", "Rider mass.", "kg", 70.0, **_POS),
        _ride("frame_mass", "Sprung bike mass.", "kg", 8.0, **_POS),
        _ride("front_unsprung_mass", "Front unsprung mass.", "kg", 5.0, **_POS),
        _ride("rear_unsprung_mass", "Rear unsprung mass.", "kg", 6.0, **_POS),
        _ride("frame_pitch_inertia", "Frame pitch inertia about its mass centre.", "kg m^2", 0.2, **_POS),
        _ride("rider_pitch_inertia", "Rider pitch inertia (kept, unused by the five-coordinate model).",
              "kg m^2", 0.2, **_POS),
        _ride("saddle_stiffness", "Saddle and seat-post stiffness.", "N/m", 34182.86, **_NONNEG),
        _ride("saddle_damping", "Saddle damping.", "N s/m", 0.1344, **_NONNEG),
        _ride("handlebar_stiffness", "Hand-arm stiffness at the bar.", "N/m", 48650.0, **_NONNEG),
        _ride("handlebar_damping", "Hand-arm damping at the bar.", "N s/m", 1000.0, **_NONNEG),
        _ride("fork_stiffness", "Fork stiffness at the front axle.", "N/m", 10000.0, **_NONNEG),
        _ride("fork_damping", "Fork damping at the front axle.", "N s/m", 400.0, **_NONNEG),
        _ride("front_tyre_stiffness", "Front tyre stiffness.", "N/m", 134000.0, **_POS),
        _ride("front_tyre_damping", "Front tyre damping.", "N s/m", 271.0, **_NONNEG),
        _ride("rear_tyre_stiffness", "Rear tyre stiffness.", "N/m", 134000.0, **_POS),
        _ride("rear_tyre_damping", "Rear tyre damping.", "N s/m", 271.0, **_NONNEG),
        _ride("wheel_radius", "Wheel radius where the bike gives none.", "m", 0.33, **_POS),
        _ride("rear_damping_ratio", "Target damping ratio of the rear suspension.", "", 0.5, **_NONNEG),
        _ride_position("saddle_x", "Saddle x."),
        _ride_position("saddle_y", "Saddle y."),
        _ride_position("handlebar_x", "Handlebar x."),
        _ride_position("handlebar_y", "Handlebar y."),
        _ride_position("frame_cg_x", "Sprung frame mass centre x."),
        _ride_position("frame_cg_y", "Sprung frame mass centre y."),
        Key("sag", NUMBER, "Target sag of the spring sizing, a fraction of the stroke.",
            default_text="`[shock] sag`", **_FRACTION),
        Key("air_volume", NUMBER, "Air-spring volume at top-out (sizes an air spring).", unit="cm^3",
            default_text="size a coil", **_POS),
        Key("air_piston_diameter", NUMBER, "Air-spring piston diameter.", unit="mm", default=30.0, **_POS),
        Key("air_spacers", NUMBER, "Volume spacers.", unit="cm^3", default=0.0, **_NONNEG),
        Key("air_negative_volume", NUMBER, "Negative-chamber volume at top-out (0: none).", unit="cm^3",
            default=0.0, **_NONNEG),
        Key("air_equalisation_stroke", NUMBER, "Stroke where the two air chambers share one pressure.",
            unit="mm", default=0.0, **_NONNEG),
        Key("air_token_volume", NUMBER, "Volume of one volume spacer (token), for `linkage spring --tokens`.",
            unit="cm^3", default=5.0, **_POS),
        Key("polytropic_index", NUMBER, "Polytropic index of the air spring (1 isothermal).", default=1.0,
            min=1.0, max=2.0),
    )),
    Table("regions", "Named regions where a pivot may go (`linkage pivots --region NAME`, `--feasible`)."),
    Table("regions.*", "One region: the intersection of what it gives, minus the keep-outs.", keys=(
        Key("polygon", POLYGON, "Within this polygon.", unit="mm", min=-COORDINATE_LIMIT, max=COORDINATE_LIMIT,
            default_text="no polygon"),
        Key("lengths", RANGES, "Link-length ranges to other points.", unit="mm", min=0.0, max=COORDINATE_LIMIT,
            default_text="no length constraint"),
        Key("keep_out", POLYGONS, "Polygons to exclude.", unit="mm", min=-COORDINATE_LIMIT,
            max=COORDINATE_LIMIT, default_text="none"),
        Key("tyre_clearance", NUMBER, "Exclude the area the rear tyre sweeps, grown by this much.", unit="mm",
            default_text="the tyre is not excluded", min=0.0, max=COORDINATE_LIMIT),
    )),
    Table("design", "What `linkage optimize` was asked for when it wrote this design; `linkage check` "
          "re-evaluates it band by band.", keys=(
        Key("moves", POINT_NAMES, "The points the search moved.", default_text="none"),
        Key("targets", STRINGS, "Target bands `METRIC=LO:HI`.", default_text="none"),
        Key("target_curves", STRINGS, "Curve targets `CURVE=FILE.csv:TOL` (the file relative to this one).",
            default_text="none"),
        Key("objective", STRING, "`min:METRIC` or `max:METRIC`.", default_text="distance to the band centres"),
        Key("gear", STRING, "Gear of the metrics, `CHAINRINGxCOG`.", default_text="the default gear"),
        Key("attitude", STRING, "Where the ground is.", default="level", choices=Attitude.values()),
        Key("fork", STRING, "Fork mode of the pitch attitude.", default_text="the bike's default",
            choices=ForkMode.values()),
        Key("steps", INTEGER, "Stroke samples of the evaluation.", default=101, min=BOUNDS["search_steps"].lo,
            max=BOUNDS["search_steps"].hi),
        Key("shock", STRING, "The shock size, `EYE_TO_EYExSTROKE` (mm).", default_text="`[shock]`"),
        Key("road", STRING, "Road of a `comfort_av` target (as `linkage optimize --road`).", default_text="C"),
        Key("speed", NUMBER, "Speed of a `comfort_av` target.", unit="m/s", default=5.0, min=0.1, max=100.0),
        Key("ride_duration", NUMBER, "Simulated seconds of a `comfort_av` target.", unit="s", default=4.0,
            min=0.5, max=60.0),
        Key("seed", INTEGER, "Random seed of the search.", default_text="not recorded", min=0),
        Key("islands", INTEGER, "Independent populations of the search (`linkage optimize --islands`).", default=1,
            min=BOUNDS["islands"].lo, max=BOUNDS["islands"].hi),
        Key("version", STRING, "Version of linkage that wrote the design.", default_text="not recorded"),
    )),
    Table("photo", "A side photo traced in `linkage view`, shown behind the bike (read by `linkage.viewer.photo`).",
          keys=(
        Key("file", STRING, "The PNG or JPEG file, relative to the bike file's folder.", required=True),
        Key("scale", NUMBER, "Photo scale.", unit="mm/px", default_text="the photo spans the bike",
            min=0.0, min_open=True, max=1.0e4),
        Key("offset", POINT, "Where the photo's top-left corner lies (as shown: mirrored and turned; before `angle`).",
            unit="mm", default_text="the photo is centred on the bike", min=-COORDINATE_LIMIT, max=COORDINATE_LIMIT),
        Key("mirror", INTEGER, "1: the photo is shown mirrored left to right (a photo of the other side).",
            default=0, min=0, max=1),
        Key("turns", INTEGER, "Quarter turns (counter-clockwise) the photo is shown turned by.", default=0,
            min=0, max=3),
        Key("opacity", NUMBER, "How opaque the photo is drawn.", default=0.6, min=0.1, max=1.0),
        Key("angle", NUMBER, "The placement turned about the BB (counter-clockwise; levelling a traced bike).",
            unit="deg", default=0.0, min=-180.0, max=180.0),
    )),
    Table("chart", "A manufacturer's geometry chart: the front axle, head tube and saddle points are built from "
          "it (`linkage.chart`; see the definitions page); the rear end stays the drawn one.", keys=_chart_keys()),
    Table("sizes", "Frame sizes sharing the rear end (`--size NAME`)."),
    Table("sizes.*", "One size: chart numbers that override `[chart]` for it.", keys=_chart_keys()),
    Table("sizes.*.points", "Drawn points the size moves (they must be in `[points]`).",
          free=Key("NAME", POINT, "The point's position in this size.", unit="mm",
                   min=-COORDINATE_LIMIT, max=COORDINATE_LIMIT)),
)

_BY_PATH = {t.path: t for t in SCHEMA}


def table(path: str) -> Table:
    """The :class:`Table` at dotted ``path`` (``"shock"``, ``"regions.*"``)."""
    return _BY_PATH[path]


def key(path: str, name: str) -> Key:
    """The :class:`Key` ``name`` of table ``path``."""
    return _BY_PATH[path].key(name)


def default(path: str, name: str):
    """The default value of key ``name`` of table ``path`` (None if it has none)."""
    return key(path, name).default


def _children(path: str) -> dict[str, Table]:
    """Sub-tables of ``path`` by their last name component (``"*"`` for any name)."""
    prefix = f"{path}." if path else ""
    out = {}
    for t in SCHEMA:
        if t.path.startswith(prefix) and "." not in t.path[len(prefix):]:
            out[t.path[len(prefix):]] = t
    return out


# ------------------------------------------------------------------ lines
_BARE = r"[A-Za-z0-9_-]+"
_KEYPART = rf"(?:{_BARE}|\"[^\"]*\"|'[^']*')"


def _split_dotted(text: str) -> list[str]:
    return [p.strip().strip("\"'") for p in re.findall(_KEYPART, text)]


def _key_pattern(names: Sequence[str]) -> str:
    return r"\s*\.\s*".join(rf"(?:{re.escape(n)}|\"{re.escape(n)}\"|'{re.escape(n)}')" for n in names)


class SourceLines:
    """Which section of a TOML text each line is in, to find the line of a key."""

    _HEADER = re.compile(r"^\s*(\[\[?)\s*(.*?)\s*\]\]?\s*(#.*)?$")

    def __init__(self, text: str | None):
        self.lines = text.splitlines() if text else []
        self.section: list[tuple] = []
        self.headers: dict[tuple, int] = {}
        current: tuple = ()
        counts: dict[tuple, int] = {}
        depth = 0  # open brackets of a multi-line array: its lines are never headers
        for i, line in enumerate(self.lines, 1):
            m = self._HEADER.match(line) if depth == 0 else None
            bare = re.sub(r"#.*$", "", re.sub(r'"(?:[^"\\]|\\.)*"|\'[^\']*\'', '""', line))
            if m is None:
                depth = max(depth + bare.count("[") - bare.count("]"), 0)
            if m and not line.lstrip().startswith("[" + "]"):
                names = tuple(_split_dotted(m.group(2)))
                if m.group(1) == "[[":
                    k = counts.get(names, -1) + 1
                    counts[names] = k
                    current = (*names, k)
                else:
                    current = self._resolve(names, counts)
                self.headers.setdefault(current, i)
            self.section.append(current)

    @staticmethod
    def _resolve(names: tuple, counts: dict) -> tuple:
        """``[drivetrain.idlers.x]`` inside the last ``[[drivetrain.idlers]]`` gets its index."""
        out: list = []
        for n in names:
            out.append(n)
            if tuple(p for p in out if isinstance(p, str)) in counts:
                out.append(counts[tuple(p for p in out if isinstance(p, str))])
        return tuple(out)

    def find(self, path: tuple, name: str | None) -> int | None:
        """Line (1-based) of key ``name`` in the table at ``path`` (names and array indices)."""
        if not self.lines:
            return None
        for sub in ((*path, name), (*path, name, 0)):
            if name is not None and sub in self.headers:
                return self.headers[sub]
        if name is not None:
            for cut in range(len(path), -1, -1):
                section, rest = path[:cut], [p for p in path[cut:] if isinstance(p, str)]
                if any(not isinstance(p, str) for p in path[cut:]):
                    continue  # an entry of an inline array: fall back to its key's line
                dotted = re.compile(r"^\s*" + _key_pattern([*rest, name]) + r"\s*[=.]")
                inline = (re.compile(r"^\s*" + _key_pattern(rest) + r"\s*=.*[{,]\s*" + _key_pattern([name])
                                     + r"\s*=") if rest else None)
                for i, (line, sec) in enumerate(zip(self.lines, self.section), 1):
                    if sec == section and (dotted.match(line) or (inline and inline.match(line))):
                        return i
            for cut in range(len(path), 0, -1):  # the line of the enclosing key
                section, first = path[:cut - 1], path[cut - 1]
                if isinstance(first, str) and all(isinstance(p, str) for p in path[:cut - 1]):
                    pat = re.compile(r"^\s*" + _key_pattern([first]) + r"\s*=")
                    for i, (line, sec) in enumerate(zip(self.lines, self.section), 1):
                        if sec == section and pat.match(line):
                            return i
        for cut in range(len(path), 0, -1):
            if path[:cut] in self.headers:
                return self.headers[path[:cut]]
        return None


def locate(text: str | None, path: Sequence, name: str | None = None) -> int | None:
    """Line (1-based) of key ``name`` in the table at ``path`` of TOML ``text``, else of the table's header.

    ``path`` holds table names and, for arrays of tables, entry indices:
    ``("links", 1)`` is the second ``[[links]]`` entry.
    """
    return SourceLines(text).find(tuple(path), name)


# ------------------------------------------------------------- validation
class _Bad(Exception):
    """A value does not fit its key (message without location)."""


def _show(value) -> str:
    """A short rendering of a bad value (huge integers by their digit count)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        try:
            return f"an integer of {len(str(abs(value)))} digits"
        except ValueError:  # beyond Python's digit limit for int -> str
            return f"an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_number(value, what: str, key: Key | None = None, *, integer: bool = False) -> float | int:
    """``value`` as a float (int when ``integer``), finite and within ``key``'s bounds; else :class:`BikeFileError`."""
    try:
        return _number(value, key, integer=integer)
    except _Bad as exc:
        raise BikeFileError(f"{what} {exc}") from None


def _number(value, key: Key | None, *, integer: bool = False, symbol: str | None = None):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:  # numpy scalars
            if isinstance(value, np.generic) and np.issubdtype(type(value), np.number) \
                    and not isinstance(value, np.bool_):
                value = value.item()
            else:
                raise TypeError
        except TypeError:
            raise _Bad(f"must be {'an integer' if integer else 'a number'}, not {_show(value)}") from None
    if integer and not isinstance(value, int):
        raise _Bad(f"must be an integer, not {_show(value)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise _Bad(f"must be finite, not {value}")
    lo, hi = (None, None) if key is None else (key.min, key.max)
    if key is not None and (lo is not None and (value < lo or (key.min_open and value == lo))
                            or hi is not None and (value > hi or (key.max_open and value == hi))):
        if key.min == 0 and key.min_open and value <= 0:
            raise _Bad(f"must be positive, not {_show(value) if isinstance(value, int) else format(value, 'g')}")
        shown = _show(value) if isinstance(value, int) else format(value, "g")
        symbol = symbol or (key.name if key.name.isidentifier() and not key.name.isupper() else "x")
        raise _Bad(f"must satisfy {key.range_text(symbol)}, not {shown}")
    if integer:
        return value
    try:
        return float(value)
    except OverflowError:
        raise _Bad(f"is too large for a number ({_show(value)})") from None


def _value(key: Key, value, what: str):
    """Check one value against ``key``; returns it normalised (numbers as float)."""
    t = key.type
    if t == STRING or t in (POINT_NAME, BODY_NAME):
        if not isinstance(value, str) or not value.strip():
            raise _Bad(f"must be {'a non-empty string' if t == STRING else 'a ' + t}, not {_show(value)}")
        if key.choices and value not in key.choices:
            raise _Bad(f"must be one of {', '.join(map(repr, key.choices))}, not {value!r}")
        return value
    if t == NUMBER:
        return _number(value, key)
    if t == INTEGER:
        return _number(value, key, integer=True)
    if t == POINT:
        return _point(value, key)
    if t == RANGES:
        if not isinstance(value, Mapping):
            raise _Bad("must be a table of point = [min, max]")
        out = {}
        for name, pair in value.items():
            if not isinstance(pair, (list, tuple)) or len(pair) != 2:
                raise _Bad(f"{name!r} must be [min, max], not {_show(pair)}")
            lo, hi = (_prefixed(f"{name!r} ", _number, v, key) for v in pair)
            if lo > hi:
                raise _Bad(f"{name!r} must be [min, max] with min <= max, not {[lo, hi]}")
            out[name] = [lo, hi]
        return out
    if not isinstance(value, (list, tuple)):
        raise _Bad(f"must be a {TYPES[t].split(':')[0].split(' (')[0]}, not {_show(value)}")
    if key.length is not None and len(value) != key.length:
        raise _Bad(f"must have {key.length} entries, not {len(value)}")
    if key.min_length is not None and len(value) < key.min_length:
        raise _Bad(f"must have at least {key.min_length} {'entry' if key.min_length == 1 else 'entries'}")
    if t == POINT_NAMES:
        if not all(isinstance(v, str) and v for v in value):
            raise _Bad("must be a list of point names")
        return list(value)
    if t == STRINGS:
        if not all(isinstance(v, str) and v for v in value):
            raise _Bad("must be a list of non-empty strings")
        return list(value)
    if t in (INTEGERS, NUMBERS):
        return [_prefixed(f"entry {i + 1} ", _number, v, key, integer=t == INTEGERS) for i, v in enumerate(value)]
    if t == POLYGON:
        return _polygon(value, key)
    if t == POLYGONS:
        return [_prefixed(f"polygon {i + 1} ", _polygon, v, key) for i, v in enumerate(value)]
    raise AssertionError(f"unknown schema type {t!r}")  # a schema bug, not a user error


def _prefixed(prefix, fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except _Bad as exc:
        raise _Bad(prefix + str(exc)) from None


def _point(value, key: Key | None):
    if hasattr(value, "tolist"):
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise _Bad(f"must be [x, y], not {_show(value)}")
    return [_prefixed("x ", _number, value[0], key, symbol="x"), _prefixed("y ", _number, value[1], key, symbol="y")]


def _polygon(value, key: Key):
    if not isinstance(value, (list, tuple)) or len(value) < 3:
        raise _Bad("must be a list of at least 3 [x, y] vertices")
    return [_prefixed(f"vertex {i + 1} ", _point, v, key) for i, v in enumerate(value)]


def check_point(value, what: str) -> list[float]:
    """``[x, y]`` as floats, finite and within :data:`COORDINATE_LIMIT`; else :class:`BikeFileError` naming ``what``."""
    try:
        return _point(value, table("points").free)
    except _Bad as exc:
        raise BikeFileError(f"{what} {exc}") from None


def _suggest(name: str, options: Sequence[str]) -> str:
    if not options:
        return ""
    if isinstance(name, str):
        norm = name.replace("-", "_").lower()
        exact = [o for o in options if o.lower() == norm]
        hits = exact or difflib.get_close_matches(name, options, n=1, cutoff=0.6)
        if hits:
            return hits[0]
    return ""


class _Checker:
    def __init__(self, source, text):
        self.source = source
        self.lines = SourceLines(text)

    def fail(self, message: str, path: tuple = (), name: str | None = None) -> NoReturn:
        line = self.lines.find(path, name) if self.lines.lines else None
        prefix = f"{self.source}:{line}: " if self.source and line else f"{self.source}: " if self.source else ""
        raise BikeFileError(prefix + message)

    @staticmethod
    def header(path: tuple) -> str:
        names = [p for p in path if isinstance(p, str)]
        idx = path[-1] if path and not isinstance(path[-1], str) else None
        if idx is not None:
            return f"[[{'.'.join(names)}]] entry {idx + 1}"
        return f"[{'.'.join(names)}]"

    def top(self, data) -> None:
        if not isinstance(data, Mapping):
            self.fail("bike data must be a table")
        self.table(None, (), data)

    def table(self, spec: Table | None, path: tuple, data: Mapping) -> None:
        where = self.header(path)
        if spec is not None and spec.array and isinstance(data.get("name"), str):
            where += f" ({data['name']!r})"
        elif spec is not None and spec.array and isinstance(data.get("point"), str):
            where += f" (idler {data['point']!r})"
        children = _children(spec.path if spec else "")
        keys = {k.name: k for k in spec.keys} if spec else {}
        for name, value in data.items():
            if name in keys:
                what = f"{where} {name}"
                try:
                    _value(keys[name], value, what)
                except _Bad as exc:
                    self.fail(f"{what} {exc}", path, name)
            elif name in children or ("*" in children and name not in keys):
                self.sub(children.get(name) or children["*"], (*path, name), value)
            elif spec is not None and spec.free is not None:
                what = f"point {name!r}" if spec.path == "points" else f"{where} {name!r}"
                try:
                    _value(spec.free, value, what)
                except _Bad as exc:
                    self.fail(f"{what} {exc}", path, name)
            else:
                self.unknown(spec, path, name, value, keys, children, where)
        for t in children.values():
            name = t.path.rsplit(".", 1)[-1]
            if t.required and name != "*" and name not in data:
                self.fail(f"missing {t.header} table" if not t.array
                          else f"missing {t.header}: a suspension needs at least one moving body"
                          if t.path == "links" else f"missing {t.header}", path)
        for k in keys.values():
            if k.required and k.name not in data:
                self.fail(f"{where} {k.name} is missing ({_NOUN[k.type]})", path)

    def sub(self, spec: Table, path: tuple, value) -> None:
        if spec.array:
            if not isinstance(value, (list, tuple)) or not value:
                self.fail(f"{spec.header} must be an array of tables", path[:-1], path[-1])
            for i, entry in enumerate(value):
                if not isinstance(entry, Mapping):
                    self.fail(f"{spec.header} entry {i + 1} must be a table", (*path, i))
                self.table(spec, (*path, i), entry)
        else:
            if not isinstance(value, Mapping):
                self.fail(f"{spec.header.replace('NAME', str(path[-1]))} must be a table", path[:-1], path[-1])
            self.table(spec, path, value)

    def unknown(self, spec, path, name, value, keys, children, where) -> NoReturn:
        options = [*keys, *(c for c in children if c != "*")]
        hint = _suggest(name, options)
        shown = name if isinstance(name, str) else repr(name)
        if spec is None:
            if isinstance(value, Mapping) or (isinstance(value, list) and value
                                               and all(isinstance(v, Mapping) for v in value)):
                message = f"unknown table [{shown}]"
                message += f" (did you mean [{hint}]?)" if hint else \
                    f" (the tables are {', '.join(f'[{o}]' for o in options)})"
            else:
                message = f"unknown key {shown!r} at the top level of the bike file"
                message += f" (did you mean [{hint}]?)" if hint else \
                    " (every value belongs in a table; lengths are always mm)"
        else:
            message = f"unknown key {shown!r} in {where}"
            if hint:
                message += f" (did you mean {hint!r}?)"
            elif options:
                message += f" (valid: {', '.join(options)})"
        self.fail(message, path, name)


def validate(data: Mapping, *, source=None, text: str | None = None) -> None:
    """Check parsed bike-file data against :data:`SCHEMA`.

    Parameters
    ----------
    data : mapping
        Parsed TOML (or the same structure built in code).
    source : path, optional
        Named in error messages.
    text : str, optional
        The file's text, for line numbers.

    Raises
    ------
    BikeFileError
        One line naming file, line and key: an unknown table or key (with the
        closest valid name), a missing required table or key, a value of the
        wrong type, not finite, or out of its range.
    """
    _Checker(source, text).top(data)


def validate_table(data: Mapping, name: str, *, source=None, text: str | None = None) -> None:
    """Check one top-level table ``data[name]`` (and its sub-tables) against :data:`SCHEMA`.

    The same checks and messages as :func:`validate`, for a table that is
    read before the rest (``[chart]`` and ``[sizes]``, which build points).
    """
    _Checker(source, text).sub(table(name), (name,), data[name])


# --------------------------------------------------------------- reference
def _default_text(k: Key) -> str:
    if k.required:
        return "required"
    if k.default is not None:
        return f"`{k.default!r}`"
    return k.default_text or "—"


def reference_markdown() -> str:
    """The bike-file reference page (Markdown), generated from :data:`SCHEMA`.

    Examples
    --------
    >>> page = reference_markdown()
    >>> "| `sag` |" in page and page.startswith("# The bike file")
    True
    """
    out = [
        "# The bike file",
        "",
        "A bike is a TOML file of the tables below (generated from `linkage.schema`). "
        "Lengths are in mm, in frame coordinates: the bottom-bracket centre at the origin, x towards "
        "the front wheel, y up, drive side in view. Bike files are data: they are parsed as TOML and "
        "never executed.",
        "",
        "Validation refuses, with a one-line error naming the file, line and key: an unknown table or "
        "key (with the closest valid name, e.g. `unknown key 'sagg' in [shock] (did you mean 'sag'?)`), "
        "a missing required table or key, a value of the wrong type, a number that is not finite or "
        f"lies outside its range (every coordinate within ±{COORDINATE_LIMIT:g} mm), and references to "
        "points or bodies that do not exist.",
        "",
    ]
    for t in SCHEMA:
        out += [f"## `{t.header}`", "", t.description + (" Required." if t.required else " Optional."), ""]
        rows = ([t.free] if t.free else []) + list(t.keys)
        if not rows:
            sub = [c.header for c in SCHEMA if c.path.startswith(t.path + ".")]
            out += [f"Holds {', '.join(f'`{s}`' for s in sub)}.", ""]
            continue
        out += ["| key | type | unit | default | range | description |", "|---|---|---|---|---|---|"]
        for k in rows:
            extra = []
            if k.length is not None:
                extra.append(f"exactly {k.length}")
            if k.min_length:
                extra.append(f"at least {k.min_length}")
            if k.choices:
                extra.append("one of " + ", ".join(f"`{c}`" for c in k.choices))
            rng = "; ".join(filter(None, [k.range_text(), *extra])) or "—"
            shown = f"`{k.name}`" if k is not t.free else f"*{k.name}* (any name)"
            out.append(f"| {shown} | {TYPES[k.type]} | {k.unit or '—'} | {_default_text(k)} | {rng} "
                       f"| {k.description} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"
