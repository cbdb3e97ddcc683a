"""Serving the workbench apps with voila: the websocket guard, the kernel culler that spares
the preheated pool, and the configuration of ``make serve`` (a class) and ``make app`` (local).

The voila configuration file ``serve/voila.py`` of the repository calls :func:`configure`;
``make serve`` and ``make app`` load it with ``--Voila.config_file_paths=serve``.  It reads:

``NSM_SERVED``
    ``1`` for ``make serve`` (a class), unset for ``make app`` (one user)
``NSM_TOKEN``
    the token a visitor's first URL carries (``?token=...``); required to serve
``NSM_IDLE``
    seconds before an idle, unconnected kernel is culled (default 600; both
    ``make serve`` and ``make app``)
``NSM_MAX_SOLVE``
    cap on one solve's seconds (default 60), enforced in the kernels
``NSM_POOL``
    preheated kernels per app (default: sized to the machine)
``NSM_CULL_INTERVAL``
    seconds between two looks of the culler (default: IDLE / 10, 5 to 60)
``NSM_CONNECT_GRACE``
    seconds a kernel handed to a page waits for the page's websocket
    before it may be culled (default: ``NSM_IDLE``, at least 300)
``NSM_CULL_CONNECTED``
    ``1``: cull idle kernels even while a tab is connected (default: no)
``NSM_PREHEAT_DENY``
    a regex of the notebooks (full path) that get no preheated kernel
``NSM_PLAIN_WIDGETS``
    ``1``: figures carry plotly's widget code in their state (the way
    before :func:`install_plotly_widget_route`; for comparisons)

The modules: :mod:`.guard` (the kernel websocket guard), :mod:`.redact` (the token kept
out of the kernels and the log), :mod:`.kernels` (the kernel manager), :mod:`.routes` (routes
and pages), :mod:`.config` (:func:`configure`).

The kernels inherit the environment: :mod:`nsmlib.apps.limits` reads ``NSM_SERVED``,
``NSM_MAX_SOLVE``, ``NSM_SOLVE_SLOTS`` and ``NSM_QUEUE_DIR`` there.
"""

from __future__ import annotations

from .config import (
    FILE_ALLOWLIST,
    FILE_DENYLIST,
    KERNEL_BYTES,
    configure,
    cores,
    memory_bytes,
    pool_size,
)
from .guard import V1_PROTOCOL, check_frame_v1, install_websocket_guard, read_header_v1
from .kernels import ServeKernelManager
from .redact import scrub, scrub_env
from .routes import (
    EXTENSION_DENYLIST,
    PLOTLY_WIDGET_CACHE_S,
    PLOTLY_WIDGET_PATH,
    install_server_hooks,
    plotly_widget_file,
    strip_external_assets,
)

__all__ = [
    "EXTENSION_DENYLIST",
    "FILE_ALLOWLIST",
    "FILE_DENYLIST",
    "KERNEL_BYTES",
    "PLOTLY_WIDGET_CACHE_S",
    "PLOTLY_WIDGET_PATH",
    "V1_PROTOCOL",
    "ServeKernelManager",
    "check_frame_v1",
    "configure",
    "cores",
    "install_server_hooks",
    "install_websocket_guard",
    "memory_bytes",
    "plotly_widget_file",
    "pool_size",
    "read_header_v1",
    "scrub",
    "scrub_env",
    "strip_external_assets",
]
