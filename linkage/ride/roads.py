"""Road profiles and the wheel inputs they give at a speed.

Road heights are in mm along the road position ``x`` in mm (the user's
units), converted to SI (m, m/s) in :class:`RoadInput` for the dynamics.  The
front wheel is at ``x = speed * t``; the rear wheel, one wheelbase behind at
``x - wheelbase``, sees the same profile delayed by ``wheelbase / speed``
(a sine road is already under both wheels at ``t = 0``; a bump starts
``start`` mm ahead of the front wheel; an ISO 8608 profile starts under the
rear wheel).

ISO 8608
--------
Displacement PSD ``Gd(n) = Gd(n0) (n / n0)^-2`` with ``n0 = 0.1 cycle/m`` and
the class geometric means ``Gd(n0) = 16e-6 * 4^i m^3`` (A: i = 0 ... E: 4;
also F, G).  A profile is a sum of cosines at ``n_k = k dn`` with amplitudes
``sqrt(2 Gd(n_k) dn)`` and uniformly random phases from ``seed`` (computed by
an inverse FFT), so its one-sided PSD is ``Gd`` in expectation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import UsageError

__all__ = ["SineRoad", "BumpRoad", "ISO8608Road", "RoadInput", "road_input", "parse_road",
           "ISO8608_CLASSES", "iso8608_psd"]

#: Geometric-mean ``Gd(n0)`` (m^3) of each ISO 8608 class at ``n0 = 0.1 cycle/m``.
ISO8608_CLASSES = {c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFG")}
N0 = 0.1


def iso8608_psd(road_class: str, n) -> np.ndarray:
    """``Gd(n)`` (m^3) of a class's geometric mean at spatial frequency ``n`` (cycle/m)."""
    return ISO8608_CLASSES[_class(road_class)] * (np.asarray(n, dtype=float) / N0) ** -2.0


def _class(road_class: str) -> str:
    c = str(road_class).strip().upper()
    if c not in ISO8608_CLASSES:
        raise UsageError(f"unknown ISO 8608 road class {road_class!r} (use A to G)")
    return c


#: Largest road feature (mm): heights and amplitudes up to 1 m, lengths up to 1 km.
MAX_ROAD_HEIGHT, MAX_ROAD_LENGTH = 1000.0, 1e6


def _positive(name: str, value: float, unit: str, most: float = math.inf) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise UsageError(f"{name} must be positive, not {value:g} {unit}")
    if value > most:
        raise UsageError(f"{name} must be at most {most:g} {unit}, not {value:g}")
    return value


@dataclass(frozen=True)
class SineRoad:
    """``h(x) = amplitude sin(2 pi x / wavelength)`` (mm).

    The road of Bu et al. (2010) (see :mod:`linkage.ride.response_surface` for the
    reference) is ``SineRoad(amplitude=25, wavelength=500)``.
    """

    amplitude: float
    wavelength: float

    def __post_init__(self):
        _positive("sine amplitude", self.amplitude, "mm", MAX_ROAD_HEIGHT)
        _positive("sine wavelength", self.wavelength, "mm", MAX_ROAD_LENGTH)

    def elevation(self, x) -> np.ndarray:
        """Road height (mm) at ``x`` (mm)."""
        return self.amplitude * np.sin(2 * np.pi * np.asarray(x, dtype=float) / self.wavelength)

    def slope(self, x) -> np.ndarray:
        """Road slope ``dh/dx`` at ``x`` (mm/mm)."""
        k = 2 * np.pi / self.wavelength
        return self.amplitude * k * np.cos(k * np.asarray(x, dtype=float))

    def frequency(self, speed: float) -> float:
        """Excitation frequency (Hz) at ``speed`` (m/s)."""
        return speed * 1000.0 / self.wavelength

    def describe(self) -> str:
        """The road as a short phrase."""
        return f"sine, amplitude {self.amplitude:g} mm, wavelength {self.wavelength:g} mm"


