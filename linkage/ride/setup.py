"""From a bike (or plain arrays) to a sized rear suspension and a ride model.

:func:`ride_setup` is the pure-array entry point; :func:`from_bike` reads a
:class:`linkage.Bike` and its :func:`linkage.analyze` curves and calls it.

Conventions chosen here
-----------------------
* Masses: ``total = rider + frame + front unsprung + rear unsprung``
  (:class:`~linkage.ride.params.RideParameters`), split between the axles by
  the bike file's ``[mass] centre`` x (bike + rider).
* Rear axle x: the axle's position at sag; front axle x: the drawn one.
* Saddle and handlebar: ``[ride] saddle_x/_y, handlebar_x/_y`` (mm); else a
  bike point named ``saddle``/``seat`` and ``handlebar``/``bar``; else
  ``x = rear + 0.22 wb, y = 700`` and ``x = rear + 0.72 wb, y = 650``.
* Frame mass centre: ``[ride] frame_cg_x/_y``; else the file's (bike +
  rider) mass centre.
* Static loads: the linear model is about equilibrium and needs none; the
  nonlinear simulation takes the rear suspension's static force and the tyre
  loads from the mass-centre split (:meth:`RideSetup.static_loads`), so it
  runs about the target sag.  (The model's own statics would share the
  rider's weight between saddle and bar by their stiffness, since the
  published model has no feet on the pedals; :meth:`RideModel.static_forces` shows it.)
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..analysis import analyze
from ..errors import UsageError
from .model import RideGeometry, RideModel, build_model
from .params import RideParameters, parameters_from_section
from .response import RearSuspension
from .sizing import DamperSizing, SpringSizing, size_air, size_coil, size_damper
from .spring import CoilSpring, LeverageCurve, MassSplit, mass_split

__all__ = ["AirSpec", "RideSetup", "ride_setup", "from_bike", "ride_geometry"]


@dataclass(frozen=True, kw_only=True)
class AirSpec:
    """An air spring to size: volumes in cm^3, piston diameter and equalisation stroke in mm.

    ``negative_volume`` (cm^3 at top-out, 0: none) is a negative chamber on
    the same piston area, its pressure equal to the positive chamber's at
    ``equalisation_stroke`` (see :class:`~linkage.ride.spring.AirSpring`).
    """

    volume: float
    piston_diameter: float = 30.0
    spacers: float = 0.0
    polytropic_index: float = 1.0
    negative_volume: float = 0.0
    equalisation_stroke: float = 0.0

    @property
    def piston_area(self) -> float:
        """mm^2."""
        return math.pi * self.piston_diameter**2 / 4.0


@dataclass(frozen=True)
class RideSetup:
    """A bike's rear suspension sized for a rider, and its ride model.

    Attributes
    ----------
    name : str
    parameters : RideParameters
    geometry : RideGeometry
    curve : LeverageCurve
    split : MassSplit
    sizing : SpringSizing
        Spring for the target sag.
    damper : DamperSizing
        Damping for ``parameters.rear_damping_ratio``.
    suspension : RearSuspension
        Force and damping along the travel, for nonlinear simulation.
    """

    name: str
    parameters: RideParameters
    geometry: RideGeometry
    curve: LeverageCurve
    split: MassSplit
    sizing: SpringSizing
    damper: DamperSizing
    suspension: RearSuspension

    @functools.cached_property
    def model(self) -> RideModel:
        """The linear model at sag (from the generated numpy code; no sympy)."""
        return build_model(self.parameters, self.geometry, rear_wheel_rate=self.sizing.tangent_wheel_rate * 1000.0,
                           rear_wheel_damping=self.damper.wheel_damping)

    def static_loads(self) -> dict[str, float]:
        """Static forces (N) from the mass split: rear suspension, front and rear tyre."""
        return {"rear_suspension": self.split.rear_sprung_load, "front_tyre": self.split.front_load,
                "rear_tyre": self.split.rear_load}

    def spring_summary(self) -> dict:
        """Plain numbers for reports (N, mm, N/mm, lb/in, bar, psi, Hz, N s/m)."""
        s = self.sizing
        out = {
            "bike": self.name, "rider_mass_kg": self.parameters.rider_mass,
            "total_mass_kg": self.split.total_mass, "rear_weight_fraction": self.split.rear_fraction,
            "rear_sprung_load_N": self.split.rear_sprung_load, "front_sprung_load_N": self.split.front_sprung_load,
            "spring": s.kind, "sag": s.sag, "sag_stroke_mm": s.sag_stroke, "sag_travel_mm": s.sag_travel,
            "leverage_ratio_at_sag": s.leverage_ratio, "shock_force_at_sag_N": s.shock_force,
            "wheel_rate_N_per_mm": s.wheel_rate, "tangent_wheel_rate_N_per_mm": s.tangent_wheel_rate,
            "rear_natural_frequency_Hz": s.natural_frequency, "damping_ratio": self.damper.damping_ratio,
            "wheel_damping_Ns_per_m": self.damper.wheel_damping, "shock_damping_Ns_per_m": self.damper.shock_damping,
        }
        if isinstance(s.spring, CoilSpring):
            out |= {"spring_rate_N_per_mm": s.spring.rate, "spring_rate_lb_per_in": s.spring.rate_lb_per_in,
                    "preload_N": s.spring.preload}
        else:
            a = s.spring
            out |= {"air_pressure_bar": a.pressure_bar, "air_pressure_psi": a.pressure_psi,
                    "air_volume_cm3": a.volume / 1000.0, "air_spacers_cm3": a.spacers / 1000.0,
                    "air_piston_area_mm2": a.piston_area, "polytropic_index": a.polytropic_index,
                    "air_negative_volume_cm3": a.negative_volume / 1000.0,
                    "air_equalisation_stroke_mm": a.equalisation_stroke}
        return out


def ride_geometry(*, rear_axle_x: float, front_axle_x: float, mass_centre: np.ndarray,
                  parameters: RideParameters, points: dict | None = None) -> RideGeometry:
    """Element positions (mm) from parameters, named bike points or defaults (module docstring)."""
    wb = front_axle_x - rear_axle_x
    points = {k.lower(): v for k, v in (points or {}).items()}

    def pick(field_x, field_y, names, fx, fy):
        x, y = getattr(parameters, field_x), getattr(parameters, field_y)
        for n in names:
            if n in points:
                px, py = points[n]
                x = px if x is None else x
                y = py if y is None else y
                break
        return (rear_axle_x + fx * wb if x is None else x), (fy if y is None else y)

    sx, sy = pick("saddle_x", "saddle_y", ("saddle", "seat"), 0.22, 700.0)
    hx, hy = pick("handlebar_x", "handlebar_y", ("handlebar", "handlebars", "bar"), 0.72, 650.0)
    gx = float(mass_centre[0]) if parameters.frame_cg_x is None else parameters.frame_cg_x
    gy = float(mass_centre[1]) if parameters.frame_cg_y is None else parameters.frame_cg_y
    return RideGeometry(rear_axle_x=float(rear_axle_x), front_axle_x=float(front_axle_x), saddle_x=float(sx),
                        handlebar_x=float(hx), frame_cg_x=float(gx), saddle_y=float(sy), handlebar_y=float(hy),
                        frame_cg_y=float(gy))


def ride_setup(*, stroke, wheel_travel, leverage_ratio, rear_axle_x: float, front_axle_x: float,
               mass_centre, parameters: RideParameters, sag: float, air: AirSpec | None = None,
               points: dict | None = None, name: str = "bike", preload: float = 0.0) -> RideSetup:
    """Size the rear spring and damper and place the model's elements (pure arrays).

    Parameters
    ----------
    stroke, wheel_travel, leverage_ratio : array_like, shape (N,)
        Kinematic curves (mm, mm, -).
    rear_axle_x : float
        Rear axle x at sag (mm).
    front_axle_x : float
        mm.
    mass_centre : array_like, shape (2,)
        Bike + rider mass centre (mm).
    parameters : RideParameters
    sag : float
        Fraction of the stroke, 0 < sag < 1.
    air : AirSpec, optional
        Size an air spring instead of a coil.
    points : dict, optional
        Named bike points (mm) that may give the saddle and bar.
    preload : float
        Coil preload (N at top-out); the rate is sized with it.
    """
    curve = LeverageCurve(np.asarray(stroke, float), np.asarray(wheel_travel, float),
                          np.asarray(leverage_ratio, float))
    mc = np.asarray(mass_centre, dtype=float)
    p = parameters
    split = mass_split(total_mass=p.total_mass, mass_centre_x=float(mc[0]), rear_axle_x=rear_axle_x,
                       front_axle_x=front_axle_x, rear_unsprung_mass=p.rear_unsprung_mass,
                       front_unsprung_mass=p.front_unsprung_mass)
    if air is None:
        sizing = size_coil(curve, rear_sprung_load=split.rear_sprung_load, sag=sag, preload=preload)
    else:
        sizing = size_air(curve, rear_sprung_load=split.rear_sprung_load, sag=sag, volume=air.volume * 1000.0,
                          piston_area=air.piston_area, spacers=air.spacers * 1000.0,
                          polytropic_index=air.polytropic_index, negative_volume=air.negative_volume * 1000.0,
                          equalisation_stroke=air.equalisation_stroke)
    damper = size_damper(wheel_rate=sizing.tangent_wheel_rate, sprung_mass=sizing.rear_sprung_mass,
                         leverage_ratio=sizing.leverage_ratio, damping_ratio=p.rear_damping_ratio)
    geometry = ride_geometry(rear_axle_x=rear_axle_x, front_axle_x=front_axle_x, mass_centre=mc, parameters=p,
                             points=points)
    suspension = RearSuspension.from_curve(sizing.spring, curve, shock_damping=damper.shock_damping)
    return RideSetup(name, p, geometry, curve, split, sizing, damper, suspension)


def from_bike(bike, *, rider_mass: float | None = None, sag: float | None = None, air: AirSpec | float | None = None,
              coil: bool = False, analysis=None, steps: int = 201, preload: float = 0.0,
              **overrides) -> RideSetup:
    """:func:`ride_setup` for a :class:`linkage.Bike`.

    Parameters
    ----------
    bike : linkage.Bike
    rider_mass : float, optional
        kg; default ``[ride] rider_mass`` or 70.
    sag : float, optional
        Fraction of stroke; default ``[ride] sag`` or the bike's ``[shock] sag``.
    air : AirSpec or float, optional
        An air spring (a float is the volume in cm^3, the rest from
        ``[ride] air_piston_diameter`` (mm), ``air_spacers`` (cm^3),
        ``polytropic_index``).  Default: ``[ride] air_volume`` if the file
        gives one, else a coil.
    coil : bool
        Size a coil even if the file gives ``air_volume``.
    analysis : linkage.Analysis, optional
        Reused if given, else ``linkage.analyze(bike, steps=steps)``.
    preload : float
        Coil preload (N).
    **overrides
        :class:`RideParameters` fields.

    Examples
    --------
    >>> from linkage import examples
    >>> from linkage.ride import from_bike
    >>> setup = from_bike(examples.load("horst"), rider_mass=75)
    >>> s = setup.spring_summary()
    >>> print(f"{s['spring']} spring, {s['spring_rate_N_per_mm']:.1f} N/mm, {s['sag_stroke_mm']:.1f} mm of sag")
    coil spring, 82.4 N/mm, 16.5 mm of sag
    """
    section = dict(bike.sections.get("ride", {}) or {})
    params = parameters_from_section(section, rider_mass=rider_mass, **overrides)
    if sag is None:
        sag = section.get("sag", bike.shock.sag)
    if air is None and not coil and "air_volume" in section:
        air = float(section["air_volume"])
    if isinstance(air, (int, float)) and not isinstance(air, bool):
        air = AirSpec(volume=float(air), piston_diameter=float(section.get("air_piston_diameter", 30.0)),
                      spacers=float(section.get("air_spacers", 0.0)),
                      polytropic_index=float(section.get("polytropic_index", 1.0)),
                      negative_volume=float(section.get("air_negative_volume", 0.0)),
                      equalisation_stroke=float(section.get("air_equalisation_stroke", 0.0)))
    if air is not None and not isinstance(air, AirSpec):
        raise UsageError(f"air must be an AirSpec or a volume in cm^3, not {air!r}")
    if analysis is None:
        analysis = analyze(bike, steps=steps)
    c = analysis.curves
    sag_f = float(sag)
    s_sag = sag_f * bike.shock.stroke
    rear_x = float(np.interp(s_sag, c.shock_stroke, c.axle_x))
    front_x = float(bike.point(bike.wheels.front_axle)[0])
    points = {n: bike.point(n) for n in bike.point_names}
    return ride_setup(stroke=c.shock_stroke, wheel_travel=c.wheel_travel, leverage_ratio=c.leverage_ratio,
                      rear_axle_x=rear_x, front_axle_x=front_x, mass_centre=bike.mass_centre, parameters=params,
                      sag=sag_f, air=air, points=points, name=bike.name, preload=preload)
