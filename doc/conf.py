"""Sphinx configuration of lugre_tire_ros's documentation (MyST Markdown).

Built by `make docs` (sphinx-build -W: warnings are errors) and found by rosdoc2, which runs
Sphinx on the conventional `doc/` directory of a package when it holds a conf.py. The API pages
import the package, so it must be importable (the Makefile's venv, or a built colcon workspace).
"""

import os
import sys

# rosdoc2 copies doc/ into a build directory inside the package and execs this file from its own
# conf.py there: __file__ is that one's, so the package's root is looked for upwards.
HERE = os.path.dirname(os.path.abspath(__file__)) if "__file__" in globals() else os.getcwd()


def _package_root(directory):
    """The first directory upwards that holds package.xml and lugre_tire_ros/, or None."""
    while True:
        if os.path.isfile(os.path.join(directory, "package.xml")) and os.path.isfile(
            os.path.join(directory, "lugre_tire_ros", "__init__.py")
        ):
            return directory
        parent = os.path.dirname(directory)
        if parent == directory:
            return None
        directory = parent


ROOT = _package_root(HERE)
if ROOT is not None and ROOT not in sys.path:
    sys.path.insert(0, ROOT)

project = "lugre_tire_ros"
author = "lugre_tire_ros maintainers"
copyright = "lugre_tire_ros maintainers, Apache-2.0"
release = "0.1.0"

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
master_doc = "index"
root_doc = "index"
exclude_patterns = ["_build", "results", "README.md", "_generated"]
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False}
html_theme = "alabaster"
html_title = "lugre_tire_ros"

# The paper's Figures 4-6 (doc/model.md) are drawn by the package itself, not committed:
# `make docs` draws them first (lugre-tire figures --out doc/_generated); a build without them
# (rosdoc2) draws them here, in a few seconds.
_FIGURES = os.path.join(HERE, "_generated")
if not all(os.path.exists(os.path.join(_FIGURES, f"figure{k}.png")) for k in (4, 5, 6)):
    try:
        import matplotlib

        matplotlib.use("Agg")
        from lugre_tire_ros.api.figures import make_figures
    except ImportError as error:  # the package not built here: the pages build without the figures
        print(f"conf.py: not drawing the paper's figures ({error})", file=sys.stderr)
    else:
        make_figures(_FIGURES)


# The performance page's latest results: for each benchmark table, its newest dated run under
# doc/results/ (written by `make bench`, i.e. `python -m benchmarks --results doc/results`);
# --quick runs (small sizes) are not shown.
_RESULTS = os.path.join(HERE, "results")
if not os.path.isdir(_RESULTS) and ROOT is not None:
    _RESULTS = os.path.join(ROOT, "doc", "results")


def _latest_results(results, page):
    import csv

    runs = sorted(
        d
        for d in (os.listdir(results) if os.path.isdir(results) else [])
        if os.path.isdir(os.path.join(results, d)) and not d.endswith("-quick")
    )
    latest = {}
    for run in runs:
        for name in sorted(os.listdir(os.path.join(results, run))):
            if name.endswith(".md"):
                latest[name[:-3]] = run
    lines = []
    for section, run in latest.items():
        directory = os.path.join(results, run)
        with open(os.path.join(directory, f"{section}.md")) as handle:
            table = handle.read().split("\n\n", 1)[1]  # the first paragraph is the machine
        about = {}
        if os.path.exists(os.path.join(directory, "machine.csv")):
            with open(os.path.join(directory, "machine.csv"), newline="") as handle:
                about = {row["key"]: row["value"] for row in csv.DictReader(handle)}
        cores = about.get("cpu", "").rsplit(" x ", 1)[-1]
        lines += [
            table.strip(),
            "",
            f"Measured {about.get('date', run).split()[0]} ({cores} cores, Python "
            f"{about.get('python', '?')}, NumPy {about.get('numpy', '?')}); files: "
            f"`doc/results/{run}/{section}.csv`, `{section}.md`, `machine.csv`.",
            "",
        ]
    if not lines:
        lines = ["No result files yet: `make bench` writes them.", ""]
    os.makedirs(os.path.dirname(page), exist_ok=True)
    with open(page, "w") as handle:
        handle.write("\n".join(lines))


_latest_results(_RESULTS, os.path.join(_FIGURES, "results.md"))


def _plain_pipes(app, what, name, obj, options, lines):
    """Docstrings write |v_r| for a magnitude, which reStructuredText reads as a substitution."""
    lines[:] = [line.replace("|", "\\|") for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _plain_pipes)
