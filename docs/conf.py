"""Sphinx configuration of the API reference (``make docs``: HTML in ``build/docs/``).

Every page names the modules it documents with the ``nsm-modules`` directive (defined here): a
package expands to its own docstring and public names, then one section per public submodule,
found in the package tree when the page is read, so a module added later appears without an
edit here.  A module that is not there at all is left out (the pages may name a module before it
lands); one that is there and fails to import fails the build.  Docstrings are numpy style
(numpydoc); ``:math:`` and ``.. math::`` are typeset by the MathJax 2 that the course book also
uses (``jupyter-server-mathjax``), copied beside the pages, so the reference needs no network
(and no intersphinx: names of other projects stay plain text).  A reference to a re-exported
name, or a short name that exactly one documented object has, links to where that object is
documented (:func:`resolve_reexport`).
"""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
import re
import shutil
import sys
import types
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from sphinx.util.nodes import nested_parse_with_titles

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

project = "MINID Workbench (nsmlib)"
copyright = "the MINID Workbench authors"
extensions = ["sphinx.ext.autodoc", "numpydoc", "sphinx.ext.mathjax"]
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_title = "nsmlib API reference"
html_static_path: list[str] = []
# the pages carry no copies of their reST sources
html_copy_source = False
html_show_sourcelink = False

# autodoc: members with docstrings, in source order; signatures keep their type hints.  Each
# automodule names its members (``:members:``, written by ``nsm-modules``): a default
# ``members`` here would also pull in names that a ``:members: a, b`` list leaves out
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "signature"
# fully qualified: in "short" form a dataclass field typed ``np.ndarray | None`` shows as
# ``~numpy.ndarray | None`` (the tilde is parsed as an operator, not as the short-name mark)
autodoc_typehints_format = "fully-qualified"
autodoc_preserve_defaults = True

# numpydoc: the classes' methods are documented by autodoc itself (no autosummary tables of
# members, which would need a stub page per member)
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# MathJax 2 from beside the pages (``_static/mathjax``, copied by :func:`copy_mathjax`), with
# the configuration the course book loads (``nsmlib.course.book.MATHJAX_URL``: the combined
# TeX-AMS-MML_HTMLorMML-full file and Safe mode) and its fonts (only STIX-Web is shipped)
mathjax_path = "mathjax/MathJax.js"
mathjax2_config = {
    "config": ["TeX-AMS-MML_HTMLorMML-full.js", "Safe.js"],
    "HTML-CSS": {
        "availableFonts": [],
        "preferredFont": None,
        "webFont": "STIX-Web",
        "imageFont": None,
    },
}


def mathjax_source() -> Path:
    """The MathJax 2 tree shipped by ``jupyter-server-mathjax``."""
    import jupyter_server_mathjax

    return Path(jupyter_server_mathjax.__file__).parent / "static"


def copy_mathjax(app, exception) -> None:
    """Copy MathJax beside the pages once they are written (``_static/mathjax``)."""
    if exception is None and app.builder.format == "html":
        shutil.copytree(
            mathjax_source(), Path(app.outdir) / "_static" / "mathjax", dirs_exist_ok=True
        )


def _public(name: str) -> bool:
    return not any(part.startswith("_") for part in name.split("."))


def submodules(package) -> list[str]:
    """The public modules under ``package`` (subpackages included, recursively), sorted and
    imported; private ones (a leading underscore) and ``__main__`` are left out.  An import
    error propagates (it fails the build)."""

    def failed(name: str) -> None:
        raise ImportError(f"cannot import {name} while listing {package.__name__}")

    found = []
    for info in pkgutil.walk_packages(package.__path__, package.__name__ + ".", onerror=failed):
        if _public(info.name):
            importlib.import_module(info.name)
            found.append(info.name)
    return sorted(found)


def package_members(package, documented: list[str]) -> list[str] | None:
    """The public names of ``package`` that no submodule of ``documented`` documents: its
    ``__all__`` less what it re-exports from those submodules (``None`` without ``__all__``:
    autodoc then takes what the package itself defines)."""
    names = getattr(package, "__all__", None)
    if names is None:
        return None
    source = Path(package.__file__).read_text(encoding="utf-8")
    kept = []
    for n in names:
        obj = getattr(package, n)
        home = getattr(obj, "__module__", None)
        if isinstance(obj, types.ModuleType) or home in documented:
            continue
        if home is None and not re.search(rf"^{re.escape(n)}\b\s*(:[^=\n]*)?=", source, re.M):
            continue  # a constant (no ``__module__``) that the package imports
        kept.append(n)
    return kept


