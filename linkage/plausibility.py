"""The plausibility model of a bicycle: one table of bounds, as data, read by every check.

A design that validates and assembles may still be no bicycle: wheels of
20 mm, a 20 degree head angle, a saddle below the BB, a bike drawn in metres.
:data:`TABLE` lists every quantity the project bounds, with two pairs of
bounds and the reason for each:

* **refuse** bounds that no real bicycle passes: outside them the design is a
  one-line :class:`~linkage.errors.ImplausibleError` naming the quantity, its
  value and the bound (the command line exits with status 2; the optimizer
  counts the candidate infeasible);
* **warn** bounds a designer should look at: outside them the design runs
  and a :class:`~linkage.errors.LinkageWarning` names the quantity (the
  command line prints ``linkage: warning: ...``; the viewer shows it).

Each row is measured at one :class:`Stage`, in one place:

* ``static``, the bike as drawn, by :func:`check_static` (every bike built,
  through :meth:`linkage.Bike.from_dict`);
* ``motion``, the rear axle over the whole stroke, by :func:`check_motion`
  (every :func:`linkage.solve`);
* ``design``, the curves at top-out, sag and full stroke, by
  :func:`linkage.design_check.check_design` (every command, once per bike, on the common load path;
  the viewer on every edit).

:func:`feasible` applies the static and motion refuse bounds to a batch of
candidate geometries at once (the optimizer's mask), and
:func:`table_markdown` is the table as it is printed on the definitions page.
"""

from __future__ import annotations

import enum
import math
import warnings
import weakref
from dataclasses import dataclass

import numpy as np

from .errors import ImplausibleError, LinkageWarning
from .schema import COORDINATE_LIMIT, default

__all__ = ["Stage", "Bound", "TABLE", "bound", "judge", "check_static", "check_motion", "feasible",
           "static_values", "motion_values", "table_markdown",
           "COORDINATE_BOUND", "MIN_LEVERAGE", "MAX_LEVERAGE", "TOGGLE_WARN_RATIO"]

INF = math.inf

#: Largest coordinate (mm) a bike, a region or a length range may use: the schema's bound (100 m).
COORDINATE_BOUND = COORDINATE_LIMIT


class Stage(str, enum.Enum):
    """When a quantity is measured."""

    STATIC = "static"
    MOTION = "motion"
    DESIGN = "design"

    @property
    def text(self) -> str:
        """How the definitions page describes the stage."""
        return {"static": "as drawn", "motion": "over the stroke",
                "design": "top-out, sag, full stroke"}[self.value]


@dataclass(frozen=True)
class Bound:
    """One row of the plausibility table.

    Attributes
    ----------
    quantity : str
        Its key (the name :func:`static_values`, :func:`motion_values` and
        :func:`design_values` give it).
    label : str
        What the messages and the definitions page call it.
    unit : str
        ``"mm"``, ``"deg"``, ``"%"``, ``"kg"``, ... or ``""``.
    stage : Stage
    refuse : (float, float)
        The closed range a bicycle can have; outside it the design is refused.
    warn : (float, float)
        The range a designer need not look at; outside it (and inside
        ``refuse``) the design runs with a warning.
    reason : str
        Why the refuse bounds: what a value outside them means.
    caution : str
        Why the warn bounds.
    low_hint : str
        Added to a refusal below the lower bound (lengths in metres or inches).
    message, warn_message : str
        Format templates of the refusal and the warning when a plain
        "quantity is value, below/above the bound" would not say what is
        wrong; fields: ``where``, ``value``, ``bound``, ``label``, ``unit``
        and the stage's context (point and body names, strokes).
    """

    quantity: str
    label: str
    unit: str
    stage: Stage
    refuse: tuple[float, float] = (-INF, INF)
    warn: tuple[float, float] = (-INF, INF)
    reason: str = ""
    caution: str = ""
    low_hint: str = ""
    message: str = ""
    warn_message: str = ""


_METRES = ("a length in metres or inches? Bike files are in mm (a 29-inch tyre is about 372 mm in radius, "
           "a chainstay about 435 mm)")

#: Least leverage ratio (mm wheel per mm shock) somewhere in the stroke of a rear axle that moves.
MIN_LEVERAGE = 0.05
#: A leverage ratio above this anywhere in the stroke is refused: the shock is at a toggle.
MAX_LEVERAGE = 50.0
#: An end of the stroke whose leverage ratio is this many times its mid-stroke value (or that fraction of it)
#: is near a toggle: warned, not refused.
TOGGLE_WARN_RATIO = 3.0

S, M, D = Stage.STATIC, Stage.MOTION, Stage.DESIGN
_B = Bound

