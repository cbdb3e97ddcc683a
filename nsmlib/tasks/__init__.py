"""The one place nsmlib gets a :class:`distributed.Client`, and the one way it maps tasks.

This is a bottom-floor module: bounds, physics, methods, robustness and the batch runner all map
their tasks through it, and it imports nothing of nsmlib but :mod:`nsmlib.validate` and
:mod:`nsmlib.errors`.

* :func:`client_for` hands out a client: the one given, else the scheduler named by ``scheduler``
  or the ``DASK_SCHEDULER_ADDRESS`` setting (any Dask deployment: SSH, Kubernetes, HPC job
  queues), else a :class:`distributed.LocalCluster` on 127.0.0.1 with ``workers`` single-threaded
  worker processes (default: the cores).  A cluster it started is closed on exit.
* :func:`run_tasks` runs ``fn(item, **shared)`` for every item, on the client's workers or, with
  no client, here, one after the other, and yields ``(index, result)`` as each finishes.  The
  shared arguments are scattered to every worker once; tasks are impure (never deduplicated), and
  a task whose worker dies is rescheduled by Dask on another worker.

Library functions take an optional ``client=`` and never start pools of their own; the command
line makes the client (``--workers N`` / ``--scheduler ADDRESS``).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from nsmlib import validate
from nsmlib.errors import InputError

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"


@contextlib.contextmanager
def client_for(
    client=None,
    workers: int | None = None,
    scheduler: str | None = None,
    dashboard: bool = False,
) -> Iterator[Any]:
    """A :class:`distributed.Client` for the ``with`` block.

    Parameters
    ----------
    client
        An existing client: used as it is and left open.
    workers
        Worker processes of the :class:`~distributed.LocalCluster` started when no client and
        no scheduler is given (default: the cores); one thread each.
    scheduler
        The address of a running scheduler (``tcp://host:8786``); default: the
        ``DASK_SCHEDULER_ADDRESS`` environment variable.
    dashboard
        Unused, kept for callers: the local cluster's dashboard always listens on a free port
        of 127.0.0.1 and shows when ``bokeh`` is installed (:func:`dashboard_link`).
    """
    if client is not None:
        yield client
        return
    from distributed import Client, LocalCluster

    if scheduler:
        address = validate.scheduler(scheduler, "scheduler")
    else:  # the setting is checked under its own name
        address = validate.scheduler(os.environ.get(SCHEDULER_ENV) or None, SCHEDULER_ENV)
    if address:
        try:
            c = Client(address, timeout="10s")
        except (OSError, ValueError, TypeError) as exc:
            raise InputError(f"no Dask scheduler answers at {address} ({exc})") from None
        try:
            yield c
        finally:
            c.close()
        return
    import dask

    n = validate.count(workers, "workers") if workers is not None else validate.cores()
    preload = list(dask.config.get("distributed.worker.preload", None) or [])
    with (
        LocalCluster(
            n_workers=n,
            # Ctrl-C reaches the workers too: they ignore it, this process closes them
            preload=[*preload, "nsmlib.tasks.worker_preload"],
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            # the scheduler serves HTTP (health, and the dashboard with bokeh) in any case:
            # on a free port of the loopback address, never on every interface
            dashboard_address="127.0.0.1:0",
            worker_dashboard_address="127.0.0.1:0",
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c


def dashboard_link(client) -> str | None:
    """The client's dashboard address, when one runs."""
    try:
        link = client.dashboard_link
    except Exception:  # no bokeh, or a scheduler without a dashboard
        return None
    return link or None


def run_tasks(
    fn: Callable,
    items: Iterable,
    client=None,
    shared: dict | None = None,
) -> Iterator[tuple[int, Any]]:
    """``(index, fn(item, **shared))`` for every item, in the order they finish.

    With ``client=None`` the tasks run here, in order.  Otherwise ``shared`` is scattered to
    every worker once and one task per item is submitted; a worker that dies costs nothing but
    the time of its running task, which Dask runs again elsewhere.
    """
    items = list(items)
    shared = dict(shared or {})
    if client is None:
        for i, item in enumerate(items):
            yield i, fn(item, **shared)
        return
    from distributed import as_completed

    scattered = {k: client.scatter([v], broadcast=True, hash=False)[0] for k, v in shared.items()}
    futures = client.map(fn, items, pure=False, **scattered)
    index = {f.key: i for i, f in enumerate(futures)}
    try:
        for fut in as_completed(futures):
            yield index[fut.key], fut.result()
    finally:
        for fut in futures:
            fut.cancel()
