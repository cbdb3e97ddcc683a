"""Widget apps of the MINID Workbench, each served by a thin voila notebook in ``apps/``.

* :class:`~nsmlib.apps.inversion.InversionApp` (``apps/01-inversion.ipynb``): pick a shipped
  surrogate, set a target, solve and certify the inverse design.
* :class:`~nsmlib.apps.selection.SelectionApp` (``apps/02-material-selection.ipynb``): choose
  at most D of K inks for several targets at once.
* :class:`~nsmlib.apps.gapwatch.GapWatchApp` (``apps/03-gap-watch.ipynb``): watch the incumbent
  and the bound of the MILP alone, the NA + MILP hybrid or the branch-and-bound close live.
* :class:`~nsmlib.apps.explorer.BranchingExplorerApp` (``apps/04-branching-explorer.ipynb``):
  run nsmlib's branch-and-bound, step through its tree, click a node to see its box and bounds.
* :class:`~nsmlib.apps.robust.RobustDesignsApp` (``apps/05-robust-designs.ipynb``): search
  candidate designs, certify each one's worst case within eps, compare them in a bubble plot.

Apps load lazily (``from nsmlib.apps import InversionApp`` imports only that app's module).
"""

from __future__ import annotations

import importlib
from typing import Any

_APPS = {
    "InversionApp": "nsmlib.apps.inversion",
    "SelectionApp": "nsmlib.apps.selection",
    "GapWatchApp": "nsmlib.apps.gapwatch",
    "BranchingExplorerApp": "nsmlib.apps.explorer",
    "RobustDesignsApp": "nsmlib.apps.robust",
}

__all__ = sorted(_APPS)


def __getattr__(name: str) -> Any:
    module = _APPS.get(name)
    if module is None:
        raise AttributeError(f"module 'nsmlib.apps' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
