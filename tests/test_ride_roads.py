"""Road inputs (linkage.ride.roads)."""

import numpy as np
import pytest
from scipy import signal

from linkage.errors import UsageError
from linkage.ride.roads import (ISO8608_CLASSES, BumpRoad, ISO8608Road, SineRoad, iso8608_psd, parse_road,
                                road_input)


@pytest.mark.parametrize("cls", list("ABCDE"))
def test_iso8608_psd_matches_its_class(cls):
    road = ISO8608Road(cls, seed=7)
    x, h = road.profile(3_000_000.0)  # 3 km
    dx = (x[1] - x[0]) / 1000.0
    n, P = signal.welch(h / 1000.0, fs=1.0 / dx, nperseg=2**13)
    band = (n >= 0.05) & (n <= 5.0)
    ratio = P[band] / iso8608_psd(cls, n[band])
    # the mean over the band within 10 %, every octave's mean within a factor 1.5
    assert np.exp(np.mean(np.log(ratio))) == pytest.approx(1.0, rel=0.1)
    for lo in (0.05, 0.1, 0.2, 0.4, 0.8, 1.6, 2.5):
        sel = (n[band] >= lo) & (n[band] < 2 * lo)
        assert 1 / 1.5 < np.mean(ratio[sel]) < 1.5
    # the class's Gd(n0) is 4x the previous class's, from 16e-6 m^3 for A
    assert ISO8608_CLASSES[cls] == pytest.approx(16e-6 * 4 ** "ABCDE".index(cls))


def test_iso8608_seed_repeatable_and_distinct():
    a = ISO8608Road("C", seed=3).profile(50_000.0)[1]
    b = ISO8608Road("C", seed=3).profile(50_000.0)[1]
    c = ISO8608Road("C", seed=4).profile(50_000.0)[1]
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_rear_wheel_sees_front_input_delayed_by_wheelbase_over_speed():
    for road in (SineRoad(20, 700), BumpRoad(40, 300, 500), ISO8608Road("B", seed=1)):
        ri = road_input(road, speed=4.0, wheelbase=1200.0, duration=3.0, fs=1000.0)
        lag = int(round(1.2 / 4.0 * 1000))
        np.testing.assert_allclose(ri.u[lag:, 1], ri.u[:-lag, 0], atol=1e-4 * np.abs(ri.u).max())
        # du is the time derivative of u
        np.testing.assert_allclose(np.gradient(ri.u[:, 0], ri.t)[5:-5], ri.du[5:-5, 0],
                                   atol=0.05 * np.abs(ri.du).max())


def test_sine_frequency_and_harmonic():
    road = SineRoad(25, 500)
    assert road.frequency(1.78) == pytest.approx(3.56)
    ri = road_input(road, speed=1.78, wheelbase=1100, duration=1, fs=500)
    w, uc = ri.harmonic
    np.testing.assert_allclose((uc[None, :] * np.exp(1j * w * ri.t[:, None])).real, ri.u, atol=1e-12)


@pytest.mark.parametrize("spec, message", [
    ("iso8608:Z", "unknown ISO 8608 road class 'Z'"),
    ("gravel:3", "unknown road 'gravel'"),
    ("sine:amplitude=x", "amplitude must be a number"),
    ("sine:amp=3", "unknown option 'amp=3'"),
    ("sine:amplitude=-2", "sine amplitude must be positive"),
])
def test_bad_road_specs(spec, message):
    with pytest.raises(UsageError, match=message):
        parse_road(spec)


def test_zero_speed_is_a_usage_error():
    with pytest.raises(UsageError, match="speed must be positive, not 0 m/s"):
        road_input(SineRoad(25, 500), speed=0.0, wheelbase=1200, duration=1)


def test_parse_road_values():
    assert parse_road("sine:amplitude=25,wavelength=500") == SineRoad(25.0, 500.0)
    assert parse_road("iso8608:c,seed=5") == ISO8608Road("C", seed=5)
    assert parse_road("bump:height=50,length=200") == BumpRoad(50.0, 200.0)
