"""``linkage.png.encode_png`` and the PNG files ``save_figure`` writes, read back by Pillow's decoder.

The reference is independent of the encoder: Pillow decodes every file, and
the pixels of a saved figure are compared with matplotlib's own PNG of the
same figure (drawn by matplotlib, encoded by Pillow).
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from linkage import examples
from linkage.analysis import analyze
from linkage.plot import SAVE_DPI, plot_analyses, save_figure
from linkage.png import encode_png


def _decode(data: bytes) -> Image.Image:
    im = Image.open(io.BytesIO(data))
    im.load()
    return im


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(1, 40), st.integers(0, 2**32 - 1), st.sampled_from(["noise", "flat", "bands"]))
def test_pixels_round_trip_through_pillow(height, width, seed, kind):
    rng = np.random.default_rng(seed)
    if kind == "noise":
        rgba = rng.integers(0, 256, size=(height, width, 4), dtype=np.uint8)
    elif kind == "flat":
        rgba = np.full((height, width, 4), rng.integers(0, 256, size=4, dtype=np.uint8), dtype=np.uint8)
    else:  # rows that differ from the row above by wrapping amounts (the Up filter's modulo 256)
        rgba = np.repeat(rng.integers(0, 256, size=(height, 1, 4), dtype=np.uint8), width, axis=1)
    im = _decode(encode_png(rgba))
    assert im.format == "PNG" and im.mode == "RGBA" and im.size == (width, height)
    np.testing.assert_array_equal(np.asarray(im), rgba)


def test_resolution_and_text_are_written():
    rgba = np.zeros((3, 5, 4), dtype=np.uint8)
    im = _decode(encode_png(rgba, dpi=100, text={"Software": "linkage test"}))
    assert im.info["Software"] == "linkage test"
    assert im.info["dpi"] == pytest.approx((100, 100), abs=0.01)  # 3937 pixels per metre
    assert "dpi" not in _decode(encode_png(rgba)).info


def test_many_data_chunks():
    """A file of several IDAT chunks (incompressible pixels) decodes to the same pixels."""
    rgba = np.random.default_rng(0).integers(0, 256, size=(300, 300, 4), dtype=np.uint8)
    data = encode_png(rgba, level=0)
    assert data.count(b"IDAT") > 1
    np.testing.assert_array_equal(np.asarray(_decode(data)), rgba)


@pytest.mark.parametrize("bad", [np.zeros((2, 2, 3), np.uint8), np.zeros((2, 2, 4), np.float64),
                                 np.zeros((0, 2, 4), np.uint8), np.zeros((4, 4), np.uint8)])
def test_refuses_what_is_not_rgba_bytes(bad):
    with pytest.raises(ValueError, match="uint8"):
        encode_png(bad)


@pytest.fixture(scope="module")
def sheet_axes():
    a = analyze(examples.load("horst"), steps=21)
    axes = plot_analyses([a], pyplot=False)
    yield axes


def test_saved_sheet_has_matplotlibs_pixels(sheet_axes, tmp_path):
    fig = sheet_axes["bike"].figure
    out = tmp_path / "sheet.png"
    save_figure(sheet_axes, out)
    ours = _decode(out.read_bytes())
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=SAVE_DPI)  # matplotlib's own file (Pillow's encoder)
    theirs = _decode(buf.getvalue())
    assert ours.mode == theirs.mode == "RGBA" and ours.size == theirs.size
    np.testing.assert_array_equal(np.asarray(ours), np.asarray(theirs))
    assert ours.info["Software"] == theirs.info["Software"]
    assert ours.info["dpi"] == pytest.approx(theirs.info["dpi"])


def test_pyplot_figure_with_a_layout_engine_and_a_cropping_matplotlibrc(tmp_path):
    """A constrained-layout pyplot figure is saved as matplotlib saves it, also with ``savefig.bbox: tight``."""
    for rc in ({}, {"savefig.bbox": "tight"}):
        with matplotlib.rc_context(rc):
            fig, ax = plt.subplots(figsize=(3.1, 2.3), layout="constrained")
            ax.plot([0, 1, 3], [2, 0, 1], label="a $5 line")
            ax.set_xlabel("x (mm)")
            ax.legend()
            out = tmp_path / "f.png"
            save_figure(ax, out)  # closes the pyplot figure
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=SAVE_DPI)
        ours, theirs = _decode(out.read_bytes()), _decode(buf.getvalue())
        assert ours.size == theirs.size
        if not rc:
            assert ours.size == (310, 230)
        np.testing.assert_array_equal(np.asarray(ours), np.asarray(theirs))
