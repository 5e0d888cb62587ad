"""Sphinx configuration of the ofrf documentation.

Why Sphinx: the docstrings of ofrf are numpydoc already, and ``numpydoc`` renders them and checks their
sections; ``autodoc`` imports the real package, so the API reference is generated from the code that runs
and cannot drift from it; ``sphinx-build -W`` turns every broken reference or malformed docstring into a
failure (``make docs`` and ``tests/test_docs.py`` build that way); MyST lets the prose pages stay Markdown,
readable as they are on GitHub.

Build: ``make docs`` (or ``python -m sphinx -W --keep-going -b html docs docs/_build/html``).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))  # the local extension: verification table, API page list

project = "ofrf"
author = "the ofrf authors"
copyright = "the ofrf authors, BSD-3-Clause"  # noqa: A001 - Sphinx's name for it

try:  # the version of the package the reference is generated from
    from importlib.metadata import version as _version

    release = _version("ofrf")
except Exception:  # noqa: BLE001 - an uninstalled checkout still builds
    release = "unknown"
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "ofrf_docs",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

# --- MyST: Markdown pages with $…$ maths, definition lists and heading anchors ------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "deflist", "colon_fence"]
myst_heading_anchors = 3

# --- autodoc: the members named in each package's ``__all__``, in source order --------------------------
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types (with units and shapes)
autodoc_mock_imports: list[str] = []

# --- numpydoc: render the sections; the class member tables are autodoc's job -------------------------
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = True
# validation at build time: a section numpydoc does not know, or a malformed one, fails the build (-W)
numpydoc_validation_checks: set[str] = set()

# --- HTML ------------------------------------------------------------------------------------------------
html_theme = "alabaster"
html_title = f"ofrf {release}"
html_static_path = ["_static"]
html_theme_options = {"description": "Nonlinear frequency-domain analysis and design of vehicle suspensions",
                      "fixed_sidebar": False, "page_width": "1240px", "body_max_width": "none"}
