"""``linkage spring``: spring rate (or air pressure) and damping for a rider and a sag."""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path

from .. import plot
from ..errors import UsageError
from ..jsonio import dumps
from ..options import OutputFormat
from ..ride.plot import plot_spring_curves
from ..ride.setup import AirSpec, from_bike
from ..ride.spring import AirSpring
from ..ride.spring_curves import CURVES, parse_tokens, spring_curves, token_springs
from .analyze import (about, add_bike_argument, add_output_arguments, emit, finite_float, load_bike_argument,
                      output_format)


def add_spring_arguments(p) -> None:
    add_bike_argument(p)
    p.add_argument("--rider-mass", type=finite_float, default=None, metavar="KG",
                   help="rider mass in kg (default [ride] rider_mass or 70)")
    p.add_argument("--sag", type=finite_float, default=None, metavar="FRACTION",
                   help="target sag as a fraction of the shock stroke (default: the bike file's)")
    kind = p.add_mutually_exclusive_group()
    kind.add_argument("--coil", action="store_true",
                      help="size a coil spring (the default unless [ride] air_volume is set)")
    kind.add_argument("--air", type=finite_float, default=None, metavar="VOLUME",
                      help="size an air spring of VOLUME cm^3 (positive chamber at top-out)")
    p.add_argument("--piston-diameter", type=finite_float, default=None, metavar="MM",
                   help="air piston diameter in mm (default [ride] air_piston_diameter or 30)")
    p.add_argument("--spacers", type=finite_float, default=None, metavar="CM3",
                   help="volume spacers in cm^3 (default [ride] air_spacers or 0)")
    p.add_argument("--polytropic", type=finite_float, default=None, metavar="N",
                   help="polytropic index: 1 isothermal (default), 1.4 adiabatic")
    p.add_argument("--negative-volume", type=finite_float, default=None, metavar="CM3",
                   help="air negative-chamber volume at top-out in cm^3 (default [ride] air_negative_volume or 0: "
                        "none)")
    p.add_argument("--equalisation-stroke", type=finite_float, default=None, metavar="MM",
                   help="stroke where the negative and positive chambers share one pressure (default [ride] "
                        "air_equalisation_stroke or 0: top-out)")
    p.add_argument("--damping-ratio", type=finite_float, default=None, metavar="ZETA",
                   help="target rear damping ratio (default [ride] rear_damping_ratio or 0.5)")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "spring", help="spring rate or air pressure and damping for a rider and a sag",
        description="Split the bike + rider weight between the axles from the mass centre, then size the "
                    "rear spring (coil rate in N/mm and lb/in, or air pressure) for the target sag through the "
                    "linkage's leverage ratio, with the wheel rate, rear natural frequency and the shock damping "
                    "for a target damping ratio (c_shock = c_wheel LR^2).")
    add_spring_arguments(p)
    p.add_argument("--preload", type=finite_float, default=0.0, metavar="N",
                   help="coil preload at top-out in N (default 0); the rate is sized with it")
    p.add_argument("--tokens", metavar="0..N",
                   help="air: overlay the spring with these counts of volume spacers added (a count, a range "
                        "0..3 or a list 0,2,4), each at the pressure that keeps the sag")
    p.add_argument("--token-volume", type=finite_float, default=None, metavar="CM3",
                   help="volume of one token in cm^3 (default [ride] air_token_volume or 5)")
    p.add_argument("--plot", metavar="PNG",
                   help="draw shock force, wheel force and wheel rate through the travel (.png, .svg or .pdf)")
    add_output_arguments(p, (OutputFormat.TABLE, OutputFormat.JSON, OutputFormat.CSV))
    p.set_defaults(func=run)


