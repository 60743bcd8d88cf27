"""The adapter from a bike to the ride model (linkage.ride.setup.from_bike), on the bundled examples."""

import numpy as np
import pytest

import linkage
from linkage.errors import BikeFileError, UsageError
from linkage.ride import AirSpec, from_bike, ride
from linkage.ride.roads import SineRoad


@pytest.fixture(scope="module", params=["single_pivot", "horst"])
def setup(request):
    return from_bike(linkage.examples.load(request.param), rider_mass=80)


def test_sag_reached_and_loads_consistent(setup):
    s = setup.sizing
    # shock force at sag over LR at sag equals the rear sprung load
    assert s.shock_force / s.leverage_ratio == pytest.approx(setup.split.rear_sprung_load, rel=1e-9)
    # the nonlinear suspension carries that load exactly at the sag travel
    assert setup.suspension.travel_at_force(setup.split.rear_sprung_load) == pytest.approx(s.sag_travel, abs=0.05)
    assert setup.split.total_mass == pytest.approx(80 + setup.parameters.bike_mass)
    assert setup.damper.shock_damping == pytest.approx(setup.damper.wheel_damping * s.leverage_ratio**2)


def test_leverage_curve_comes_from_analyze(setup):
    bike = linkage.examples.load("single_pivot" if "pivot" in setup.name.lower() else "horst")
    a = linkage.analyze(bike)
    np.testing.assert_allclose(setup.curve.leverage_ratio, a.curves.leverage_ratio)
    assert setup.sizing.leverage_ratio == pytest.approx(a.at_sag["leverage_ratio"], rel=2e-3)


def test_ride_section_overrides(tmp_path):
    src = linkage.examples.path("single_pivot").read_text()
    f = tmp_path / "bike.toml"
    f.write_text(src + "\n[ride]\nrider_mass = 90\nfork_stiffness = 12000\nsag = 0.25\nsaddle_x = -150.0\n")
    s = from_bike(linkage.load_bike(f))
    assert s.parameters.rider_mass == 90
    assert s.parameters.fork_stiffness == 12000
    assert s.sizing.sag == 0.25
    assert s.geometry.saddle_x == -150.0
    f.write_text(src + "\n[ride]\nrider_mas = 90\n")
    with pytest.raises(BikeFileError, match=r"unknown key 'rider_mas' in \[ride\] \(did you mean 'rider_mass'\?\)"):
        linkage.load_bike(f)  # refused when the file is read
    f.write_text(src + "\n[ride]\nfront_unsprung_mass = -3\n")
    with pytest.raises(BikeFileError, match=r"\[ride\] front_unsprung_mass must be positive, not -3"):
        linkage.load_bike(f)
    with pytest.raises(UsageError, match="front_unsprung_mass must be positive, not -3"):
        from_bike(linkage.examples.load("single_pivot"), front_unsprung_mass=-3)


def test_air_spring_setup():
    s = from_bike(linkage.examples.load("horst"), rider_mass=75, air=AirSpec(volume=250, piston_diameter=32))
    assert s.sizing.kind == "air"
    assert s.sizing.spring.force(s.sizing.sag_stroke) == pytest.approx(s.sizing.shock_force)
    assert 2 < s.sizing.spring.pressure_bar < 40


def test_ride_end_to_end(setup):
    r = ride(setup, SineRoad(25, 500), speed=1.78, duration=4.0)
    d = r.to_dict()
    assert len(d["natural_frequencies_Hz"]) == 5
    assert d["comfort"]["saddle"]["vertical"]["av"] > 0
    assert r.excitation_frequency == pytest.approx(3.56)
    assert "ISO 2631-1" in r.to_table()
