"""Sphinx configuration of the linkage documentation.

Build it with ``sphinx-build -W --keep-going docs docs/_build/html`` (see the
README).  Two kinds of pages are generated at build time into the gitignored
``docs/_generated/``: the bike-file reference, from the declarative schema in
:mod:`linkage.schema`, and copies of the notebooks in ``notebooks/``, which
myst-nb executes (they are committed without outputs).

Every build executes every notebook (``nb_execution_mode = "force"``), so a
page never shows outputs of older code; ``LINKAGE_DOCS_EXECUTE=off`` skips
execution for a quick look at the prose (the pages then have no outputs).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
GENERATED = HERE / "_generated"
sys.path.insert(0, str(ROOT))
# The notebooks are executed in Jupyter kernels: their figures go inline into the pages, whatever
# backend the calling shell (or test) has chosen.
os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"

project = "linkage"
author = "the linkage authors"
copyright = "the linkage authors, MIT licence"

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]

exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints", "comparing.md"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"
templates_path = ["_templates"]

html_theme = "furo"
html_title = "linkage"
html_static_path: list[str] = []

# MyST: $...$ maths, definition lists, anchors for headings (for links into the definitions page).
myst_enable_extensions = ["dollarmath", "deflist", "colon_fence"]
myst_heading_anchors = 3

# myst-nb: execute every notebook at build time (they are committed without outputs).
nb_execution_mode = os.environ.get("LINKAGE_DOCS_EXECUTE", "force")
nb_execution_timeout = 180
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True

# autodoc / autosummary / napoleon (numpydoc-style docstrings).
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_preprocess_types = False


def _bike_file_reference() -> str:
    """The bike-file reference page, from the declarative schema."""
    from linkage.schema import reference_markdown

    return reference_markdown()


def _generate(app) -> None:
    """Write the generated pages into ``docs/_generated`` (rewritten only when they change)."""
    GENERATED.mkdir(exist_ok=True)
    pages = {"bike_file.md": _bike_file_reference()}
    nbdir = GENERATED / "notebooks"
    nbdir.mkdir(exist_ok=True)
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        pages[f"notebooks/{nb.name}"] = nb.read_text(encoding="utf-8")
    for stale in nbdir.glob("*.ipynb"):
        if f"notebooks/{stale.name}" not in pages:
            stale.unlink()
    for name, text in pages.items():
        path = GENERATED / name
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")


def setup(app):
    """Generate the pages before Sphinx reads the sources."""
    app.connect("builder-inited", _generate)
