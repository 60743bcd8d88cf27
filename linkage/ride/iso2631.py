"""ISO 2631-1:1997 whole-body vibration: frequency weightings Wk, Wd and comfort values.

The weightings are the standard's Annex A transfer functions (``p = j 2 pi f``)::

    band limiting   Hh = 1 / (1 + sqrt2 w1/p + (w1/p)^2)          high pass at f1
                    Hl = 1 / (1 + sqrt2 p/w2 + (p/w2)^2)          low pass at f2
    a-v transition  Ht = (1 + p/w3) / (1 + p/(Q4 w4) + (p/w4)^2)
    upward step     Hs = (1 + p/(Q5 w5) + (p/w5)^2) / (1 + p/(Q6 w6) + (p/w6)^2) * (w5/w6)^2

with (Table A.2)::

    weighting   f1    f2    f3     f4     Q4    f5    Q5    f6    Q6
    Wk          0.4   100   12.5   12.5   0.63  2.37  0.91  3.35  0.91
    Wd          0.4   100   2.0    2.0    0.63  -     -     -     -     (no step)

``W = Hh Hl Ht Hs`` is an analog filter (:func:`weighting_zpk`); the digital
filter used on sampled signals (:func:`weight`) is its bilinear transform as
second-order sections.  Bilinear warping is below 0.2 % in frequency under
20 Hz at 1 kHz sampling and 3 % at the 100 Hz band edge.

Quantities (clause 6): weighted r.m.s. acceleration ``a_w`` (m/s^2), vibration
dose value ``VDV = (int a_w^4 dt)^(1/4)`` (m/s^1.75), crest factor
``max|a_w| / a_w`` (the basic r.m.s. method is adequate up to 9).  The point
vibration total value ``a_v = sqrt(kx^2 awx^2 + ky^2 awy^2 + kz^2 awz^2)``
uses ``k = 1`` for comfort at the seat (clause 8.2).

Comfort wording (Annex C.2.3, overlapping bands as printed)::

    < 0.315 m/s^2      not uncomfortable
    0.315 to 0.63      a little uncomfortable
    0.5 to 1           fairly uncomfortable
    0.8 to 1.6         uncomfortable
    1.25 to 2.5        very uncomfortable
    > 2                extremely uncomfortable

ISO 2631-1 covers the seated body through the seat; the hand-arm path is ISO
5349-1 (weighting Wh).  Handlebar values here apply Wk to the bar's vertical
acceleration as a like-for-like comparison, not as an ISO 5349 assessment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import UsageError
from ..kinematics.kernel import backend

__all__ = ["WeightingParameters", "WEIGHTINGS", "weighting_zpk", "weighting_magnitude", "weighting_sos",
           "weight", "ComfortResult", "evaluate", "comfort_reaction", "vibration_total_value",
           "COMFORT_BANDS"]


@dataclass(frozen=True)
class WeightingParameters:
    """Annex A parameters of one weighting (Hz; ``None`` = stage absent)."""

    name: str
    f1: float
    f2: float
    f3: float | None
    f4: float | None
    q4: float | None
    f5: float | None = None
    q5: float | None = None
    f6: float | None = None
    q6: float | None = None


WEIGHTINGS = {
    "Wk": WeightingParameters("Wk", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": WeightingParameters("Wd", 0.4, 100.0, 2.0, 2.0, 0.63),
}


def _params(name: str) -> WeightingParameters:
    try:
        return WEIGHTINGS[name[0].upper() + name[1:].lower()]
    except (KeyError, IndexError, TypeError):
        raise UsageError(f"unknown ISO 2631 weighting {name!r} (use Wk or Wd)") from None


def weighting_zpk(name: str):
    """Analog weighting as ``scipy.signal.ZerosPolesGain`` (s-plane, rad/s)."""
    from scipy import signal

    p = _params(name)
    w = lambda f: 2 * math.pi * f
    num = np.poly1d([1.0])
    den = np.poly1d([1.0])
    w1, w2 = w(p.f1), w(p.f2)
    # high pass: p^2 / (p^2 + sqrt2 w1 p + w1^2)
    num *= np.poly1d([1.0, 0.0, 0.0])
    den *= np.poly1d([1.0, math.sqrt(2) * w1, w1**2])
    # low pass: w2^2 / (p^2 + sqrt2 w2 p + w2^2)
    num *= np.poly1d([w2**2])
    den *= np.poly1d([1.0, math.sqrt(2) * w2, w2**2])
    if p.f3 is not None:
        w3, w4 = w(p.f3), w(p.f4)
        # (1 + p/w3) / (1 + p/(Q4 w4) + p^2/w4^2) = (w4^2/w3) (p + w3) / (p^2 + w4/Q4 p + w4^2)
        num *= np.poly1d([w4**2 / w3, w4**2])
        den *= np.poly1d([1.0, w4 / p.q4, w4**2])
    if p.f5 is not None:
        w5, w6 = w(p.f5), w(p.f6)
        # (1 + p/(Q5 w5) + p^2/w5^2) / (1 + p/(Q6 w6) + p^2/w6^2) * (w5/w6)^2
        #   = (p^2 + w5/Q5 p + w5^2) / (p^2 + w6/Q6 p + w6^2)
        num *= np.poly1d([1.0, w5 / p.q5, w5**2])
        den *= np.poly1d([1.0, w6 / p.q6, w6**2])
    return signal.TransferFunction(num.coeffs, den.coeffs).to_zpk()


def _analog_sections(name: str) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """The weighting's Annex A stages as analog biquads ``(b2, b1, b0), (a2, a1, a0)`` in ``p`` (rad/s)."""
    p = _params(name)
    w = lambda f: 2 * math.pi * f
    w1, w2 = w(p.f1), w(p.f2)
    sections = [((1.0, 0.0, 0.0), (1.0, math.sqrt(2) * w1, w1**2)),    # high pass
                ((0.0, 0.0, w2**2), (1.0, math.sqrt(2) * w2, w2**2))]  # low pass
    if p.f3 is not None:
        w3, w4 = w(p.f3), w(p.f4)
        sections.append(((0.0, w4**2 / w3, w4**2), (1.0, w4 / p.q4, w4**2)))
    if p.f5 is not None:
        w5, w6 = w(p.f5), w(p.f6)
        sections.append(((1.0, w5 / p.q5, w5**2), (1.0, w6 / p.q6, w6**2)))
    return sections


