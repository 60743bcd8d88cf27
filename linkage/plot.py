"""Matplotlib figures (imported only by the commands and methods that plot).

Every function takes ``ax=None`` (or ``axes=None``) and returns what it drew on.
"""

from __future__ import annotations

import numpy as np

__all__ = ["axes_for", "joint_names", "draw_bike", "plot_curve", "plot_analyses", "save_figure", "off_screen"]

_CURVE_LABELS = {
    "leverage_ratio": "leverage ratio",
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
              chainring=False, pivot_label=None, chain=None):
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
    color, alpha, label
        Line colour, opacity and legend label of the bodies.
    wheels, chainring : bool
        Draw the wheels' and the first front sprocket's circles.
    pivot_label : str, optional
        Legend label of the joint markers (joints and shock eyes).
    chain : bool or (int, int), optional
        Draw the chain's tension run in this gear (``True``: the default
        gear): front sprocket, idlers and cog, and every span; the last span,
        idler (or front sprocket) to cog, is the chain-force line (drawn thicker).
    """
    from matplotlib.patches import Circle

    ax = axes_for(ax)
    if points is None and stroke is None:
        points = np.asarray(bike.coords, dtype=float)
    elif points is None:
        from .kinematics.solver import solve

        points = solve(bike, [stroke]).points[0]
    idx = {n: i for i, n in enumerate(bike.point_names)}
    for k, body in enumerate(bike.bodies):
        xy = points[[idx[p] for p in body.points]]
        if len(xy) > 2:  # draw a body as the closed polygon of its points
            xy = np.vstack([xy, xy[:1]])
        ax.plot(xy[:, 0], xy[:, 1], "-", color=color, alpha=alpha, lw=2.5 if k == 0 else 2.0,
                label=label if k == 0 else None, solid_capstyle="round", zorder=3)
    joints = joint_names(bike)
    if joints:
        pv = points[[idx[p] for p in joints]]
        ax.plot(pv[:, 0], pv[:, 1], "o", ms=5, mfc="white", mec=color, alpha=alpha, zorder=6, label=pivot_label)
    e = points[[idx[p] for p in bike.shock.eyes]]
    ax.plot(e[:, 0], e[:, 1], "-", color="0.35", lw=5, alpha=0.6 * alpha, solid_capstyle="butt", zorder=3)
    if wheels:
        w = bike.wheels
        for name, r in ((w.rear_axle, w.rear_radius), (w.front_axle, w.front_radius)):
            ax.add_patch(Circle(points[idx[name]], r, fill=False, color=color, alpha=0.35 * alpha, lw=1, zorder=2))
    front = points[idx[bike.drivetrain.output]] if bike.drivetrain.output else np.zeros(2)
    if chainring:
        ring = float(bike.drivetrain.radius(bike.drivetrain.chainrings[0]))
        ax.add_patch(Circle(tuple(front), ring, fill=False, ec=color, alpha=alpha, lw=1.0, ls="--", zorder=2))
    if chain is not None and chain is not False:
        _draw_chain(ax, bike, points, None if chain is True else chain, color, alpha)
    ax.set_aspect("equal", adjustable="box")
    return ax


def chain_run_at(bike, points, gear=None):
    """The tension run (:class:`linkage.routing.Run`, batch shape ()) of ``bike`` with its points at ``points``."""
    from .routing import chain_run, signed_radii

    d = bike.drivetrain
    ring, cog = bike.gear(gear)
    idx = {n: i for i, n in enumerate(bike.point_names)}
    front = points[idx[d.output]] if d.output else np.zeros(2)
    centres = np.array([front, *(points[idx[i.point]] for i in d.idlers), points[idx[bike.wheels.rear_axle]]])
    radii = d.radius(np.array([ring, *(i.teeth for i in d.idlers), cog], dtype=float))
    return chain_run(centres, signed_radii(radii, [i.side for i in d.idlers]), names=[i.point for i in d.idlers])


def _draw_chain(ax, bike, points, gear, color, alpha):
    from matplotlib.patches import Circle

    run = chain_run_at(bike, points, gear)
    for k, (c, r) in enumerate(zip(run.centres, run.radii)):
        ax.add_patch(Circle(tuple(c), abs(float(r)), fill=False, ec=color, alpha=0.8 * alpha, lw=1.0,
                            ls="-" if 0 < k < len(run.radii) - 1 else "--", zorder=2))
    seg = run.segments()
    for k, (a, b) in enumerate(seg):
        last = k == len(seg) - 1
        ax.plot([a[0], b[0]], [a[1], b[1]], "-", color=color, alpha=alpha, lw=2.2 if last else 1.2, zorder=4)


def plot_curve(analysis, name, *, ax=None, color=None, label=None, **kwargs):
    """Plot curve ``name`` against wheel travel; returns the axes."""
    ax = axes_for(ax)
    c = analysis.curves
    ax.plot(c.wheel_travel, getattr(c, name), color=color, label=label, **kwargs)
    ax.set_xlabel("wheel travel (mm)")
    ax.set_ylabel(_CURVE_LABELS.get(name, name))
    ax.grid(True, alpha=0.3)
    return ax


def plot_analyses(analyses, *, axes=None, title=None):
    """The publication figure for one or several analysed bikes, overlaid.

    Panels: the linkage at top-out (faint) and at sag with the axle path and
    the instant-centre trace; leverage ratio; anti-squat and anti-rise;
    chain growth; pedal kickback; and, when a bike has ``[geometry]``, its
    geometry (BB height, and head angle on the right-hand axis, measured in
    the pitch attitude at the analysis's fork mode) -- each against wheel
    travel.

    Parameters
    ----------
    analyses : list of Analysis
    axes : dict of Axes, optional
        Keys ``"bike", "leverage_ratio", "anti", "chain_growth", "pedal_kickback"``
        and, with geometry, ``"geometry"`` (its twin, the head-angle axis, is
        ``"head_angle"``); created in a new figure when not given.

    Returns
    -------
    dict of Axes
    """
    geometry = any("head_angle" in a.curves for a in analyses)
    if axes is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(20 if geometry else 16, 10), layout="constrained")
        grid = fig.add_gridspec(2, 5 if geometry else 4, height_ratios=[1.35, 1])
        axes = {"bike": fig.add_subplot(grid[0, :]), "leverage_ratio": fig.add_subplot(grid[1, 0]),
                "anti": fig.add_subplot(grid[1, 1]), "chain_growth": fig.add_subplot(grid[1, 2]),
                "pedal_kickback": fig.add_subplot(grid[1, 3])}
        if geometry:
            axes["geometry"] = fig.add_subplot(grid[1, 4])
        if title:
            fig.suptitle(title)
    if geometry and "geometry" in axes and "head_angle" not in axes:
        axes["head_angle"] = axes["geometry"].twinx()
    bounds = []
    for i, a in enumerate(analyses):
        color = f"C{i}"
        label = f"{a.bike.name} ({a.gear[0]}x{a.gear[1]})"
        sol, c = a.solution, a.curves
        k_sag = int(np.argmin(np.abs(c.shock_stroke - a.bike.shock.sag_stroke)))
        ax = axes["bike"]
        draw_bike(a.bike, _fork_points(a, 0), ax=ax, color=color, alpha=0.3)
        draw_bike(a.bike, _fork_points(a, k_sag), ax=ax, color=color, label=label, chain=a.gear)
        ax.plot(c.axle_x, c.axle_y, "--", color=color, lw=1)
        ok = np.isfinite(c.ic_x) & (np.hypot(c.ic_x, c.ic_y) < 5000)
        ax.plot(c.ic_x[ok], c.ic_y[ok], ":", color=color, lw=1.5)
        if np.isfinite(a.at_sag["ic_x"]):
            ax.plot(a.at_sag["ic_x"], a.at_sag["ic_y"], "x", color=color, ms=7)
        plot_curve(a, "leverage_ratio", ax=axes["leverage_ratio"], color=color, label=label)
        plot_curve(a, "anti_squat", ax=axes["anti"], color=color, label=f"anti-squat, {label}")
        plot_curve(a, "anti_rise", ax=axes["anti"], color=color, ls="--", label=f"anti-rise, {label}")
        plot_curve(a, "chain_growth", ax=axes["chain_growth"], color=color, label=label)
        plot_curve(a, "pedal_kickback", ax=axes["pedal_kickback"], color=color, label=label)
        if "head_angle" in c and "geometry" in axes:
            plot_curve(a, "bb_height", ax=axes["geometry"], color=color, label=f"BB height, {label}")
            plot_curve(a, "head_angle", ax=axes["head_angle"], color=color, ls="--",
                       label=f"head angle, {label}")
        bounds.append(_extent(a.bike, sol.points))
    lo = np.min([b[0] for b in bounds], axis=0)
    hi = np.max([b[1] for b in bounds], axis=0)
    axes["bike"].set_xlim(lo[0], hi[0])
    axes["bike"].set_ylim(lo[1], hi[1])
    # anti-squat runs off to infinity where the axle moves along the ground:
    # keep the readable range (-100 % .. 300 %) and clip beyond it
    values = np.concatenate([np.concatenate([a.curves.anti_squat, a.curves.anti_rise]) for a in analyses])
    values = values[np.isfinite(values)]
    if values.size:
        lo, hi = max(values.min(), -100.0), min(values.max(), 300.0)
        pad = 0.05 * max(hi - lo, 10.0)
        axes["anti"].set_ylim(lo - pad, hi + pad)
    axes["anti"].set_ylabel("anti-squat (solid), anti-rise (dashed) (%)")
    axes["anti"].axhline(100, color="0.5", lw=0.8)
    ax = axes["bike"]
    ax.set_title("linkage at top-out (faint) and sag; axle path (--), IC trace (:)")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    axes["leverage_ratio"].legend(fontsize="small")
    if "geometry" in axes:
        forks = sorted({a.fork for a in analyses if "head_angle" in a.curves})
        axes["geometry"].set_title(f"geometry on level ground, fork {'/'.join(forks)}", fontsize="medium")
        axes["geometry"].set_ylabel("BB height (mm, solid)")
        axes["head_angle"].set_ylabel("head angle (deg, dashed)")
        axes["head_angle"].grid(False)
    return axes


def _fork_points(analysis, k):
    """Point positions at stroke sample ``k``, the front axle where the analysis's fork mode puts it."""
    pts = analysis.solution.points[k]
    c = analysis.curves
    if "fork_compression" not in c or c.fork_compression[k] == 0.0:
        return pts
    from .geometry import compressed_front_axle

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


def save_figure(axes, path) -> None:
    """Save the figure of ``axes`` to ``path`` atomically (format from the suffix)."""
    import io
    from pathlib import Path

    from .fileio import atomic_write_bytes

    fig = next(iter(axes.values())).figure if isinstance(axes, dict) else axes.figure
    buf = io.BytesIO()
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    fig.savefig(buf, format=fmt, dpi=130)
    atomic_write_bytes(path, buf.getvalue())
    import matplotlib.pyplot as plt

    plt.close(fig)


def off_screen() -> None:
    """Let a command that only writes image files draw off-screen.

    Sets ``MPLBACKEND=Agg`` unless the user chose a backend; it takes effect
    when matplotlib is first imported and never switches one already in use.
    """
    import os

    os.environ.setdefault("MPLBACKEND", "Agg")
