"""Sphinx configuration of the cclearn documentation.

Build with ``sphinx-build -W --keep-going -b html docs docs/_build/html`` from the
repository root (``pip install -e ".[docs]"`` first).
"""

import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))  # the source tree, also when cclearn is not installed
os.environ.setdefault("MPLBACKEND", "Agg")

import cclearn  # noqa: E402

project = "cclearn"
author = "the cclearn developers"
copyright = "the cclearn developers"  # noqa: A001
version = release = cclearn.__version__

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
exclude_patterns = ["_build"]
templates_path = ["_templates"]

# the API pages are generated from cclearn.__all__ and the subpackages' __all__
autosummary_generate = True
autosummary_ignore_module_all = False
autodoc_default_options = {"members": True, "inherited-members": False}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types and shapes
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]
suppress_warnings = ["myst.header"]  # the results tables written by reproduce start at h1

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "pydata_sphinx_theme"
html_title = f"cclearn {release}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
html_static_path = []


_SHAPE_NAME = re.compile(r"(?<=\w)_(?=[,)])")


def _escape_shape_names(app, what, name, obj, options, lines):
    """Shapes such as ``(n_features_in_,)`` name fitted attributes; their trailing
    underscore would make reStructuredText read them as references."""
    for index, line in enumerate(lines):
        if "shape (" in line:
            lines[index] = _SHAPE_NAME.sub(r"\\_", line)


def _skip_metadata_requests(app, what, name, obj, skip, options):
    """scikit-learn's generated ``set_*_request`` methods are not cclearn's API."""
    if re.fullmatch(r"set_\w+_request", name):
        return True
    return None


def setup(app):
    app.connect("autodoc-process-docstring", _escape_shape_names, priority=400)
    app.connect("autodoc-skip-member", _skip_metadata_requests)
