"""Sphinx configuration: the API reference from the docstrings, and the docs/ pages.

Build (README): ``python -m sphinx -W --keep-going -b html docs docs/_build/html``.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

# The checkout's sources, when pusupu is not installed (an installed one is found first).
sys.path.append(str(Path(__file__).resolve().parents[1] / "src"))

from pusupu.compiled import load  # noqa: E402

# The compiled extension itself, imported before autodoc's scan: Sphinx >= 9 would otherwise
# execute its type stub (_core.pyi, values without values) as the module.
load()

project = "pusupu"
author = "the pusupu authors"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary", "sphinx.ext.napoleon",
              "myst_parser"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_templates"]
templates_path = ["_templates"]

# One page per module (its own members only: a sub-package's re-exports are documented where
# they are defined, so nothing is described twice).
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True,
                           "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
# Google-style docstrings (ruff D, convention google); "Attributes:" as :ivar: fields, so a
# dataclass field is not described twice (once by napoleon, once by autodoc).
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True

# docs/*.md are written for GitHub: heading levels may skip (h1 -> h3), and they link to the
# repository's files outside docs/ (README.md, examples/), which are no pages here.
myst_heading_anchors = 3
suppress_warnings = ["myst.header", "myst.xref_missing"]

html_theme = "alabaster"
html_title = "pusupu"

# The docstrings are plain text first (read in the editor and by help()): they write an absolute
# value or a norm as |x|, which reStructuredText would read as a substitution. Outside inline
# code and roles (`...`), such a pair of bars is escaped before autodoc parses the docstring.
_NORM = re.compile(r"\|\|(?=\S)([^|`]*?\S)\|\|")
_BARS = re.compile(r"\|(?=[^\s|])([^|`]*?[^\s|\\])\|")
_CODE = re.compile(r"(``.*?``|:\w+:`.*?`|`.*?`)")


def _escape_bars(app, what, name, obj, options, lines):  # Sphinx calls it so
    for i, line in enumerate(lines):
        parts = _CODE.split(line)
        lines[i] = "".join(
            p if k % 2 else _BARS.sub(r"\\|\1\\|", _NORM.sub(r"\\|\\|\1\\|\\|", p))
            for k, p in enumerate(parts))


def setup(app):
    """Sphinx hook: escape the docstrings' |x| before autodoc parses them."""
    app.connect("autodoc-process-docstring", _escape_bars)
