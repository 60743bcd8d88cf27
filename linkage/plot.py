"""Matplotlib figures (imported only by the commands and methods that plot).

Every function takes ``ax=None`` (or ``axes=None``) and returns what it drew on.
"""

from __future__ import annotations

import functools
import io
import os
import sys
from pathlib import Path

import numpy as np

from .fileio import atomic_write_bytes
from .gears import gear_curves, parse_gears
from .geometry import compressed_front_axle
from .kinematics.solver import solve
from .routing import chain_run, signed_radii

__all__ = ["axes_for", "joint_names", "draw_bike", "plot_curve", "plot_analyses", "sheet_axes", "analysis_label",
           "tyre_envelope", "ticks_in_view", "save_figure", "SAVE_DPI", "off_screen"]

_CURVE_LABELS = {
    "leverage_ratio": "leverage ratio (-)",
    "anti_squat": "anti-squat (%)",
    "anti_rise": "anti-rise (%)",
    "chain_growth": "chain growth (mm)",
    "pedal_kickback": "pedal kickback (deg)",
    "bb_height": "BB height (mm)",
    "head_angle": "head angle (deg)",
    "seat_angle": "seat angle (deg)",
    "wheelbase": "wheelbase (mm)",
    "reach": "reach (mm)",
    "stack": "stack (mm)",
    "trail": "trail (mm)",
    "bb_drop": "BB drop (mm)",
}


def axes_for(ax=None, limits=None):
    """``ax``, or new axes (the one axes helper of every plotting module).

    With ``limits = ((x0, x1), (y0, y1))`` (mm) the new figure is shaped for
    a drawing at equal aspect.
    """
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    if limits is None:
        _, ax = plt.subplots(layout="constrained")
        return ax
    (x0, x1), (y0, y1) = limits
    ratio = (y1 - y0) / max(x1 - x0, 1e-9)
    w = 10.0 if ratio < 1.0 else 8.0
    _, ax = plt.subplots(figsize=(w, min(max(0.8 * w * ratio + 1.2, 4.0), 11.0)), layout="constrained")
    return ax


def joint_names(bike) -> list[str]:
    """Points joining two bodies, and the shock eyes: the pivots a designer moves."""
    count: dict[str, int] = {}
    for body in bike.bodies:
        for p in body.points:
            count[p] = count.get(p, 0) + 1
    joints = [p for p in bike.point_names if count.get(p, 0) > 1]
    return joints + [e for e in bike.shock.eyes if e not in joints]


def draw_bike(bike, points=None, *, stroke=None, ax=None, color="C0", alpha=1.0, label=None, wheels=True,
              chainring=False, pivot_label=None, chain=None, ls="-", key=False, autoscale=True):
    """Draw the frame, links, shock and wheels at one state; returns the axes.

    Parameters
    ----------
    bike : Bike
    points : ndarray, shape (n, 2), optional
        Point positions (mm) of that state, in ``bike.point_names`` order.
    stroke : float, optional
        Solve the bike at this shock stroke (mm) instead; with neither, the
        bike as drawn.
    ax : matplotlib Axes, optional
    color, alpha, label, ls
        Line colour, opacity, legend label and line style of the bodies.
    wheels, chainring : bool
        Draw the wheels' and the first front sprocket's circles.
    pivot_label : str, optional
        Legend label of the joint markers (joints and shock eyes).
    chain : bool or (int, int), optional
        Draw the chain's tension run in this gear (``True``: the default
        gear): front sprocket, idlers and cog, and every span; the last span,
        idler (or front sprocket) to cog, is the chain-force line (drawn thicker).
    key : bool
        Label the tyres, the sprockets and the chain for a legend.
    autoscale : bool
        Let the circles widen the axes' data limits (``False`` for axes whose
        limits are set: it spares computing each circle's extent).
    """
    from matplotlib.patches import Circle

    ax = axes_for(ax)
    if points is None and stroke is None:
        points = np.asarray(bike.coords, dtype=float)
    elif points is None:
        points = solve(bike, [stroke]).points[0]
    idx = {n: i for i, n in enumerate(bike.point_names)}
    for k, body in enumerate(bike.bodies):
        xy = points[[idx[p] for p in body.points]]
        if len(xy) > 2:  # draw a body as the closed polygon of its points
            xy = np.vstack([xy, xy[:1]])
        ax.plot(xy[:, 0], xy[:, 1], ls, color=color, alpha=alpha, lw=2.5 if k == 0 else 2.0,
                label=label if k == 0 else None, solid_capstyle="round", zorder=3)
    joints = joint_names(bike)
    if joints:
        pv = points[[idx[p] for p in joints]]
        ax.plot(pv[:, 0], pv[:, 1], "o", ms=5, color=color, mfc="white", mec=color, alpha=alpha, zorder=6,
                label=pivot_label)
    e = points[[idx[p] for p in bike.shock.eyes]]
    ax.plot(e[:, 0], e[:, 1], "-", color="0.35", lw=5, alpha=0.6 * alpha, solid_capstyle="butt", zorder=3)
    add = ax.add_patch if autoscale else ax.add_artist
    if wheels:
        w = bike.wheels
        for k, (name, r) in enumerate(((w.rear_axle, w.rear_radius), (w.front_axle, w.front_radius))):
            add(Circle(points[idx[name]], r, fill=False, color=color, alpha=0.35 * alpha, lw=1, zorder=2,
                       label="tyres" if key and k == 0 else None))
    front = points[idx[bike.drivetrain.output]] if bike.drivetrain.output else np.zeros(2)
    if chainring:
        ring = float(bike.drivetrain.radius(bike.drivetrain.chainrings[0]))
        add(Circle(tuple(front), ring, fill=False, ec=color, alpha=alpha, lw=1.0, ls="--", zorder=2,
                   label=f"chainring ({bike.drivetrain.chainrings[0]} teeth)" if key else None))
    if chain is not None and chain is not False:
        _draw_chain(ax, bike, points, None if chain is True else chain, color, alpha, key=key, add=add)
    ax.set_aspect("equal", adjustable="box")
    return ax


