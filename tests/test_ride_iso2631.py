"""ISO 2631-1 weightings and comfort values (linkage.ride.iso2631)."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from linkage.errors import UsageError
from linkage.ride.iso2631 import comfort_reaction, evaluate, weight, weighting_magnitude

TABLE = Path(__file__).parent / "data" / "iso2631_1_weightings.csv"


def table():
    with open(TABLE) as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    return rows


@pytest.mark.parametrize("name, column", [("Wk", "wk_x1000"), ("Wd", "wd_x1000")])
def test_analog_weightings_match_the_standards_table(name, column):
    rows = table()
    f = np.array([float(r["frequency_hz"]) for r in rows])
    tab = np.array([float(r[column]) for r in rows]) / 1000
    ours = weighting_magnitude(name, f)
    flagged = np.array([name == "Wd" and r["note"] == "misprint?" for r in rows])
    np.testing.assert_allclose(ours[~flagged], tab[~flagged], rtol=0.005)
    if flagged.any():
        # Wd at 10 Hz: the printed 212 is 5 % above the Annex A formula's 202
        assert ours[flagged][0] == pytest.approx(0.2017, abs=5e-4)


@pytest.mark.parametrize("name, column", [("Wk", "wk_x1000"), ("Wd", "wd_x1000")])
def test_digital_filter_gain_on_sines_matches_the_table(name, column):
    """r.m.s. of a filtered sine over its r.m.s., at 1 kHz sampling, up to 31.5 Hz."""
    fs = 1000.0
    for r in table():
        f = float(r["frequency_hz"])
        if f < 0.5 or f > 31.5 or (name == "Wd" and r["note"]):
            continue
        n_settle = int(fs * max(8.0, 8 / f))
        t = np.arange(n_settle + int(fs * max(4.0, 20 / f))) / fs
        x = np.sin(2 * np.pi * f * t)
        y = weight(x, fs, name)[n_settle:]
        periods = int(len(y) * f / fs)
        y = y[: int(periods * fs / f)]
        gain = np.sqrt(np.mean(y**2)) / math.sqrt(0.5)
        assert gain == pytest.approx(float(r[column]) / 1000, rel=0.02), f


@settings(max_examples=20, deadline=None)
@given(amp=st.floats(0.05, 5.0), f=st.sampled_from([4.0, 5.0, 6.3, 8.0]))
def test_av_vdv_crest_of_a_sine(amp, f):
    """Steady sine of amplitude A through Wk: a_w = |W| A / sqrt2, VDV = |W| A (3T/8)^(1/4), crest sqrt2."""
    fs = 1000.0
    t = np.arange(int(14 * fs)) / fs
    res = evaluate(amp * np.sin(2 * np.pi * f * t), fs, weighting="Wk", discard=6.0)
    w = float(weighting_magnitude("Wk", f))
    T = res.duration
    assert res.av == pytest.approx(w * amp / math.sqrt(2), rel=0.01)
    assert res.vdv == pytest.approx(w * amp * (3 * T / 8) ** 0.25, rel=0.01)
    assert res.crest_factor == pytest.approx(math.sqrt(2), rel=0.01)
    assert res.rms == pytest.approx(amp / math.sqrt(2), rel=0.01)


@pytest.mark.parametrize("av, words", [
    (0.1, "not uncomfortable"), (0.4, "a little uncomfortable"),
    (0.55, "a little uncomfortable to fairly uncomfortable"), (0.7, "fairly uncomfortable"),
    (0.9, "fairly uncomfortable to uncomfortable"), (1.1, "uncomfortable"),
    (1.3, "uncomfortable to very uncomfortable"), (2.2, "very uncomfortable to extremely uncomfortable"),
    (3.0, "extremely uncomfortable"),
])
def test_comfort_wording(av, words):
    assert comfort_reaction(av) == words


def test_bad_weighting_name():
    with pytest.raises(UsageError, match="unknown ISO 2631 weighting 'Wz'"):
        weighting_magnitude("Wz", 1.0)
