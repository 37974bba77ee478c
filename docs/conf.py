"""Sphinx configuration of armrobot's documentation site: `make docs` builds it into
build/docs/html with warnings as errors (a broken link, a missing page, a bad docstring)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / "_ext"))

project = "armrobot"
author = "armrobot's authors"
copyright = "armrobot's authors, BSD-3-Clause"
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinxarg.ext", "armrobot_docs"]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build", "_ext"]
html_theme = "furo"
html_title = "armrobot"
myst_heading_anchors = 3  # links to #section anchors of headings, checked at build time
suppress_warnings = []
autodoc_member_order = "bysource"
autodoc_typehints = "description"
nitpicky = False
