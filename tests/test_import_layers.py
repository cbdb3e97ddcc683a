"""Imports only go down: every import of ``nsmlib.*`` anywhere in a module (at module level,
inside functions, under ``TYPE_CHECKING``) reaches a unit lower in :data:`LAYERS` or its own.

A unit is a top-level module or subpackage of nsmlib.  Importing a name of the package facade
(``from nsmlib import InverseProblem``) counts as importing the facade, which sits above the
library and below the apps.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "nsmlib"

#: bottom to top; a unit may import only units before it
LAYERS = [
    "errors",
    "validate",
    "registry",
    "torch_threads",
    "network",
    "result",
    "tasks",
    "formulation",
    "solvers",
    "io",
    "physics",
    "shipped",
    "bounds",
    "design",
    "heuristics",
    "bab",
    "methods",
    "problem",
    "surrogates",
    "scaleout",
    "robustness",
    "analysis",
    "baselines",
    "plots",
    "report",
    "__init__",  # the facade: re-exports the library
    "apps",
    "serve",
    "course",
    "cli",
    "__main__",
]
FACADE_CONSTANTS = {"__version__"}


def _units(package: Path = PACKAGE) -> set[str]:
    out = {p.stem for p in package.glob("*.py")}
    out |= {p.name for p in package.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    return out


def _unit_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "nsmlib":
        return None
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path, package: Path = PACKAGE) -> list[tuple[int, str, str]]:
    """``(line, imported module or facade name, unit)`` for every nsmlib import in ``path``."""
    rel = path.relative_to(package.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    units = _units(package)
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, _unit_of(a.name)) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = parts[: len(parts) - node.level + (1 if path.name == "__init__.py" else 0)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module == "nsmlib":  # names of the facade, or submodules
                for a in node.names:
                    if a.name in units:
                        out.append((node.lineno, f"nsmlib.{a.name}", a.name))
                    elif a.name not in FACADE_CONSTANTS:
                        out.append((node.lineno, f"nsmlib.{a.name}", "__init__"))
            else:
                out.append((node.lineno, module, _unit_of(module)))
    return [(line, mod, unit) for line, mod, unit in out if unit is not None]


def _own_unit(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return "__init__" if rel == Path("__init__.py") else rel.parts[0].removesuffix(".py")


def test_every_unit_has_a_place_in_the_layers():
    missing = sorted(_units() - set(LAYERS))
    assert not missing, f"place these units in LAYERS (tests/test_import_layers.py): {missing}"


def test_imports_only_go_down():
    rank = {u: i for i, u in enumerate(LAYERS)}
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        own = _own_unit(path)
        for line, module, unit in _imports(path):
            if unit != own and rank.get(unit, -1) >= rank[own]:
                upward.append(f"{path.relative_to(PACKAGE.parent)}:{line} ({own}) -> {module}")
    assert not upward, "imports that go up:\n" + "\n".join(upward)


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("from nsmlib.problem import InverseProblem", ["problem"]),
        ("def f():\n    from nsmlib import InverseProblem", ["__init__"]),
        ("from nsmlib import validate, __version__", ["validate"]),
        ("import nsmlib.bab.core", ["bab"]),
        ("if TYPE_CHECKING:\n    from nsmlib.methods import SolveClock", ["methods"]),
        ("from ..methods import METHODS", ["methods"]),
    ],
)
def test_the_reader_sees_every_kind_of_import(tmp_path, source, expected):
    fake = tmp_path / "nsmlib"
    (fake / "bounds").mkdir(parents=True)
    for unit in ("problem", "validate", "bab", "methods"):
        (fake / f"{unit}.py").write_text("")
    (fake / "bounds" / "__init__.py").write_text("")
    (fake / "bounds" / "x.py").write_text(source)
    assert [u for _, _, u in _imports(fake / "bounds" / "x.py", fake)] == expected
