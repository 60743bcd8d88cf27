"""The numbers of docs/comparing.md ("Comparing with other tools"), computed independently, and the page checked.

Each convention another tool may choose is computed here from first
principles on the bundled bikes, using only the solved axle path and instant
centre of :func:`linkage.analyze`:

* anti-squat by the line construction (rear contact patch -> the point
  where the chain line meets the line axle-IC; height over the front contact
  patch / centre-of-mass height), with the exact sprocket pitch radius
  ``p / (2 sin(pi / N))`` and with the approximation ``N p / (2 pi)``;
* progression relative to the start value and to the end value;
* chain growth as the change of the upper run (this project) and as half the
  change of the closed loop around both sprockets;
* the frame's pitch rotation in the pitch attitude (the angle of the lower
  common tangent of the two wheel circles in frame coordinates).

Run ``python tests/test_comparing.py`` to print the page's table.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

import linkage
from linkage import examples

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "comparing.md"


def names() -> list[str]:
    """The bundled bikes whose chain runs straight from the chainring to the cog (the page compares those)."""
    return [n for n in examples.names() if not examples.load(n).drivetrain.routed]


def exact_radius(teeth: int, pitch: float) -> float:
    return pitch / (2.0 * math.sin(math.pi / teeth))


def approx_radius(teeth: int, pitch: float) -> float:
    return teeth * pitch / (2.0 * math.pi)


def common_tangent(c1, r1, c2, r2, *, upper: bool) -> np.ndarray:
    """Unit normal ``n`` (pointing away from both circles) of their upper or lower external common tangent."""
    c = np.asarray(c2, float) - np.asarray(c1, float)
    d, a = float(np.hypot(*c)), math.atan2(c[1], c[0])
    b = math.acos((r1 - r2) / d)  # n . (c2 - c1) = r1 - r2
    cands = [np.array([math.cos(a + s * b), math.sin(a + s * b)]) for s in (1.0, -1.0)]
    return max(cands, key=lambda v: v[1]) if upper else min(cands, key=lambda v: v[1])


def construction_anti_squat(bike, axle, ic, r_ring, r_cog) -> float:
    """Anti-squat (%) in the level attitude by the line construction."""
    R = bike.wheels.rear_radius
    n = common_tangent((0.0, 0.0), r_ring, axle, r_cog, upper=True)
    t_ring, t_cog = r_ring * n, axle + r_cog * n
    d1, d2 = t_ring - t_cog, ic - axle
    u, _ = np.linalg.solve(np.array([d1, -d2]).T, axle - t_cog)
    X = t_cog + u * d1  # the chain line meets the line axle - IC
    C = np.array([axle[0], axle[1] - R])  # rear contact patch; the ground is y = C[1]
    xf = bike.point(bike.wheels.front_axle)[0]
    height = (X[1] - C[1]) * (xf - C[0]) / (X[0] - C[0])
    return 100.0 * height / (bike.mass_centre[1] - C[1])


def loop_length(axle, r1, r2) -> np.ndarray:
    """Length of a closed chain loop around the chainring (at the BB) and the cog (at ``axle``), shape (...)."""
    d = np.hypot(axle[..., 0], axle[..., 1])
    return 2 * np.sqrt(d**2 - (r1 - r2) ** 2) + math.pi * (r1 + r2) + 2 * (r1 - r2) * np.arcsin((r1 - r2) / d)


def frame_pitch(bike, axle) -> np.ndarray:
    """Frame rotation (deg, counter-clockwise = nose up) relative to level ground since top-out, pitch attitude."""
    w = bike.wheels
    front = bike.point(w.front_axle)
    angles = []
    for a in axle:
        n = common_tangent(a, w.rear_radius, front, w.front_radius, upper=False)
        angles.append(math.atan2(-n[0], n[1]))  # direction of the ground line, rear to front, in frame axes
    angles = np.unwrap(np.array(angles))
    return -np.degrees(angles - angles[0])  # the ground turns one way in the frame: the frame turns the other


def row(name: str) -> dict:
    """Every compared number of bundled bike ``name`` (level attitude unless said, default gear)."""
    bike = examples.load(name)
    a = linkage.analyze(bike)
    p = bike.drivetrain.pitch
    z, c, s = a.at_sag, a.curves, a.summary
    axle = np.array([z["axle_x"], z["axle_y"]])
    ic = np.array([z["ic_x"], z["ic_y"]])
    ring, cog = a.gear
    exact = construction_anti_squat(bike, axle, ic, exact_radius(ring, p), exact_radius(cog, p))
    approx = construction_anti_squat(bike, axle, ic, approx_radius(ring, p), approx_radius(cog, p))
    gears = [construction_anti_squat(bike, axle, ic, approx_radius(r, p), approx_radius(k, p))
             - construction_anti_squat(bike, axle, ic, exact_radius(r, p), exact_radius(k, p))
             for r in bike.drivetrain.chainrings for k in bike.drivetrain.cogs]
    path = np.stack([c.axle_x, c.axle_y], axis=-1)
    loop = loop_length(path, exact_radius(ring, p), exact_radius(cog, p))
    pitch = frame_pitch(bike, path)
    kick_pitch = linkage.analyze(bike, attitude="pitch").curves.pedal_kickback[-1]
    return {"name": name, "gear": f"{ring}x{cog}", "as_lib": z["anti_squat"], "as_exact": exact,
            "as_approx": approx, "as_gears": (min(gears), max(gears)), "prog": s["progression"],
            "prog_end": s["progression_end_ref"], "growth": float(c.chain_growth[-1]),
            "half_loop": float((loop[-1] - loop[0]) / 2.0), "pitch": float(pitch[-1]),
            "kick": float(c.pedal_kickback[-1]), "kick_pitch": float(kick_pitch)}


def table_rows() -> list[str]:
    out = []
    for name in names():
        r = row(name)
        out.append(f"| `{name}` | {r['gear']} | {r['as_exact']:.2f} → {r['as_approx']:.2f} "
                   f"(+{r['as_approx'] - r['as_exact']:.2f}) | {r['prog']:.1f} / {r['prog_end']:.1f} "
                   f"| {r['growth']:.1f} / {r['half_loop']:.1f} ({r['half_loop'] - r['growth']:+.1f}) "
                   f"| {r['pitch']:.1f} | {r['kick']:.1f} |")
    return out


# ---------------------------------------------------------------------- tests
def test_the_construction_reproduces_the_library_anti_squat():
    """The independent construction with the exact radius is the library's virtual-work value."""
    for name in names():
        r = row(name)
        assert abs(r["as_exact"] - r["as_lib"]) < 1e-9, name