#: The plausibility table: every bounded quantity, in the order it is checked.
TABLE: tuple[Bound, ...] = (
    # ---- the bike as drawn: units first (a bike in metres fails here, with the hint)
    _B("rear_radius", "rear tyre radius ([wheels] rear_radius)", "mm", S, (100.0, 600.0), (200.0, 420.0),
       "wheels from a balance bike (about 150 mm) to a 36-inch wheel (about 470 mm) fit", "outside 20- to 29-inch "
       "wheels with tyres", low_hint=_METRES),
    _B("front_radius", "front tyre radius ([wheels] front_radius)", "mm", S, (100.0, 600.0), (200.0, 420.0),
       "wheels from a balance bike (about 150 mm) to a 36-inch wheel (about 470 mm) fit", "outside 20- to 29-inch "
       "wheels with tyres", low_hint=_METRES),
    _B("bb_to_axle", "BB-to-rear-axle distance (as drawn)", "mm", S, (100.0, 1200.0), (380.0, 520.0),
       "a chainstay is longer than the rear tyre's radius and shorter than a long cargo bike's", "chainstays of "
       "mountain and road bikes are 400-480 mm", low_hint=_METRES),
    _B("stroke", "shock stroke ([shock] stroke)", "mm", S, (5.0, 200.0), (20.0, 100.0),
       "bicycle shocks have 25-90 mm of stroke", "outside the strokes of bicycle shocks", low_hint=_METRES),
    _B("eye_to_eye", "shock eye-to-eye length", "mm", S, (30.0, 1000.0), (130.0, 320.0),
       "bicycle shocks are 150-300 mm eye to eye", "outside the lengths of bicycle shocks", low_hint=_METRES),
    _B("front_ahead", "front axle ahead of the rear axle", "mm", S, (0.0, INF), reason="x points towards the "
       "front wheel",
       message="{where}front axle {front_axle!r} (x = {front_x:g} mm) is not ahead of the rear axle "
               "{rear_axle!r} (x = {rear_x:g} mm): x points towards the front wheel"),
    _B("wheel_gap", "gap between the tyres (axle distance minus the radii's sum)", "mm", S, (0.0, INF),
       reason="the two wheels cannot overlap",
       message="{where}the wheels overlap: axles {rear_axle!r} and {front_axle!r} are {axle_gap:.1f} mm apart, "
               "less than the radii's sum {radii:g} mm"),
    _B("mass_share", "mass centre between the axles (fraction of the wheelbase from the rear axle)", "", S,
       (0.0, 1.0), (0.2, 0.8), "outside the axles the bike tips over", "more than 80 % of the weight on one wheel",
       message="{where}[mass] centre (x = {mass_x:g} mm) is not between the axles {rear_axle!r} (x = {rear_x:g} "
               "mm) and {front_axle!r} (x = {front_x:g} mm): the bike would tip over"),
    _B("mass_height", "[mass] centre above the ground (as drawn)", "mm", S, (0.0, INF), (500.0, 1600.0),
       "the mass centre is above the ground", "a seated rider's mass centre is about 1000-1300 mm up",
       message="{where}[mass] centre (y = {mass_y:g} mm) is at or below the ground (y = {ground_y:g} mm, under "
               "the rear axle {rear_axle!r})"),
    _B("wheelbase", "wheelbase (axle to axle, as drawn)", "mm", S, (500.0, 3000.0), (1000.0, 1450.0),
       "from a kid's bike to a long cargo bike or a tandem", "mountain and road bikes are 1000-1400 mm"),
    _B("point_height", "height of a point above the ground (as drawn)", "mm", S, (0.0, 2500.0), (20.0, 1500.0),
       "every pivot of a bicycle is above the ground and below its rider's shoulders", "pivots and frame points "
       "sit 100-1200 mm above the ground"),
    _B("head_angle_drawn", "head angle (as drawn, from the frame's x axis)", "deg", S, (45.0, 85.0),
       reason="bicycles steer with head angles of 60-75 deg; above 90 deg [geometry] head_tube has its top "
              "point drawn ahead of its bottom point"),
    _B("saddle_height", "saddle above the BB ([geometry] saddle y)", "mm", S, (150.0, 1500.0), (450.0, 950.0),
       "a rider sits above the cranks", "adult saddles are 600-850 mm above the BB"),
    _B("saddle_behind_head", "saddle behind the head tube's top (x)", "mm", S, (0.0, INF), (350.0, 900.0),
       "the rider sits behind the bar", "effective top tubes are 500-700 mm"),
    _B("pitch", "chain pitch ([drivetrain] pitch)", "mm", S, (5.0, 30.0), (8.0, 16.0),
       "bicycle chains are 12.7 mm (1/2 inch) and belts 8-14 mm", "not a bicycle chain (12.7 mm) or belt",
       low_hint=_METRES),
    _B("chainring_teeth", "chainring teeth ([drivetrain] chainrings)", "teeth", S, (6.0, 150.0), (18.0, 60.0),
       "no sprocket of a bicycle", "outside 20-58 tooth chainrings"),
    _B("cog_teeth", "cog teeth ([drivetrain] cogs)", "teeth", S, (6.0, 150.0), (9.0, 60.0),
       "no sprocket of a bicycle", "outside 9-52 tooth cogs"),
    _B("idler_teeth", "idler teeth ([[drivetrain.idlers]] teeth)", "teeth", S, (6.0, 150.0), (10.0, 40.0),
       "no sprocket of a bicycle", "idlers have 12-20 teeth"),
    _B("gearbox_ratio", "gearbox ratio ([drivetrain] gearbox_ratios)", "", S, (0.1, 10.0), (0.3, 4.0),
       "bicycle gearboxes turn the crank 0.3-2 times per output turn", "outside the ratios of bicycle gearboxes"),
    _B("rider_mass", "[ride] rider_mass", "kg", S, (5.0, 400.0), (30.0, 150.0), "no rider", "an unusual rider"),
    _B("frame_mass", "[ride] frame_mass", "kg", S, (1.0, 100.0), (5.0, 40.0), "no bicycle", "an unusual bicycle"),
    _B("unsprung_mass", "[ride] unsprung mass", "kg", S, (0.1, 50.0), (1.0, 15.0), "no wheel",
       "wheels with tyres weigh 2-8 kg"),
    _B("pitch_inertia", "[ride] pitch inertia", "kg m^2", S, (1e-3, 100.0), (0.02, 20.0), "no bicycle or rider",
       "unusual for a bicycle or rider"),
    _B("body_stiffness", "[ride] saddle, handlebar or fork stiffness", "N/m", S, (0.0, 1e9), (0.0, 1e6),
       "stiffer than steel bar stock", "unusually stiff"),
    _B("tyre_stiffness", "[ride] tyre stiffness", "N/m", S, (1e3, 1e8), (2e4, 1e6), "no pneumatic tyre",
       "tyres are 50-300 kN/m"),
    _B("damping", "[ride] damping", "N s/m", S, (0.0, 1e6), (0.0, 1e5), "a rigid block, not a damper",
       "unusually strong damping"),
    _B("ride_wheel_radius", "[ride] wheel_radius", "m", S, (0.1, 0.6), (0.2, 0.42),
       "wheels from a balance bike to a 36-inch wheel (this key is in metres)",
       "outside 20- to 29-inch wheels (this key is in metres)"),
    # ---- the rear axle over the stroke (the solver)
    _B("leverage_peak", "largest leverage ratio magnitude", "", M, (MIN_LEVERAGE, INF),
       reason="the rear axle must move",
       message="{where}rear axle {rear_axle!r} does not move over the stroke (body {body!r} is held by the "
               "frame: {travel:.3g} mm of wheel travel for {stroke_span:g} mm of shock stroke)"),
    _B("leverage_min", "smallest leverage ratio", "", M, (0.0, INF),
       reason="wheel travel rises as the shock compresses",
       message="{where}wheel travel goes down as the shock compresses (leverage ratio {value:.3g} at stroke "
               "{lr_min_stroke:.2f} mm): shock eye {eye1!r} or {eye0!r} acts on the far side of a pivot of {body!r}"),
    _B("mass_height_travel", "[mass] centre above the ground through the travel", "mm", M, (0.0, INF),
       reason="the mass centre is above the ground",
       message="{where}[mass] centre is at or below the ground at stroke {low_mass_stroke:.2f} mm (rear axle "
               "{rear_axle!r} at y = {low_mass_axle_y:g} mm)"),
    _B("leverage_max", "largest leverage ratio", "", M, (-INF, MAX_LEVERAGE),
       reason="the linkage is at a toggle (dead-centre) position",
       message="{where}leverage ratio of {body!r} reaches {value:.4g} at stroke {lr_max_stroke:.3f} mm, above "
               "{bound:g}: the linkage is at a toggle (dead-centre) position there"),
    _B("leverage_topout", "leverage ratio at top-out over its mid-stroke value", "", M,
       warn=(1.0 / TOGGLE_WARN_RATIO, TOGGLE_WARN_RATIO), caution="top-out is near a toggle",
       warn_message="{where}top-out (stroke {s_first:g} mm) is near a toggle: the leverage ratio reaches "
                    "{lr_first:.3g} there, {value:.2g} times its mid-stroke value {lr_mid:.3g}"),
    _B("leverage_bottomout", "leverage ratio at bottom-out over its mid-stroke value", "", M,
       warn=(1.0 / TOGGLE_WARN_RATIO, TOGGLE_WARN_RATIO), caution="bottom-out is near a toggle",
       warn_message="{where}bottom-out (stroke {s_last:g} mm) is near a toggle: the leverage ratio reaches "
                    "{lr_last:.3g} there, {value:.2g} times its mid-stroke value {lr_mid:.3g}"),
    _B("mean_leverage", "mean leverage ratio (wheel travel over shock stroke)", "", M, (0.3, 20.0), (1.5, 4.5),
       "bicycle linkages have leverage ratios of 1.8-4; far above, a shock eye sits next to its pivot",
       "outside the leverage ratios of bicycle linkages"),
    _B("wheel_travel", "rear wheel travel", "mm", M, (5.0, 400.0), (40.0, 250.0),
       "bicycle suspensions have 30-250 mm of travel", "outside the travel of bicycle suspensions",
       low_hint=_METRES),
    _B("axle_forward", "forward motion of the rear axle from top-out", "mm", M, (-INF, 80.0), (-INF, 30.0),
       "an axle this far forward runs into the seat tube and pulls the chain slack; the main pivot is where "
       "no bicycle has it", "the axle path bends forward more than bicycles' do"),
    _B("tyre_to_bb", "rear tyre's clearance to the BB over the stroke", "mm", M, (0.0, INF), (25.0, INF),
       "the tyre's swept envelope passes through the BB", "less room than a BB shell needs"),
    _B("tyre_to_main_pivot", "rear tyre's clearance to the main pivot over the stroke", "mm", M, (-25.0, INF),
       (5.0, INF), "the tyre's swept envelope passes through the main pivot (the frame pivot nearest the BB) and "
       "its bearing",
       "the tyre grazes the main pivot"),
    _B("tyre_to_seat_tube", "rear tyre's clearance to the seat tube over the stroke", "mm", M, (-50.0, INF),
       (3.0, INF), "the tyre's swept envelope passes through the seat tube (the upper half of the line from "
       "the BB to [geometry] saddle; below it tubes bend or stop to clear the tyre) and beyond its width",
       "the tyre grazes or crosses the seat tube"),
    _B("bb_height_topout", "BB height above the ground at top-out", "mm", M, (50.0, 800.0), (250.0, 420.0),
       "the chainring would touch the ground", "outside the BB heights of bicycles (270-360 mm)"),
    _B("bb_height_full", "BB height above the ground at full travel", "mm", M, (0.0, 800.0), (120.0, INF),
       "the BB is at or below the ground at full travel", "the pedals strike the ground at full travel"),
    # ---- the curves (every command, once per bike)
    _B("head_angle", "head angle at top-out", "deg", D, (45.0, 85.0), (60.0, 76.0),
       "bicycles steer with head angles of 60-75 deg", "outside 62-74 deg"),
    _B("seat_angle", "effective seat angle at top-out", "deg", D, (45.0, 100.0), (65.0, 84.0),
       "the rider sits above and behind the cranks", "outside 70-80 deg"),
    _B("trail", "trail at top-out", "mm", D, (-50.0, 400.0), (40.0, 180.0),
       "the bike would not steer", "outside 55 (road) to 150 mm (downhill)"),
    _B("reach", "reach at top-out", "mm", D, (0.0, 1000.0), (300.0, 560.0),
       "the head tube must be ahead of the BB and within the rider's arms", "outside 350-530 mm"),
    _B("anti_squat", "anti-squat at sag (every gear)", "%", D, (-2000.0, 2000.0), (-300.0, 1000.0),
       "no chain line pulls on a suspension that hard: a pitch, a stroke or a sprocket off by a unit",
       "far from 50-200 %"),
    _B("anti_rise", "anti-rise at sag", "%", D, (-2000.0, 2000.0), (-100.0, 400.0),
       "no brake reaction is that strong", "far from 50-150 %"),
    _B("chain_growth", "chain growth at full travel (every gear)", "mm", D, (-300.0, 300.0), (-50.0, 120.0),
       "no derailleur or tensioner takes up that much chain", "more chain growth than a derailleur takes up"),
    _B("pedal_kickback", "pedal kickback at full travel (every gear)", "deg", D, (-360.0, 360.0), (-45.0, 150.0),
       "the cranks would turn a whole turn back", "more kickback than riders accept"),
)