def chain_run_at(bike, points, gear=None):
    """The tension run (:class:`linkage.routing.Run`, batch shape ()) of ``bike`` with its points at ``points``."""
    d = bike.drivetrain
    ring, cog = bike.gear(gear)
    idx = {n: i for i, n in enumerate(bike.point_names)}
    front = points[idx[d.output]] if d.output else np.zeros(2)
    centres = np.array([front, *(points[idx[i.point]] for i in d.idlers), points[idx[bike.wheels.rear_axle]]])
    radii = d.radius(np.array([ring, *(i.teeth for i in d.idlers), cog], dtype=float))
    return chain_run(centres, signed_radii(radii, [i.side for i in d.idlers]), names=[i.point for i in d.idlers])


def _draw_chain(ax, bike, points, gear, color, alpha, *, key=False, add=None):
    from matplotlib.patches import Circle

    add = ax.add_patch if add is None else add
    run = chain_run_at(bike, points, gear)
    ring, cog = bike.gear(gear)
    n = len(run.radii)
    names = {0: f"chainring ({ring} teeth)", n - 1: f"cog ({cog} teeth)"}
    for k, (c, r) in enumerate(zip(run.centres, run.radii)):
        label = names.get(k, "idler" if k == 1 else None) if key else None
        add(Circle(tuple(c), abs(float(r)), fill=False, ec=color, alpha=0.8 * alpha, lw=1.0,
                   ls="-" if 0 < k < n - 1 else "--", zorder=2, label=label))
    seg = run.segments()
    for k, (a, b) in enumerate(seg):
        last = k == len(seg) - 1
        label = ("chain-force line" if last else "chain" if k == 0 else None) if key else None
        ax.plot([a[0], b[0]], [a[1], b[1]], "-", color=color, alpha=alpha, lw=2.2 if last else 1.2, zorder=4,
                label=label)


def plot_curve(analysis, name, *, ax=None, color=None, label=None, sag=True, **kwargs):
    """Plot curve ``name`` against wheel travel, its value at sag marked; returns the axes."""
    ax = axes_for(ax)
    c = analysis.curves
    ax.plot(c.wheel_travel, getattr(c, name), color=color, label=label, **kwargs)
    if sag and name in analysis.at_sag:
        _mark_sag(ax, analysis.at_sag["wheel_travel"], analysis.at_sag[name], color)
    ax.set_xlabel("wheel travel (mm)")
    ax.set_ylabel(_CURVE_LABELS.get(name, name))
    ax.grid(True, alpha=0.3)
    return ax


def _mark_sag(ax, travel, value, color):
    """The sag marker: a filled dot on the curve at the sag's wheel travel."""
    ax.plot([travel], [value], "o", ms=5, color=color, mec="k", mew=0.6, zorder=5)