def test_the_library_reproduces_the_other_conventions():
    """``--sprocket-radius approx`` and the frame-pitch curve agree with the independent computations here."""
    for name in names():
        bike = examples.load(name)
        r = row(name)
        assert abs(linkage.analyze(bike, radius="approx").at_sag["anti_squat"] - r["as_approx"]) < 1e-9, name
        pitch = linkage.analyze(bike, attitude="pitch", fork="top").curves.frame_pitch
        c = linkage.analyze(bike).curves
        np.testing.assert_allclose(pitch - pitch[0], frame_pitch(bike, np.stack([c.axle_x, c.axle_y], axis=-1)),
                                   atol=1e-9)  # the curve is the angle from frame x; here its change since top-out


def test_the_page_quotes_the_computed_numbers():
    text = PAGE.read_text(encoding="utf-8")
    quoted = [line for line in text.splitlines() if re.match(r"^\| `\w+` \| \d+x\d+ \|", line)]
    assert quoted == table_rows()


def test_the_sizes_the_page_states():
    rows = [row(n) for n in names()]
    text = " ".join(PAGE.read_text(encoding="utf-8").split())
    radii = [exact_radius(n, 12.7) - approx_radius(n, 12.7) for n in (10, 24, 51)]
    assert "{:.2f} mm on a 10-tooth cog, {:.2f} mm on a 24-tooth cog, {:.2f} mm on a 51-tooth cog".format(*radii) \
        in text
    for n, d in zip((10, 24, 51), radii):
        assert abs(d / exact_radius(n, 12.7) - math.pi**2 / (6 * n**2)) < 0.02 * d / exact_radius(n, 12.7)
    lo, hi = (min(r["as_approx"] - r["as_exact"] for r in rows), max(r["as_approx"] - r["as_exact"] for r in rows))
    assert f"{lo:.2f} to {hi:.2f} anti-squat points" in text
    g_lo, g_hi = min(r["as_gears"][0] for r in rows), max(r["as_gears"][1] for r in rows)
    assert f"{g_lo:.2f} points (largest chainring, largest cog) to {g_hi:.1f} points" in text
    d = [r["half_loop"] - r["growth"] for r in rows]
    assert f"{min(d):.1f} to {max(d):.1f} mm more at full travel" in text
    pitches = [r["pitch"] for r in rows]
    assert f"{min(pitches):.1f} to {max(pitches):.1f} degrees nose-up at full travel" in text
    h = next(r for r in rows if r["name"] == "horst")
    assert f"{h['prog']:.1f} % progressive relative to its start value and {h['prog_end']:.1f} %" in text
    hs = linkage.analyze(examples.load("horst")).summary
    assert f"near {hs['leverage_ratio_min_travel']:.0f} mm of its {hs['wheel_travel']:.0f} mm travel" in text
    # kickback is the same in both attitudes: the frame's pitch rotation is not part of it
    for r in rows:
        assert abs(r["kick_pitch"] - r["kick"]) < 1e-9


if __name__ == "__main__":
    print("\n".join(table_rows()))
    rows = [row(n) for n in names()]
    print("approx - exact at sag, default gear:", min(r["as_approx"] - r["as_exact"] for r in rows),
          max(r["as_approx"] - r["as_exact"] for r in rows))
    print("over every gear:", min(r["as_gears"][0] for r in rows), max(r["as_gears"][1] for r in rows))
