"""What the viewer's panels show: the curve plots' data, scales and axes, and the values read-out.

Pure functions of an :class:`~linkage.viewer.state.EditorState` (no viser):
:class:`~linkage.viewer.app.ViewerApp` pushes their results to the handles.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .state import EditorState

if TYPE_CHECKING:
    from viser import uplot

__all__ = ["PLOTS", "MARKS", "MARK_STYLE", "plot_data", "plot_scales", "plot_axes", "y_ticks", "label_width",
           "readout_markdown", "ground_captions"]

#: The plots: title, then (curve name, label, colour) per series, all against wheel travel.
PLOTS = (
    ("Leverage ratio", (("leverage_ratio", "leverage ratio", "#d62728"),)),
    ("Anti-squat (blue) / anti-rise (orange) (%)", (("anti_squat", "anti-squat", "#1f77b4"),
                                    ("anti_rise", "anti-rise", "#ff7f0e"))),
    ("Chain growth (mm)", (("chain_growth", "chain growth", "#2ca02c"),)),
    ("Pedal kickback (deg)", (("pedal_kickback", "kickback", "#9467bd"),)),
)


#: The cursor-dot series of every plot, in drawing order (uPlot draws later series on top): the sag
#: marker, a ring wide enough to leave a dot inside it visible, then the filled dot at the shown stroke.
MARKS = ("sag", "shown")
#: Each mark's uPlot point style: diameter (px), stroke width (px), and whether it is filled.
MARK_STYLE = {"sag": {"size": 16, "width": 2, "filled": False}, "shown": {"size": 10, "width": 2, "filled": True}}


def _at(x, curves: dict, order, name: str) -> np.ndarray:
    """``curves[name]`` (sorted by ``order``) interpolated at travel ``x``: NaN outside its range."""
    xs, ys = curves["wheel_travel"][order], curves[name][order]
    ok = np.isfinite(ys) & np.isfinite(xs)
    if ok.sum() < 2:
        return np.full_like(x, np.nan)
    return np.interp(x, xs[ok], ys[ok], left=np.nan, right=np.nan)


def plot_data(analysis, original, marks=None, *, compare=None) -> list[tuple[np.ndarray, ...]]:
    """uPlot data for :data:`PLOTS`: x = the edited design's wheel travel (mm).

    Each plot holds, per curve, the edited design's values (exactly the
    library's samples) and the loaded design's curve at the same travel
    (NaN outside its range).  Samples are sorted by travel, as uPlot needs.
    ``compare`` (the analysis of a second, read-only bike) adds its curves,
    per curve, interpolated at the same travel; where its travel goes beyond
    the edited design's, x goes on with its own samples (the edited and
    loaded curves are NaN there).  ``marks`` (``{"sag": values, "shown":
    values}``, curve values at one stroke each) adds, per mark (in
    :data:`MARKS` order) and curve, a series that is NaN except at the
    sample nearest that stroke's wheel travel, where it holds the exact
    value at that stroke: the cursor dots.
    """
    c = analysis.curves.as_dict()
    o = original.curves.as_dict()
    order = np.argsort(c["wheel_travel"], kind="stable")
    x = c["wheel_travel"][order]
    o_order = np.argsort(o["wheel_travel"], kind="stable")
    k_curves = k_order = None
    n = len(x)
    if compare is not None:
        k_curves = compare.curves.as_dict()
        k_order = np.argsort(k_curves["wheel_travel"], kind="stable")
        kx = k_curves["wheel_travel"][k_order]
        kx = kx[np.isfinite(kx)]
        lo, hi = np.nanmin(x), np.nanmax(x)
        x = np.concatenate([kx[kx < lo], x, kx[kx > hi]])
    first = 0 if compare is None else int((kx < lo).sum())

    def edited(values):  # the edited design's samples, NaN where x is the compared bike's own
        out = np.full_like(x, np.nan)
        out[first:first + n] = values[order]
        return out

    out = []
    for _, series in PLOTS:
        arrays = [x]
        for name, _, _ in series:
            arrays.append(edited(c[name]))
        for name, _, _ in series:
            arrays.append(_at(x, o, o_order, name))
        if k_curves is not None:
            for name, _, _ in series:
                arrays.append(_at(x, k_curves, k_order, name))
        for values in (marks[m] for m in MARKS if m in (marks or {})):
            k = int(np.nanargmin(np.abs(x - float(values["wheel_travel"])))) if np.isfinite(
                values["wheel_travel"]) else None
            for name, _, _ in series:
                dot = np.full_like(x, np.nan)
                if k is not None:
                    dot[k] = float(values[name]) if values[name] is not None else np.nan
                arrays.append(dot)
        out.append(tuple(np.asarray(a, dtype=float) for a in arrays))
    return out


def plot_scales(data, keep=None) -> dict:
    """uPlot scales for one plot's ``data``: both axes fitted to it, explicitly.

    x spans the finite travel exactly; y a rounded range around every finite
    value of every series.  Both ranges are set here, never left to uPlot:
    its autoscale does not skip the NaN gaps of the loaded-design and
    cursor-dot series, and a scale left on ``auto`` lost its range when
    another scale of the same plot changed (the x axis ran 0-1.26 mm over
    data to 195 mm after a drag that rescaled y).  ``keep`` (the scales in
    use) is returned, unchanged, when it is already the fit: each change
    redraws the plot.
    """
    x = np.asarray(data[0], dtype=float) if len(data) else np.zeros(1)
    x = x[np.isfinite(x)]
    x_lo, x_hi = (float(x.min()), float(x.max())) if x.size else (0.0, 1.0)
    if not x_hi > x_lo:
        x_lo, x_hi = x_lo - 0.5, x_hi + 0.5
    ys = np.concatenate([np.asarray(a, dtype=float) for a in data[1:]]) if len(data) > 1 else np.zeros(1)
    ys = ys[np.isfinite(ys)]
    lo, hi = (float(ys.min()), float(ys.max())) if ys.size else (0.0, 1.0)
    pad = max(0.06 * (hi - lo), 1e-3 * max(abs(lo), abs(hi)), 1e-6)
    nice = 10.0 ** np.floor(np.log10(pad))
    lo, hi = np.floor((lo - pad) / nice) * nice, np.ceil((hi + pad) / nice) * nice
    fit = {"x": {"time": False, "auto": False, "range": [x_lo, x_hi]},
           "y": {"auto": False, "range": [float(lo), float(hi)]}}
    return keep if keep == fit else fit


#: uPlot's axis geometry (CSS px): tick length and the gap between tick and value, its value
#: font size, and the least y-axis width (so the plots' left edges line up for usual values).
TICK_PX, GAP_PX, FONT_PX, Y_AXIS_MIN = 10, 5, 12, 62
#: Plot padding (top, right, bottom, left; CSS px): room for half a value label above the top
#: tick and beyond the last travel value.
PLOT_PADDING = (8, 24, 0, 0)
#: The plots' cursor: hovering one plot shows the same wheel travel on all of them (in the
#: browser only: viser's uPlot sends no cursor events back, so the shown stroke moves with
#: the stroke slider, and each plot marks it with a dot).
PLOT_CURSOR: "uplot.Cursor" = {"sync": {"key": "linkage-wheel-travel"}}
#: Advance widths (em) of the characters of a tick value in DejaVu Sans, the widest of the
#: fonts uPlot's axis font list falls back to (Segoe UI, Roboto, Arial, Noto Sans are narrower).
_ADVANCE_EM = {**dict.fromkeys("0123456789", 0.637), ",": 0.318, ".": 0.318, "\u2212": 0.838}
#: Most y ticks on a plot of :data:`~linkage.viewer.panels.PLOT_HEIGHT` (uPlot's default spacing is 30 px).
Y_TICKS = 4


def y_ticks(lo: float, hi: float, *, most: int = Y_TICKS) -> tuple[list[float], list[str]]:
    """Tick values in ``[lo, hi]`` at a 1-2-5 step (at most ``most`` of them, at least one) and their labels.

    Labels use a thousands comma, as many decimals as the step needs and the
    minus sign U+2212.
    """
    span = max(hi - lo, 1e-12)
    step = 10.0 ** np.floor(np.log10(span / most))
    for m in (1.0, 2.0, 5.0, 10.0, 20.0):
        if np.floor(hi / (m * step) + 1e-9) - np.ceil(lo / (m * step) - 1e-9) + 1 <= most:
            step *= m
            break
    first, last = int(np.ceil(lo / step - 1e-9)), int(np.floor(hi / step + 1e-9))
    values = [k * step for k in range(first, last + 1)] or [0.5 * (lo + hi)]
    digits = max(0, -int(np.floor(np.log10(step) + 1e-9)))
    labels = [f"{v:,.{digits}f}".replace("-", "\u2212") for v in values]
    return [float(v) for v in values], labels


def label_width(text: str, *, font_px: float = FONT_PX) -> float:
    """Width (CSS px) of a tick label at ``font_px``: an upper bound over the fonts uPlot may use."""
    return font_px * sum(_ADVANCE_EM.get(ch, 1.0) for ch in text)


def plot_axes(scales: dict) -> tuple["uplot.Axis", "uplot.Axis"]:
    """uPlot axes for a plot with y scale ``scales``: the ticks set here, and a y axis wide enough for them.

    The y axis is ``max(Y_AXIS_MIN, tick + gap + widest label)`` px wide, so
    no value label is clipped (uPlot does not size axes to their labels).
    """
    ticks, labels = y_ticks(*scales["y"]["range"])
    need = TICK_PX + GAP_PX + max(label_width(t) for t in labels)
    size = float(max(Y_AXIS_MIN, int(np.ceil(need)) + 2))
    return ({"label": "wheel travel (mm)", "size": 36, "labelSize": 18},
            {"size": size, "splits": tuple(ticks), "values": tuple(labels)})


def readout_markdown(state: EditorState) -> str:
    """The read-out: values at sag and at the shown stroke (markdown table)."""
    a = state.analysis
    s, p = a.at_sag, state.pose.values
    summary = a.summary

    def f(v, digits=1):
        return "–" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"

    rows = [("shock stroke (mm)", f(s["shock_stroke"]), f(p["shock_stroke"])),
            ("wheel travel (mm)", f(s["wheel_travel"]), f(p["wheel_travel"])),
            ("leverage ratio", f(s["leverage_ratio"], 3), f(p["leverage_ratio"], 3)),
            ("anti-squat (%)", f(s["anti_squat"]), f(p["anti_squat"])),
            ("anti-rise (%)", f(s["anti_rise"]), f(p["anti_rise"])),
            ("chain growth (mm)", f(s["chain_growth"], 2), f(p["chain_growth"], 2)),
            ("kickback (deg)", f(s["pedal_kickback"], 2), f(p["pedal_kickback"], 2)),
            # one row per coordinate: "x, y" in one cell read as a decimal comma ("-87, 58" beside "-10, 71")
            ("IC x (mm)", f(s["ic_x"], 0), f(p["ic_x"], 0)),
            ("IC y (mm)", f(s["ic_y"], 0), f(p["ic_y"], 0))]
    ring, cog = state.gear
    box = "" if state.gearbox_ratio is None else f", gearbox {state.gearbox_ratio:g}"
    lines = [f"**{ring}x{cog}{box}, {state.attitude}** · travel {summary['wheel_travel']:.1f} mm · "
             f"progression {summary['progression']:.1f} %", "",
             f"| | at sag ({100 * state.sag:.0f} %) | shown |", "|---|---:|---:|"]
    lines += [f"| {a_} | {b} | {c} |" for a_, b, c in rows]
    lines += _geometry_rows(state, f)
    if state.pose.squat_note is not None:
        lines += ["", f"*No anti-squat construction:* {state.pose.squat_note}."]
    caption, geo_caption = ground_captions(state)
    lines += ["", f"*Ground (brown line):* {caption}."]
    if geo_caption is not None:
        lines += [f"*Geometry (amber line):* {geo_caption}."]
    return "\n".join(lines)


def ground_captions(state: EditorState) -> tuple[str, str | None]:
    """What the drawn ground lines are: the force metrics' ground, and the geometry's where it differs.

    The second caption is None unless the attitude is ``level`` and the bike
    has ``[geometry]``: then the geometry rows stand on another ground (the
    pitch attitude at the fork's compression).
    """
    geometry = state.pose.geometry_ground is not None
    fork = state.pose.values.get("fork_compression")
    at = f", fork at {fork:.0f} mm" if geometry and fork is not None and np.isfinite(fork) else ""
    if state.attitude == "pitch":
        what = "anti-squat, anti-rise and geometry" if geometry else "anti-squat and anti-rise"
        return f"both tyres touch it (pitch{at}): {what}", None
    caption = "level through the rear contact patch: anti-squat, anti-rise"
    if not geometry:
        return caption, None
    return caption, f"both tyres touch it (pitch{at}): the geometry rows"


#: Geometry read-out rows: curve, label, digits.
_GEOMETRY_ROWS = (("head_angle", "head angle (deg)", 2), ("seat_angle", "seat angle (deg)", 2),
                  ("bb_height", "BB height (mm)", 1), ("bb_drop", "BB drop (mm)", 1),
                  ("wheelbase", "wheelbase (mm)", 1), ("reach", "reach (mm)", 1), ("stack", "stack (mm)", 1),
                  ("trail", "trail (mm)", 1), ("fork_compression", "fork compression (mm)", 1))


def _geometry_rows(state: EditorState, f) -> list[str]:
    """Geometry at sag and at the shown stroke (pitch attitude, fork mode), when the bike has [geometry]."""
    s, p = state.analysis.at_sag, state.pose.values
    if "head_angle" not in s:
        return []
    rows = [f"| **geometry**, fork {state.fork} | | |"]
    rows += [f"| {label} | {f(s[k], d)} | {f(p[k], d)} |" for k, label, d in _GEOMETRY_ROWS]
    return rows