_BY_QUANTITY = {b.quantity: b for b in TABLE}


def bound(quantity: str) -> Bound:
    """The row of :data:`TABLE` for ``quantity``."""
    return _BY_QUANTITY[quantity]


# ----------------------------------------------------------------------------- judging
def _where(bike) -> str:
    return f"{bike.source}: " if getattr(bike, "source", None) else ""


def _fmt(value: float) -> str:
    return f"{value:.4g}"


def _with_unit(text: str, unit: str) -> str:
    return f"{text} {unit}" if unit and unit != "%" else f"{text}{unit}"


def judge(bike, stage: Stage, values: dict, context: dict, *, stacklevel: int = 3) -> None:
    """Raise for the first refused row of ``stage``, in table order; then warn for every row outside its warn bounds."""
    where = _where(bike)
    notes = []
    for row in _STAGE_ROWS[stage]:
        if row.quantity not in values:
            continue
        v = np.asarray(values[row.quantity], dtype=float).ravel()
        if v.size == 0:
            continue
        lo, hi = float(v.min()), float(v.max())
        if not (math.isfinite(lo) and math.isfinite(hi)):  # (NaN is the min and the max of an array holding one)
            raise ImplausibleError(f"{where}{row.label} is not finite")
        inside = row.warn[0] <= lo and hi <= row.warn[1] and row.refuse[0] <= lo and hi <= row.refuse[1]
        if inside:  # (the common case: nothing to say)
            continue
        fields = dict(context, where=where, label=row.label, unit=row.unit)
        names = context.get(f"{row.quantity}_names")
        for value, limit, low in ((lo, row.refuse[0], True), (hi, row.refuse[1], False)):
            if (value < limit) if low else (value > limit):
                if row.message:
                    raise ImplausibleError(row.message.format(value=value, bound=limit, **fields))
                why = row.low_hint if low and row.low_hint else row.reason  # a unit mistake, said first
                label = row.label if names is None else \
                    f"{row.label} ({names[int(np.argmin(v) if low else np.argmax(v))]!r})"
                raise ImplausibleError(f"{where}{label} is {_with_unit(_fmt(value), row.unit)}, "
                                       f"{'below' if low else 'above'} the bound {_with_unit(f'{limit:g}', row.unit)}"
                                       f": {why}")
        for value, limit, low in ((lo, row.warn[0], True), (hi, row.warn[1], False)):
            if (value < limit) if low else (value > limit):
                if row.warn_message:
                    notes.append(row.warn_message.format(value=value, bound=limit, **fields))
                else:
                    label = row.label if names is None else \
                        f"{row.label} ({names[int(np.argmin(v) if low else np.argmax(v))]!r})"
                    notes.append(f"{where}{label} is {_with_unit(_fmt(value), row.unit)}, "
                                 f"{'below' if low else 'above'} {_with_unit(f'{limit:g}', row.unit)}: "
                                 f"{row.caution}")
                break
    try:
        told = _WARNED.setdefault(bike, set())
    except TypeError:  # pragma: no cover - not weak-referenceable
        told = set()
    for note in notes:
        if note not in told:  # once per bike, whichever of its solves finds it
            told.add(note)
            warnings.warn(note, LinkageWarning, stacklevel=stacklevel)


