"""The result of a load case over the travel: joint, shock and link forces, bearing swings; tables and files."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import jsonio
from ..errors import UsageError
from ..fileio import atomic_write_text, json_safe
from .cases import BrakeModel, CaseOptions, WheelLoads
from .plot import plot_loads

__all__ = ["JointLoad", "Loads"]


@dataclass(frozen=True)
class JointLoad:
    """One revolute joint (a point listed by ``k >= 2`` bodies) over the travel.

    Attributes
    ----------
    point : str
    bodies : tuple of str, length k
        File order, the frame first where it is one of them.
    force : ndarray, shape (N, k, 2)
        Force (N, frame coordinates) on each body by the joint's pin.
    local : ndarray, shape (N, k, 2)
        The same force in each body's own frame (the drawn frame turned with the body).
    rotation : ndarray, shape (N, k)
        Rotation (degrees, counter-clockwise) of each body relative to
        ``bodies[0]`` since top-out (column 0 is 0).
    pin_load : bool
        Whether an external load acts on the pin itself (a shock eye, an idler,
        the wheel's axle on a joint): then the bodies' forces do not cancel.
    position : ndarray, shape (N, 2), optional
        Where the joint is at each stroke (mm).
    """

    point: str
    bodies: tuple[str, ...]
    force: np.ndarray
    local: np.ndarray
    rotation: np.ndarray
    pin_load: bool
    position: np.ndarray | None = None

    @property
    def magnitude(self) -> np.ndarray:
        """``|force|`` (N), shape (N, k)."""
        return np.hypot(self.force[..., 0], self.force[..., 1])

    @property
    def simple(self) -> bool:
        """A plain pair: two bodies, no load on the pin (one force, equal and opposite on the two)."""
        return len(self.bodies) == 2 and not self.pin_load

    def swing(self, i: int = 1, j: int = 0) -> tuple[float, float, float]:
        """Bearing swing of body ``i`` relative to body ``j``: (total = max - min, min, max) in degrees."""
        rel = self.rotation[:, i] - self.rotation[:, j]
        lo, hi = float(np.min(rel)), float(np.max(rel))
        return hi - lo, lo, hi

    def direction(self, i: int) -> np.ndarray:
        """Direction (degrees, counter-clockwise from the body's x axis) of the force on body ``i`` in its frame."""
        return np.degrees(np.arctan2(self.local[:, i, 1], self.local[:, i, 0]))


@dataclass(frozen=True)
class Loads:
    """Pivot loads of one load case over the travel; N strokes, sample 0 at top-out.

    Attributes
    ----------
    bike : str
        The bike's name.
    options : CaseOptions
    stroke, wheel_travel : ndarray, shape (N,)
        Shock stroke and wheel travel (mm).
    sag_index : int
        Sample at sag.
    joints : tuple of JointLoad
    shock : ndarray, shape (N,)
        Shock force (N), positive in compression.
    links : dict of str -> ndarray, shape (N,)
        Axial force (N, positive in tension) of every two-force link.
    wheel : WheelLoads
        The case's forces on the rear wheel and the hub force on the axle.
    angles : ndarray, shape (N, m)
        Every link's rotation since the drawn configuration (rad).
    body_names : tuple of str, length m
    axle : ndarray, shape (N, 2), optional
        The rear axle at each stroke (mm).
    """

    bike: str
    options: CaseOptions
    stroke: np.ndarray
    wheel_travel: np.ndarray
    sag_index: int
    joints: tuple[JointLoad, ...]
    shock: np.ndarray
    links: dict
    wheel: WheelLoads
    angles: np.ndarray
    body_names: tuple[str, ...]
    axle: np.ndarray | None = None

    def __repr__(self) -> str:
        return (f"Loads({self.bike!r}, case {self.options.case.value}, {len(self.joints)} joints, "
                f"{self.stroke.size} strokes)")

    @property
    def brake_model(self) -> BrakeModel:
        """How the rotor's reaction reaches the caliper's body (``none`` when the case does not brake)."""
        return self.wheel.brake_model

    def joint(self, point: str) -> JointLoad:
        """The joint at ``point``."""
        for j in self.joints:
            if j.point == point:
                return j

        raise UsageError(f"no joint at point {point!r} (joints: {', '.join(j.point for j in self.joints)})")

    # ------------------------------------------------------------------ rows
    def rows(self) -> list[dict]:
        """One summary row per joint force (per body where the forces differ), shock and two-force link."""
        i0, isag, iend = 0, self.sag_index, -1
        out = []

        def summary(name, kind, bodies, value, swing=None):
            mag = np.abs(value)
            k = int(np.nanargmax(mag))
            row = {"name": name, "kind": kind, "bodies": bodies, "topout": float(value[i0]),
                   "sag": float(value[isag]), "full": float(value[iend]), "peak": float(value[k]),
                   "peak_stroke": float(self.stroke[k]), "peak_travel": float(self.wheel_travel[k])}
            if swing is not None:
                row.update(swing=swing[0], swing_min=swing[1], swing_max=swing[2])
            out.append(row)

        for j in self.joints:
            mag = j.magnitude
            if j.simple:
                summary(j.point, "joint", "/".join(j.bodies), mag[:, 1], j.swing(1, 0))
            else:
                for i, b in enumerate(j.bodies):
                    if b == "frame":
                        continue
                    summary(f"{j.point}[{b}]", "joint", "/".join(j.bodies), mag[:, i],
                            j.swing(i, 1 if i == 0 else 0))
        summary("shock", "shock", "", self.shock)
        for name, axial in self.links.items():
            summary(name, "link", name, axial)
        hub = np.hypot(self.wheel.hub[:, 0], self.wheel.hub[:, 1])
        summary("rear hub", "hub", "wheel", hub)
        return out

    def _meta(self) -> dict:
        o = self.options
        meta = {"bike": self.bike, "case": o.case.value, "brake_model": self.brake_model.value,
                "attitude": o.attitude, "mass_kg": o.mass, "sag_stroke": float(self.stroke[self.sag_index])}
        if o.case == "pedal":
            meta.update(crank_torque=o.crank_torque, gear=f"{o.gear[0]}x{o.gear[1]}", gearbox_ratio=o.gearbox_ratio)
        elif o.case == "brake":
            meta.update(decel_g=o.decel, rear_share=o.rear_share)
        elif o.case in ("bump", "landing"):
            meta.update(factor=o.factor, angle=o.angle)
        return meta

    # --------------------------------------------------------------- outputs
    def to_table(self) -> str:
        """A plain-text table: force at top-out, sag and full stroke, peak and where, bearing swing."""
        meta = self._meta()
        skip = ("bike", "case", "sag_stroke") + (("brake_model",) if self.brake_model == BrakeModel.NONE else ())
        head = [f"{self.bike}: {meta['case']} case"
                + "".join(f", {k} {v}" for k, v in meta.items() if k not in skip)]
        if self.brake_model == BrakeModel.COUPLE:
            head.append("brake: the rotor's reaction is a pure couple on the caliper's body "
                        "(no [brake] caliper point)")
        elif self.brake_model == BrakeModel.PAD:
            head.append("brake: the rotor's reaction is the tangential pad force at the [brake] caliper point")
        head.append("forces in N (joints: magnitude; shock: + compression; links: + tension); "
                    "peak at wheel travel (mm); swing in degrees")
        cols = ["", "bodies", "top-out", "sag", "full", "peak", "at", "swing"]
        body = []
        for r in self.rows():
            body.append([r["name"], r["bodies"], f"{r['topout']:.0f}", f"{r['sag']:.0f}", f"{r['full']:.0f}",
                         f"{r['peak']:.0f}", f"{r['peak_travel']:.1f}",
                         f"{r['swing']:.2f}" if "swing" in r else "-"])
        widths = [max(len(x[i]) for x in [cols, *body]) for i in range(len(cols))]
        lines = ["  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))).rstrip()
                 for row in [cols, *body]]
        return "\n".join(head + lines) + "\n"

    def curves(self) -> dict[str, np.ndarray]:
        """Every curve by column name, each shape (N,)."""
        c = {"stroke": self.stroke, "wheel_travel": self.wheel_travel, "shock_force": self.shock}
        for name, axial in self.links.items():
            c[f"{name}.axial"] = axial
        for j in self.joints:
            for i, b in enumerate(j.bodies):
                key = f"{j.point}[{b}]"
                c[f"{key}.fx"], c[f"{key}.fy"] = j.force[:, i, 0], j.force[:, i, 1]
                c[f"{key}.local_x"], c[f"{key}.local_y"] = j.local[:, i, 0], j.local[:, i, 1]
                c[f"{key}.magnitude"] = j.magnitude[:, i]
                if i:
                    c[f"{key}.rotation"] = j.rotation[:, i]
        c["hub.fx"], c["hub.fy"] = self.wheel.hub[:, 0], self.wheel.hub[:, 1]
        c["rear_normal"], c["rear_along"] = self.wheel.normal, self.wheel.along
        c["chain_tension"] = self.wheel.chain_tension
        return c

    def to_json_dict(self) -> dict:
        """Plain data: the case, the summary rows and every curve."""
        return json_safe({**self._meta(), "summary": self.rows(),
                          "curves": {k: v.tolist() for k, v in self.curves().items()}})

    def to_json(self) -> str:
        """:meth:`to_json_dict` as JSON text."""
        return jsonio.dumps(self.to_json_dict())

    def to_csv(self) -> str:
        """Every curve, one row per stroke."""
        c = self.curves()
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(list(c))
        for k in range(self.stroke.size):
            w.writerow([f"{v[k]:.6g}" for v in c.values()])
        return buf.getvalue()

    def fea_csv(self, strokes=None) -> str:
        """Per joint, body and chosen stroke, the force on the body in frame and body coordinates (N).

        ``strokes``: sample indices (default top-out, sag and full stroke).
        """
        idx = [0, self.sag_index, self.stroke.size - 1] if strokes is None else list(strokes)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["case", "stroke_mm", "wheel_travel_mm", "joint", "body", "fx_frame_N", "fy_frame_N",
                    "fx_body_N", "fy_body_N", "magnitude_N", "body_angle_deg"])
        for k in idx:
            for j in self.joints:
                for i, b in enumerate(j.bodies):
                    ang = 0.0 if b == "frame" else float(np.degrees(self.angles[k, self.body_names.index(b)]))
                    f, lo = j.force[k, i], j.local[k, i]
                    w.writerow([self.options.case.value, f"{self.stroke[k]:.4f}", f"{self.wheel_travel[k]:.4f}",
                                j.point, b, f"{f[0]:.3f}", f"{f[1]:.3f}", f"{lo[0]:.3f}", f"{lo[1]:.3f}",
                                f"{np.hypot(*f):.3f}", f"{ang:.4f}"])
        return buf.getvalue()

    def write(self, path: str | Path, *, format: str = "json") -> Path:
        """Write the result atomically as ``json``, ``csv`` or ``table``."""
        text = {"json": self.to_json, "csv": self.to_csv, "table": self.to_table}[format]()
        return atomic_write_text(path, text)

    def plot(self, *, axes=None):
        """Force magnitude against wheel travel per joint, and the polar traces; returns the axes."""
        return plot_loads(self, axes=axes)