def automodule(name: str, members: list[str] | None = None) -> list[str]:
    """An ``automodule`` directive: ``members`` named, or (``None``) all documented ones."""
    if members is None:
        option = "   :members:"
    elif members:
        option = f"   :members: {', '.join(members)}"
    else:
        option = "   :no-members:"
    return [f".. automodule:: {name}", option, ""]


def module_rst(name: str) -> list[str]:
    """reStructuredText for one module (a package: its docstring and public names, then each
    public submodule in a section of its own)."""
    if importlib.util.find_spec(name) is None:
        return []
    module = importlib.import_module(name)  # an import error fails the build
    lines = []
    if hasattr(module, "__path__"):
        subs = submodules(module)
        members = package_members(module, subs)
        lines += automodule(name, members)
        for sub in subs:
            title = f"``{sub}``"
            lines += [title, "-" * len(title), ""]
            inner = sys.modules[sub]
            if hasattr(inner, "__path__"):  # a subpackage: what its own modules do not show
                lines += automodule(sub, package_members(inner, subs))
            else:
                lines += automodule(sub)
    else:
        lines += automodule(name)
    return lines


class ModulesDirective(Directive):
    """``.. nsm-modules:: nsmlib.bounds [nsmlib.other ...]``: the API of these modules."""

    required_arguments = 1
    optional_arguments = 20
    has_content = False

    def run(self):
        lines = []
        for name in self.arguments:
            if len(self.arguments) > 1 and importlib.util.find_spec(name) is not None:
                title = f"``{name}``"
                lines += [title, "-" * len(title), ""]
            lines += module_rst(name)
        node = nodes.section()
        node.document = self.state.document
        source = self.state.document.current_source
        nested_parse_with_titles(self.state, StringList(lines, source=source), node)
        return node.children


def _lookup(name: str):
    """The object ``name`` (``nsmlib...``) names, or ``None``."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for part in parts[i:]:
            obj = getattr(obj, part, None)
            if obj is None:
                return None
        return obj
    return None


def _canonical(name: str) -> str | None:
    """Where the object ``name`` names is defined, as a dotted name (``None``: unknown)."""
    obj = _lookup(name)
    if obj is None:
        return None
    if isinstance(obj, types.ModuleType):
        return obj.__name__
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if isinstance(module, str) and isinstance(qualname, str) and "<" not in qualname:
        return f"{module}.{qualname}"
    parent, _, last = name.rpartition(".")
    if "." in parent and not isinstance(_lookup(parent), types.ModuleType):
        home = _canonical(parent)  # an attribute or property of a re-exported class
        return f"{home}.{last}" if home else None
    return None


def resolve_reexport(app, env, node, contnode):
    """A reference to a re-exported name (``nsmlib.InverseProblem``, a package's ``__all__``)
    goes to the page of the module that defines it, where the object is documented."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip(".~")
    module, cls = node.get("py:module"), node.get("py:class")
    names = [target]
    if module:
        names = ([f"{module}.{cls}.{target}"] if cls else []) + [f"{module}.{target}"] + names
    domain = env.get_domain("py")
    for name in names:
        if not name.startswith("nsmlib."):
            continue
        canonical = _canonical(name) or _defined_at(domain, name)
        if canonical and canonical != name:
            found = domain.resolve_xref(
                env, node["refdoc"], app.builder, node["reftype"], canonical, node, contnode
            )
            if found is not None:
                return found
    # a short name for an object of another module (``layer_bounds``, ``Simulator.sample``):
    # the one documented object of that name, if there is exactly one
    suffix = "." + target
    unique = [n for n in domain.objects if n.startswith("nsmlib.") and n.endswith(suffix)]
    if len(unique) == 1:
        return domain.resolve_xref(
            env, node["refdoc"], app.builder, node["reftype"], unique[0], node, contnode
        )
    return None


def _defined_at(domain, name: str) -> str | None:
    """For a re-exported constant (no ``__module__``): the one documented name under the same
    package that is the very same object."""
    obj = _lookup(name)
    package, _, last = name.rpartition(".")
    if obj is None or not package:
        return None
    found = [
        n
        for n in domain.objects
        if n != name and n.startswith(package + ".") and n.endswith("." + last)
    ]
    found = [n for n in found if _lookup(n) is obj]
    return found[0] if len(found) == 1 else None


def setup(app):
    app.add_directive("nsm-modules", ModulesDirective)
    app.connect("build-finished", copy_mathjax)
    app.connect("missing-reference", resolve_reexport)
    return {"parallel_read_safe": True}
