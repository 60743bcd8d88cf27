"""Manufacturing tolerances: the spread of the summary metrics from random pivot position errors.

:func:`tolerance` gives every pivot of a bike (by default the joints and the
shock eyes, :func:`linkage.plot.joint_names`) an independent random position
error in each coordinate, re-solves every sample in one vectorised batch
(:func:`~linkage.kinematics.solver.solve_batch` and the curve pipeline
:func:`linkage.curves.rear_curves`, the path of the sensitivity maps and the
synthesis code) and returns the 5th, 50th and 95th percentiles of every
summary metric with the pivots that contribute most to its spread.

The model (docs/definitions.md, "Manufacturing tolerances"):

* ``±t`` is read as the ±3 sigma limits of a normal process (``normal``,
  the default: each coordinate ``N(0, (t/3)^2)``, 99.73 % of pivots inside
  ``±t``), or as a uniform error over ``±t`` (``uniform``).  The draws are
  exactly ``numpy.random.default_rng(seed).standard_normal((samples, k, 2)) * t / 3``
  (``.uniform(-t, t, (samples, k, 2))``), pivots in the given order.
* The errors move the points as the bike file draws them; the shock is a
  part: its eye-to-eye length and stroke are held, so the perturbed frame
  sits at a slightly different top-out.
* A pivot's **share** of a metric's spread is its part of the variance of
  the linear model fitted to the samples by least squares
  (``metric ~ a + sum b_i . e_i``): ``|b_i|^2 / sum_j |b_j|^2`` (the errors
  are independent with one variance); ``r2`` says how much of the sampled
  variance that model explains.

Examples
--------
>>> import linkage
>>> res = linkage.tolerance(linkage.examples.load("horst"), pivot_tolerance=0.2, samples=200, seed=1)
>>> res.pivots[:2]
('main_pivot', 'horst_pivot')
>>> p5, p50, p95 = res.percentiles["wheel_travel"]
>>> bool(p5 < res.nominal["wheel_travel"] < p95)
True
"""

from __future__ import annotations

import csv
import difflib
import io
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .curves import UNITS, rear_curves, rear_state, state_bodies, state_points
from .errors import AssemblyError, GeometryError, LinkageWarning, UsageError
from .fileio import atomic_write_text, json_safe
from .geometry import GEOMETRY_NAMES, fork_mode
from .jsonio import dumps
from .kinematics.solver import solve, solve_batch, stroke_grid
from .options import Attitude, ToleranceDistribution, check_count
from .plot import joint_names
from .terminal import progress_bar

if TYPE_CHECKING:
    from .bike import Bike

__all__ = ["ToleranceResult", "tolerance", "summary_metrics", "draw_errors", "check_tolerance", "MAX_TOLERANCE",
           "PERCENTILES"]

#: Largest pivot tolerance (mm): beyond it the "errors" are design changes (see ``linkage pivots``).
MAX_TOLERANCE = 10.0
#: The percentiles reported.
PERCENTILES = (5.0, 50.0, 95.0)
#: Samples solved and composed at once (bounded memory; a progress bar advances per chunk).
CHUNK = 8192

#: The kinematic summary metrics: name -> (curve, where); where indexes the solved strokes [top-out, full, sag].
_KINEMATIC: dict[str, tuple[str | None, int | None]] = {
    "wheel_travel": ("wheel_travel", 1), "leverage_ratio_start": ("leverage_ratio", 0),
    "leverage_ratio_sag": ("leverage_ratio", 2), "leverage_ratio_end": ("leverage_ratio", 1),
    "progression": (None, None), "anti_squat_sag": ("anti_squat", 2), "anti_rise_sag": ("anti_rise", 2),
    "chain_growth_sag": ("chain_growth", 2), "chain_growth_end": ("chain_growth", 1),
    "pedal_kickback_sag": ("pedal_kickback", 2), "pedal_kickback_end": ("pedal_kickback", 1)}


