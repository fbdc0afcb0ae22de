"""MkDocs hook of adhesio's site: MathJax served from the site itself, so formulas typeset offline.

The formulas of the pages are written as ``\\( ... \\)`` and ``\\[ ... \\]`` and wrapped by
pymdownx.arithmatex (generic mode) in ``<span class="arithmatex">``; MathJax 3 typesets them in
the browser.  MathJax comes from the Python package ``django-static-mathjax`` (the docs extra),
which ships the MathJax 3 distribution as plain files and depends on nothing (Django is only
needed to serve them from a Django site, which this hook does not do).  The hook adds one file
of it to the site, ``javascripts/vendor/mathjax/tex-svg-full.js`` -- the TeX input with every
extension and the SVG output, fonts included, so it loads nothing else -- and the page loads it
after its configuration (``javascripts/mathjax.js``, see ``extra_javascript`` in mkdocs.yml).
Nothing is fetched from the network, and nothing of MathJax is kept in the repository.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

#: the MathJax component the site loads, relative to the package's static folder
COMPONENT = Path("static") / "mathjax" / "es5" / "tex-svg-full.js"
#: where it lands in the site (the path named in mkdocs.yml's extra_javascript)
SITE_PATH = "javascripts/vendor/mathjax/tex-svg-full.js"


def mathjax_file() -> Path:
    """The installed MathJax component (raises PluginError naming the missing package)."""
    spec = importlib.util.find_spec("mathjax")
    roots = list(spec.submodule_search_locations or []) if spec else []
    for root in roots:
        path = Path(root) / COMPONENT
        if path.is_file():
            return path
    raise PluginError("mathjax: MathJax 3 not found (the package django-static-mathjax of the "
                      "docs extra: pip install -e '.[docs]'); the formulas would show as raw TeX")


def on_files(files, config):
    files.append(File.generated(config, SITE_PATH, abs_src_path=str(mathjax_file())))
    return files