def weighting_magnitude(name: str, f) -> np.ndarray:
    """``|W(j 2 pi f)|`` of the analog weighting at ``f`` (Hz); same shape as ``f``."""
    f = np.asarray(f, dtype=float)
    jw = 2j * np.pi * f
    out = np.ones(f.shape)
    for b, a in _analog_sections(name):
        out = out * np.abs(np.polyval(b, jw)) / np.abs(np.polyval(a, jw))
    return out


def weighting_sos(name: str, fs: float) -> np.ndarray:
    """Digital weighting filter as second-order sections ``[b0, b1, b2, 1, a1, a2]``, shape (n, 6).

    Each Annex A stage is bilinear-transformed on its own (``p = 2 fs (z - 1)
    / (z + 1)``), so the sections are the standard's stages and the cascade is
    the bilinear transform of ``W``.
    """
    if not fs > 2 * _params(name).f2:
        raise UsageError(f"sampling rate {fs:g} Hz is too low for ISO 2631 weighting (needs > 200 Hz)")
    K = 2.0 * fs
    rows = []
    for b, a in _analog_sections(name):
        def z_coeffs(c):
            c2, c1, c0 = c[0] * K * K, c[1] * K, c[2]
            return np.array([c2 + c1 + c0, 2.0 * (c0 - c2), c2 - c1 + c0])
        B, A = z_coeffs(b), z_coeffs(a)
        rows.append(np.concatenate([B / A[0], A / A[0]]))
    return np.array(rows)


def weight(acceleration, fs: float, name: str = "Wk") -> np.ndarray:
    """Frequency-weighted acceleration, same shape as ``acceleration`` (filtered along the last axis).

    The cascade runs in direct form II transposed from rest; compiled with
    numba when ``LINKAGE_KERNEL=numba``, else a plain loop.
    """
    sos = weighting_sos(name, fs)
    x = np.asarray(acceleration, dtype=float)
    flat = np.ascontiguousarray(x.reshape(-1, x.shape[-1]) if x.ndim else x.reshape(1, 1))
    if backend() == "numba":
        from ._fast import sosfilt

        out = sosfilt(sos, flat)
    else:
        out = np.array([_sosfilt_row(sos.tolist(), row) for row in flat])
    return out.reshape(x.shape)