#: The warnings already given for each live bike.
_WARNED: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _refused(stage: Stage, values: dict) -> np.ndarray:
    """Which of G candidates a refuse bound of ``stage`` rejects (values of shape (G,) or (G, k)); NaN is refused.

    Every bound of the stage is one column block of a single comparison.
    """
    cols, lo, hi, ks = [], [], [], []
    for quantity, low, high in _REFUSE_ROWS[stage]:
        v = values.get(quantity)
        if v is None:
            continue
        v = np.asarray(v, dtype=float)
        if v.ndim != 2:
            v = v.reshape(v.shape[0], -1) if v.ndim else v.reshape(1, 1)
        if v.shape[1] == 0:
            continue
        cols.append(v)
        lo.append(low)
        hi.append(high)
        ks.append(v.shape[1])
    if not cols:
        return np.zeros(0, dtype=bool)
    G = max(v.shape[0] for v in cols)
    every = np.concatenate([v if v.shape[0] == G else np.broadcast_to(v, (G, v.shape[1])) for v in cols], axis=1)
    with np.errstate(invalid="ignore"):
        return ~np.all((every >= np.repeat(lo, ks)) & (every <= np.repeat(hi, ks)), axis=1)


#: The rows of each stage, in table order.
_STAGE_ROWS = {stage: tuple(row for row in TABLE if row.stage is stage) for stage in Stage}

