"""Where an error points: the exact failing stroke and the line of a later [[links]] entry."""

from __future__ import annotations

import numpy as np
import pytest

import bikes
import linkage
import linkage.cli
from linkage.errors import AssemblyError, ImplausibleError


def _failure(stroke):
    with pytest.raises(AssemblyError) as info:
        linkage.solve(bikes.bike("cannot_assemble", shock={"stroke": stroke}))
    return info.value.stroke


def test_failing_stroke_does_not_depend_on_the_sampling():
    # the same mechanism with two different full strokes samples different grids
    a, b = _failure(68.0), _failure(75.0)
    assert a == pytest.approx(b, abs=2e-4)


def test_failing_stroke_is_where_the_brute_force_closure_stops():
    s_fail = _failure(75.0)
    good = bikes.bike("cannot_assemble", shock={"stroke": 75.0})
    # an independent closure still closes just before the reported stroke ...
    bikes.brute_force(good, np.array([s_fail - 0.01]), step=0.5)
    # ... and the solver's own check says the dyad's half-chord vanishes there:
    # the stroke 0.01 mm short of it assembles, 0.01 mm past it does not
    strokes = np.array([0.0, s_fail - 0.01, s_fail + 0.01])
    batch = linkage.solve_batch(good, good.coords[None], strokes[:2])
    assert batch.valid[0]
    assert not linkage.solve_batch(good, good.coords[None], strokes[[0, 2]]).valid[0]
    # so close to the toggle the leverage ratio is absurd: solve refuses it, but not as an assembly failure
    with pytest.raises(ImplausibleError, match="leverage ratio of .* reaches"):
        linkage.solve(bikes.bike("cannot_assemble", shock={"stroke": s_fail - 0.01}))
    with pytest.raises(AssemblyError):
        linkage.solve(bikes.bike("cannot_assemble", shock={"stroke": s_fail + 0.01}))


def test_error_in_a_later_links_entry_names_its_own_line(tmp_path, capsys):
    text = bikes.to_toml(bikes.data("horst"))
    lines = text.splitlines()
    headers = [i for i, line in enumerate(lines) if line.strip() == "[[links]]"]
    assert len(headers) >= 2
    # give the last body a point that does not exist, on the line after its header
    k = headers[-1]
    j = next(i for i in range(k + 1, len(lines)) if lines[i].startswith("points"))
    lines[j] = lines[j].replace("[", '["ghost", ', 1)
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines) + "\n")
    assert linkage.cli.main(["analyze", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"linkage: error: {path}:{j + 1}: "), err
    assert "'ghost'" in err
