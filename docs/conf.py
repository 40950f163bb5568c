"""Sphinx configuration of simuun's documentation: Markdown pages (myst-parser) and an API
reference from the docstrings (autodoc, autosummary, numpy style through napoleon).

    sphinx-build -W -b html docs docs/_build/html
"""

import sys
from pathlib import Path

# the checkout, so that the API reference documents these sources without an install
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

project = "simuun"
author = "the simuun authors"
copyright = "the simuun authors, MIT licence"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "**/_build", "*_results", "**.csv", "Thumbs.db", ".DS_Store"]

# Markdown: anchors for headings down to ###, so pages can link to sections of others
myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence"]

# the API pages list their modules themselves: autosummary writes no stub files
autosummary_generate = False
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
# the types of the parameters a docstring documents, and return types (a model's fields are
# in its own table, below)
autodoc_typehints_description_target = "documented_params"
napoleon_google_docstring = False
napoleon_numpy_docstring = True

nitpicky = False

html_theme = "alabaster"
html_title = "simuun"
html_theme_options = {"description": "undulatory locomotion as FMI co-simulation", "fixed_sidebar": False}


# -- the models' parameters -------------------------------------------------------------
# A model's fields are its parameters, each declared once with its default, unit and
# description (simuun.parameters.parameter); the reference lists them under the class.
def _escaped(text: str) -> str:
    for char in "\\*`|_":
        text = text.replace(char, "\\" + char)
    return text


def _parameter_table(app, what, name, obj, options, lines):
    import dataclasses

    from simuun.parameters import parameters

    if what != "class" or not dataclasses.is_dataclass(obj):
        return
    declared = parameters(obj)
    if not declared:
        return
    lines += [
        "",
        ".. rubric:: Parameters of the model",
        "",
        ".. list-table::",
        "   :header-rows: 1",
        "",
        "   * - field",
        "     - type",
        "     - default",
        "     - unit",
        "     - what",
    ]
    for p in declared:
        lines += [
            f"   * - ``{p.name}``",
            f"     - ``{p.type}``",
            f"     - ``{p.default!r}``",
            f"     - {_escaped(p.unit) or '-'}",
            f"     - {_escaped(p.doc) or '-'}",
        ]
    lines.append("")


def setup(app):
    app.connect("autodoc-process-docstring", _parameter_table)