def summary_metrics(bike) -> dict[str, str]:
    """The metrics a tolerance analysis reports, name -> unit ("" for a ratio).

    Wheel travel, the leverage ratio at top-out, sag and full stroke,
    progression, anti-squat and anti-rise at sag, chain growth and pedal
    kickback at sag and at full stroke; with ``[geometry]``, every geometry
    value at sag but the fork's compression (an input, not a result).
    """
    out = {name: "%" if curve is None else UNITS[curve] for name, (curve, _) in _KINEMATIC.items()}
    if bike.geometry is not None:
        out.update({f"{g}_sag": UNITS[g] for g in GEOMETRY_NAMES if g != "fork_compression"})
    return out


def _curve_of(name: str) -> tuple[str | None, int | None]:
    if name in _KINEMATIC:
        return _KINEMATIC[name]
    return name[: -len("_sag")], 2


def draw_errors(samples: int, pivots: int, pivot_tolerance: float, *, distribution="normal",
                seed: int = 0) -> np.ndarray:
    """The random position errors (mm), shape (samples, pivots, 2): exactly the draws of :func:`tolerance`.

    ``normal``: ``default_rng(seed).standard_normal(shape) * t / 3``;
    ``uniform``: ``default_rng(seed).uniform(-t, t, shape)``.
    """
    dist = ToleranceDistribution.parse(distribution)
    rng = np.random.default_rng(int(seed))
    shape = (int(samples), int(pivots), 2)
    if dist is ToleranceDistribution.UNIFORM:
        return rng.uniform(-pivot_tolerance, pivot_tolerance, shape)
    return rng.standard_normal(shape) * (pivot_tolerance / 3.0)


def _sigma(t: float, dist: ToleranceDistribution) -> float:
    return t / math.sqrt(3.0) if dist is ToleranceDistribution.UNIFORM else t / 3.0