#: The refuse bounds of each stage: (quantity, low, high) in table order.
_REFUSE_ROWS = {stage: tuple((row.quantity, *row.refuse) for row in rows) for stage, rows in _STAGE_ROWS.items()}


# ----------------------------------------------------------------------------- static
def _ride_values(bike) -> dict:
    """The ride quantities of a bike, (1, k) each (read-only; kept for the bike: a batch of its designs shares them)."""
    try:
        return _RIDE[bike]
    except (KeyError, TypeError):
        pass
    out = _read_ride_values(bike)
    for v in out.values():
        v.flags.writeable = False
    try:
        _RIDE[bike] = out
    except TypeError:  # pragma: no cover - not weak-referenceable
        pass
    return out


#: The ride quantities of each live bike.
_RIDE: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _read_ride_values(bike) -> dict:
    ride = bike.sections.get("ride") if hasattr(bike.sections, "get") else None
    ride = ride if hasattr(ride, "get") else {}

    def get(*names):
        return np.array([float(ride.get(n, default("ride", n))) for n in names])[None, :]

    return {q: get(*names) for q, names in _RIDE_KEYS.items()}


#: The ``[ride]`` keys of each ride quantity of :data:`TABLE`.
_RIDE_KEYS = {"rider_mass": ("rider_mass",), "frame_mass": ("frame_mass",),
              "unsprung_mass": ("front_unsprung_mass", "rear_unsprung_mass"),
              "pitch_inertia": ("frame_pitch_inertia", "rider_pitch_inertia"),
              "body_stiffness": ("saddle_stiffness", "handlebar_stiffness", "fork_stiffness"),
              "tyre_stiffness": ("front_tyre_stiffness", "rear_tyre_stiffness"),
              "damping": ("saddle_damping", "handlebar_damping", "fork_damping", "front_tyre_damping",
                          "rear_tyre_damping"),
              "ride_wheel_radius": ("wheel_radius",)}


def static_values(bike, coords=None) -> dict[str, np.ndarray]:
    """Every static quantity of :data:`TABLE`, for the drawing or for G redrawn geometries.

    Parameters
    ----------
    bike : Bike
    coords : ndarray, shape (G, n, 2), optional
        Coordinates of the bike's points (default: as drawn, G = 1).

    Returns
    -------
    dict of str -> ndarray, shape (G, k)
        ``k`` values of each quantity (one, or one per sprocket, per mass ...);
        quantities the bike does not have (no ``[geometry]``, no idlers) are absent.
    """
    coords = np.asarray(bike.coords if coords is None else coords, dtype=float)
    coords = coords.reshape((-1,) + coords.shape[-2:])
    G = coords.shape[0]
    w, d = bike.wheels, bike.drivetrain

    def col(a):
        return np.full((G, 1), float(a))

    def per(values):
        return np.broadcast_to(np.asarray(values, dtype=float).reshape(1, -1), (G, len(values)))

    rear, front = coords[:, bike.index(w.rear_axle)], coords[:, bike.index(w.front_axle)]
    gap = np.hypot(*(front - rear).T)
    mass = np.asarray(bike.mass_centre, dtype=float)
    ground_y = rear[:, 1] - w.rear_radius
    i, j = (bike.index(e) for e in bike.shock.eyes)
    drawn = np.hypot(*(coords[:, i] - coords[:, j]).T)
    e2e = drawn + (bike.shock.eye_to_eye - float(np.hypot(*(bike.coords[i] - bike.coords[j]))))
    with np.errstate(invalid="ignore", divide="ignore"):
        share = (mass[0] - rear[:, 0]) / (front[:, 0] - rear[:, 0])
    out = {
        "rear_radius": col(w.rear_radius), "front_radius": col(w.front_radius),
        "bb_to_axle": np.hypot(*rear.T)[:, None], "stroke": col(bike.shock.stroke), "eye_to_eye": e2e[:, None],
        "wheelbase": gap[:, None], "front_ahead": (front[:, 0] - rear[:, 0])[:, None],
        "wheel_gap": (gap - (w.rear_radius + w.front_radius))[:, None], "mass_share": share[:, None],
        "mass_height": (mass[1] - ground_y)[:, None], "point_height": coords[..., 1] - ground_y[:, None],
        "pitch": col(d.pitch), "chainring_teeth": per(d.chainrings), "cog_teeth": per(d.cogs),
    }
    if d.idlers:
        out["idler_teeth"] = per([idler.teeth for idler in d.idlers])
    if d.gearbox_ratios:
        out["gearbox_ratio"] = per(d.gearbox_ratios)
    g = bike.geometry
    if g is not None:
        top, bottom, saddle = (coords[:, bike.index(p)] for p in (g.head_top, g.head_bottom, g.saddle))
        axis = top - bottom
        out["head_angle_drawn"] = np.degrees(np.arctan2(axis[:, 1], -axis[:, 0]))[:, None]
        out["saddle_height"] = saddle[:, 1:2]
        out["saddle_behind_head"] = (top[:, 0] - saddle[:, 0])[:, None]
    out.update({k: np.broadcast_to(v, (G, v.shape[1])) for k, v in _ride_values(bike).items()})
    return out


