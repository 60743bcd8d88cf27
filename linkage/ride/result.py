"""One ride evaluated end to end: modes, response, transmissibility, comfort."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .model import Modes
from .comfort import RideComfort, ride_comfort
from .frequency import CriticalSpeeds, FrequencyResponse, critical_speeds, frequency_response
from .response import TimeResponse, simulate
from .roads import BumpRoad, ISO8608Road, SineRoad, road_input

if TYPE_CHECKING:
    from .setup import RideSetup

__all__ = ["RideResult", "run_ride"]


@dataclass(frozen=True)
class RideResult:
    """Everything ``linkage ride`` reports.

    Attributes
    ----------
    setup : RideSetup
    road : object
        The road description object (SineRoad, BumpRoad, ISO8608Road).
    speed : float
        m/s.
    modes : Modes
    response : TimeResponse
    frequency : FrequencyResponse
    comfort : RideComfort
    critical : CriticalSpeeds or None
        For sine roads.
    excitation_frequency : float or None
        Hz, sine roads.
    """

    setup: RideSetup
    road: SineRoad | BumpRoad | ISO8608Road
    speed: float
    modes: Modes
    response: TimeResponse
    frequency: FrequencyResponse
    comfort: RideComfort
    critical: CriticalSpeeds | None
    excitation_frequency: float | None

    def to_dict(self) -> dict:
        """The result as plain data (JSON-ready after :func:`~linkage.fileio.json_safe`)."""
        r = self.response
        out = {
            "bike": self.setup.name, "road": self.road.describe(), "speed_m_per_s": self.speed,
            "duration_s": float(r.t[-1]), "sample_rate_Hz": float(r.fs),
            "model": "nonlinear" if r.nonlinear else "linear",
            "spring": self.setup.spring_summary(),
            "natural_frequencies_Hz": [float(f) for f in self.modes.frequencies],
            "mode_dominant_coordinate": list(self.modes.dominant),
            "damping_ratios": [float(z) for z in self.modes.damping_ratios],
            "comfort": self.comfort.as_dict(),
            "rear_travel_mm": {"min": float(r.rear_travel.min()), "max": float(r.rear_travel.max()),
                               "available": float(self.setup.curve.max_travel)},
        }
        if self.critical is not None:
            out["excitation_frequency_Hz"] = self.excitation_frequency
            out["critical_speeds_m_per_s"] = [float(v) for v in self.critical.speeds]
        return out

    def to_table(self) -> str:
        """The result as a text table for the terminal."""
        d = self.to_dict()
        s = d["spring"]
        lines = [f"{d['bike']}: {d['road']} at {self.speed:g} m/s ({self.speed * 3.6:.1f} km/h), "
                 f"{d['model']} model, {d['duration_s']:g} s at {d['sample_rate_Hz']:g} Hz",
                 f"rider {s['rider_mass_kg']:g} kg, sag {s['sag'] * 100:.0f} %, wheel rate "
                 f"{s['tangent_wheel_rate_N_per_mm']:.2f} N/mm, wheel damping {s['wheel_damping_Ns_per_m']:.0f} N s/m",
                 "", "mode  natural frequency (Hz)  damping ratio  dominant coordinate"]
        for i, (f, z, n) in enumerate(zip(d["natural_frequencies_Hz"], d["damping_ratios"],
                                          d["mode_dominant_coordinate"])):
            line = f"{i + 1:>4}  {f:>22.2f}  {z:>13.2f}  {n}"
            if self.critical is not None:
                line += f"  (critical speed {self.critical.speeds[i]:.2f} m/s)"
            lines.append(line)
        if self.excitation_frequency is not None:
            lines.append(f"excitation frequency {self.excitation_frequency:.2f} Hz")
        lines += ["", "ISO 2631-1 (comfort, k = 1)      saddle      handlebar"]
        c = d["comfort"]
        for label, key, sub in (("a_w vertical, Wk (m/s²)", "av", "vertical"),
                                ("a_w fore-aft, Wd (m/s²)", "av", "horizontal"),
                                ("VDV vertical (m/s^1.75)", "vdv", "vertical"),
                                ("crest factor vertical", "crest_factor", "vertical")):
            lines.append(f"{label:<32}{c['saddle'][sub][key]:>10.3f}{c['handlebar'][sub][key]:>15.3f}")
        lines.append(f"{'a_v total (m/s²)':<32}{c['saddle']['total']:>10.3f}{c['handlebar']['total']:>15.3f}")
        lines.append(f"saddle: {c['saddle']['comfort']}; handlebar (Wk, not ISO 5349): {c['handlebar']['comfort']}")
        if max(c["saddle"]["vertical"]["crest_factor"], c["handlebar"]["vertical"]["crest_factor"]) > 9:
            lines.append("crest factor above 9: ISO 2631-1 asks for VDV or the running r.m.s. as well as a_w")
        t = d["rear_travel_mm"]
        lines.append(f"rear wheel travel {t['min']:.1f} to {t['max']:.1f} mm of {t['available']:.1f} mm")
        return "\n".join(lines) + "\n"


def run_ride(setup, road, *, speed: float, duration: float = 10.0, fs: float = 1000.0, nonlinear: bool = True,
             discard: float | None = None, frequencies=None) -> RideResult:
    """Simulate and evaluate one ride of ``setup`` over ``road`` at ``speed`` m/s."""
    model = setup.model
    ri = road_input(road, speed=speed, wheelbase=setup.geometry.wheelbase, duration=duration, fs=fs)
    if nonlinear:
        resp = simulate(model, ri, suspension=setup.suspension, static=setup.static_loads())
    else:
        resp = simulate(model, ri, sag_travel=setup.sizing.sag_travel)
    f = np.logspace(-1, 2, 400) if frequencies is None else np.asarray(frequencies, dtype=float)
    fr = frequency_response(model, f, speed=speed)
    modes = model.modes()
    crit, fexc = None, None
    if isinstance(road, SineRoad):
        crit = critical_speeds(model, road.wavelength)
        fexc = road.frequency(speed)
    return RideResult(setup, road, float(speed), modes, resp, fr, ride_comfort(resp, discard=discard), crit, fexc)