#: The panels of the designer's sheet below the drawing, in order; then the geometry row.
CURVE_PANELS = ("leverage_ratio", "anti", "chain_growth", "pedal_kickback")
GEOMETRY_PANELS = ("head_angle", "bb_height", "wheelbase", "reach")
#: Line styles that tell the bikes apart where colours mean gears.
_STYLES = ("-", "--", ":", "-.")


def analysis_label(analysis, *, gear: bool = True) -> str:
    """The legend label of an analysis: ``"name (32x24)"`` (``gear=False``: the name)."""
    return f"{analysis.bike.name} ({analysis.gear[0]}x{analysis.gear[1]})" if gear else str(analysis.bike.name)


def new_figure(figsize, *, pyplot: bool = True):
    """A new matplotlib figure of ``figsize`` (inches).

    ``pyplot=False`` makes it without pyplot (an Agg canvas of its own: for
    writing files; ``plt.show`` does not know it), which spares importing
    pyplot and its widgets.
    """
    if pyplot:
        import matplotlib.pyplot as plt

        return plt.figure(figsize=figsize)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def sheet_axes(*, geometry: bool, title: str | None = None, gears: int = 0, pyplot: bool = True) -> dict:
    """A new figure with the designer's sheet's panels (keys as :func:`plot_analyses` returns).

    ``gears``: the number of gears overlaid (a margin on the right for their
    legend); ``pyplot``: as :func:`new_figure`.
    """
    rows = 3 if geometry else 2
    margin = 0.0 if not gears else (0.07 if gears <= 13 else 0.12)
    fig = new_figure((18 / (1 - margin), 15 if geometry else 10.5), pyplot=pyplot)
    grid = fig.add_gridspec(rows, 4, height_ratios=[1.5] + [1] * (rows - 1), left=0.05, right=0.99 - margin,
                            bottom=0.05 if geometry else 0.07, top=0.95 if title else 0.97,
                            wspace=0.3, hspace=0.32 if geometry else 0.25)
    axes = {"bike": fig.add_subplot(grid[0, :3]), "axle_path": fig.add_subplot(grid[0, 3])}
    for k, name in enumerate(CURVE_PANELS):
        axes[name] = fig.add_subplot(grid[1, k])
    if geometry:
        for k, name in enumerate(GEOMETRY_PANELS):
            axes[name] = fig.add_subplot(grid[2, k])
    if title:
        fig.suptitle(title)
    return axes