def check_static(bike) -> None:
    """Refuse (or warn about) a drawn bike outside the static bounds of :data:`TABLE`.

    Called for every bike built (:meth:`linkage.Bike.from_dict`).

    Raises
    ------
    ImplausibleError
        The first static quantity outside its refuse bounds, in table order:
        one line naming it, its value and the bound.

    Warns
    -----
    LinkageWarning
        For each static quantity outside its warn bounds.
    """
    w = bike.wheels
    rear, front = bike.point(w.rear_axle), bike.point(w.front_axle)
    context = {"rear_axle": w.rear_axle, "front_axle": w.front_axle, "rear_x": rear[0], "front_x": front[0],
               "axle_gap": float(np.hypot(*(front - rear))), "radii": w.rear_radius + w.front_radius,
               "mass_x": bike.mass_centre[0], "mass_y": bike.mass_centre[1], "ground_y": rear[1] - w.rear_radius}
    values = static_values(bike)
    context["point_height_names"] = bike.point_names
    context.update({f"{q}_names": names for q, names in _RIDE_KEYS.items() if len(names) > 1})
    judge(bike, Stage.STATIC, values, context, stacklevel=4)


# ----------------------------------------------------------------------------- motion
def _main_pivot(bike, coords) -> np.ndarray | None:
    """The main pivot of each geometry (G, 2): the frame pivot (a frame point some link shares) nearest the BB."""
    pivots = [bike.index(p) for p in bike.frame.points if any(p in b.points for b in bike.links)]
    if not pivots:
        return None
    drawn = bike.coords[pivots]
    k = pivots[int(np.argmin(np.hypot(*drawn.T)))]
    return coords[:, k]


def _front_axle(bike, coords) -> np.ndarray:
    """The front axle (G, 2) at the fork's default compression (sag with a ``[fork]`` table, else as drawn)."""
    front = coords[:, bike.index(bike.wheels.front_axle)]
    if bike.fork is None or bike.geometry is None:
        return front
    g = bike.geometry
    axis = coords[:, bike.index(g.head_top)] - coords[:, bike.index(g.head_bottom)]
    return front + bike.fork.sag_compression * axis / np.hypot(*axis.T)[:, None]


def _height_of_bb(axle, front, rr: float, fr: float) -> np.ndarray:
    """Height (mm) of the BB (the origin) above the pitch-attitude ground of ``axle`` (..., 2) and ``front``."""
    d = front - axle
    dist = np.hypot(d[..., 0], d[..., 1])
    with np.errstate(invalid="ignore"):
        ang = np.arctan2(d[..., 1], d[..., 0]) + np.arccos(np.clip((fr - rr) / dist, -1.0, 1.0))
    nx, ny = np.cos(ang), np.sin(ang)
    return -((axle[..., 0] - rr * nx) * nx + (axle[..., 1] - rr * ny) * ny)