@dataclass(frozen=True)
class ToleranceResult:
    """The spread of the summary metrics over random pivot errors (:func:`tolerance`).

    Attributes
    ----------
    bike : Bike
    pivots : tuple of str
        The toleranced points (k of them), in the order of ``errors``.
    pivot_tolerance : float
        ``t`` (mm).
    distribution : str
        ``normal`` (``±t`` = ±3 sigma) or ``uniform`` (over ``±t``).
    sigma : float
        Standard deviation (mm) of each coordinate's error.
    seed : int
    gear : (int, int)
    attitude, fork : str
    errors : ndarray, shape (S, k, 2)
        Every sample's error (mm) of every pivot.
    valid : ndarray of bool, shape (S,)
        Samples whose mechanism assembles over the whole stroke.
    units : dict of str -> str
        Every metric's unit ("" for a ratio), in report order.
    nominal : dict of str -> float
        Every metric of the bike as drawn.
    values : dict of str -> ndarray, shape (S,)
        Every metric of every sample (NaN where it does not assemble).
    percentiles : dict of str -> ndarray, shape (3,)
        p5, p50, p95 of the finite values (``numpy.percentile``, linear).
    std : dict of str -> float
        Standard deviation of the finite values.
    gradients : dict of str -> ndarray, shape (k, 2)
        Least-squares slopes of the metric on each pivot's x and y error (unit per mm).
    shares : dict of str -> ndarray, shape (k,)
        Each pivot's share of the linear model's variance (sums to 1; NaN without spread).
    r2 : dict of str -> float
        Fraction of the sampled variance the linear model explains.
    """

    bike: Bike = field(repr=False)
    pivots: tuple[str, ...]
    pivot_tolerance: float
    distribution: str
    sigma: float
    seed: int
    gear: tuple[int, int]
    attitude: str
    fork: str
    errors: np.ndarray = field(repr=False)
    valid: np.ndarray = field(repr=False)
    units: dict = field(repr=False)
    nominal: dict = field(repr=False)
    values: dict = field(repr=False)
    percentiles: dict = field(repr=False)
    std: dict = field(repr=False)
    gradients: dict = field(repr=False)
    shares: dict = field(repr=False)
    r2: dict = field(repr=False)

    @property
    def samples(self) -> int:
        """Samples drawn."""
        return int(self.errors.shape[0])

    @property
    def failed(self) -> int:
        """Samples that do not assemble (left out of every statistic)."""
        return int(np.count_nonzero(~self.valid))

    def top(self, metric: str, n: int = 3) -> list[tuple[str, float]]:
        """The ``n`` pivots with the largest shares of ``metric``'s spread, largest first: (pivot, share)."""
        share = self.shares[metric]
        if not np.all(np.isfinite(share)):
            return []
        order = np.argsort(-share, kind="stable")[:n]
        return [(self.pivots[i], float(share[i])) for i in order]

    def __repr__(self) -> str:
        return (f"ToleranceResult({self.bike.name!r}, {self.samples} samples, ±{self.pivot_tolerance:g} mm "
                f"{self.distribution}, {len(self.pivots)} pivots)")

    # -- outputs (edges)
    def to_json_dict(self) -> dict:
        """The JSON document of ``linkage tolerance --format json`` (NaN as None)."""
        metrics = {}
        for name, unit in self.units.items():
            p = self.percentiles[name]
            metrics[name] = {
                "unit": unit, "nominal": self.nominal[name], "p5": float(p[0]), "p50": float(p[1]),
                "p95": float(p[2]), "std": self.std[name], "r2": self.r2[name],
                "contributions": [{"pivot": piv, "share": float(self.shares[name][i]),
                                   "gradient": [float(v) for v in self.gradients[name][i]]}
                                  for i, piv in enumerate(self.pivots)]}
        doc = {"bike": self.bike.name, "gear": list(self.gear), "attitude": self.attitude, "fork": self.fork,
               "pivot_tolerance": self.pivot_tolerance, "distribution": self.distribution, "sigma": self.sigma,
               "seed": self.seed, "samples": self.samples, "failed": self.failed, "pivots": list(self.pivots),
               "contribution_method": "variance share of the least-squares linear model", "metrics": metrics}
        return json_safe(doc)

    def to_json(self) -> str:
        """The JSON text of :meth:`to_json_dict`."""
        return dumps(self.to_json_dict())

    def to_csv(self) -> str:
        """One row per metric: unit, nominal, p5, p50, p95, std, r2 and each pivot's share; empty where undefined."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(["metric", "unit", "nominal", "p5", "p50", "p95", "std", "r2",
                         *(f"share_{p}" for p in self.pivots)])

        def num(x):
            return "" if not math.isfinite(x) else repr(float(x))

        for name, unit in self.units.items():
            p = self.percentiles[name]
            writer.writerow([name, unit, num(self.nominal[name]), *(num(v) for v in p), num(self.std[name]),
                             num(self.r2[name]), *(num(s) for s in self.shares[name])])
        return buf.getvalue()

    def to_table(self) -> str:
        """A human-readable table: nominal, p5, p50, p95 with units and the top three contributors."""
        dist = (f"normal per coordinate, sigma {self.sigma:.4g} mm (±{self.pivot_tolerance:g} mm = ±3 sigma)"
                if self.distribution == "normal" else
                f"uniform over ±{self.pivot_tolerance:g} mm per coordinate (sigma {self.sigma:.4g} mm)")
        lines = [f"Tolerance analysis: {self.bike.name}, gear {self.gear[0]}x{self.gear[1]}, "
                 f"{self.attitude} attitude",
                 f"{self.samples} samples (seed {self.seed}), pivot errors {dist}",
                 f"pivots: {', '.join(self.pivots)}"]
        if self.failed:
            lines.append(f"{self.failed} samples do not assemble and are left out")
        head = ("metric", "unit", "nominal", "p5", "p50", "p95", "top contributors (share of variance)")
        rows = []
        for name, unit in self.units.items():
            p = self.percentiles[name]
            digits = _digits(self.std[name], self.nominal[name])
            top = ", ".join(f"{piv} {100 * s:.0f}%" for piv, s in self.top(name)) or "-"
            if top != "-" and self.r2[name] < 0.9:
                top += f" (the linear fit explains {100 * self.r2[name]:.0f}%)"
            rows.append((name, unit or "-", *(_fmt(v, digits) for v in (self.nominal[name], *p)), top))
        widths = [max(len(r[i]) for r in (head, *rows)) for i in range(len(head) - 1)]
        for r in (head, *rows):
            cells = [r[0].ljust(widths[0]), r[1].ljust(widths[1]), *(c.rjust(w) for c, w in zip(r[2:6], widths[2:]))]
            lines.append("  ".join([*cells, r[6]]).rstrip())
        lines.append("shares: each pivot's part of the variance of a least-squares linear fit of the metric on "
                     "the pivot errors")
        return "\n".join(lines) + "\n"

    def write(self, path: str | Path, *, format: str = "json") -> Path:
        """Write JSON, CSV or the table to ``path`` atomically."""
        text = {"json": self.to_json, "csv": self.to_csv, "table": self.to_table}[format]()
        return atomic_write_text(path, text)


def _digits(std: float, nominal: float) -> int:
    """Decimals that show the spread: two significant figures of the standard deviation (2 to 6)."""
    if not (math.isfinite(std) and std > 0):
        return 3
    return int(min(6, max(2, 1 - math.floor(math.log10(std)))))


def _fmt(value: float, digits: int) -> str:
    return "-" if not math.isfinite(value) else f"{value:.{digits}f}"


def check_tolerance(value, name: str = "pivot tolerance") -> float:
    """A pivot tolerance (mm) from 0 to :data:`MAX_TOLERANCE`, else a one-line error naming ``name``."""
    try:
        t = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{name} must be a number of mm, not {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(t) or t < 0 or t > MAX_TOLERANCE:
        raise UsageError(f"{name} must be from 0 to {MAX_TOLERANCE:g} mm, not {value!r} "
                         "(a larger change is a design change: see linkage pivots)")
    return t


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**32:
        raise UsageError(f"seed must be an integer from 0 to 2**32 - 1, not {seed!r}")
    return int(seed)


def _check_pivots(bike, pivots) -> tuple[str, ...]:
    joints = joint_names(bike)
    if pivots is None:
        return tuple(joints)
    if isinstance(pivots, str):
        pivots = [p.strip() for p in pivots.split(",") if p.strip()]
    names = tuple(dict.fromkeys(pivots))
    if not names:
        raise UsageError("give at least one pivot to tolerance")
    where = f"{bike.source}: " if bike.source else ""
    for name in names:
        if name not in bike.point_names:
            close = difflib.get_close_matches(name, bike.point_names, n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise UsageError(f"{where}unknown pivot {name!r}{hint} (the pivots are {', '.join(joints)}; "
                             f"any point of the bike may be named: {', '.join(bike.point_names)})")
    return names


def _solver_bike(bike, drawn_s: np.ndarray) -> tuple[Bike, float]:
    """The bike to solve the samples on, and the stroke offset of its top-out.

    ``drawn_s`` (G,) is each sample's drawn stroke: the held eye-to-eye
    length ``E`` minus its drawn eye distance.  The shock keeps ``E``; a
    perturbed drawing may put the eyes a few tenths of a mm beyond top-out
    (or full stroke), which the solver's drawn-stroke check refuses.  Then
    the same shock is described as a longer one, ``E + c0`` with stroke
    ``full + c0 + c1``, solved at strokes ``s + c0``: the eye-to-eye lengths,
    and so every position and every derivative, are those of the held shock,
    and every drawing lies inside the longer stroke.
    """
    shock = bike.shock
    margin = 1e-3  # mm, clear of the check's own tolerance
    lo, hi = float(drawn_s.min()), float(drawn_s.max())
    c0 = margin - lo if lo < 0.0 else 0.0
    c1 = hi - shock.stroke + margin if hi > shock.stroke else 0.0
    if c0 == 0.0 and c1 == 0.0:
        return bike, 0.0
    return bike.with_shock(eye_to_eye=shock.eye_to_eye + c0, stroke=shock.stroke + c0 + c1), c0


def _drawn_strokes(bike, idx, errors) -> np.ndarray:
    """Drawn stroke (mm) of the bike as drawn and of every sample, shape (S + 1,)."""
    eyes = [bike.index(e) for e in bike.shock.eyes]
    pos = np.broadcast_to(bike.coords[eyes], (errors.shape[0] + 1, 2, 2)).copy()
    for j, e in enumerate(eyes):
        if e in idx:
            pos[1:, j] += errors[:, idx.index(e)]
    d = pos[:, 0] - pos[:, 1]
    return bike.shock.eye_to_eye - np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)


def _measure(bike, solver_bike, offset, coords, strokes, checked, gear, attitude, fork, names) -> tuple:
    """Every metric of G geometries ``coords`` (G, n, 2): (valid (G,), values name -> (G,))."""
    sol = solve_batch(solver_bike, coords, strokes + offset, eye_to_eye=solver_bike.shock.eye_to_eye,
                      points=state_points(bike), bodies=state_bodies(bike), checked=checked + offset)
    ok = sol.valid & np.all(np.isfinite(sol.points), axis=(1, 2, 3))
    g = bike.geometry
    front = coords[:, bike.index(bike.wheels.front_axle)][:, None, :]
    heads = None if g is None else coords[:, [bike.index(g.head_top), bike.index(g.head_bottom),
                                              bike.index(g.saddle)]]
    ia = sol.point_names.index(bike.wheels.rear_axle)
    travel = sol.points[:, 1, ia, 1] - sol.points[:, 0, ia, 1]  # for the fork's follow mode
    with np.errstate(invalid="ignore", divide="ignore"):
        state = rear_state(bike, sol, front=front, fork=fork, front_points=heads, travel=travel)
        c = rear_curves(bike, state, gear=gear, attitude=attitude, invalid="nan")
        out = {}
        for name in names:
            curve, k = _curve_of(name)
            if curve is None:  # progression
                lr = c.leverage_ratio
                v = 100.0 * (lr[:, 0] - lr[:, 1]) / lr[:, 0]
            else:
                v = np.asarray(c[curve])[:, k]
            out[name] = np.where(ok, v, np.nan)
    return ok, out


class _Fit:
    """Least-squares fits of metrics on the pivot errors (S, k, 2), sharing one Gram matrix.

    The columns are independent errors of one variance, so the normal
    equations are as well conditioned as a QR factorisation (and far cheaper
    on a loaded machine).
    """

    def __init__(self, errors: np.ndarray):
        self.errors = errors
        self.k = errors.shape[1]
        self._gram: dict = {}

    def _factor(self, keep: np.ndarray):
        key = keep.tobytes()
        if key not in self._gram:
            x = self.errors[keep].reshape(-1, 2 * self.k)
            xc = x - x.mean(axis=0)
            self._gram = {key: (xc, xc.T @ xc)}  # the common mask is asked for again and again
        return self._gram[key]

    def __call__(self, y: np.ndarray, nominal: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Slopes (k, 2), shares (k,) and r2 of the fit of ``y`` (S,); NaN without spread."""
        k = self.k
        keep = np.isfinite(y)
        nan = (np.full((k, 2), np.nan), np.full(k, np.nan), math.nan)
        if np.count_nonzero(keep) < 2 * k + 2:
            return nan
        yy = y[keep]
        yc = yy - yy.mean()
        ss = float(yc @ yc)
        if not ss > (1e-12 * max(1.0, abs(nominal))) ** 2 * yy.size:  # no spread beyond rounding
            return nan
        xc, gram = self._factor(keep)
        try:
            coef = np.linalg.solve(gram, xc.T @ yc)
        except np.linalg.LinAlgError:  # repeated draws (a zero tolerance has no spread and stops above)
            return nan
        grad = coef.reshape(k, 2)
        power = np.sum(grad ** 2, axis=1)
        total = float(power.sum())
        shares = power / total if total > 0 else np.full(k, np.nan)
        resid = yc - xc @ coef
        return grad, shares, float(1.0 - (resid @ resid) / ss)


