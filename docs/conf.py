"""Sphinx configuration of the documentation: ``python -m sphinx -W -n -b html docs docs/_build``.

The API reference is built from the docstrings (autodoc), the command-line reference from the
program's own parser and the options' tables from the registered plugins (``_ext/inquire_docs.py``);
``-W -n`` turns every warning, a broken cross-reference included, into an error (``.ci/run``
builds it so).  Nothing is fetched: references to numpy, matplotlib and the standard library
are not linked.
"""

import sys
from pathlib import Path

import inquire_opt

sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

project = "inquire-opt"
author = "inquire-opt contributors"
release = inquire_opt.__version__
extensions = ["sphinx.ext.autodoc", "inquire_docs"]
exclude_patterns = ["_build"]
# docstrings write the likelihood's sets as |c+| and |c-| (their sizes): plain text, not substitutions
rst_prolog = """
.. |c+| replace:: \\|c+\\|
.. |c-| replace:: \\|c-\\|
"""
html_theme = "alabaster"
# wide enough for the results pages' tables of eight conditions
html_theme_options = {"page_width": "1200px", "body_max_width": "none"}
autodoc_typehints = "none"  # the signatures' annotations name numpy and typing objects we do not link
autodoc_default_options = {"member-order": "bysource"}
# names outside this project (no intersphinx: nothing is downloaded)
nitpick_ignore_regex = [
    ("py:.*", r"(np|numpy|matplotlib|typing|collections|os|pathlib|argparse|dataclasses|joblib|ray)(\..*)?"),
    ("py:.*", r"(str|int|float|bool|dict|list|tuple|set|None|Any|Mapping|Sequence|Callable|Iterable|Path)"),
    ("py:.*", r"(KeyboardInterrupt|ValueError|TypeError|OSError|Exception)"),
]


def _canonical_name(target):
    """Where a re-exported name is documented: ``inquire_opt.running.config.ExperimentConfig``
    (an import path kept after a module was split) -> the class's own module and name."""
    import importlib

    module, _, attr = target.rpartition(".")
    if not module.startswith("inquire_opt"):
        return None
    try:
        obj = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError, ValueError):
        return None
    owner, name = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    return f"{owner}.{name}" if owner and name else None


def _resolve_short_names(app, env, node, contnode):
    """A docstring's short reference (``Belief``, ``curves.cost_auc``) names the one documented
    object whose full name ends with it; a reference that names none, or several, stays broken
    (and fails the build under ``-n -W``)."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "").lstrip(".~")
    if target.startswith("inquire_opt.") and target.count(".") >= 1:
        target = target.split(".", 1)[1]  # the top level re-exports: inquire_opt.Belief is core.types.Belief
    domain = env.get_domain("py")
    matches = sorted({name for name in domain.objects if name == target or name.endswith("." + target)})
    if len(matches) != 1:
        canonical = _canonical_name(node.get("reftarget", "").lstrip(".~"))
        matches = [canonical] if canonical in domain.objects else []
    if len(matches) != 1:
        return None
    from sphinx.util.nodes import make_refnode

    docname = domain.objects[matches[0]].docname
    return make_refnode(app.builder, node["refdoc"], docname, matches[0], contnode, matches[0])


def setup(app):
    app.connect("missing-reference", _resolve_short_names)
