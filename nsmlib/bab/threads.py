"""How many BLAS threads the searches' numpy products may use.

numpy's matrix products run on its BLAS's thread pool; :func:`blas_threads` limits that pool
for the duration of a search (``threads=1`` by default, so that concurrent solves, Dask workers
and served visitors do not oversubscribe the cores) and restores it afterwards, through
threadpoolctl.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def blas_threads(threads: int | None) -> Iterator[None]:
    """Limit the BLAS pool to ``threads`` (``None``: 1) inside the ``with`` block."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=max(int(threads or 1), 1), user_api="blas"):
        yield
