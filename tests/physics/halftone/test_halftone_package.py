"""The package :mod:`nsmlib.physics.halftone` re-exports every public name of its modules."""

from __future__ import annotations

import ast
import inspect

import pytest

from nsmlib.physics import halftone as ht
from nsmlib.physics.halftone import inks, model, painting

ENTRY_POINTS = {"main"}
"""Public but not re-exported: ``python -m nsmlib.physics.halftone`` runs ``inks.main``."""


def _defined(module) -> list[str]:
    """Public names a module defines at top level (functions, classes, constants)."""
    names = []
    for node in ast.parse(inspect.getsource(module)).body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.append(node.name)
        elif isinstance(node, ast.Assign):
            names += [t.id for t in node.targets if isinstance(t, ast.Name)]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.append(node.target.id)
    return [n for n in names if not n.startswith("_") and n not in ENTRY_POINTS]


@pytest.mark.parametrize("module", [model, painting, inks], ids=lambda m: m.__name__)
def test_every_public_name_is_reexported(module) -> None:
    names = _defined(module)
    assert names
    for name in names:
        assert name in ht.__all__, name
        assert getattr(ht, name) is getattr(module, name), name


def test_all_names_exist_and_the_library_file_is_package_data() -> None:
    assert sorted(ht.__all__) == sorted(_defined(model) + _defined(painting) + _defined(inks))
    assert ht.INK_LIBRARY_PATH.is_file()
    assert ht.INK_LIBRARY_PATH.parent.name == "data"
    assert ht.INK_LIBRARY_PATH.parent.parent.name == "physics"
