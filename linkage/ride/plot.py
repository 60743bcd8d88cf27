"""Figures of ride results (matplotlib, imported lazily; every function takes ``ax=None`` and returns the axes)."""

from __future__ import annotations

import numpy as np

from ..plot import axes_for as _axes, new_figure
from .spring import wheel_rate

__all__ = ["plot_time_response", "plot_transmissibility", "plot_wheel_rate", "ride_figure", "plot_spring_curves"]


def plot_time_response(response, *, ax=None, what=("saddle_acceleration", "handlebar_acceleration")):
    """Accelerations (m/s^2) against time; ``what`` names :class:`TimeResponse` fields."""
    ax = _axes(ax)
    for name in what:
        ax.plot(response.t, getattr(response, name), lw=0.8, label=name.replace("_", " "))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("acceleration (m/s²)")
    ax.set_title(f"{'nonlinear' if response.nonlinear else 'linear'} response: {response.road.description}",
                 fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return ax


def plot_transmissibility(freq_response, *, ax=None, modes=None):
    """Saddle and handlebar displacement transmissibility against frequency (log-log)."""
    ax = _axes(ax)
    f = freq_response.frequency
    ax.loglog(f, freq_response.saddle_transmissibility, label="saddle")
    ax.loglog(f, freq_response.handlebar_transmissibility, label="handlebar")
    ax.loglog(f, np.abs(freq_response.rider), label="rider", ls="--")
    if modes is not None:
        for k, fn in enumerate(modes.frequencies):
            ax.axvline(fn, color="grey", lw=0.6, ls=":", label="natural frequencies" if k == 0 else None)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("transmissibility (-)")
    sp = "" if freq_response.speed is None else f" at {freq_response.speed:g} m/s"
    ax.set_title(f"road to body ({freq_response.inputs} wheels{sp})", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    return ax


def plot_wheel_rate(curve, spring, *, ax=None):
    """Wheel rate (N/mm) ``k/LR^2`` and the tangent rate along the wheel travel."""
    ax = _axes(ax)
    w = curve.wheel_travel - curve.wheel_travel[0]
    ax.plot(w, wheel_rate(spring, curve), label="k / LR²")
    ax.plot(w, wheel_rate(spring, curve, tangent=True), label="dF/dw (tangent)", ls="--")
    ax.set_xlabel("wheel travel (mm)")
    ax.set_ylabel("wheel rate (N/mm)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return ax


def plot_spring_curves(curves, *, axes=None, title=None, pyplot=True):
    """Shock force against stroke, wheel force and wheel rate against wheel travel, one colour per spring.

    Parameters
    ----------
    curves : list of SpringCurves
        Overlaid (a token count each, say); the sag (where the wheel force
        carries the rear sprung load) is a dot and bottom-out a square on
        every curve; the rear sprung load is a grey line on the wheel force.
    axes : dict of Axes, optional
        Keys ``"shock_force", "wheel_force", "wheel_rate"``; a new figure when not given.
    title : str, optional
    pyplot : bool
        As :func:`linkage.plot.new_figure`.

    Returns
    -------
    dict of Axes
    """
    if axes is None:
        fig = new_figure((15, 5.2), pyplot=pyplot)
        grid = fig.add_gridspec(1, 3, left=0.06, right=0.99, bottom=0.12, top=0.86 if title else 0.9, wspace=0.28)
        axes = {k: fig.add_subplot(grid[0, i]) for i, k in enumerate(("shock_force", "wheel_force", "wheel_rate"))}
        if title:
            fig.suptitle(title)
    panels = (("shock_force", "stroke", "shock_force", "shock stroke (mm)", "shock force (N)",
               "shock force through the stroke"),
              ("wheel_force", "wheel_travel", "wheel_force", "wheel travel (mm)", "wheel force (N)",
               "wheel force = shock force / leverage ratio"),
              ("wheel_rate", "wheel_travel", "wheel_rate", "wheel travel (mm)", "wheel rate (N/mm)",
               "wheel rate d(wheel force) / d(wheel travel)"))
    for i, c in enumerate(curves):
        color = f"C{i}"
        for key, xname, yname, _, _, _ in panels:
            ax = axes[key]
            x, y = getattr(c, xname), getattr(c, yname)
            ax.plot(x, y, color=color, label=c.label)
            ax.plot([x[-1]], [y[-1]], "s", color=color, mec="k", mew=0.6, ms=5, zorder=5)
            if np.isfinite(c.sag_stroke):
                xs = c.sag_stroke if xname == "stroke" else c.sag_travel
                ax.plot([xs], [np.interp(c.sag_stroke, c.stroke, y)], "o", color=color, mec="k", mew=0.6, ms=5,
                        zorder=5)
    loads = {c.load for c in curves if c.load is not None}
    for load in loads:
        axes["wheel_force"].axhline(load, color="0.5", lw=0.8, ls="--", label=f"rear sprung load {load:.0f} N")
    for key, _, _, xlabel, ylabel, subtitle in panels:
        ax = axes[key]
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(subtitle, fontsize="medium")
        ax.grid(True, alpha=0.3)
        ax.plot([], [], "o", color="0.6", mec="k", mew=0.6, label="sag")
        ax.plot([], [], "s", color="0.6", mec="k", mew=0.6, label="bottom-out")
        ax.legend(fontsize="x-small", loc="upper left")
    return axes


def ride_figure(response, freq_response, *, modes=None):
    """A two-panel figure: time response and transmissibility.  Returns the figure."""
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), constrained_layout=True)
    plot_time_response(response, ax=a1)
    plot_transmissibility(freq_response, ax=a2, modes=modes)
    return fig