def plot_analyses(analyses, *, axes=None, title=None, labels=None, gears=None, pyplot=True):
    """The designer's sheet for one or several analysed bikes, overlaid.

    Panels: the linkage at top-out (faint), at sag (solid) and at bottom-out
    (dashed), with the rear tyre's envelope over the travel against the
    frame, the instant-centre trace and the chain at sag; the axle path
    (from top-out, equal aspect); leverage ratio; anti-squat and anti-rise;
    chain growth; pedal kickback; and, when a bike has ``[geometry]``, head
    angle, BB height, wheelbase and reach (on level ground at the analysis's
    fork mode), each on its own axes.  Every curve is against wheel travel
    with its sag value marked (a dot).  Colours are the bikes; with
    ``gears``, the anti-squat, chain-growth and kickback panels colour the
    gears instead and tell the bikes apart by line style.

    Parameters
    ----------
    analyses : list of Analysis
        Overlaid in order (bikes, or sizes of one bike).
    axes : dict of Axes, optional
        Keys ``"bike", "axle_path"``, :data:`CURVE_PANELS` and, with
        geometry, :data:`GEOMETRY_PANELS`; a new figure (:func:`sheet_axes`)
        when not given.
    title : str, optional
        Figure title (new figures).
    labels : list of str, optional
        Legend label of each analysis (default :func:`analysis_label`, without
        the gear when ``gears`` are overlaid).
    gears : str or list, optional
        ``"all"`` or gears (``"32x24"``, ``(32, 52)``) whose anti-squat, chain
        growth and kickback are overlaid, one colour per gear, with a legend.
    pyplot : bool
        Make a new figure through pyplot (default), or without it for writing
        a file (:func:`new_figure`).

    Returns
    -------
    dict of Axes
    """
    analyses = list(analyses)
    labels = [analysis_label(a, gear=gears is None) for a in analyses] if labels is None else list(labels)
    if len(labels) != len(analyses):
        raise ValueError(f"{len(labels)} labels for {len(analyses)} analyses")
    geometry = any("head_angle" in a.curves for a in analyses)
    own_figure = axes is None
    if axes is None:
        count = 0
        if gears is not None:
            count = len({g for a in analyses for g in parse_gears(a.bike, gears)})
        axes = sheet_axes(geometry=geometry, title=title, gears=count, pyplot=pyplot)
    bounds = []
    for i, (a, label) in enumerate(zip(analyses, labels)):
        color = f"C{i}"
        _draw_poses(axes["bike"], a, color, label)
        bounds.append(_extent(a.bike, a.solution.points))
        if "axle_path" in axes:
            _draw_axle_path(axes["axle_path"], a, color, label)
        plot_curve(a, "leverage_ratio", ax=axes["leverage_ratio"], color=color, label=label)
        if gears is None:
            plot_curve(a, "anti_squat", ax=axes["anti"], color=color, label=f"anti-squat, {label}")
            plot_curve(a, "chain_growth", ax=axes["chain_growth"], color=color, label=label)
            plot_curve(a, "pedal_kickback", ax=axes["pedal_kickback"], color=color, label=label)
        plot_curve(a, "anti_rise", ax=axes["anti"], color=color if gears is None else "0.4",
                   ls="--" if gears is None else _STYLES[i % len(_STYLES)],
                   label=f"anti-rise, {label}" if gears is None or len(analyses) > 1 else "anti-rise")
        if "head_angle" in a.curves:
            for name in GEOMETRY_PANELS:
                if name in axes:
                    plot_curve(a, name, ax=axes[name], color=color, label=label)
    if gears is not None:
        _draw_gears(axes, analyses, labels, gears, own_figure=own_figure)
    lo = np.min([b[0] for b in bounds], axis=0)
    hi = np.max([b[1] for b in bounds], axis=0)
    axes["bike"].set_xlim(lo[0], hi[0])
    axes["bike"].set_ylim(lo[1], hi[1])
    _clip_anti(axes["anti"], analyses, gears)
    _finish_sheet(axes, analyses, gears)
    return axes