@dataclass(frozen=True)
class BumpRoad:
    """A single ``(1 - cos)`` bump of ``height`` over ``length`` mm, starting at ``start`` mm.

    A negative height is a dip.
    """

    height: float
    length: float
    start: float = 1000.0

    def __post_init__(self):
        if not math.isfinite(self.height) or self.height == 0 or abs(self.height) > MAX_ROAD_HEIGHT:
            raise UsageError(f"bump height must be non-zero and at most {MAX_ROAD_HEIGHT:g} mm, "
                             f"not {self.height:g} mm")
        _positive("bump length", self.length, "mm", MAX_ROAD_LENGTH)
        if not math.isfinite(self.start) or abs(self.start) > MAX_ROAD_LENGTH:
            raise UsageError(f"bump start must be within {MAX_ROAD_LENGTH:g} mm, not {self.start:g} mm")

    def elevation(self, x) -> np.ndarray:
        """Road height (mm) at ``x`` (mm)."""
        xi = (np.asarray(x, dtype=float) - self.start) / self.length
        inside = (xi >= 0) & (xi <= 1)
        return np.where(inside, 0.5 * self.height * (1 - np.cos(2 * np.pi * xi)), 0.0)

    def slope(self, x) -> np.ndarray:
        """Road slope ``dh/dx`` at ``x`` (mm/mm)."""
        xi = (np.asarray(x, dtype=float) - self.start) / self.length
        inside = (xi >= 0) & (xi <= 1)
        return np.where(inside, 0.5 * self.height * 2 * np.pi / self.length * np.sin(2 * np.pi * xi), 0.0)

    def describe(self) -> str:
        """The road as a short phrase."""
        return f"bump, height {self.height:g} mm, length {self.length:g} mm"


