"""The PNG files ``save_figure`` writes, read back by Pillow's decoder.

The pixels of a saved figure are compared with matplotlib's own PNG of the
same figure at its default settings.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from linkage import examples
from linkage.analysis import analyze
from linkage.plot import SAVE_DPI, plot_analyses, save_figure


def _decode(data: bytes) -> Image.Image:
    im = Image.open(io.BytesIO(data))
    im.load()
    return im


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