#: Physical ranges of the spring options: (option, attribute, low, high, unit); None where unbounded.
OPTION_RANGES = (("--rider-mass", "rider_mass", 10.0, 300.0, "kg"),
                 ("--sag", "sag", 0.05, 0.7, "of the stroke"),
                 ("--air", "air", 1.0, 10_000.0, "cm^3"),
                 ("--piston-diameter", "piston_diameter", 5.0, 200.0, "mm"),
                 ("--spacers", "spacers", 0.0, 10_000.0, "cm^3"),
                 ("--polytropic", "polytropic", 1.0, 1.67, ""),
                 ("--damping-ratio", "damping_ratio", 0.0, 5.0, ""),
                 ("--negative-volume", "negative_volume", 0.0, 10_000.0, "cm^3"),
                 ("--equalisation-stroke", "equalisation_stroke", 0.0, 200.0, "mm"),
                 ("--preload", "preload", 0.0, 20_000.0, "N"),
                 ("--token-volume", "token_volume", 0.1, 1000.0, "cm^3"))


def check_options(args) -> None:
    """Refuse a spring option outside its physical range, with one line naming it."""
    for option, attr, lo, hi, unit in OPTION_RANGES:
        value = getattr(args, attr, None)
        if value is not None and not lo <= value <= hi:
            raise UsageError(f"{option} must be {lo:g} to {hi:g}{' ' + unit if unit else ''}, not {value:g}")
    if args.air is not None and args.spacers is not None and not args.spacers < args.air:
        raise UsageError(f"--spacers {args.spacers:g} cm^3 must be less than the air volume {args.air:g} cm^3")


def build_setup(args):
    """The :class:`~linkage.ride.setup.RideSetup` the spring options describe."""
    check_options(args)
    bike = load_bike_argument(args.bike, size=args.size)
    with about(bike):
        return _setup(args, bike)


def _setup(args, bike):
    section = dict(bike.sections.get("ride", {}) or {})
    air = None
    if args.air is not None:
        air = AirSpec(volume=args.air,
                      piston_diameter=_pick(args.piston_diameter, section, "air_piston_diameter", 30.0),
                      spacers=_pick(args.spacers, section, "air_spacers", 0.0),
                      polytropic_index=_pick(args.polytropic, section, "polytropic_index", 1.0),
                      negative_volume=_pick(getattr(args, "negative_volume", None), section, "air_negative_volume",
                                            0.0),
                      equalisation_stroke=_pick(getattr(args, "equalisation_stroke", None), section,
                                                "air_equalisation_stroke", 0.0))
    elif getattr(args, "negative_volume", None) is not None or getattr(args, "equalisation_stroke", None) is not None:
        if "air_volume" not in section or args.coil:
            raise UsageError("--negative-volume and --equalisation-stroke describe an air spring: give --air VOLUME")
    return from_bike(bike, rider_mass=args.rider_mass, sag=args.sag, air=air, coil=args.coil,
                     rear_damping_ratio=args.damping_ratio, preload=getattr(args, "preload", 0.0) or 0.0)


def _pick(value, section, key, default):
    return float(value if value is not None else section.get(key, default))


def format_spring(summary: dict) -> str:
    s = summary
    lines = [f"{s['bike']}: rider {s['rider_mass_kg']:g} kg, total {s['total_mass_kg']:g} kg, "
             f"{s['rear_weight_fraction'] * 100:.1f} % on the rear wheel",
             f"  rear sprung load        {s['rear_sprung_load_N']:9.1f} N",
             f"  sag                     {s['sag'] * 100:9.1f} % = {s['sag_stroke_mm']:.2f} mm stroke, "
             f"{s['sag_travel_mm']:.1f} mm wheel travel",
             f"  leverage ratio at sag   {s['leverage_ratio_at_sag']:9.3f}",
             f"  shock force at sag      {s['shock_force_at_sag_N']:9.1f} N"]
    if s["spring"] == "coil":
        lines.append(f"  coil spring rate        {s['spring_rate_N_per_mm']:9.2f} N/mm = "
                     f"{s['spring_rate_lb_per_in']:.0f} lb/in")
    else:
        lines.append(f"  air pressure (top-out)  {s['air_pressure_bar']:9.2f} bar = {s['air_pressure_psi']:.0f} psi "
                     f"({s['air_volume_cm3']:g} cm³, {s['air_spacers_cm3']:g} cm³ spacers, "
                     f"piston {s['air_piston_area_mm2']:.0f} mm², n = {s['polytropic_index']:g})")
    if s.get("air_negative_volume_cm3"):
        lines.append(f"  negative chamber        {s['air_negative_volume_cm3']:9g} cm³, equal pressures at "
                     f"{s['air_equalisation_stroke_mm']:g} mm stroke")
    if s["spring"] == "coil" and s.get("preload_N"):
        lines.append(f"  preload                 {s['preload_N']:9.1f} N")
    lines += [f"  wheel rate at sag       {s['wheel_rate_N_per_mm']:9.2f} N/mm (k/LR²), "
              f"{s['tangent_wheel_rate_N_per_mm']:.2f} N/mm tangent",
              f"  rear natural frequency  {s['rear_natural_frequency_Hz']:9.2f} Hz",
              f"  damping ratio {s['damping_ratio']:g}: wheel {s['wheel_damping_Ns_per_m']:.0f} N s/m, "
              f"shock {s['shock_damping_Ns_per_m']:.0f} N s/m (c_shock = c_wheel LR²)"]
    return "\n".join(lines) + "\n"


