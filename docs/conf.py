"""Sphinx configuration of smarthand's documentation site: the docs/*.md pages (MyST) and the API reference
(autodoc + numpydoc, from the docstrings). Build with warnings as errors::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

(``tests/test_docs_site.py`` does, into a temporary directory, and opens the result in headless Chromium.)
"""

import smarthand

project = "smarthand"
author = "smarthand developers"
copyright = "smarthand developers"
release = version = smarthand.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "numpydoc",
    "sphinx.ext.mathjax",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

# MyST: $...$ and $$...$$ math as in the pages, heading anchors for links such as theory.md#lqr
myst_enable_extensions = ["dollarmath", "amsmath", "deflist"]
myst_heading_anchors = 3

# autodoc + numpydoc: members in each package's __all__, in source order; no per-member stub pages
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"  # the numpydoc "Parameters" sections carry the types, with shapes and units
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()

html_theme = "alabaster"
html_title = f"smarthand {release}"
html_static_path: list[str] = []
html_theme_options = {"description": "Controllers of a smart prosthetic hand", "fixed_sidebar": True}
