"""Plausibility warnings for a design being edited: it assembles, but is it a bike.

Pure computation on analyses the viewer already has (no solving here).  A
warning does not refuse the design; the viewer shows it and offers one click
back to the last design without warnings.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["TRAVEL_CHANGE", "MAX_LEVERAGE", "design_warnings", "slope_sign_changes", "keep_outs"]

#: Relative change of wheel travel from the loaded design that is warned about.
TRAVEL_CHANGE = 0.30
#: Leverage ratio above which a design is warned about.
MAX_LEVERAGE = 5.0


def slope_sign_changes(y, *, tol: float = 0.05) -> int:
    """How often the samples ``y`` (N,) turn from rising to falling or back (NaN skipped).

    A turn counts once the curve has moved back by more than ``tol`` from
    its extreme since the last turn (hysteresis), so wiggles smaller than
    ``tol`` (numerical or negligible) are not turns.
    """
    y = np.asarray(y, dtype=float)
    y = y[np.isfinite(y)]
    if len(y) < 3:
        return 0
    turns, direction, lo, hi = 0, 0, y[0], y[0]
    for v in y[1:]:
        if direction >= 0 and v < hi - tol:
            turns += direction > 0
            direction, lo = -1, v
        elif direction <= 0 and v > lo + tol:
            turns += direction < 0
            direction, hi = 1, v
        hi, lo = max(hi, v), min(lo, v)
    return int(turns)


def keep_outs(bike, *, ring_radius: float) -> list[tuple[str, object]]:
    """The frame's keep-outs for the rear tyre, as (name, shapely geometry) in drawn coordinates (mm).

    The chainring (a disc of ``ring_radius`` about the BB), the seat tube
    (the line from the BB to ``[geometry] saddle``, when the file gives one)
    and every ``keep_out`` polygon of the file's ``[regions]`` tables.
    """
    from shapely.geometry import LineString, Point, Polygon

    out = [("the chainring", Point(0.0, 0.0).buffer(float(ring_radius), quad_segs=16))]
    geometry: Any = bike.sections.get("geometry") if hasattr(bike.sections, "get") else None
    saddle = geometry.get("saddle") if hasattr(geometry, "get") else None
    if saddle is not None:
        try:
            xy = np.asarray(saddle, dtype=float).reshape(2)
            if np.all(np.isfinite(xy)):
                out.append(("the seat tube", LineString([(0.0, 0.0), tuple(xy)])))
        except (TypeError, ValueError):
            pass
    regions: Any = bike.sections.get("regions") if hasattr(bike.sections, "get") else None
    if hasattr(regions, "items"):
        for name, table in regions.items():
            polys = table.get("keep_out", ()) if hasattr(table, "get") else ()
            for k, poly in enumerate(polys or ()):
                try:
                    p = Polygon(np.asarray(poly, dtype=float).reshape(-1, 2))
                except (TypeError, ValueError):
                    continue
                if p.is_valid and not p.is_empty:
                    out.append((f"keep-out {k + 1} of [regions.{name}]", p))
    return out


def design_warnings(analysis, original, *, ring_radius: float) -> list[str]:
    """One line per reason the design of ``analysis`` looks implausible (empty when none).

    Parameters
    ----------
    analysis, original : Analysis
        The edited design and the design as loaded (same gear and sag).
    ring_radius : float
        Pitch radius (mm) of the chainring in use.

    Notes
    -----
    Warned: wheel travel more than :data:`TRAVEL_CHANGE` away from the loaded
    design's; a leverage ratio above :data:`MAX_LEVERAGE` (or below zero); a
    leverage curve whose slope changes sign more than once (by more than
    0.05, see :func:`slope_sign_changes`); the rear tyre's
    swept envelope (the axle path over the stroke, buffered by the tyre
    radius) crossing a keep-out of :func:`keep_outs` that the loaded
    design's envelope does not cross (in a side view the tyre and the
    chainring overlap on many real bikes: they are in different planes).
    """
    out = []
    travel = float(analysis.summary["wheel_travel"])
    before = float(original.summary["wheel_travel"])
    if before > 0 and abs(travel - before) > TRAVEL_CHANGE * before:
        out.append(f"wheel travel {travel:.0f} mm is {100 * (travel - before) / before:+.0f} % from the "
                   f"loaded design's {before:.0f} mm")
    lr = np.asarray(analysis.curves.leverage_ratio, dtype=float)
    finite = lr[np.isfinite(lr)]
    if finite.size and finite.max() > MAX_LEVERAGE:
        out.append(f"leverage ratio reaches {finite.max():.1f} (above {MAX_LEVERAGE:g})")
    if finite.size and finite.min() < 0:
        out.append(f"leverage ratio goes negative ({finite.min():.2f})")
    turns = slope_sign_changes(lr)
    if turns > 1:
        out.append(f"leverage ratio changes slope {turns} times")
    c = analysis.curves
    path = np.stack([c.axle_x, c.axle_y], axis=-1)
    path = path[np.all(np.isfinite(path), axis=1)]
    if len(path) >= 2:
        envelope = _envelope(analysis)
        loaded = _ENVELOPES.get(id(original))
        if loaded is None or loaded[0] is not original:
            _ENVELOPES.clear()
            loaded = _ENVELOPES[id(original)] = (original, _envelope(original))
        loaded = loaded[1]
        for name, shape in keep_outs(analysis.bike, ring_radius=ring_radius):
            if envelope.intersects(shape) and (loaded is None or not loaded.intersects(shape)):
                out.append(f"the rear tyre's swept envelope crosses {name}")
    return out


_ENVELOPES: dict = {}  # the loaded design's envelope, computed once per analysis


def _envelope(analysis):
    """The rear tyre's swept area over the stroke (shapely), or None when the axle path is not finite."""
    from shapely.geometry import LineString

    c = analysis.curves
    path = np.stack([c.axle_x, c.axle_y], axis=-1)
    path = path[np.all(np.isfinite(path), axis=1)]
    if len(path) < 2:
        return None
    return LineString(path[::2] if len(path) > 50 else path).buffer(analysis.bike.wheels.rear_radius, quad_segs=12)