def motion_values(bike, stroke, axle, leverage, coords=None, *, small: bool | None = None,
                  reductions=None) -> dict[str, np.ndarray]:
    """Every motion quantity of :data:`TABLE`, for one axle path or G of them.

    Parameters
    ----------
    bike : Bike
    stroke : ndarray, shape (N,)
        Increasing shock strokes covering 0..full stroke (mm).
    axle : ndarray, shape (N, 2) or (G, N, 2)
        Rear-axle position (mm, frame coordinates) at each stroke.
    leverage : ndarray, shape (N,) or (G, N)
        The exact ``d axle_y / ds`` there.
    coords : ndarray, shape (G, n, 2), optional
        The geometries' points (default: as drawn).
    small : bool, optional
        Interpolate the mid-stroke leverage one row at a time (as for a batch
        of fewer than 8; default: whether G < 8), so that a part of a batch
        gets the numbers of the whole.
    reductions : callable, optional
        What reduces each path over the stroke (:func:`path_reductions`, the
        default, or the same compiled: ``linkage.synthesis._fast``).

    Returns
    -------
    dict of str -> ndarray, shape (G, 1)
    """
    s = np.asarray(stroke, dtype=float)
    axle = np.asarray(axle, dtype=float)
    axle = axle.reshape((-1,) + axle.shape[-2:])
    lr = np.asarray(leverage, dtype=float).reshape(axle.shape[:2])
    G = axle.shape[0]
    coords = np.broadcast_to(bike.coords if coords is None else np.asarray(coords, dtype=float),
                             (G,) + bike.coords.shape)
    w = bike.wheels
    r = w.rear_radius
    x, y = axle[..., 0], axle[..., 1]
    travel = y[:, -1] - y[:, 0]
    span = s[-1] - s[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        mid = np.array([np.interp(0.5 * (s[0] + s[-1]), s, row) for row in lr]) if (
            G < 8 if small is None else small) else \
            _interp_rows(0.5 * (s[0] + s[-1]), s, lr)
        g = bike.geometry
        paths = (reductions or path_reductions)(x, y, lr, r, float(bike.mass_centre[1]), _main_pivot(bike, coords),
                                                None if g is None else coords[:, bike.index(g.saddle)])
        out = {
            "leverage_peak": paths["leverage_peak"],
            "leverage_min": paths["leverage_min"],
            "mass_height_travel": paths["mass_height_travel"],
            "leverage_max": paths["leverage_max"],
            "leverage_topout": lr[:, 0] / mid,
            "leverage_bottomout": lr[:, -1] / mid,
            "mean_leverage": travel / span if span > 0 else np.full(G, np.nan),
            "wheel_travel": travel,
            **{k: v for k, v in paths.items() if k not in ("leverage_peak", "leverage_min", "mass_height_travel",
                                                           "leverage_max")},
        }
        front = _front_axle(bike, coords)
        ends = axle[:, [0, -1]]
        h = _height_of_bb(ends, front[:, None, :], r, w.front_radius)
        out["bb_height_topout"], out["bb_height_full"] = h[:, 0], h[:, 1]
    return {k: np.asarray(v, dtype=float).reshape(G, 1) for k, v in out.items()}


def path_reductions(x, y, lr, r: float, mass_y: float, pivot=None, saddle=None) -> dict[str, np.ndarray]:
    """The motion quantities that reduce each axle path over the stroke to one number (numpy).

    Parameters
    ----------
    x, y : ndarray, shape (G, N)
        The rear axle at each stroke (mm).
    lr : ndarray, shape (G, N)
        The leverage there.
    r : float
        Rear wheel radius (mm).
    mass_y : float
        Height of the mass centre in the frame (mm).
    pivot, saddle : ndarray, shape (G, 2), optional
        The main pivot and the saddle of each geometry (the seat tube runs from the BB to the saddle).

    Returns
    -------
    dict of str -> ndarray, shape (G,)
        ``leverage_peak``, ``leverage_min``, ``mass_height_travel``,
        ``leverage_max``, ``axle_forward``, ``tyre_to_bb``, and with ``pivot``
        ``tyre_to_main_pivot``, with ``saddle`` ``tyre_to_seat_tube``; NaN
        where a path holds one.
    """
    def dist(dx, dy):  # sqrt(dx^2 + dy^2): mm-sized, no overflow; a third of np.hypot's cost (glibc's hypot)
        return np.sqrt(dx * dx + dy * dy)

    out = {
        "leverage_peak": np.max(np.abs(lr), axis=1),
        "leverage_min": np.min(lr, axis=1),
        "mass_height_travel": np.min(mass_y - (y - r), axis=1),
        "leverage_max": np.max(lr, axis=1),
        "axle_forward": np.max(x - x[:, :1], axis=1),
        "tyre_to_bb": np.min(dist(x, y), axis=1) - r,
    }
    if pivot is not None:
        out["tyre_to_main_pivot"] = np.min(dist(x - pivot[:, :1], y - pivot[:, 1:]), axis=1) - r
    if saddle is not None:
        length = dist(saddle[:, 0], saddle[:, 1])
        u = saddle / length[:, None]
        t = np.clip(x * u[:, :1] + y * u[:, 1:], 0.5 * length[:, None], length[:, None])
        out["tyre_to_seat_tube"] = np.min(dist(x - t * u[:, :1], y - t * u[:, 1:]), axis=1) - r
    return out


def _interp_rows(x0: float, s: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Each row of ``rows`` (G, N) linearly interpolated at ``x0`` over the increasing ``s`` (N,)."""
    k = int(np.clip(np.searchsorted(s, x0) - 1, 0, s.size - 2))
    t = (x0 - s[k]) / (s[k + 1] - s[k])
    return rows[:, k] + t * (rows[:, k + 1] - rows[:, k])


def check_motion(bike, stroke, axle_y, leverage, *, axle_x=None) -> None:
    """Refuse (or warn about) a solved stroke range outside the motion bounds of :data:`TABLE`.

    Called by :func:`linkage.solve` on its assembly-check grid.

    Parameters
    ----------
    bike : Bike
    stroke : ndarray, shape (N,)
        Increasing shock strokes covering 0..full stroke (mm).
    axle_y : ndarray, shape (N,)
        Rear-axle height (mm, frame coordinates) at each stroke.
    leverage : ndarray, shape (N,)
        ``d axle_y / ds`` (the leverage ratio) at each stroke, exact.
    axle_x : ndarray, shape (N,), optional
        Rear-axle x (mm); default: as drawn at every stroke (no fore-aft motion).

    Raises
    ------
    ImplausibleError
        The axle has no defined motion somewhere (not finite), or the first
        motion quantity outside its refuse bounds (the axle does not move,
        wheel travel goes down, the mass centre reaches the ground, a
        toggle, ...).

    Warns
    -----
    LinkageWarning
        For each motion quantity outside its warn bounds (an end of the
        stroke near a toggle, ...).
    """
    where = _where(bike)
    s = np.asarray(stroke, dtype=float)
    y = np.asarray(axle_y, dtype=float)
    lr = np.asarray(leverage, dtype=float)
    w = bike.wheels
    x = np.full_like(y, bike.point(w.rear_axle)[0]) if axle_x is None else np.asarray(axle_x, dtype=float)
    body = bike.axle_body.name
    if not (np.all(np.isfinite(lr)) and np.all(np.isfinite(y)) and np.all(np.isfinite(x))):
        k = int(np.argmax(~(np.isfinite(lr) & np.isfinite(y) & np.isfinite(x))))
        raise ImplausibleError(f"{where}rear axle {w.rear_axle!r} has no defined motion at stroke {s[k]:.2f} mm "
                               f"(body {body!r} at a toggle)")
    values = motion_values(bike, s, np.stack([x, y], axis=-1), lr)
    low = int(np.argmin(bike.mass_centre[1] - (y - w.rear_radius)))
    with np.errstate(invalid="ignore", divide="ignore"):
        mid = float(np.interp(0.5 * (s[0] + s[-1]), s, lr))
    context = {"rear_axle": w.rear_axle, "body": body, "eye0": bike.shock.eyes[0], "eye1": bike.shock.eyes[1],
               "travel": float(y[-1] - y[0]), "stroke_span": float(s[-1] - s[0]),
               "lr_min_stroke": float(s[int(np.argmax(lr < 0.0))] if np.any(lr < 0.0) else s[int(np.argmin(lr))]),
               "lr_max_stroke": float(s[int(np.argmax(lr))]), "low_mass_stroke": float(s[low]),
               "low_mass_axle_y": float(y[low]), "s_first": float(s[0]), "s_last": float(s[-1]),
               "lr_first": float(lr[0]), "lr_last": float(lr[-1]), "lr_mid": mid}
    if "leverage_min" in values and np.any(lr < 0.0):
        values["leverage_min"] = np.array([[lr[int(np.argmax(lr < 0.0))]]])  # the first stroke it goes down
    judge(bike, Stage.MOTION, values, context, stacklevel=4)


# ----------------------------------------------------------------------------- batches
def feasible(bike, coords, stroke=None, axle=None, leverage=None, *, small: bool | None = None,
             reductions=None) -> np.ndarray:
    """Which of G redrawn geometries pass every static (and, given the motion, every motion) refuse bound.

    The optimizer's mask: vectorised over the batch, no warnings, no errors.

    Parameters
    ----------
    bike : Bike
    coords : ndarray, shape (G, n, 2)
    stroke : ndarray, shape (N,), optional
        Increasing strokes covering 0..full stroke (mm).
    axle : ndarray, shape (G, N, 2), optional
        Each geometry's rear-axle path there.
    leverage : ndarray, shape (G, N), optional
        Its exact ``d axle_y / ds``.
    small, reductions
        Passed to :func:`motion_values`.

    Returns
    -------
    ndarray of bool, shape (G,)
        NaN anywhere counts as refused.
    """
    coords = np.asarray(coords, dtype=float)
    bad = _refused(Stage.STATIC, static_values(bike, coords))
    if axle is not None:
        bad = bad | _refused(Stage.MOTION, motion_values(bike, stroke, axle, leverage, coords, small=small,
                                                         reductions=reductions))
    return ~bad


# ----------------------------------------------------------------------------- the page
def _range_text(lo: float, hi: float, unit: str) -> str:
    if lo == -INF and hi == INF:
        return "—"
    u = f" {unit}" if unit and unit != "%" else unit
    if lo == -INF:
        return f"≤ {hi:g}{u}"
    if hi == INF:
        return f"≥ {lo:g}{u}"
    return f"{lo:g} to {hi:g}{u}"


def table_markdown() -> str:
    """The plausibility table as the definitions page prints it (Markdown), generated from :data:`TABLE`.

    Examples
    --------
    >>> text = table_markdown()
    >>> text.splitlines()[0].startswith("| quantity |")
    True
    """
    lines = ["| quantity | measured | refused outside | warned outside | why |", "|---|---|---|---|---|"]
    for b in TABLE:
        why = "; ".join(filter(None, [b.reason, b.caution and f"warned: {b.caution}", b.low_hint and
                                      "a low value names the likely unit mistake"]))
        lines.append(f"| {b.label} (`{b.quantity}`) | {b.stage.text} | {_range_text(*b.refuse, b.unit)} | "
                     f"{_range_text(*b.warn, b.unit)} | {why} |".replace("[[", "\\[\\[").replace("*", "\\*"))
    return "\n".join(lines) + "\n"