def spring_curves_of(args, setup) -> list:
    """The sized spring through the travel, then (air, ``--tokens``) each token count's spring."""
    sizing, load = setup.sizing, setup.split.rear_sprung_load
    spring = sizing.spring
    air = isinstance(spring, AirSpring)
    label = (f"air {spring.pressure_bar:.2f} bar, {spring.spacers / 1000:g} cm³ spacers" if air
             else f"coil {spring.rate:.1f} N/mm")
    base = spring_curves(spring, setup.curve, load=load, label=label)
    if getattr(args, "tokens", None) is None:
        return [base]
    if not air:
        raise UsageError("--tokens adds volume spacers to an air spring: give --air VOLUME")
    token = _pick(args.token_volume, _ride_section(args), "air_token_volume", 5.0) * 1000.0
    counts = parse_tokens(args.tokens)
    springs = token_springs(spring, counts, token, curve=setup.curve, load=load, sag_stroke=sizing.sag_stroke)
    return [spring_curves(sp, setup.curve, load=load, tokens=n,
                          label=f"{n} token{'' if n == 1 else 's'} ({sp.spacers / 1000:g} cm³), "
                                f"{sp.pressure_bar:.2f} bar")
            for n, sp in zip(counts, springs)]


def _ride_section(args) -> dict:
    """The bike file's ``[ride]`` table (defaults of the spring-only options)."""
    return dict(load_bike_argument(args.bike).sections.get("ride", {}) or {})


def _csv(curves) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["tokens", *(f"{k} ({u})" if u else k for k, u in CURVES.items())])
    for c in curves:
        for row in zip(*(getattr(c, k) for k in CURVES)):
            w.writerow(["" if c.tokens is None else c.tokens, *(repr(float(v)) for v in row)])
    return buf.getvalue()


def _curves_table(curves) -> str:
    lines = ["", "  through the travel      sag (wheel force = rear sprung load)     bottom-out",
             "  spring                          stroke   travel  wheel rate      shock force  wheel force"]
    for c in curves:
        lines.append(f"  {c.label[:30]:<30} {c.sag_stroke:6.1f} mm {c.sag_travel:5.1f} mm {c.sag_wheel_rate:6.2f} N/mm"
                     f" {c.bottom_out_shock_force:9.0f} N {c.bottom_out_wheel_force:9.0f} N")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    if args.plot and Path(args.plot).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise UsageError(f"--plot {args.plot}: the figure must end in .png, .svg or .pdf")
    setup = build_setup(args)
    summary = setup.spring_summary()
    curves = spring_curves_of(args, setup)
    base = curves[0] if curves[0].tokens in (None, 0) else None
    if base is not None:
        summary |= {"bottom_out_shock_force_N": base.bottom_out_shock_force,
                    "bottom_out_wheel_force_N": base.bottom_out_wheel_force}
    fmt = output_format(args)
    if fmt == "json":
        text = dumps({**summary, "through_travel": [c.as_dict() for c in curves]})
    elif fmt == "csv":
        text = _csv(curves)
    else:
        text = format_spring(summary) + _curves_table(curves)
    if args.plot:
        plot.off_screen()
        plot.save_figure(plot_spring_curves(curves, title=f"{summary['bike']}: the spring through the travel",
                                       pyplot=False), args.plot)
    emit(text, args.out)
    return 0
