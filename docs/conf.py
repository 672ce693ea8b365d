"""Sphinx configuration: Markdown pages (myst-parser), the furo theme, an API reference from the
docstrings (autodoc). Build with ``python -m sphinx -W -b html docs docs/_build/html``."""

from importlib.metadata import version as _version

project = "erl_sb3"
author = "The erl_sb3 developers"
copyright = "2026, the erl_sb3 developers"
release = _version("erl-sb3")

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.viewcode"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build"]
myst_heading_anchors = 3  # link to a section as page.md#its-title
myst_enable_extensions = ["colon_fence"]

html_theme = "furo"
html_title = "erl_sb3"

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_inherit_docstrings = False  # the docs of this project, not its base classes' (gymnasium, SB3)
