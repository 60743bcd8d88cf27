"""Figures of ride results (matplotlib, imported lazily; every function takes ``ax=None`` and returns the axes)."""

from __future__ import annotations

import numpy as np

from ..plot import axes_for as _axes

__all__ = ["plot_time_response", "plot_transmissibility", "plot_wheel_rate", "ride_figure"]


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
        for fn in modes.frequencies:
            ax.axvline(fn, color="grey", lw=0.6, ls=":")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("transmissibility (-)")
    sp = "" if freq_response.speed is None else f" at {freq_response.speed:g} m/s"
    ax.set_title(f"road to body ({freq_response.inputs} wheels{sp})", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    return ax


def plot_wheel_rate(curve, spring, *, ax=None):
    """Wheel rate (N/mm) ``k/LR^2`` and the tangent rate along the wheel travel."""
    from .spring import wheel_rate

    ax = _axes(ax)
    w = curve.wheel_travel - curve.wheel_travel[0]
    ax.plot(w, wheel_rate(spring, curve), label="k / LR²")
    ax.plot(w, wheel_rate(spring, curve, tangent=True), label="dF/dw (tangent)", ls="--")
    ax.set_xlabel("wheel travel (mm)")
    ax.set_ylabel("wheel rate (N/mm)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return ax


def ride_figure(response, freq_response, *, modes=None):
    """A two-panel figure: time response and transmissibility.  Returns the figure."""
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), constrained_layout=True)
    plot_time_response(response, ax=a1)
    plot_transmissibility(freq_response, ax=a2, modes=modes)
    return fig
