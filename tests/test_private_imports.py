"""No module in nsmlib takes a private name (``_name``, not a dunder) from another module.

A helper that several modules use is public in its home module: a name without the underscore
and a docstring.  Two forms of taking a private name are found, imports inside functions
included:

* ``from nsmlib.x.y import _helper`` (relative imports resolved the same way), and
* ``mod._helper``, where ``mod`` is bound in the file to another nsmlib module
  (``import nsmlib.x.y as mod``, ``from nsmlib.x import y``, or the dotted
  ``nsmlib.x.y._helper`` after ``import nsmlib.x.y``).

A private *module* shared inside its package (``nsmlib/plots/_style.py``,
``nsmlib/io/_onnx_proto.py``) may stay: importing it is not taking a private name, but the names
other modules take from it are public.  A module using its own private names is fine.  Tests,
benchmarks and notebooks may reach private names to test them; the rule is for the package.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "nsmlib"


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _absolute(node: ast.ImportFrom, here: str, is_package: bool) -> str:
    """The module an ``ImportFrom`` names, its relative form resolved from module ``here``."""
    if not node.level:
        return node.module or ""
    base = here.split(".") if is_package else here.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _dotted(node: ast.expr) -> list[str] | None:
    """``a.b.c`` as ``["a", "b", "c"]``; ``None`` for anything but names and attributes."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return [node.id, *reversed(parts)]


def private_imports(root: Path = PACKAGE) -> list[str]:
    """Every place under ``root`` (a package folder) where a module takes a private name from
    another module of the package, as ``"path:line: what"`` (path relative to ``root``'s
    parent), in file and line order."""
    package = root.name
    files = sorted(root.rglob("*.py"))
    modules = {_module_name(p, root) for p in files}
    found: list[tuple[str, int, str]] = []
    for path in files:
        here = _module_name(path, root)
        where = path.relative_to(root.parent).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        bound: dict[str, str] = {}  # a name in this file -> the package module it is bound to
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                source = _absolute(node, here, path.name == "__init__.py")
                if source != package and not source.startswith(package + "."):
                    continue
                for alias in node.names:
                    target = f"{source}.{alias.name}"
                    if target in modules:
                        bound[alias.asname or alias.name] = target
                    elif _private(alias.name) and source != here:
                        found.append((where, node.lineno, f"from {source} import {alias.name}"))
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] != package:
                        continue
                    if alias.asname:
                        bound[alias.asname] = alias.name
                    else:
                        bound[package] = package
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Attribute) and _private(node.attr)):
                continue
            chain = _dotted(node.value)
            if chain is None or chain[0] not in bound:
                continue
            owner = ".".join([bound[chain[0]], *chain[1:]])
            if owner in modules and owner != here and f"{owner}.{node.attr}" not in modules:
                found.append((where, node.lineno, f"{owner}.{node.attr}"))
    return [f"{w}:{line}: {what}" for w, line, what in sorted(set(found))]


def test_the_package_is_found():
    assert (PACKAGE / "__init__.py").is_file()
    assert len(list(PACKAGE.rglob("*.py"))) > 50


def test_no_module_takes_a_private_name_from_another():
    offenders = private_imports()
    assert not offenders, (
        "private names taken across modules (make each public in its home module):\n"
        + "\n".join(offenders)
    )


def test_the_scanner_on_a_hand_made_package(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from pkg.a import public\n")
    (pkg / "a.py").write_text(
        "import pkg.a as me\n\n"
        "def _helper():\n    return 1\n\n\n"
        "def public():\n    return _helper() + me._helper()\n"  # its own private name: fine
    )
    (pkg / "sub" / "__init__.py").write_text("from . import _shared\nfrom ._shared import TABLE\n")
    (pkg / "sub" / "_shared.py").write_text("TABLE = {}\n_CACHE = {}\n")
    (pkg / "b.py").write_text(
        "import os\n"
        "import pkg.a as a\n"
        "import pkg.sub._shared\n"
        "from pkg import a as also\n"
        "from pkg.a import __doc__, _helper, public\n"  # 5: _helper
        "from pkg.sub._shared import TABLE\n"
        "from .sub import _shared\n\n\n"
        "def f(obj):\n"
        "    from .a import _helper as h\n"  # 11
        "    os._exit, obj._private, _shared.TABLE, pkg.sub._shared.TABLE\n"
        "    return a._helper, also._helper, pkg.sub._shared._CACHE\n"  # 13: three
    )
    (pkg / "sub" / "c.py").write_text("from .. import a\nfrom ..a import _helper\n\na._helper\n")
    assert private_imports(pkg) == [
        "pkg/b.py:5: from pkg.a import _helper",
        "pkg/b.py:11: from pkg.a import _helper",
        "pkg/b.py:13: pkg.a._helper",
        "pkg/b.py:13: pkg.sub._shared._CACHE",
        "pkg/sub/c.py:2: from pkg.a import _helper",
        "pkg/sub/c.py:4: pkg.a._helper",
    ]
