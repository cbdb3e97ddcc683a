"""Registries: named entries (a callable with its label and one-line description).

Every menu of choices (the command line's ``choices``, the apps' dropdowns, the README's
tables) is built from a :class:`Registry`, so an entry added in Python appears everywhere
without another edit.  A registry is a ``dict`` from name to callable, so ``REG[name](...)``
calls an entry and ``REG[name] = fn`` adds one (its label is then its name, its description
the first line of its docstring); :meth:`Registry.add` sets both explicitly, and
:meth:`Registry.register` does the same as a decorator::

    from nsmlib.bounds import BOUND_METHODS, interval_bounds

    @BOUND_METHODS.register("ibp2", "interval (again)", "interval bounds, under another name")
    def ibp2(network, lower, upper, **options):
        return interval_bounds(network, lower, upper, **options)

The registries: :data:`nsmlib.bounds.BOUND_METHODS` (bound methods),
:data:`nsmlib.methods.METHODS` (solve methods) and :data:`nsmlib.io.FILE_READERS` (model
readers, by file suffix).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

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


def _one_line(text: str) -> str:
    """``text`` with its line breaks and runs of spaces folded into single spaces."""
    return " ".join(str(text).split())


class Registry(dict):
    """A ``dict`` name -> callable that also keeps each entry's label and description.

    Every way of adding an entry (``REG[name] = fn``, :meth:`add`, :meth:`register`,
    :meth:`update`, :meth:`setdefault`, ``|=``) checks the name and the callable, and every
    way of removing one forgets its label and description.

    Parameters
    ----------
    what
        What the entries are, for messages (``"bound method"``).
    """

    def __init__(self, what: str) -> None:
        super().__init__()
        self.what = what
        self._meta: dict[str, tuple[str, str]] = {}

    # -- adding -------------------------------------------------------------------------

    def add(self, name: str, fn: Callable, label: str | None = None, description: str = "") -> None:
        """Register ``fn`` under ``name`` with a menu ``label`` and a one-line ``description``.

        Parameters
        ----------
        name
            The key (a non-empty string).
        fn
            The callable.
        label
            The menu label (default: ``name``).
        description
            One line (default: the first paragraph of ``fn``'s docstring, else
            ``"<what> '<name>'"``: never empty); line breaks are folded into spaces.

        Raises
        ------
        ValueError
            For an empty or non-string name.
        TypeError
            For an ``fn`` that is not callable.
        """
        if not isinstance(name, str) or not name:
            raise ValueError(f"a {self.what}'s name must be a non-empty string, not {name!r}")
        if not callable(fn):
            raise TypeError(f"{self.what} {name!r} must be callable, not {type(fn).__name__}")
        super().__setitem__(name, fn)
        description = description or _first_line(fn) or f"{self.what} {name!r}"
        self._meta[name] = (_one_line(label or name), _one_line(description))

    def register(
        self, name: str, label: str | None = None, description: str = ""
    ) -> Callable[[Callable], Callable]:
        """A decorator: ``@REG.register(name, label, description)`` adds the function it
        decorates (see :meth:`add`) and returns it unchanged."""

        def decorate(fn: Callable) -> Callable:
            self.add(name, fn, label, description)
            return fn

        return decorate

    def __setitem__(self, name: str, fn: Callable) -> None:
        label, description = self._meta.get(name, (None, ""))
        self.add(name, fn, label, description)

    def update(self, *args: Any, **kw: Callable) -> None:  # type: ignore[override]
        """Add every entry of a mapping (a :class:`Registry`'s with its labels and
        descriptions) or of ``name=fn`` keywords."""
        for other in (*args, kw):
            if isinstance(other, Registry):
                for e in other.entries():
                    self.add(e.name, e.fn, e.label, e.description)
            else:
                for name, fn in dict(other).items():
                    self[name] = fn

    def setdefault(self, name: str, fn: Callable) -> Callable:  # type: ignore[override]
        if name not in self:
            self[name] = fn
        return super().__getitem__(name)

    def __ior__(self, other: Mapping) -> Registry:  # type: ignore[override]
        self.update(other)
        return self

    def __or__(self, other: Mapping) -> Registry:  # type: ignore[override]
        out = self.copy()
        out.update(other)
        return out

    # -- removing -----------------------------------------------------------------------

    def __delitem__(self, name: str) -> None:
        super().__delitem__(name)
        self._meta.pop(name, None)

    def pop(self, name, *default):  # type: ignore[override]
        self._meta.pop(name, None)
        return super().pop(name, *default)

    def popitem(self) -> tuple[str, Callable]:
        name, fn = super().popitem()
        self._meta.pop(name, None)
        return name, fn

    def clear(self) -> None:
        super().clear()
        self._meta.clear()

    # -- copies -------------------------------------------------------------------------

    def copy(self) -> Registry:  # type: ignore[override]
        """A new registry with the same entries, labels and descriptions."""
        out = Registry(self.what)
        out.update(self)
        return out

    def extended(self, extra: Mapping[str, Callable] | None = None) -> Registry:
        """A copy with the entries of ``extra`` added or replacing these (what
        ``InverseProblem(methods=...)`` takes); this registry is untouched."""
        out = self.copy()
        if extra:
            out.update(extra)
        return out

    def __reduce__(self):
        rows = [(e.name, e.fn, e.label, e.description) for e in self.entries()]
        return _rebuild, (self.what, rows)

    # -- reading ------------------------------------------------------------------------

    def entry(self, name: str) -> Entry:
        """The :class:`Entry` registered under ``name`` (``KeyError`` naming the choices)."""
        try:
            fn = super().__getitem__(name)
        except KeyError:
            raise KeyError(
                f"unknown {self.what} {name!r}; choose one of {', '.join(self)}"
            ) from None
        label, description = self._meta[name]
        return Entry(name, label, description, fn)

    def entries(self) -> Iterator[Entry]:
        """Every entry, in the order they were added."""
        return (self.entry(n) for n in list(self))

    def names(self) -> list[str]:
        """The registered names, in the order they were added."""
        return list(self)

    def label(self, name: str) -> str:
        """The menu label of ``name``."""
        return self.entry(name).label

    def description(self, name: str) -> str:
        """The one-line description of ``name``."""
        return self.entry(name).description

    def menu(self) -> list[tuple[str, str]]:
        """``[(label, name), ...]``, in order: the ``options`` of an ipywidgets menu."""
        return [(e.label, e.name) for e in self.entries()]

    def help(self) -> str:
        """``"name: description; ..."``: one line for a command-line option's help."""
        return "; ".join(f"{e.name}: {e.description}" for e in self.entries())

    def markdown_table(
        self, header: tuple[str, str, str] = ("name", "label", "what it does")
    ) -> str:
        """A Markdown table of the entries, one row each (for the README), ending in a newline."""
        rows = [f"| {' | '.join(header)} |", "|---|---|---|"]
        rows += [
            f"| `{e.name}` | {_cell(e.label)} | {_cell(e.description)} |" for e in self.entries()
        ]
        return "\n".join(rows) + "\n"


def _cell(text: str) -> str:
    """``text`` for a Markdown table cell (its pipes escaped)."""
    return text.replace("|", "\\|")


def _rebuild(what: str, rows: Iterable[tuple[str, Callable, str, str]]) -> Registry:
    """A :class:`Registry` from its pickled rows (``__setitem__`` needs its labels first)."""
    out = Registry(what)
    for name, fn, label, description in rows:
        out.add(name, fn, label, description)
    return out
