"""No function in nsmlib is 100 lines or more (docstring included).

A function's length is ``end_lineno - lineno + 1`` of its AST node, from the ``def`` line to
its last line (decorators not counted); nested functions and methods are measured too.  A long
function is split into parts that have names (private helpers in the same module, or small
dataclasses for long parameter lists).
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "nsmlib"
MAX_LINES = 100
"""A function of this many lines or more fails the test."""


def long_functions(root: Path = PACKAGE, limit: int = MAX_LINES) -> list[tuple[int, str, str]]:
    """``(lines, path relative to the repository, qualified name)`` of every function under
    ``root`` of ``limit`` lines or more, longest first."""
    found = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        found += _walk(tree, path.relative_to(root.parent).as_posix(), "", limit)
    return sorted(found, key=lambda f: (-f[0], f[1], f[2]))


def _walk(node: ast.AST, where: str, prefix: str, limit: int) -> list[tuple[int, str, str]]:
    out = []
    for child in ast.iter_child_nodes(node):
        name = prefix
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            name = f"{prefix}{child.name}"
            if not isinstance(child, ast.ClassDef):
                lines = child.end_lineno - child.lineno + 1
                if lines >= limit:
                    out.append((lines, where, name))
            name += "."
        out += _walk(child, where, name, limit)
    return out


def test_the_package_is_found():
    assert (PACKAGE / "__init__.py").is_file()
    assert len(list(PACKAGE.rglob("*.py"))) > 50


def test_the_measure_counts_def_to_last_line(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(97))
    deeper = "\n".join(f"        x{i} = {i}" for i in range(97))
    (pkg / "m.py").write_text(
        f"def short():\n{body}\n    return 0\n\n\n"  # 99 lines
        f"class K:\n    def long(self):\n{deeper}\n        return 1\n"  # 99 lines, nested deeper
        f"\n\ndef longest():\n    '''doc'''\n{body}\n    return 2\n"  # 100 lines
    )
    assert long_functions(pkg, limit=100) == [(100, "pkg/m.py", "longest")]
    assert [f[2] for f in long_functions(pkg, limit=99)] == ["longest", "K.long", "short"]


def test_no_function_is_100_lines_or_more():
    offenders = long_functions()
    listing = "\n".join(f"  {n} lines  {path}  {name}" for n, path, name in offenders)
    assert not offenders, (
        f"{len(offenders)} function(s) of {MAX_LINES} lines or more (split them into named "
        f"parts):\n{listing}"
    )
