"""How many threads torch may use for nsmlib's gradient work (one by default).

nsmlib's torch work is small: batched descents through surrogates of a few hundred ReLUs (the
neural adjoint, starting designs, the tandem) and the training of such surrogates.  torch's
intra-op thread pool gains nothing there on a quiet machine, and on a busy one it is a
disaster: its threads wait for each other by spinning, so a descent that takes 0.3 s on one
thread took 33 s on two beside two CPU-bound processes (a class server during a lab).  Every
entry point that runs torch therefore takes ``threads`` (default 1; ``None`` leaves torch's
own setting) and runs inside :func:`torch_threads`.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
from collections.abc import Callable, Iterator
from typing import ParamSpec, TypeVar

from nsmlib import validate

P = ParamSpec("P")
R = TypeVar("R")


@contextlib.contextmanager
def torch_threads(threads: int | None = 1, name: str = "threads") -> Iterator[None]:
    """torch's intra-op threads set to ``threads`` in the block, restored after it.

    Parameters
    ----------
    threads
        At least 1 (capped at the machine's cores); ``None`` leaves torch's setting alone.
    name
        How an error names the option.

    Raises
    ------
    nsmlib.errors.InputError
        When ``threads`` is not a whole number of at least 1.
    """
    n, _ = validate.threads(threads, name)
    if n is None:
        yield
        return
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def uses_torch_threads(fn: Callable[P, R]) -> Callable[P, R]:
    """Run ``fn`` inside :func:`torch_threads` with its own ``threads`` argument.

    ``fn`` declares ``threads`` in its signature (documented there); the wrapper reads it, as
    passed or by default, and sets torch's threads around the call.
    """
    sig = inspect.signature(fn)
    default = sig.parameters["threads"].default

    @functools.wraps(fn)
    def run(*args: P.args, **kwargs: P.kwargs) -> R:
        threads = sig.bind_partial(*args, **kwargs).arguments.get("threads", default)
        with torch_threads(threads):
            return fn(*args, **kwargs)

    return run