@dataclass(frozen=True)
class ISO8608Road:
    """A random road of an ISO 8608 class.

    Attributes
    ----------
    road_class : str
        "A" (very good) to "E" (very poor); "F", "G" accepted.
    seed : int
        Random seed; equal seeds give equal profiles.
    n_min, n_max : float
        Spatial-frequency band (cycle/m) of the generated content.
    """

    road_class: str
    seed: int = 0
    n_min: float = 0.01
    n_max: float = 10.0

    def __post_init__(self):
        object.__setattr__(self, "road_class", _class(self.road_class))
        if not 0 < self.n_min < self.n_max:
            raise UsageError(f"ISO 8608 band must satisfy 0 < n_min < n_max, not {self.n_min:g}, {self.n_max:g}")

    @property
    def gd0(self) -> float:
        """``Gd(n0)`` (m^3)."""
        return ISO8608_CLASSES[self.road_class]

    def psd(self, n) -> np.ndarray:
        """Displacement PSD ``Gd(n)`` (m^3) at spatial frequencies ``n`` (cycles/m)."""
        return iso8608_psd(self.road_class, n)

    def profile(self, length: float, *, dx: float | None = None):
        """Heights (mm) on a uniform grid over ``length`` mm.

        Returns
        -------
        x, h : ndarray, shape (N,)
            Positions and heights (mm).  The grid spacing is at most
            ``1 / (4 n_max)`` so the band is resolved.
        """
        length_m = _positive("road length", length, "mm") / 1000.0
        dx_m = (dx / 1000.0) if dx else 1.0 / (4.0 * self.n_max)
        # period >= length and >= 1/n_min so the lowest band is represented
        period = max(length_m, 1.0 / self.n_min)
        n_pts = int(2 ** math.ceil(math.log2(period / dx_m)))
        dx_m = period / n_pts
        dn = 1.0 / period
        n = np.arange(n_pts // 2 + 1) * dn
        band = (n >= self.n_min) & (n <= self.n_max)
        amp = np.zeros_like(n)
        amp[band] = np.sqrt(2.0 * self.psd(n[band]) * dn)
        rng = np.random.default_rng(self.seed)
        phase = rng.uniform(0.0, 2 * np.pi, n.size)
        spec = amp * np.exp(1j * phase) * (n_pts / 2.0)
        h = np.fft.irfft(spec, n_pts)
        x = np.arange(n_pts) * dx_m
        keep = x <= length_m + dx_m
        return x[keep] * 1000.0, h[keep] * 1000.0

    def describe(self) -> str:
        """The road as a short phrase."""
        return f"ISO 8608 class {self.road_class} (Gd(n0) = {self.gd0 * 1e6:g}e-6 m^3, seed {self.seed})"


@dataclass(frozen=True)
class RoadInput:
    """Road heights under each tyre in time (SI).

    Attributes
    ----------
    t : ndarray, shape (N,)
        s, uniform.
    u : ndarray, shape (N, 2)
        Road height under the front and rear tyre (m).
    du : ndarray, shape (N, 2)
        Their time derivatives (m/s).
    speed : float
        m/s.
    wheelbase : float
        mm.
    description : str
    kind : str
        "sine", "bump" or "iso8608".
    harmonic : tuple or None
        For a sine road ``(omega, uc)``: ``u = Re(uc e^{i omega t})`` with
        ``omega`` in rad/s and ``uc`` complex, shape (2,), in m.
    """

    t: np.ndarray
    u: np.ndarray
    du: np.ndarray
    speed: float
    wheelbase: float
    description: str
    harmonic: tuple | None = None
    kind: str = "sine"

    @property
    def fs(self) -> float:
        """Sample rate (Hz)."""
        return 1.0 / (self.t[1] - self.t[0])

    @property
    def delay(self) -> float:
        """Rear-wheel delay ``wheelbase / speed`` (s)."""
        return self.wheelbase / 1000.0 / self.speed

    def values(self):
        """``(N, 4)`` array ``[u_front, u_rear, du_front, du_rear]``."""
        return np.hstack([self.u, self.du])


def road_input(road, *, speed: float, wheelbase: float, duration: float, fs: float = 1000.0) -> RoadInput:
    """Sample a road's wheel inputs.

    Parameters
    ----------
    road : SineRoad, BumpRoad or ISO8608Road
    speed : float
        m/s (> 0).
    wheelbase : float
        mm (> 0).
    duration : float
        s (> 0).
    fs : float, keyword-only
        Sampling rate (Hz).
    """
    speed = _positive("speed", speed, "m/s")
    wheelbase = _positive("wheelbase", wheelbase, "mm")
    duration = _positive("duration", duration, "s")
    fs = _positive("sampling rate", fs, "Hz")
    n = int(round(duration * fs)) + 1
    t = np.arange(n) / fs
    xf = speed * 1000.0 * t  # front wheel; the rear is one wheelbase behind
    xr = xf - wheelbase
    if isinstance(road, ISO8608Road):
        xg, hg = road.profile(xf[-1] + wheelbase + 1.0, dx=min(speed * 1000.0 / fs, 250.0 / road.n_max))
        xg = xg - wheelbase
        dh = np.gradient(hg, xg)
        hf, hr = np.interp(xf, xg, hg), np.interp(xr, xg, hg)
        sf, sr = np.interp(xf, xg, dh), np.interp(xr, xg, dh)
    else:
        hf, hr = road.elevation(xf), road.elevation(xr)
        sf, sr = road.slope(xf), road.slope(xr)
    u = np.column_stack([hf, hr]) / 1000.0
    du = np.column_stack([sf, sr]) * speed  # mm/mm * m/s
    harmonic = None
    if isinstance(road, SineRoad):
        k = 2 * np.pi / road.wavelength  # rad/mm
        amp = road.amplitude / 1000.0
        harmonic = (k * speed * 1000.0, np.array([-1j * amp, -1j * amp * np.exp(-1j * k * wheelbase)]))
    kind = {SineRoad: "sine", BumpRoad: "bump", ISO8608Road: "iso8608"}[type(road)]
    return RoadInput(t, u, du, speed, wheelbase, road.describe(), harmonic, kind)


def parse_road(spec: str):
    """A road from a command-line spec.

    ``sine:amplitude=25,wavelength=500`` (mm), ``bump:height=50,length=300[,start=1000]``
    (mm), ``iso8608:C`` or ``iso8608:C,seed=3``.
    """
    kind, _, rest = str(spec).partition(":")
    kind = kind.strip().lower()
    items = [p for p in rest.split(",") if p.strip()]
    if kind == "iso8608":
        if not items or "=" in items[0]:
            raise UsageError(f"road {spec!r}: give a class, as in iso8608:C")
        opts = _options(spec, items[1:], {"seed"})
        seed = opts.get("seed", 0.0)
        if not (seed >= 0 and seed == int(seed) and seed < 2.0 ** 63):
            raise UsageError(f"road {spec!r}: seed must be a whole number from 0 to 2**63 - 1, not {seed:g}")
        return ISO8608Road(items[0], seed=int(seed))
    if kind == "sine":
        opts = _options(spec, items, {"amplitude", "wavelength"})
        return SineRoad(amplitude=opts.get("amplitude", 25.0), wavelength=opts.get("wavelength", 500.0))
    if kind == "bump":
        opts = _options(spec, items, {"height", "length", "start"})
        return BumpRoad(height=opts.get("height", 50.0), length=opts.get("length", 300.0),
                        start=opts.get("start", 1000.0))
    raise UsageError(f"unknown road {kind!r} in {spec!r} (use sine:..., bump:... or iso8608:CLASS)")


def _options(spec, items, allowed):
    out = {}
    for item in items:
        key, eq, value = item.partition("=")
        key = key.strip().lower()
        if not eq or key not in allowed:
            raise UsageError(f"road {spec!r}: unknown option {item.strip()!r} (allowed: {', '.join(sorted(allowed))})")
        try:
            out[key] = float(value)
        except ValueError:
            raise UsageError(f"road {spec!r}: {key} must be a number, not {value.strip()!r}") from None
        if not math.isfinite(out[key]):
            raise UsageError(f"road {spec!r}: {key} must be finite, not {value.strip()!r}")
    return out