def tolerance(bike, *, pivot_tolerance: float = 0.2, samples: int = 10_000, seed: int = 0,
              distribution: str = "normal", pivots: Sequence[str] | str | None = None, gear=None,
              attitude: str = "level", fork: str | None = None, steps: int = 201,
              progress: bool | None = None) -> ToleranceResult:
    """The spread of every summary metric when each pivot is off by a random manufacturing error.

    Parameters
    ----------
    bike : Bike
    pivot_tolerance : float
        ``t`` (mm, 0 to :data:`MAX_TOLERANCE`): each coordinate of each pivot
        is off by up to ``±t`` (see ``distribution``).
    samples : int
        Random samples (``BOUNDS["tolerance_samples"]``), all solved in one batch.
    seed : int
        The draws are those of :func:`draw_errors` with this seed.
    distribution : {"normal", "uniform"}
        ``normal``: ``±t`` are the ±3 sigma limits (sigma = t/3); ``uniform``: evenly over ``±t``.
    pivots : sequence of str or str, optional
        The toleranced points (a comma-separated string is split); default
        the joints and shock eyes (:func:`linkage.plot.joint_names`); any
        point of the bike may be named (an axle, a head-tube point).
    gear : str or (int, int), optional
        Default: the first chainring with the middle cog.
    attitude : {"level", "pitch"}
    fork : {"top", "sag", "follow"}, optional
    steps : int
        Stroke samples on which each sample is checked for assembly, as :func:`linkage.analyze` checks them.
    progress : bool, optional
        Progress bar on a terminal for runs longer than a second (False: never).

    Returns
    -------
    ToleranceResult
    """
    t = check_tolerance(pivot_tolerance)
    samples = check_count("tolerance_samples", samples, "samples")
    seed = _check_seed(seed)
    dist = ToleranceDistribution.parse(distribution)
    names_p = _check_pivots(bike, pivots)
    k = len(names_p)
    if samples < 2 * k + 2:
        raise UsageError(f"{samples} samples cannot separate the contributions of {k} pivots: "
                         f"give at least {2 * k + 2}")
    Attitude.parse(attitude)
    steps = check_count("steps", steps)
    gear = bike.gear(gear)
    fork = fork_mode(bike, fork)
    units = summary_metrics(bike)
    names = tuple(units)
    errors = draw_errors(samples, k, t, distribution=dist, seed=seed)
    idx = [bike.index(p) for p in names_p]
    strokes = np.array([0.0, bike.shock.stroke, bike.shock.sag_stroke])
    checked = stroke_grid(bike, steps)[1:-1]
    values = {n: np.empty(samples + 1) for n in names}
    valid = np.empty(samples + 1, dtype=bool)
    total = samples + 1
    solver_bike, offset = _solver_bike(bike, _drawn_strokes(bike, idx, errors))
    bar = progress_bar(total, progress, desc="tolerance", unit="sample")
    try:
        for a in range(0, total, CHUNK):
            b = min(total, a + CHUNK)
            coords = np.broadcast_to(bike.coords, (b - a,) + bike.coords.shape).copy()
            lo = max(a, 1)  # geometry 0 is the bike as drawn
            coords[lo - a:, idx] += errors[lo - 1:b - 1]
            ok, got = _measure(bike, solver_bike, offset, coords, strokes, checked, gear, attitude, fork, names)
            valid[a:b] = ok
            for n in names:
                values[n][a:b] = got[n]
            if bar is not None:
                bar.update(b - a)
    finally:
        if bar is not None:
            bar.close()
    if not valid[0]:
        solve(bike, strokes)  # names the failure
        raise AssemblyError(f"{bike.source or bike.name}: the bike as drawn does not assemble")  # pragma: no cover
    nominal = {n: float(values[n][0]) for n in names}
    valid = valid[1:]
    if not valid.any():
        raise GeometryError(f"none of the {samples} samples assembles: a pivot tolerance of {t:g} mm is too "
                            "large for this linkage")
    if not valid.all():
        warnings.warn(f"{np.count_nonzero(~valid)} of {samples} samples do not assemble over the stroke and are "
                      "left out", LinkageWarning, stacklevel=2)
    vals = {n: values[n][1:].copy() for n in names}
    pct, std, grads, shares, r2 = {}, {}, {}, {}, {}
    fit = _Fit(errors)
    for n in names:
        v = vals[n]
        fin = v[np.isfinite(v)]
        pct[n] = np.percentile(fin, PERCENTILES) if fin.size else np.full(len(PERCENTILES), np.nan)
        std[n] = float(np.std(fin)) if fin.size else math.nan
        grads[n], shares[n], r2[n] = fit(v, nominal[n])
    return ToleranceResult(bike, names_p, t, dist.value, _sigma(t, dist), seed, gear, attitude, fork, errors, valid,
                           units, nominal, vals, pct, std, grads, shares, r2)