def _draw_poses(ax, a, color, label):
    """Top-out (faint), sag (solid, with the chain and the IC) and bottom-out (dashed, with the tyre envelope)."""
    c = a.curves
    k_sag = int(np.argmin(np.abs(c.shock_stroke - a.bike.shock.sag_stroke)))
    # the drawing's limits are set from every point over the stroke (_extent): no circle's extent is needed
    draw_bike(a.bike, _fork_points(a, 0), ax=ax, color=color, alpha=0.3, autoscale=False)
    draw_bike(a.bike, _fork_points(a, k_sag), ax=ax, color=color, label=label, chain=a.gear, autoscale=False)
    draw_bike(a.bike, _fork_points(a, c.shock_stroke.size - 1), ax=ax, color=color, ls="--", wheels=False,
              autoscale=False)
    w = a.bike.wheels
    rear = np.stack([c.axle_x, c.axle_y], axis=-1)
    step = max(1, (rear.shape[0] - 1) // 40)  # 40 tyres are plenty for the outline; keep the last one
    env = tyre_envelope(np.vstack([rear[:-1:step], rear[-1:]]), w.rear_radius)
    ax.plot(env[:, 0], env[:, 1], "-", color=color, lw=0.8, alpha=0.8, zorder=2)
    from matplotlib.patches import Circle

    ax.add_artist(Circle((float(c.axle_x[-1]), float(c.axle_y[-1])), w.rear_radius, fill=False, ec=color,
                         ls="--", lw=1.2, zorder=2))  # the tyre at bottom-out (add_artist: as above)
    ax.plot(c.axle_x, c.axle_y, "-", color=color, lw=1)
    ok = np.isfinite(c.ic_x) & (np.hypot(c.ic_x, c.ic_y) < 5000)
    ax.plot(c.ic_x[ok], c.ic_y[ok], ":", color=color, lw=1.5)
    if np.isfinite(a.at_sag["ic_x"]):
        ax.plot(a.at_sag["ic_x"], a.at_sag["ic_y"], "x", color=color, ms=7)


def tyre_envelope(centres, radius: float, *, n: int = 241) -> np.ndarray:
    """Outline of the region the rear tyre sweeps: the union of circles of ``radius`` about ``centres``.

    Parameters
    ----------
    centres : ndarray, shape (C, 2)
        The axle at samples of the travel (mm, frame coordinates).
    radius : float
        Tyre radius (mm).
    n : int
        Points per circle.

    Returns
    -------
    ndarray, shape (M, 2)
        The arcs of every circle outside all the others, NaN rows between
        separate arcs (plot it as one line).
    """
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    t = np.linspace(0.0, 2.0 * np.pi, n)
    u = np.stack([np.cos(t), np.sin(t)], axis=-1)  # (n, 2)
    pts = centres[:, None, :] + radius * u[None]
    # point k of circle i is inside circle j when |c_i + r u_k - c_j|^2 < (r (1 - 1e-9))^2, that is when
    # |d_ij|^2 + 2 r d_ij . u_k < r^2 ((1 - 1e-9)^2 - 1) with d_ij = c_i - c_j
    d = centres[:, None, :] - centres[None, :, :]  # (C, C, 2)
    lhs = np.sum(d * d, axis=-1)[..., None] + 2.0 * radius * (d[..., :1] * u[:, 0] + d[..., 1:] * u[:, 1])  # (C, C, n)
    inside = (lhs < radius**2 * ((1.0 - 1e-9) ** 2 - 1.0)).any(axis=1)  # (C, n)
    outline = np.where(inside[..., None], np.nan, pts)
    return np.concatenate([outline, np.full((len(centres), 1, 2), np.nan)], axis=1).reshape(-1, 2)


def _draw_axle_path(ax, a, color, label):
    """The axle path from top-out at equal aspect: sag (dot) and bottom-out (square) marked."""
    c = a.curves
    x, y = c.axle_x - c.axle_x[0], c.axle_y - c.axle_y[0]
    ax.plot(x, y, "-", color=color, label=label)
    _mark_sag(ax, a.at_sag["axle_x"] - c.axle_x[0], a.at_sag["axle_y"] - c.axle_y[0], color)
    ax.plot([x[-1]], [y[-1]], "s", ms=5, color=color, mec="k", mew=0.6, zorder=5)


def _draw_gears(axes, analyses, labels, gears, *, own_figure: bool):
    """Anti-squat, chain growth and kickback in each gear: one colour per gear, one line style per bike."""
    from matplotlib import colormaps

    per_bike = [gear_curves(a, gears) for a in analyses]
    # colours in order of the gear ratio (ring / cog, lowest first), the same gear the same colour on every bike
    pairs = sorted({tuple(int(v) for v in gear) for g in per_bike for gear in g.gears},
                   key=lambda rc: (rc[0] / rc[1], rc))
    cmap = colormaps["viridis"]
    colors = {rc: cmap(0.92 * k / max(1, len(pairs) - 1)) for k, rc in enumerate(pairs)}
    for i, (g, label) in enumerate(zip(per_bike, labels)):
        style = _STYLES[i % len(_STYLES)]
        for k, gear in enumerate(g.gears):
            color = colors[(int(gear[0]), int(gear[1]))]
            for field, panel in (("anti_squat", "anti"), ("chain_growth", "chain_growth"),
                                 ("pedal_kickback", "pedal_kickback")):
                ax = axes[panel]
                ax.plot(g.wheel_travel, getattr(g, field)[k], style, color=color, gid=f"gear {gear[0]}x{gear[1]}")
                _mark_sag(ax, g.sag_travel, g.at_sag[field][k], color)
                ax.set_xlabel("wheel travel (mm)")
                ax.set_ylabel(_CURVE_LABELS[field])
                ax.grid(True, alpha=0.3)
        if len(analyses) > 1:  # the bikes' line styles, in each gear panel's own legend
            for panel in ("anti", "chain_growth", "pedal_kickback"):
                axes[panel].plot([], [], style, color="0.3", label=label)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=colors[rc], lw=2) for rc in pairs]
    names = [f"{r}x{c}" for r, c in pairs]
    kick = axes["pedal_kickback"]
    fig = kick.figure
    if own_figure:  # a sheet made with a margin for the gears: their legend right of its row
        box = kick.get_position()
        fig.legend(handles, names, loc="center left", bbox_to_anchor=(box.x1 + 0.01, 0.5 * (box.y0 + box.y1)),
                   fontsize="small", title="gear (ring x cog)", ncol=1 if len(names) <= 13 else 2)
    else:
        kick.legend(handles, names, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="x-small",
                    title="gear", ncol=1 if len(names) <= 13 else 2)


