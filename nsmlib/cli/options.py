"""The command line's options and choices, built from the registries.

Every ``choices`` and help text that lists bound methods, solve methods, worst-case methods or
readers reads its registry (:data:`nsmlib.bounds.BOUND_METHODS`, :data:`nsmlib.methods.METHODS`,
:data:`nsmlib.robustness.METHODS`, :data:`nsmlib.io.FILE_READERS`) each time a parser is built,
so an entry added in Python is a choice at once; :func:`readme_tables` writes the README's
tables from the same registries.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable, Iterator

__all__ = [
    "LazyChoices",
    "add_cluster_options",
    "add_invert_options",
    "bound_methods",
    "bounds_help",
    "escape",
    "methods_help",
    "model_help",
    "readme_tables",
    "solve_methods",
    "worst_methods",
]


def bound_methods() -> list[str]:
    """The bound methods of the registry (:data:`nsmlib.bounds.BOUND_METHODS`), as it is now:
    an entry added in Python is a choice of ``--bounds`` and ``bounds --method``."""
    from nsmlib.bounds import BOUND_METHODS

    return BOUND_METHODS.names()


def solve_methods() -> list[str]:
    """The solve methods of the registry (:data:`nsmlib.methods.METHODS`), as it is now."""
    from nsmlib.methods import METHODS

    return METHODS.names()


def escape(text: str) -> str:
    """A registry's words as an argparse help string (which %-formats it)."""
    return text.replace("%", "%%")


class LazyChoices:
    """An option's ``choices`` read from a registry each time argparse looks at them (checking a
    value, writing the help), not when the parser is built: a registry that is slow to import
    costs nothing to a command that does not use it."""

    def __init__(self, read: Callable[[], Iterable[str]]) -> None:
        self._read = read

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._read()))

    def __contains__(self, value: object) -> bool:
        return value in list(self._read())

    def __len__(self) -> int:
        return len(list(self._read()))


def worst_methods() -> list[str]:
    """The worst-case methods (:data:`nsmlib.robustness.METHODS`: the solve methods of
    :data:`nsmlib.methods.METHODS` that answer worst cases), as they are now."""
    from nsmlib import robustness

    return list(robustness.METHODS)


def bounds_help(default: str) -> str:
    from nsmlib.bounds import BOUND_METHODS

    text = f"how the pre-activation bounds are computed (default {default}): {BOUND_METHODS.help()}"
    return escape(text)


def methods_help() -> str:
    from nsmlib.methods import METHODS

    return escape(
        "the solve method, overriding --solver (any name registered in nsmlib.methods.METHODS): "
        f"{METHODS.help()}"
    )


def model_help() -> str:
    """``MODEL``'s help: the suffixes of :data:`nsmlib.io.FILE_READERS`, as it is now."""
    from nsmlib.io import FILE_READERS

    return escape(f"a model file ({', '.join(FILE_READERS)}) or a shipped surrogate's name")


def readme_tables() -> str:
    """The README's tables of the bound methods, the solve methods and the readers, built from
    their registries (:data:`nsmlib.bounds.BOUND_METHODS`, :data:`nsmlib.methods.METHODS`,
    :data:`nsmlib.io.FILE_READERS`); ``tests/test_registries.py`` checks that the README holds
    exactly this text.

    Returns
    -------
    str
        Markdown: a heading line and a table per registry, separated by blank lines.
    """
    from nsmlib.bounds import BOUND_METHODS
    from nsmlib.io import FILE_READERS
    from nsmlib.methods import METHODS

    parts = [
        (
            "Bound methods (`nsmlib.bounds.BOUND_METHODS`; `invert --bounds`, `bounds --method`, "
            "App 1's bound picker):",
            BOUND_METHODS.markdown_table(),
        ),
        (
            "Solve methods (`nsmlib.methods.METHODS`; `invert --method`, "
            "`InverseProblem.solve(method=...)`):",
            METHODS.markdown_table(),
        ),
        (
            "Readers (`nsmlib.io.FILE_READERS`, by file suffix; `MODEL`, "
            "`nsmlib.read_network`, App 1's upload):",
            FILE_READERS.markdown_table(("suffix", "label", "what it reads")),
        ),
    ]
    return "\n".join(f"{head}\n\n{table}" for head, table in parts)


def add_invert_options(p: argparse.ArgumentParser) -> None:
    """The options that ``invert`` and ``batch`` share (box, bounds, solver, constraints)."""
    p.add_argument("model", help=model_help())
    p.add_argument("--lower", default="0", help="number or comma list per input (default 0)")
    p.add_argument("--upper", default="1", help="number or comma list per input (default 1)")
    p.add_argument("--bounds", default="auto", choices=bound_methods(), help=bounds_help("auto"))
    p.add_argument("--time-limit", type=float, default=60.0, help="seconds (default 60)")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--mip-gap", type=float, default=1e-4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--select", type=int, default=None, help="at most D inputs non-zero")
    p.add_argument(
        "--grid", default=None, help="steps K (or a comma list): x = lower + j (upper-lower)/K"
    )
    p.add_argument("--sum", type=float, default=None, help="the inputs must sum to S")
    p.add_argument(
        "--solver",
        default="auto",
        choices=["auto", "milp", "bab"],
        help="milp: HiGHS on the big-M MILP; bab: nsmlib's branch-and-bound; auto: by size",
    )
    p.add_argument(
        "--method",
        default=None,
        choices=solve_methods(),
        help=methods_help(),
    )
    p.add_argument(
        "--start",
        default="gradient",
        choices=["gradient", "none"],
        help="starting design: a polished gradient search (default) or none",
    )
    p.add_argument(
        "--hybrid",
        action="store_true",
        help="run the neural adjoint beside the MILP, handing its designs to HiGHS",
    )


def add_cluster_options(p: argparse.ArgumentParser, jobs_alias: bool = False) -> None:
    flags = ["--workers", "--jobs"] if jobs_alias else ["--workers"]
    p.add_argument(
        *flags,
        dest="workers",
        type=int,
        default=None,
        help="Dask workers of a local cluster (default: the cores)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        help="address of a running Dask scheduler, tcp://host:port or host:port "
        "(default: $DASK_SCHEDULER_ADDRESS)",
    )
