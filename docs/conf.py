"""Sphinx configuration of penrisk's documentation.

Build: ``sphinx-build -W --keep-going -b html docs docs/_build/html`` (or run
``tests/test_docs.py``).  Everything is local: no intersphinx, nothing downloaded; the
gallery examples under ``docs/examples/`` run once per build.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import penrisk

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))  # the gallery's figure scraper

project = "penrisk"
author = "the penrisk developers"
copyright = "penrisk developers, MIT licence"
release = penrisk.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "examples", "**.ipynb_checkpoints"]
templates_path = ["_templates"]

# ---- MyST ---------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist", "attrs_block"]
myst_heading_anchors = 3  # `#frame-and-state`-style links to headings in Markdown pages
myst_dmath_double_inline = True

# ---- autodoc / autosummary / numpydoc ----------------------------------------------
autosummary_generate = True
autosummary_imported_members = False
autosummary_ignore_module_all = True  # each object on the page of the module that defines it
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpydoc sections carry the types and units
numpydoc_show_class_members = False  # members are listed by the autosummary templates
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# ---- sphinx-gallery ----------------------------------------------------------------
# The examples run once per build (sphinx-gallery skips an example whose source has not
# changed since its last run in this source tree); nothing is downloaded: no binder, no
# jupyterlite, no zip of all examples, no links to other projects' documentation.
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "within_subsection_order": "FileNameSortKey",
    # penrisk's plotting functions return a Figure and never touch pyplot: collect those
    # from the example's namespace, and pyplot's own where an example uses it.
    "image_scrapers": ("matplotlib", "penrisk_gallery.figure_scraper"),
    "download_all_examples": False,
    "write_computation_times": False,
    "remove_config_comments": True,
    "show_memory": False,
    "abort_on_example_error": False,
    # PENRISK_DOCS_GALLERY=0 builds the pages without running the examples (a quick look).
    "plot_gallery": os.environ.get("PENRISK_DOCS_GALLERY", "True"),
}

# ---- HTML --------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"penrisk {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 7,
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_static_path: list[str] = []
html_show_sourcelink = False

# ---- warnings ----------------------------------------------------------------------
# The build runs with -W: every warning is an error.  Suppressions, each narrow, are
# listed here with the reason.
suppress_warnings: list[str] = []
