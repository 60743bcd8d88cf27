"""The documentation: it builds with warnings as errors, and it defines every number the tools report.

The Sphinx build goes into a temporary folder (never into the repository);
the notebooks are executed during it, so a notebook that fails, a docstring
that does not parse or a broken cross-reference fails this test.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
DEFINITIONS = (DOCS / "definitions.md").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def html(tmp_path_factory) -> Path:
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_nb")
    out = tmp_path_factory.mktemp("docs")
    env = dict(os.environ)
    env.pop("MPLBACKEND", None)
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                          "-d", str(out / "doctrees"), str(DOCS), str(out / "html")],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-5000:] + run.stderr[-10000:]
    return out / "html"


def _text(path: Path) -> str:
    return re.sub(r"<[^>]+>", " ", path.read_text(encoding="utf-8"))


def test_docs_build_without_warnings(html):
    for page in ("index", "getting_started", "definitions", "notebooks", "api", "_generated/bike_file"):
        assert (html / f"{page}.html").is_file(), page


def test_notebooks_are_rendered_with_their_outputs(html):
    names = sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))
    assert len(names) >= 5
    for name in names:
        page = html / "_generated" / "notebooks" / f"{name}.html"
        assert page.is_file(), name
        text = page.read_text(encoding="utf-8")
        assert 'class="cell_output' in text, f"{name}: no executed output"
    # the figures are there as images, not as text reprs
    figures = [n for n in names if "<img" in (html / "_generated" / "notebooks" / f"{n}.html").read_text("utf-8")]
    assert len(figures) >= 4, figures


def test_getting_started_is_executed(html):
    text = _text(html / "getting_started.html")
    import linkage

    travel = linkage.analyze(linkage.examples.load("horst")).summary["wheel_travel"]
    assert f"travel {travel:.1f} mm" in text


def test_api_reference_documents_the_public_api(html):
    text = (html / "_generated" / "api" / "linkage.html").read_text(encoding="utf-8")
    for name in ("analyze", "load_bike", "solve", "solve_batch", "Bike", "Analysis", "LinkageError"):
        assert f'id="linkage.{name}"' in text, name
    text = (html / "_generated" / "api" / "linkage.pivots.html").read_text(encoding="utf-8")
    for name in ("pivot_torque", "torque_map", "sensitivity_map"):
        assert f'id="linkage.pivots.{name}"' in text, name
    # parameters sections are parsed (numpydoc style), not shown as raw text
    assert "Parameters" in _text(html / "_generated" / "api" / "linkage.pivots.html")
    assert "----------" not in _text(html / "_generated" / "api" / "linkage.pivots.html")


def test_bike_file_reference_lists_every_table(html):
    text = _text(html / "_generated" / "bike_file.html")
    for table in ("bike", "points", "frame", "links", "shock", "wheels", "drivetrain", "brake", "mass", "ride",
                  "regions"):
        assert re.search(rf"\b{table}\b", text), table


def test_comparing_page_is_part_of_the_definitions(html):
    if not (DOCS / "comparing.md").exists():
        pytest.skip("no comparing page")
    assert re.search(r"^```\{include\} comparing\.md$", DEFINITIONS, flags=re.M)
    assert "Comparing with other tools" in _text(html / "definitions.html")


def test_definitions_page_is_linked_from_the_readme():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "docs/definitions.md" in readme


def _defined(name: str) -> bool:
    return f"`{name}`" in DEFINITIONS or f"**{name}**" in DEFINITIONS


def test_every_curve_and_summary_value_is_defined():
    import linkage

    a = linkage.analyze(linkage.examples.load("horst"))
    missing = [n for n in (*linkage.CURVE_NAMES, *a.summary) if not _defined(n)]
    assert not missing, f"not defined in docs/definitions.md: {missing}"


def test_every_map_metric_and_field_is_defined():
    from linkage.pivots import METRICS, TORQUE_FIELDS

    missing = [n for n in (*METRICS, *TORQUE_FIELDS) if not _defined(n)]
    assert not missing, f"not defined in docs/definitions.md: {missing}"


def test_attitudes_and_road_classes_are_defined():
    from linkage.ground import ATTITUDES
    from linkage.ride.roads import ISO8608_CLASSES

    for attitude in ATTITUDES:
        assert re.search(rf"^- \*\*`{attitude}`\*\*", DEFINITIONS, flags=re.M), attitude
    classes = sorted(ISO8608_CLASSES)
    assert f"**{classes[0]} to {classes[-1]}**" in DEFINITIONS


def test_ride_and_comfort_measures_are_defined():
    for term in ("Natural frequencies", "damping ratio", "dominant coordinate", "Critical speed",
                 "excitation frequency", "a_w", "VDV", "Crest factor", "a_v total", "Comfort wording",
                 "Wheel rate at sag", "tangent wheel rate", "Rear natural frequency", "Rear sprung load",
                 "Shock force at sag"):
        assert term in DEFINITIONS, term


def test_both_sources_are_cited_in_full():
    for text in (DEFINITIONS, (ROOT / "README.md").read_text(encoding="utf-8")):
        text = " ".join(text.split())
        assert "Design of a bicycle rear suspension system" in text
        assert "Bereket Tesfaye and Gudeta Berhanu" in text
        assert "Optimal Design of Mountain Bicycle Based on Biomechanics" in text
        assert "Transactions of Tianjin University* 16 (2010) 45–49" in text
        assert "10.1007/s12209-010-0009-2" in text


# ----------------------------------------------------------- self-contained

#: What a file of the repository must not say: paths outside it, and names of documents a reader cannot reach.
OUTSIDE = [r"\.\./shared", r"\bshared/", r"/work/", r"(?<![/(])\bdefinitions\.md", r"\b(first|second) seed",
           r"\bthe seeds?\b(?! of)", r"\bseeds'", r"\b[Ss]eed 00\d", r"\bissue \d", r"\bequation \(6\)(?! of)",
           r"\bseed_(?:equation|rear)", r"\bSeedSizing\b", r"\bSEED_BOUNDS\b"]


def _tracked_files() -> list[Path]:
    run = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if run.returncode != 0:
        pytest.skip("not a git checkout")
    skip = (".png", ".jpg", ".pdf", ".svg")
    return [ROOT / f for f in run.stdout.splitlines() if not f.endswith(skip) and (ROOT / f).is_file()]


def test_no_file_refers_outside_the_repository():
    bad = []
    for path in _tracked_files():
        if path == Path(__file__).resolve():
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        for pattern in OUTSIDE:
            for m in re.finditer(pattern, text):
                line = text.count("\n", 0, m.start()) + 1
                bad.append(f"{path.relative_to(ROOT)}:{line}: {m.group(0)!r}")
    assert not bad, "\n".join(bad)


# ------------------------------------------------- numbers the page quotes

def test_quoted_frame_pitch_is_the_computed_one():
    import linkage

    m = re.search(r"\(([\d.]+)° at full travel on the bundled Horst four-bar with `--fork top`\)", DEFINITIONS)
    assert m
    a = linkage.analyze(linkage.examples.load("horst"), attitude="pitch", fork="top")
    assert f"{a.curves.frame_pitch[-1]:.1f}" == m[1]
    m = re.search(r"(−[\d.]+)° for the bundled short-link, drawn at sag", DEFINITIONS)
    assert m
    short = linkage.analyze(linkage.examples.load("short_link"), attitude="pitch", fork="top")
    assert f"{short.curves.frame_pitch[0]:.2f}" == m[1].replace("−", "-")
    assert abs(a.curves.frame_pitch[0]) < 1e-9  # drawn at top-out, both axles at one height
    level = linkage.analyze(linkage.examples.load("horst"))
    assert abs(level.curves.frame_pitch).max() == 0.0  # "always 0 in the level attitude"


def test_quoted_sprocket_approximation_errors():
    import math

    m = re.search(r"smaller by ([\d.]+) % at 32 teeth and ([\d.]+) %\s+at 10 teeth", DEFINITIONS)
    assert m
    for teeth, quoted in ((32, m[1]), (10, m[2])):
        exact, approx = 12.7 / (2 * math.sin(math.pi / teeth)), teeth * 12.7 / (2 * math.pi)
        assert f"{100 * (1 - approx / exact):.{len(quoted.split('.')[1])}f}" == quoted, teeth


def test_quoted_consistent_damper_value():
    import math

    m = re.search(r"consistent value \(([\d.]+) N s/m", DEFINITIONS)
    assert m
    # by hand: K4 from (2 pi 8)^2 = 0.19 K4 / 0.2, then c = 2 zeta sqrt(K4 l^2 J) / l^2 with l^2 = 0.19, J = 0.2
    k4 = (2 * math.pi * 8) ** 2 * 0.2 / 0.19
    assert f"{2 * 0.5 * math.sqrt(k4 * 0.19 * 0.2) / 0.19:.1f}" == m[1]