def _clip_anti(ax, analyses, gears):
    """Anti-squat runs off to infinity where the axle moves along the ground: show -100 % .. 300 % at most."""
    if gears is None:
        parts = [np.concatenate([a.curves.anti_squat, a.curves.anti_rise]) for a in analyses]
    else:
        parts = [line.get_ydata() for line in ax.get_lines()]
    values = np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts]) if parts else np.zeros(0)
    values = values[np.isfinite(values)]
    if values.size:
        lo, hi = max(values.min(), -100.0), min(values.max(), 300.0)
        pad = 0.05 * max(hi - lo, 10.0)
        ax.set_ylim(lo - pad, hi + pad)


def _finish_sheet(axes, analyses, gears):
    """Titles, axis labels and legends of every panel."""
    from matplotlib.lines import Line2D

    ax = axes["bike"]
    ax.set_title("linkage at top-out (faint), sag (solid) and bottom-out (dashed); rear tyre envelope over the "
                 "travel (thin), axle path (-), IC trace (:)", fontsize="medium", y=1.0)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.grid(True, alpha=0.3)
    ticks_in_view(ax)
    handles, names = ax.get_legend_handles_labels()
    poses = [Line2D([], [], color="0.3", alpha=0.3, lw=2), Line2D([], [], color="0.3", lw=2),
             Line2D([], [], color="0.3", ls="--", lw=2), Line2D([], [], color="0.3", lw=0.8)]
    ax.legend(handles + poses, names + ["top-out", "sag", "bottom-out", "tyre envelope"], loc="upper right",
              fontsize="small", ncol=2)
    if "axle_path" in axes:
        ax = axes["axle_path"]
        ax.set_aspect("equal", adjustable="datalim")
        ticks_in_view(ax, nbins=5)
        ax.set_title("axle path from top-out", fontsize="medium", y=1.0)
        ax.set_xlabel("axle x from top-out (mm, + forward)")
        ax.set_ylabel("axle y from top-out (mm, + up)")
        ax.grid(True, alpha=0.3)
        handles, names = ax.get_legend_handles_labels()
        ax.legend(handles + [_marker_key("o"), _marker_key("s")], names + ["sag", "bottom-out"], fontsize="small",
                  loc="best")
    anti = axes["anti"]
    anti.axhline(100, color="0.5", lw=0.8)
    anti.set_ylabel("anti-squat (solid), anti-rise (dashed) (%)" if gears is None else
                    "anti-squat per gear, anti-rise (grey) (%)")
    per = " per gear (colours: gear legend)"
    titles = {"leverage_ratio": "leverage ratio", "anti": "anti-squat and anti-rise" if gears is None else
              "anti-squat" + per, "chain_growth": "chain growth" if gears is None else "chain growth" + per,
              "pedal_kickback": "pedal kickback" if gears is None else "pedal kickback" + per,
              "head_angle": "head angle", "bb_height": "BB height", "wheelbase": "wheelbase", "reach": "reach"}
    forks = sorted({a.fork for a in analyses if "head_angle" in a.curves})
    for name in (*CURVE_PANELS, *GEOMETRY_PANELS):
        if name not in axes:
            continue
        ax = axes[name]
        title = titles[name]
        if name in GEOMETRY_PANELS:
            title += f" on level ground, fork {'/'.join(forks)}"
        ax.set_title(title, fontsize="medium", y=1.0)
        ax.set_xlabel("wheel travel (mm)")
        ticks_in_view(ax, nbins=4)  # readable ticks on a small panel (and fewer to draw)
        handles, names = ax.get_legend_handles_labels()
        ax.legend(handles + [_marker_key("o")], names + ["sag"], fontsize="x-small", loc="best")


def ticks_in_view(ax, **params):
    """Give both axes of ``ax`` matplotlib's default tick locator, returning only the ticks inside the view.

    matplotlib makes a tick (two lines, a grid line and two labels) for every location its locator returns,
    also the one or two beyond each end of the view that are never drawn; those are not made.  The ticks
    drawn and their labels are the default locator's: with two or more inside, the label format and offset
    do not depend on the ones outside; with fewer, every location is returned.

    Parameters
    ----------
    ax : matplotlib Axes
    **params
        As :meth:`matplotlib.axes.Axes.locator_params` takes (``nbins=4``).

    Returns
    -------
    matplotlib Axes
    """
    for axis in (ax.xaxis, ax.yaxis):
        locator = _in_view_locator()()
        if params:
            locator.set_params(**params)
        axis.set_major_locator(locator)
    return ax


