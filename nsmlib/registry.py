"""Registries: named entries (a callable with its label and one-line description).

Every menu of choices (the command line's ``choices``, the apps' dropdowns, the README's
tables) is built from a :class:`Registry`, so an entry added in Python appears everywhere
without another edit.  A registry is a ``dict`` from name to callable, so ``REG[name](...)``
calls an entry and ``REG[name] = fn`` adds one (its label is then its name, its description
the first line of its docstring); :meth:`Registry.add` sets both explicitly.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

__all__ = ["Entry", "Registry"]


@dataclass(frozen=True)
class Entry:
    """One registered choice.

    Attributes
    ----------
    name
        The key: what the command line and the API take.
    label
        A short name for menus.
    description
        One line: what the entry does.
    fn
        The callable.
    """

    name: str
    label: str
    description: str
    fn: Callable


def _first_line(fn: Callable) -> str:
    doc = (getattr(fn, "__doc__", None) or "").strip()
    return doc.split("\n\n")[0].replace("\n", " ").strip() if doc else ""


class Registry(dict):
    """A ``dict`` name -> callable that also keeps each entry's label and description.

    Parameters
    ----------
    what
        What the entries are, for messages (``"bound method"``).
    """

    def __init__(self, what: str) -> None:
        super().__init__()
        self.what = what
        self._meta: dict[str, tuple[str, str]] = {}

    def add(self, name: str, fn: Callable, label: str | None = None, description: str = "") -> None:
        """Register ``fn`` under ``name`` with a menu ``label`` and a one-line ``description``."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"a {self.what}'s name must be a non-empty string, not {name!r}")
        if not callable(fn):
            raise TypeError(f"{self.what} {name!r} must be callable, not {type(fn).__name__}")
        super().__setitem__(name, fn)
        self._meta[name] = (label or name, description or _first_line(fn))

    def __setitem__(self, name: str, fn: Callable) -> None:
        label, description = self._meta.get(name, (None, ""))
        self.add(name, fn, label, description)

    def __delitem__(self, name: str) -> None:
        super().__delitem__(name)
        self._meta.pop(name, None)

    def pop(self, name, *default):  # type: ignore[override]
        self._meta.pop(name, None)
        return super().pop(name, *default)

    def update(self, *args, **kw) -> None:  # type: ignore[override]
        for name, fn in dict(*args, **kw).items():
            self[name] = fn

    def copy(self) -> Registry:  # type: ignore[override]
        out = Registry(self.what)
        for e in self.entries():
            out.add(e.name, e.fn, e.label, e.description)
        return out

    def entry(self, name: str) -> Entry:
        """The :class:`Entry` registered under ``name`` (``KeyError`` if none)."""
        fn = super().__getitem__(name)
        label, description = self._meta.get(name, (name, _first_line(fn)))
        return Entry(name, label, description, fn)

    def entries(self) -> Iterator[Entry]:
        """Every entry, in the order they were added."""
        return (self.entry(n) for n in self)

    def names(self) -> list[str]:
        """The registered names, in the order they were added."""
        return list(self)

    def label(self, name: str) -> str:
        """The menu label of ``name``."""
        return self.entry(name).label

    def description(self, name: str) -> str:
        """The one-line description of ``name``."""
        return self.entry(name).description

    def markdown_table(self, header: tuple[str, str] = ("name", "what it does")) -> str:
        """A Markdown table of the entries (for the README)."""
        rows = [f"| {header[0]} | {header[1]} |", "|---|---|"]
        rows += [f"| `{e.name}` | {e.description} |" for e in self.entries()]
        return "\n".join(rows)
