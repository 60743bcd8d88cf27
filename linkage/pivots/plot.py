"""Plots of pivot maps: heatmaps over the bike's drawing.

matplotlib is imported inside the functions; every function takes ``ax=None``
(a new figure) and returns the axes.  Colour maps are diverging and centred:
on zero torque for torque, on 100 % for anti-squat and anti-rise, and on the
bike's current value for the other sensitivity metrics.
"""

from __future__ import annotations

import numpy as np

from ..errors import UsageError
from ..kinematics.solver import solve
from ..plot import axes_for as _axes
from ..plot import draw_bike, joint_names
from .maps import TORQUE_FIELDS
from .output import UNITS

__all__ = ["draw_bike", "draw_region", "plot_torque_map", "plot_sensitivity_map", "joint_names"]

_CMAP = "RdBu_r"


def draw_region(region, *, ax=None, color="k"):
    """Outline of a shapely region (polygons with holes)."""
    ax = _axes(ax)
    geoms = getattr(region, "geoms", [region])
    first = True
    for g in geoms:
        if g.geom_type != "Polygon":
            continue
        for ring in [g.exterior, *g.interiors]:
            xy = np.asarray(ring.coords)
            ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.5, ls="-.", zorder=5,
                    label="region" if first else None)
            first = False
    return ax


def _centred_mesh(ax, x, y, values, centre, label):
    from matplotlib.colors import Normalize

    v = np.asarray(values, dtype=float)
    # the 98th percentile of the distance from the centre: a few extreme nodes
    # (near where anti-squat is undefined) do not wash the map out
    span = float(np.nanpercentile(np.abs(v - centre), 98)) if np.any(np.isfinite(v)) else 1.0
    span = span if np.isfinite(span) and span > 0 else 1.0
    mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(v), cmap=_CMAP, shading="nearest",
                         norm=Normalize(centre - span, centre + span), alpha=0.9, zorder=1)
    ax.figure.colorbar(mesh, ax=ax, label=label, shrink=0.8)
    return mesh


def best_label(best) -> str:
    """Legend text of a best candidate: its metric value with units and its coordinates (mm)."""
    unit = UNITS.get(best.metric, "")
    value = f"{best.value:.1f}{' ' + unit if unit else ''}" if abs(best.value) >= 10 else \
        f"{best.value:.3g}{' ' + unit if unit else ''}"
    return (f"best: {best.metric} {value} (target {best.target:g}) "
            f"at ({best.point[0]:.1f}, {best.point[1]:.1f}) mm")


def _mark_best(ax, best):
    if best is not None:
        ax.plot(*best.point, ls="none", marker="*", ms=16, mfc="gold", mec="k", zorder=7, label=best_label(best))


def _limits(bike, pts, grid, extent):
    """View limits ((x0, x1), (y0, y1)): the map with a margin, or the whole bike and the map."""
    x0, x1, y0, y1 = grid.bounds
    if extent == "map":
        m = 0.15 * max(x1 - x0, y1 - y0)
        return (x0 - m, x1 + m), (y0 - m, y1 + m)
    if extent != "bike":
        raise UsageError(f"extent must be 'bike' or 'map', not {extent!r}")
    w = bike.wheels
    r = max(w.rear_radius, w.front_radius)
    xs = np.concatenate([pts[:, 0], [0.0, x0, x1]])
    ys = np.concatenate([pts[:, 1], [0.0, y0, y1]])
    return ((xs.min() - r - 30, xs.max() + r + 30),
            (min(ys.min(), pts[:, 1].min() - r) - 30, max(ys.max(), pts[:, 1].max() + r) + 60))


def _apply(ax, limits):
    ax.set_xlim(*limits[0])
    ax.set_ylim(*limits[1])


def _heatmap(ax, bike, result, values, centre, label, *, stroke=None, gear=None):
    """The shared body of a pivot heatmap: the centred mesh, the bike and the map's region."""
    _centred_mesh(ax, result.x, result.y, values, centre, label)
    draw_bike(bike, stroke=stroke, ax=ax, color="0.25", pivot_label="current pivots", chain=gear, key=True)
    if result.grid.region is not None:
        draw_region(result.grid.region, ax=ax)


def _finish(ax, best, limits, title):
    """The shared tail of a pivot heatmap: the best candidate, the limits, the title and the legend."""
    _mark_best(ax, best)
    _apply(ax, limits)
    ax.set_title(title, fontsize="medium")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(loc="upper left", fontsize="small")
    return ax


def plot_torque_map(result, bike, *, field: str = "torque", ax=None, best=None, extent: str = "bike"):
    """Heatmap of a :class:`~linkage.pivots.TorqueMap` over the bike at the map's state.

    Parameters
    ----------
    result : TorqueMap
    bike : Bike
    field : str
        ``torque`` (centred on 0 N·m) or ``anti_squat``/``anti_rise`` (centred on
        100 %), ``chain_growth_end``/``kickback_end`` (centred on 0).
    best : Candidate, optional
        Marked with a star.
    extent : {"bike", "map"}
        Show the whole bike, or zoom on the map.
    """
    if field not in TORQUE_FIELDS:
        raise UsageError(f"unknown torque-map field {field!r} (choose from {', '.join(TORQUE_FIELDS)})")
    st = result.state
    pts = solve(bike, [st.stroke]).points[0]
    limits = _limits(bike, pts, result.grid, extent)
    ax = _axes(ax, limits)
    centre = 100.0 if field in ("anti_squat", "anti_rise") else 0.0
    unit = TORQUE_FIELDS[field]
    _heatmap(ax, bike, result, getattr(result, field), centre, f"{field} ({unit})" if unit else field,
             stroke=st.stroke, gear=st.gear)
    zl = result.zero_line
    ax.axline(tuple(zl.point), tuple(zl.point + 100.0 * zl.direction), color="k", lw=1.8, zorder=4,
              label="zero torque (100 % anti-squat)")
    ax.plot(*st.axle, "s", ms=6, mfc="k", mec="k", zorder=6)
    ring, cog = st.gear
    return _finish(ax, best, limits, f"{bike.name}: pivot {field}\n{ring}x{cog}, {st.crank_torque:g} N·m crank "
                                     f"torque, stroke {st.stroke:.1f} mm, {st.attitude}")


def plot_sensitivity_map(result, bike, *, ax=None, best=None, extent: str = "map"):
    """Heatmap of a :class:`~linkage.pivots.SensitivityMap` over the bike as drawn.

    Masked candidates (the mechanism does not assemble) are left blank; the
    colour map is centred on 100 % for anti-squat/anti-rise, else on the
    bike's current value.
    """
    limits = _limits(bike, np.asarray(bike.coords, dtype=float), result.grid, extent)
    ax = _axes(ax, limits)
    m = result.metric
    centre = 100.0 if m in ("anti_squat", "anti_rise") else result.current[m]
    if not np.isfinite(centre):
        centre = float(np.nanmedian(result.values)) if np.any(np.isfinite(result.values)) else 0.0
    unit = result.units[m]
    _heatmap(ax, bike, result, result.values, centre, f"{m} ({unit})" if unit else m, gear=result.gear)
    p = bike.point(result.point)
    ax.plot(*p, ls="none", marker="D", ms=8, mfc="none", mec="k", mew=2, zorder=7, label=f"{result.point} (drawn)")
    ring, cog = result.gear
    return _finish(ax, best, limits, f"{bike.name}: {m} vs {result.point} location\nstroke {result.stroke:.1f} mm, "
                                     f"{ring}x{cog}, {result.failed} masked")
