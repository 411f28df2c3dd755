"""Sphinx configuration of besselnav's documentation site.

Build it from the repository root with the docs extra installed::

    python -m pip install '.[docs]' && sphinx-build -W docs docs/_build/html

The user guide is the markdown pages of this folder (myst-parser), the API reference is
generated from the docstrings (autosummary, numpydoc), and the gallery runs the scripts of
``docs/gallery/`` and shows their figures (sphinx-gallery).
"""

from __future__ import annotations

import types

import besselnav

project = "besselnav"
author = "besselnav developers"
copyright = "besselnav developers, Apache-2.0"
release = besselnav.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = [
    "_build",
    "Thumbs.db",
    ".DS_Store",
    # The gallery's sources: sphinx-gallery turns them into auto_examples/.
    "gallery/README.rst",
    # The runs' logs read by tools/mutate.py --skip, not pages.
    "mutation",
    # The script that draws the README's figure (run by hand and by tests/test_readme.py).
    "figures/*.py",
]

# Markdown pages: GitHub-style heading anchors, so that the links between pages that work on
# GitHub (`page.md#a-heading`) work here too; $...$ stays text (the pages write plain formulas).
myst_heading_anchors = 4
myst_enable_extensions = ["colon_fence"]

# The API reference: one page per module, every public name (autosummary, recursive), each
# docstring read as numpydoc.
# Each name is documented once, on the page of the module that defines it (a package's __all__
# re-exports names defined below it; the top of api.rst lists those `import besselnav` gives).
autosummary_generate = True
autosummary_imported_members = False
autosummary_ignore_module_all = True
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_typehints = "none"  # numpydoc's Parameters sections give the types and units
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False


sphinx_gallery_conf = {
    "examples_dirs": "gallery",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "abort_on_example_error": True,
    "download_all_examples": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "pydata_sphinx_theme"
html_title = f"besselnav {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 6,
}
html_static_path: list[str] = []


def _skip_type_aliases(app, what, name, obj, skip, options):
    """Leave type aliases (``Bounds = tuple[float, ...]``) out: autodoc takes a parametrised
    generic for a class and cannot document it; they are annotations' vocabulary, not objects a
    program calls, and each module's source names them beside their use."""
    if isinstance(obj, types.GenericAlias | types.UnionType) or type(obj).__module__ == "typing":
        return True
    return None


def setup(app):
    app.connect("autodoc-skip-member", _skip_type_aliases)
