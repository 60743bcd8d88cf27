"""The one JSON writer keeps ``json_safe`` semantics: compared with the standard library's strict output."""

from __future__ import annotations

import json
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from linkage.fileio import json_safe
from linkage.jsonio import dumps


def _reference(value):
    """The standard library's strict JSON of ``json_safe(value)`` with arrays as lists."""
    def plain(v):
        if isinstance(v, np.ndarray):
            return plain(v.tolist())
        if isinstance(v, np.generic):
            return v.item()
        if isinstance(v, dict):
            return {str(k): plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v
    return json.loads(json.dumps(json_safe(plain(value)), allow_nan=False))


def test_non_finite_values_become_null_everywhere():
    doc = {"a": float("nan"), "b": [1.0, float("inf"), -float("inf")], "c": (1, 2.5),
           "d": np.array([[0.1, np.nan], [np.inf, -2.0]]), "e": np.float64("nan"), "f": np.int64(3),
           "g": np.array([True, False]), "h": None, "i": "text", "j": np.arange(12.0).reshape(3, 4)[:, ::2]}
    got = json.loads(dumps(doc))
    assert got == _reference(doc)
    assert got["d"] == [[0.1, None], [None, -2.0]] and got["e"] is None and got["j"] == [[0.0, 2.0], [4.0, 6.0],
                                                                                          [8.0, 10.0]]
    assert dumps(doc).endswith("\n") and dumps(doc, indent=False).count("\n") == 1


@settings(max_examples=60, deadline=None)
@given(hnp.arrays(np.float64, hnp.array_shapes(max_dims=2, max_side=6),
                  elements=st.floats(allow_nan=True, allow_infinity=True, width=64)))
def test_numbers_read_back_bit_for_bit(arr):
    back = np.array(json.loads(dumps({"x": arr}))["x"], dtype=object).reshape(arr.shape)
    for got, want in zip(back.ravel(), arr.ravel()):
        if math.isfinite(want):
            assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want) or want == 0.0
        else:
            assert got is None
