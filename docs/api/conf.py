"""Sphinx configuration of the API reference: ``.venv/bin/sphinx-build -W docs/api docs/api/_build``."""

project = "auvrac"
author = "the auvrac authors"
extensions = ["sphinx.ext.autodoc", "numpydoc"]
autodoc_typehints = "none"            # the numpydoc sections carry the types
autodoc_member_order = "bysource"
numpydoc_show_class_members = False   # members are listed by autodoc, once
numpydoc_xref_param_type = False
exclude_patterns = ["_build"]
html_theme = "alabaster"


def _escape_bars(app, what, name, obj, options, lines):
    """The docstrings write norms and absolute values as ``|x|``, which reST reads as substitutions.

    Bars are escaped everywhere except inside inline literals (no docstring uses a grid
    table or a line block).
    """
    for i, line in enumerate(lines):
        parts = line.split("``")
        lines[i] = "``".join(p if k % 2 else p.replace("|", "\\|") for k, p in enumerate(parts))


def setup(app):
    """Register the docstring hook (after numpydoc's, which runs at priority 500)."""
    app.connect("autodoc-process-docstring", _escape_bars, priority=600)