def _sosfilt_row(sos, row: np.ndarray) -> list:
    """One signal through the sections (direct form II transposed, zero initial state)."""
    out = row.tolist()
    for b0, b1, b2, _, a1, a2 in sos:
        z0 = z1 = 0.0
        for n, x in enumerate(out):
            y = b0 * x + z0
            z0 = b1 * x - a1 * y + z1
            z1 = b2 * x - a2 * y
            out[n] = y
    return out


#: (lower, upper, wording) from Annex C.2.3; bands overlap as in the standard.
COMFORT_BANDS = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)


def comfort_reaction(av: float) -> str:
    """The standard's wording for ``av`` (m/s^2); overlaps give "x to y"."""
    if not math.isfinite(av) or av < 0:
        raise UsageError(f"weighted acceleration must be a non-negative number, not {av!r}")
    hits = [label for lo, hi, label in COMFORT_BANDS if lo <= av < hi or (lo == 0.0 and av == 0.0)]
    return hits[0] if len(hits) == 1 else f"{hits[0]} to {hits[-1]}"


@dataclass(frozen=True)
class ComfortResult:
    """ISO 2631-1 values of one acceleration signal.

    Attributes
    ----------
    weighting : str
    av : float
        Weighted r.m.s. acceleration (m/s^2).
    vdv : float
        Vibration dose value (m/s^1.75).
    crest_factor : float
    peak : float
        Largest ``|a_w|`` (m/s^2).
    rms : float
        Unweighted r.m.s. (m/s^2).
    duration : float
        Seconds evaluated (after ``discard``).
    comfort : str
        Annex C wording for ``av``.
    weighted : ndarray, shape (N,)
        The weighted signal over the evaluated part.
    """

    weighting: str
    av: float
    vdv: float
    crest_factor: float
    peak: float
    rms: float
    duration: float
    comfort: str
    weighted: np.ndarray

    def as_dict(self) -> dict:
        """The scalar results by name (no time series)."""
        return {"weighting": self.weighting, "av": self.av, "vdv": self.vdv, "crest_factor": self.crest_factor,
                "peak": self.peak, "rms": self.rms, "duration": self.duration, "comfort": self.comfort}


def evaluate(acceleration, fs: float, *, weighting: str = "Wk", discard: float = 0.0) -> ComfortResult:
    """Weight ``acceleration`` (m/s^2, shape (N,)) sampled at ``fs`` Hz and compute av, VDV, crest factor.

    ``discard`` seconds at the start are filtered but not evaluated (filter
    and model transients).
    """
    a = np.asarray(acceleration, dtype=float)
    if a.ndim != 1 or a.size < 2:
        raise UsageError("acceleration must be a 1-D signal of at least two samples")
    aw = weight(a, fs, weighting)
    start = int(round(discard * fs))
    if start >= a.size - 1:
        raise UsageError(f"discarding {discard:g} s leaves nothing of a {a.size / fs:g} s signal")
    aw, a = aw[start:], a[start:]
    dt = 1.0 / fs
    av = float(np.sqrt(np.mean(aw**2)))
    vdv = float((np.sum(aw**4) * dt) ** 0.25)
    peak = float(np.max(np.abs(aw)))
    return ComfortResult(_params(weighting).name, av, vdv, peak / av if av > 0 else 0.0, peak,
                         float(np.sqrt(np.mean(a**2))), a.size * dt, comfort_reaction(av), aw)


def vibration_total_value(*values: float, k=None) -> float:
    """``sqrt(sum (k_i a_i)^2)``; ``k`` defaults to 1 for every axis (comfort, seated)."""
    k = np.ones(len(values)) if k is None else np.asarray(k, dtype=float)
    return float(np.sqrt(np.sum((k * np.asarray(values, dtype=float)) ** 2)))
