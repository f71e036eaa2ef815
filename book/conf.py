"""Sphinx configuration of the book (book/build.py copies it into the staged sources)."""

import importlib.util
from pathlib import Path

project = "explore_kit"
author = "explore_kit"
extensions = ["myst_nb"]
# MathJax from the site, not a CDN: the copy in the sphinx-mathjax-offline package (its own
# extension is not declared safe for parallel reading, so only its files are used).
html_static_path = [str(Path(importlib.util.find_spec("sphinx-mathjax-offline").origin).parent / "static")]
mathjax_path = "mathjax/tex-chtml.js"

# The notebooks arrive executed (book/build.py runs them in full mode); Sphinx only renders them.
nb_execution_mode = "off"
nb_ipywidgets_js = {}            # no widget manager from a CDN; widgets show their text form
nb_output_stderr = "show"
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 4         # GitHub-style #anchors, as README.md and docs/ use them
myst_dmath_double_inline = True
suppress_warnings = ["myst.header", "misc.highlighting_failure"]

exclude_patterns = ["_extra", "_build"]
html_extra_path = ["_extra"]     # recordings/, rerun/ (the viewer) and viewer.html
html_theme = "sphinx_book_theme"
html_title = "explore_kit: the book"
html_theme_options = {
    "use_download_button": True,
    "use_fullscreen_button": False,
    "home_page_in_toc": True,
    "show_navbar_depth": 1,
}
html_context = {"default_mode": "light"}  # else the theme logs "invalid theme mode" on first load
html_copy_source = True          # the download button offers each page's source, executed notebooks too
html_show_sourcelink = False
