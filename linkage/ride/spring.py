"""Springs and dampers seen at the rear wheel through the linkage.

All functions take plain arrays: the kinematic curves of the core
(``stroke`` and ``wheel_travel`` in mm, ``leverage_ratio`` = d wheel_travel /
d stroke, dimensionless) and masses in kg, positions in mm.  Forces are in N,
shock spring rates in N/mm (and lb/in), pressures in MPa = N/mm^2 (and bar,
psi), volumes in mm^3 (cm^3 at the command line).

Virtual work links shock and wheel: ``F_wheel dw = F_shock ds``, so
``F_wheel = F_shock / LR`` and, for a shock rate ``k`` and damping ``c``::

    wheel_rate    = k / LR^2            (the spring's own contribution)
    c_wheel       = c_shock / LR^2      i.e.  c_shock = c_wheel * LR^2

The full tangent stiffness at the wheel also has the leverage-change term,
``dF_wheel/dw = k / LR^2 - F_shock * (dLR/ds) / LR^3``; it is reported as
``tangent_wheel_rate`` and is what the linear ride model uses, so that the
linear and the nonlinear (leverage-curve) simulations agree for small motion.

Sizing a spring for a sag and a damper for a damping ratio is
:mod:`linkage.ride.sizing`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import UsageError
from .params import GRAVITY

__all__ = [
    "LeverageCurve", "MassSplit", "CoilSpring", "AirSpring", "mass_split", "wheel_force", "wheel_rate",
    "N_PER_MM_PER_LB_PER_IN", "ATMOSPHERE", "MPA_PER_PSI",
]

#: 1 lb/in in N/mm (0.45359237 kg * 9.80665 m/s^2 / 25.4 mm).
N_PER_MM_PER_LB_PER_IN = 0.45359237 * 9.80665 / 25.4
#: Standard atmosphere (MPa).
ATMOSPHERE = 0.101325
#: 1 psi in MPa.
MPA_PER_PSI = 0.45359237 * 9.80665 / 25.4**2


def check_sag(sag: float) -> float:
    sag = float(sag)
    if not math.isfinite(sag) or not 0.0 < sag < 1.0:
        raise UsageError(f"sag must be a fraction of the stroke strictly between 0 and 1, not {sag:g}")
    return sag


@dataclass(frozen=True)
class LeverageCurve:
    """Wheel travel against shock stroke.

    Attributes
    ----------
    stroke : ndarray, shape (N,)
        Shock stroke (mm), increasing from 0 (top-out).
    wheel_travel : ndarray, shape (N,)
        Vertical wheel travel (mm), increasing.
    leverage_ratio : ndarray, shape (N,)
        d wheel_travel / d stroke (dimensionless, > 0).
    """

    stroke: np.ndarray
    wheel_travel: np.ndarray
    leverage_ratio: np.ndarray

    def __post_init__(self):
        s, w, lr = (np.asarray(a, dtype=float) for a in (self.stroke, self.wheel_travel, self.leverage_ratio))
        if s.ndim != 1 or s.shape != w.shape or s.shape != lr.shape or s.size < 2:
            raise UsageError("stroke, wheel_travel and leverage_ratio must be 1-D arrays of one length >= 2")
        if np.any(np.diff(s) <= 0):
            raise UsageError("stroke must increase strictly")
        if np.any(lr <= 0):
            raise UsageError(f"leverage ratio must be positive, found {lr.min():g}")
        for name, a in (("stroke", s), ("wheel_travel", w), ("leverage_ratio", lr)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @classmethod
    def constant(cls, ratio: float, stroke: float, *, n: int = 101) -> "LeverageCurve":
        """A linear linkage: ``wheel_travel = ratio * stroke`` over ``stroke`` mm."""
        s = np.linspace(0.0, float(stroke), n)
        return cls(s, ratio * s, np.full(n, float(ratio)))

    @property
    def max_stroke(self) -> float:
        """Full shock stroke (mm)."""
        return float(self.stroke[-1])

    @property
    def max_travel(self) -> float:
        """Full wheel travel (mm)."""
        return float(self.wheel_travel[-1] - self.wheel_travel[0])

    def ratio_at(self, stroke) -> np.ndarray:
        """Leverage ratio at ``stroke`` (mm), linear interpolation."""
        return np.interp(stroke, self.stroke, self.leverage_ratio)

    def travel_at(self, stroke) -> np.ndarray:
        """Wheel travel (mm, from top-out) at ``stroke`` (mm)."""
        return np.interp(stroke, self.stroke, self.wheel_travel) - self.wheel_travel[0]

    def stroke_at(self, travel) -> np.ndarray:
        """Shock stroke (mm) at wheel ``travel`` (mm from top-out)."""
        return np.interp(travel, self.wheel_travel - self.wheel_travel[0], self.stroke)


@dataclass(frozen=True)
class MassSplit:
    """Static weight on each axle from the mass centre's x position.

    Attributes
    ----------
    total_mass : float
        kg.
    rear_fraction : float
        Share of the weight on the rear contact patch.
    rear_load, front_load : float
        N on the rear and front tyres.
    rear_sprung_load, front_sprung_load : float
        N carried by the rear suspension and the fork (tyre load minus the
        unsprung weight).
    rear_sprung_mass, front_sprung_mass : float
        The same in kg.
    """

    total_mass: float
    rear_fraction: float
    rear_load: float
    front_load: float
    rear_sprung_load: float
    front_sprung_load: float

    @property
    def rear_sprung_mass(self) -> float:
        """kg."""
        return self.rear_sprung_load / GRAVITY

    @property
    def front_sprung_mass(self) -> float:
        """kg."""
        return self.front_sprung_load / GRAVITY


def mass_split(*, total_mass: float, mass_centre_x: float, rear_axle_x: float, front_axle_x: float,
               rear_unsprung_mass: float = 0.0, front_unsprung_mass: float = 0.0) -> MassSplit:
    """Split ``total_mass`` (kg) between the axles by moments about the contact patches.

    On level ground the rear share is ``(x_front - x_cg) / (x_front - x_rear)``.
    Positions are mm in frame coordinates.
    """
    for name, m in (("total mass", total_mass), ("rear unsprung mass", rear_unsprung_mass),
                    ("front unsprung mass", front_unsprung_mass)):
        if not math.isfinite(m) or m < 0:
            raise UsageError(f"{name} must not be negative, not {m:g} kg")
    if total_mass <= 0:
        raise UsageError(f"total mass must be positive, not {total_mass:g} kg")
    wb = front_axle_x - rear_axle_x
    if wb <= 0:
        raise UsageError(f"front axle x {front_axle_x:g} mm must be ahead of rear axle x {rear_axle_x:g} mm")
    rear_fraction = (front_axle_x - mass_centre_x) / wb
    if not 0.0 < rear_fraction < 1.0:
        raise UsageError(f"mass centre x {mass_centre_x:g} mm is not between the axles")
    weight = total_mass * GRAVITY
    rear, front = weight * rear_fraction, weight * (1.0 - rear_fraction)
    rs, fs = rear - rear_unsprung_mass * GRAVITY, front - front_unsprung_mass * GRAVITY
    if rs <= 0 or fs <= 0:
        raise UsageError("the unsprung masses weigh more than an axle's share of the total mass")
    return MassSplit(float(total_mass), float(rear_fraction), float(rear), float(front), float(rs), float(fs))


@dataclass(frozen=True)
class CoilSpring:
    """A linear coil: ``F = preload + rate * s`` (N, ``s`` stroke in mm).

    Attributes
    ----------
    rate : float
        N/mm.
    preload : float
        N at top-out.
    """

    rate: float
    preload: float = 0.0

    @property
    def rate_lb_per_in(self) -> float:
        """The rate in lb/in."""
        return self.rate / N_PER_MM_PER_LB_PER_IN

    def force(self, stroke) -> np.ndarray:
        """Shock force (N) at ``stroke`` (mm)."""
        return self.preload + self.rate * np.asarray(stroke, dtype=float)

    def rate_at(self, stroke) -> np.ndarray:
        """d force / d stroke (N/mm)."""
        return np.full(np.shape(stroke), float(self.rate))


@dataclass(frozen=True)
class AirSpring:
    """A gas spring: a positive chamber and, optionally, a negative chamber, polytropic ``p V^n = const``.

    Positive chamber ``V(s) = volume - spacers - piston_area * s``, absolute
    pressure ``P(s) = (pressure + p_atm) (V(0) / V(s))^n``.  Negative
    chamber (``negative_volume > 0``), on the other side of the piston:
    ``Vn(s) = negative_volume + negative_area * s``, absolute pressure
    ``Pn(s) = Pe (Vn(s_e) / Vn(s))^n`` where ``Pe = P(s_e)``: the two
    chambers share one pressure at the equalisation stroke ``s_e`` (the
    port the air passes when the shock is pumped up; 0: at top-out).
    Shock force::

        F(s) = (P(s) - p_atm) A - (Pn(s) - p_atm) An

    Seal friction and the shaft's own volume change are not modelled.

    Attributes
    ----------
    pressure : float
        Positive-chamber gauge pressure at top-out (MPa).
    volume : float
        Positive-chamber volume at top-out without spacers (mm^3).
    piston_area : float
        mm^2.
    spacers : float
        Volume-spacer (token) volume in the positive chamber (mm^3).
    polytropic_index : float
        ``n``: 1.0 isothermal (slow, as when setting sag), 1.4 adiabatic air.
    atmosphere : float
        Absolute ambient pressure (MPa).
    negative_volume : float
        Negative-chamber volume at top-out (mm^3); 0: no negative chamber.
    negative_area : float or None
        Negative-chamber piston area (mm^2); None: ``piston_area``.
    equalisation_stroke : float
        ``s_e`` (mm).
    """

    pressure: float
    volume: float
    piston_area: float
    spacers: float = 0.0
    polytropic_index: float = 1.0
    atmosphere: float = ATMOSPHERE
    negative_volume: float = 0.0
    negative_area: float | None = None
    equalisation_stroke: float = 0.0

    @property
    def pressure_bar(self) -> float:
        """The pressure in bar."""
        return self.pressure * 10.0

    @property
    def pressure_psi(self) -> float:
        """The pressure in psi."""
        return self.pressure / MPA_PER_PSI

    @property
    def _an(self) -> float:
        return float(self.piston_area if self.negative_area is None else self.negative_area)

    def chamber(self, stroke) -> np.ndarray:
        """Positive-chamber volume (mm^3) at ``stroke`` (mm)."""
        return self.volume - self.spacers - self.piston_area * np.asarray(stroke, dtype=float)

    def negative_chamber(self, stroke) -> np.ndarray:
        """Negative-chamber volume (mm^3) at ``stroke`` (mm)."""
        return self.negative_volume + self._an * np.asarray(stroke, dtype=float)

    def absolute_pressures(self, stroke) -> tuple[np.ndarray, np.ndarray]:
        """Absolute pressures (MPa) of the positive and negative chambers at ``stroke`` (negative: 0 without one)."""
        return self._absolute(self.pressure, stroke)

    def _absolute(self, p0, stroke):
        n = self.polytropic_index
        v0 = self.volume - self.spacers
        p = (p0 + self.atmosphere) * (v0 / self.chamber(stroke)) ** n
        if self.negative_volume <= 0:
            return p, np.zeros_like(p)
        se = self.equalisation_stroke
        pe = (p0 + self.atmosphere) * (v0 / float(self.chamber(se))) ** n
        return p, pe * (float(self.negative_chamber(se)) / self.negative_chamber(stroke)) ** n

    def force(self, stroke) -> np.ndarray:
        """Spring force (N) at shock ``stroke`` (mm)."""
        p, pn = self.absolute_pressures(stroke)
        out = (p - self.atmosphere) * self.piston_area
        if self.negative_volume > 0:
            out = out - (pn - self.atmosphere) * self._an
        return out

    def rate_at(self, stroke) -> np.ndarray:
        """d force / d stroke (N/mm): ``n P A^2 / V + n Pn An^2 / Vn``."""
        n = self.polytropic_index
        p, pn = self.absolute_pressures(stroke)
        k = n * p * self.piston_area**2 / self.chamber(stroke)
        if self.negative_volume > 0:
            k = k + n * pn * self._an**2 / self.negative_chamber(stroke)
        return k

    def pressure_for(self, force: float, stroke: float) -> float:
        """The top-out gauge pressure (MPa) that makes the shock force ``force`` (N) at ``stroke`` (mm).

        The force is affine in the top-out absolute pressure (both chambers
        scale with it), so this is exact.
        """
        f0 = float(replace(self, pressure=0.0).force(stroke))
        f1 = float(replace(self, pressure=1.0).force(stroke))
        return (float(force) - f0) / (f1 - f0)


def wheel_force(spring, curve: LeverageCurve) -> np.ndarray:
    """Vertical force (N) at the wheel along the curve, ``F_shock / LR``; shape (N,)."""
    return spring.force(curve.stroke) / curve.leverage_ratio


def wheel_rate(spring, curve: LeverageCurve, *, tangent: bool = False) -> np.ndarray:
    """Wheel rate (N/mm) along the curve; shape (N,).

    ``tangent=False``: ``k(s) / LR^2`` (``k`` the spring's own rate; the
    usual definition).  ``tangent=True``: ``dF_wheel/dw``
    including the leverage-change term ``-F dLR/ds / LR^3``.
    """
    lr = curve.leverage_ratio
    k = spring.rate_at(curve.stroke) / lr**2
    if not tangent:
        return k
    dlr = np.gradient(lr, curve.stroke)
    return k - spring.force(curve.stroke) * dlr / lr**3
