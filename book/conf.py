"""Sphinx configuration of the course's website (``make book``, see ``book/build_book.py``).

The site is built from a staging folder, ``build/book-src/``, into which
``book/build_book.py`` copies the repository's own files:

    index.md        <- book/index.md          (the landing page, with the syllabus)
    notebooks/      <- notebooks/             (00, 01, ... and exercises/, the sheets without solutions)
    docs/           <- docs/                  (the reference pages and docs/teaching/, the kit)

so that every page keeps the path it has in the repository and relative links
between them (``../notebooks/05_natural_vs_virtual.ipynb``) work on the site
as they do when the Markdown files are read in a clone.  ``instructor/`` (the
sheets *with* solutions) is never linked in.

Everything the pages load comes from the site itself: the theme's files, the
search index and MathJax, which ``book/build_book.py`` takes from the npm package
it pins (see ``MATHJAX`` there) and this file serves from ``_static/mathjax``.
No page loads a font, script or style from another host (``tests/test_book.py``
checks it in Chromium).

Notebooks are executed during the build (MyST-NB, ``nb_execution_mode =
"force"``) by the ``python3`` kernel of the Python that runs Sphinx (the
course's ``.venv``), with ``SCARA_LAB_BOOK=1`` set: the apps of notebooks 05
and 06 then show static figures from their models
(:func:`scara_lab.course.widgets.static_mode`).  A cell that raises fails the
build, except the cells tagged ``raises-exception`` (the exercise sheets'
check cells, which report "not written yet" on the released sheets).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import build_book  # noqa: E402  (book/build_book.py: paths and the MathJax pin)

# ---------------------------------------------------------------------- the kernel
# The notebooks run in the kernel of this very Python (the course's .venv): its
# kernelspec comes first on the search path, whatever a user-wide "python3" says.
_venv_kernels = Path(sys.prefix) / "share" / "jupyter"
os.environ["JUPYTER_PATH"] = os.pathsep.join(
    [str(_venv_kernels)] + [p for p in os.environ.get("JUPYTER_PATH", "").split(os.pathsep) if p])
build_book.check_kernel()
# The kernels get an IPython folder of their own: no user's startup files or profile reach
# the book, and they do not warn that they talk to the build over loopback TCP.
_ipython = build_book.BUILD / "book-ipython"
(_ipython / "profile_default").mkdir(parents=True, exist_ok=True)
(_ipython / "profile_default" / "ipython_kernel_config.py").write_text(
    "c.IPKernelApp.log_level = 'ERROR'\n", encoding="utf-8")
os.environ["IPYTHONDIR"] = str(_ipython)
# Read by scara_lab.course.widgets in the kernels the build starts: apps render statically.
os.environ[build_book.BOOK_ENV] = "1"
os.environ.pop("SCARA_LAB_TEST", None)

# ---------------------------------------------------------------------- project
project = "scara_lab"
author = "the scara_lab authors, after J. F. Golin and R. Guenther (UFSC)"
copyright = "BSD-3-Clause; " + author
language = "en"

extensions = ["myst_nb", "sphinx.ext.mathjax"]
root_doc = "index"
exclude_patterns = ["**/.ipynb_checkpoints", "**/__pycache__", "_build"]
# Only what belongs on the site: the landing page, the lessons, the released sheets,
# the reference pages and the instructor's kit.
include_patterns = ["index.md", "notebooks/*.ipynb", "notebooks/exercises/*.ipynb",
                    "docs/*.md", "docs/teaching/**.md"]
# The sheets' check cells end in the tutor's message (✘ ...), which Pygments' IPython
# traceback lexer only takes in its relaxed mode: that is fine, not worth a warning.
suppress_warnings = ["misc.highlighting_failure"]

# ---------------------------------------------------------------------- MyST and MyST-NB
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "force"
nb_execution_timeout = 180            # per cell, as nbval's --nbval-cell-timeout (with slack)
# A cell that raises fails the build: myst-nb reports it as a warning with the cell's
# traceback (an error under -W, which book/build_book.py always passes), and
# _fail_on_execution_errors below stops the build even without -W.
nb_execution_raise_on_error = False
nb_execution_show_tb = True
nb_execution_in_temp = False          # the notebook's own folder, as in JupyterLab
nb_merge_streams = True
# Markdown that a cell displays (the errata tables of notebook 04) is MyST: tables and $math$.
nb_render_markdown_format = "myst"
# No widget manager from a CDN: the apps show static figures in the book.
nb_ipywidgets_js = {}

# ---------------------------------------------------------------------- math
# MathJax 3, SVG output: one script and no web fonts, so formulas render from a
# plain folder (file://) as from a web server.  Vendored by book/build_book.py.
mathjax_path = build_book.MATHJAX_SCRIPT
mathjax3_config = {
    "tex": {"inlineMath": [["\\(", "\\)"]], "displayMath": [["\\[", "\\]"]]},
    "options": {"enableMenu": True},
    "svg": {"fontCache": "global"},
}

# ---------------------------------------------------------------------- HTML
html_theme = "sphinx_book_theme"
html_title = "scara_lab · the course"
html_static_path = [str(build_book.VENDOR_STATIC), "_static"]
html_css_files = ["scara-book.css"]
html_js_files = ["scara-book.js"]
html_favicon = "_static/favicon.svg"
# Light figures on a light page; and an explicit mode, which the theme's script otherwise
# reports as a console error on a browser's first visit.
html_context = {"default_mode": "light"}
html_last_updated_fmt = None
html_copy_source = False
html_show_sourcelink = False
html_theme_options = {
    "home_page_in_toc": True,
    "show_navbar_depth": 2,
    "use_download_button": False,
    "use_fullscreen_button": False,
    "use_repository_button": False,
    "use_source_button": False,
    "use_issues_button": False,
    "launch_buttons": {},
    "navigation_with_keys": False,
    "search_bar_text": "Search the course…",
    # One search field, in the sidebar: no second one in a header band above the page.
    "navbar_persistent": [],
}


# ---------------------------------------------------------------------- execution errors
def _fail_on_execution_errors(app, env):
    """After reading: a notebook whose cell raised makes the build fail (exit status 1)."""
    from myst_nb.sphinx_ import NbMetadataCollector
    from sphinx.util import logging

    logger = logging.getLogger("scara_lab.book")
    recorded = NbMetadataCollector.get_doc_data(env)
    for docname in sorted(env.found_docs):
        data = NbMetadataCollector.get_exec_data(env, docname) if docname in recorded else None
        if data and not data.get("succeeded", True):
            tb = [line for line in (data.get("traceback") or "").strip().splitlines() if line]
            logger.error("a cell raised while the book was built (%s)%s", data.get("error"),
                         f": {tb[-1]}" if tb else "", location=docname)
            app.statuscode = 1


def _drop_widget_state(app, env):
    """No widget state in the pages: no widget runs there (the apps are static pictures)."""
    for data in getattr(env, "nb_metadata", {}).values():
        for key in [k for k in data.get("js_files", {}) if k.startswith("ipywidgets")]:
            del data["js_files"][key]


def setup(app):
    app.connect("env-updated", _fail_on_execution_errors)
    app.connect("env-updated", _drop_widget_state)
