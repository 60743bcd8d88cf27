"""Designs that assemble but are no rear suspension are refused, each with one line naming what is wrong."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import bikes
import linkage
import linkage.cli
from linkage import examples, sanity
from linkage.bike import Bike
from linkage.errors import ImplausibleError, LinkageWarning


def _cli(capsys, tmp_path, data):
    path = tmp_path / "bike.toml"
    path.write_text(bikes.to_toml(data))
    status = linkage.cli.main(["analyze", str(path), "--steps", "11"])
    out, err = capsys.readouterr()
    return status, out, err, path


CASES = {
    # fixture: (words the message must hold, the point or body it must name)
    "rigid_axle": ("does not move over the stroke", "'rear_axle'"),
    "zero_length_rocker": ("does not move over the stroke", "'seatstay'"),
    "inverted_shock": ("wheel travel goes down as the shock compresses", "'swingarm'"),
    "front_behind": ("is not ahead of the rear axle", "'front_axle'"),
    "wheels_overlap": ("the wheels overlap", "'front_axle'"),
    "mass_underground": ("at or below the ground", "[mass] centre"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_each_implausible_design_is_one_named_line(capsys, tmp_path, name):
    words, named = CASES[name]
    status, out, err, path = _cli(capsys, tmp_path, bikes.data(name))
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"linkage: error: {path}: ")
    assert words in err and named in err


def test_the_refused_designs_really_are_what_the_message_says():
    """Independent evidence for each refusal, from the drawing or a brute-force closure."""
    d = bikes.data("front_behind")
    assert d["points"]["front_axle"][0] < d["points"]["rear_axle"][0]
    d = bikes.data("wheels_overlap")
    gap = np.hypot(*np.subtract(d["points"]["front_axle"], d["points"]["rear_axle"]))
    assert gap < d["wheels"]["rear_radius"] + d["wheels"]["front_radius"]
    d = bikes.data("mass_underground")
    assert d["mass"]["centre"][1] < d["points"]["rear_axle"][1] - d["wheels"]["rear_radius"]
    # the motion cases: an independent closure, the shock 10 mm in, shows how the axle moves
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("linkage.kinematics.solver.check_motion", lambda *a, **k: None)
        for name, expect in (("rigid_axle", "still"), ("zero_length_rocker", "still"), ("inverted_shock", "down")):
            bike = bikes.bike(name)
            k = bike.index("rear_axle")
            pos = bikes.brute_force(bike, np.array([0.0, 10.0]), step=0.5)
            dy = pos[1, k, 1] - pos[0, k, 1]
            if expect == "still":
                assert abs(dy) < 0.05 * 10.0
            else:
                assert dy < -1.0


def test_a_real_bike_is_not_refused_nor_warned():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in examples.names():
            linkage.analyze(examples.load(name), steps=21)
        for name in bikes.GOOD:
            linkage.solve(bikes.bike(name))


def test_bottom_out_near_a_toggle_warns_with_the_leverage_ratio(capsys, tmp_path):
    data = bikes.near_toggle(0.1)
    bike = Bike.from_dict(data)
    with pytest.warns(LinkageWarning, match=r"bottom-out .* near a toggle: the leverage ratio reaches") as rec:
        sol = linkage.solve(bike, steps=101)
    # the leverage ratio it names is d axle_y / ds at bottom-out: a one-sided second-order difference of positions
    full = bike.shock.stroke
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("linkage.kinematics.solver.check_motion", lambda *a, **kw: None)
        h = 1e-4
        y = linkage.solve(bike, [full - 2 * h, full - h, full])["rear_axle"][:, 1]
    lr_end = (3 * y[2] - 4 * y[1] + y[0]) / (2 * h)
    assert sol.velocity("rear_axle")[-1, 1] == pytest.approx(lr_end, rel=1e-3)
    assert f"{lr_end:.3g}" in str(rec[0].message)
    assert lr_end > sanity.TOGGLE_WARN_RATIO * 2.5
    # the command line prints it as one warning line and still succeeds
    status, out, err, path = _cli(capsys, tmp_path, data)
    assert status == 0 and out
    assert err.count("\n") == 1 and err.startswith(f"linkage: warning: {path}: bottom-out")


@pytest.mark.parametrize("margin", [1e-2, 1e-6])
def test_bottom_out_at_a_toggle_is_refused(capsys, tmp_path, margin):
    status, out, err, path = _cli(capsys, tmp_path, bikes.near_toggle(margin))
    assert status == 2 and err.count("\n") == 1
    assert "leverage ratio of 'seatstay' reaches" in err and "above 50" in err


def test_motion_check_is_pure_and_reads_its_arrays():
    bike = bikes.bike("single_pivot")
    s = np.linspace(0.0, 50.0, 11)
    y = 3.0 * s
    sanity.check_motion(bike, s, y, np.full(11, 3.0))  # a plain 3:1 bike
    with pytest.raises(ImplausibleError, match="does not move"):
        sanity.check_motion(bike, s, 0 * s, np.zeros(11))
    with pytest.raises(ImplausibleError, match="goes down"):
        sanity.check_motion(bike, s, y, np.r_[np.full(10, 3.0), -0.1])
    with pytest.raises(ImplausibleError, match="no defined motion"):
        sanity.check_motion(bike, s, y, np.r_[np.full(10, 3.0), np.nan])
    with pytest.warns(LinkageWarning, match="top-out"):
        sanity.check_motion(bike, s, y, np.r_[0.5, np.full(10, 3.0)])