@functools.cache
def _in_view_locator():
    """The class of :func:`ticks_in_view`'s locator (made on first use: matplotlib is imported only then)."""
    from matplotlib.ticker import AutoLocator

    class InViewLocator(AutoLocator):
        def __call__(self):
            vmin, vmax = sorted(self.axis.get_view_interval())
            locs = self.tick_values(vmin, vmax)
            tol = 1e-10 * (vmax - vmin)  # the closeness matplotlib gives a tick at the view's edge
            inside = locs[(locs >= vmin - tol) & (locs <= vmax + tol)]
            return inside if len(inside) >= 2 else locs

    return InViewLocator


def _marker_key(marker):
    """A legend key of the sag (``"o"``) or bottom-out (``"s"``) marker, not drawn on the axes."""
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="", marker=marker, color="0.6", mec="k", mew=0.6)


def _fork_points(analysis, k):
    """Point positions at stroke sample ``k``, the front axle where the analysis's fork mode puts it."""
    pts = analysis.solution.points[k]
    c = analysis.curves
    if "fork_compression" not in c or c.fork_compression[k] == 0.0:
        return pts
    bike = analysis.bike
    pts = pts.copy()
    i = bike.index(bike.wheels.front_axle)
    pts[i] = compressed_front_axle(bike, pts[i], c.fork_compression[k])
    return pts


def _extent(bike, points):
    """Drawing limits: every point over the stroke and both wheels, with a margin (mm)."""
    w = bike.wheels
    r = max(w.rear_radius, w.front_radius)
    xy = points.reshape(-1, 2)
    lo = xy.min(axis=0) - r - 60.0
    hi = xy.max(axis=0) + 120.0
    hi[0] = max(hi[0], xy[:, 0].max() + r + 60.0)
    return lo, hi


def _plain_text(fig) -> None:
    """Every title, label, legend entry and annotation of ``fig`` drawn as typed, never as mathtext.

    Bike names, point names and ``--title`` are user text: a ``$`` in them is
    a dollar sign, not TeX markup that fails to parse.  Tick labels (which
    matplotlib's own formatters write as mathtext) are left alone.
    """
    texts = list(fig.texts)
    legends = list(fig.legends)
    for ax in fig.axes:
        texts += [ax.title, getattr(ax, "_left_title", None), getattr(ax, "_right_title", None),
                  ax.xaxis.label, ax.yaxis.label, *ax.texts]
        legends.append(ax.get_legend())
    for legend in legends:
        if legend is not None:
            texts += [*legend.get_texts(), legend.get_title()]
    for text in texts:
        if text is not None:
            text.set_parse_math(False)


#: Resolution of the files :func:`save_figure` writes (dots per inch).
SAVE_DPI = 100


def save_figure(axes, path) -> None:
    """Save the figure of ``axes`` to ``path`` atomically (format from the suffix).

    Its text is drawn as typed (a ``$`` in a bike name or title is never
    mathtext).  A PNG is written by matplotlib, at a low zlib level
    (:func:`_png`).
    """
    fig = next(iter(axes.values())).figure if isinstance(axes, dict) else axes.figure
    _plain_text(fig)
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    if fmt == "png":
        data = _png(fig)
    else:
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=SAVE_DPI)
        data = buf.getvalue()
    atomic_write_bytes(path, data)
    if "matplotlib.pyplot" in sys.modules:  # a figure made without pyplot is not in its list
        import matplotlib.pyplot as plt

        plt.close(fig)


def _png(fig) -> bytes:
    """The PNG file of ``fig`` at :data:`SAVE_DPI`, as matplotlib writes it.

    Pillow's encoder at zlib level 1: a slightly larger file, written in half the time of the default level.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=SAVE_DPI, pil_kwargs={"compress_level": 1})
    return buf.getvalue()


def off_screen() -> None:
    """Let a command that only writes image files draw off-screen.

    Sets ``MPLBACKEND=Agg`` unless the user chose a backend; it takes effect
    when matplotlib is first imported and never switches one already in use.
    """
    os.environ.setdefault("MPLBACKEND", "Agg")
