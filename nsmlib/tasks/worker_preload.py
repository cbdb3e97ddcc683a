"""Preloaded into the worker processes of the local cluster that :func:`client_for` starts.

Ctrl-C in a terminal sends SIGINT to the whole process group, the local workers included; they
leave it to the command, which keeps what it has written and closes the cluster, instead of
each printing a ``KeyboardInterrupt`` traceback of its own.
"""

from __future__ import annotations

import signal
import threading


def dask_setup(worker) -> None:
    """Dask's preload hook: the worker process ignores SIGINT (the cluster's owner stops it)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
