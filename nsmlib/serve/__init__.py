"""Serving the workbench apps with voila: the websocket guard, the kernel culler that spares
the preheated pool, and the configuration of ``make serve`` (a class) and ``make app`` (local).

The voila configuration file ``serve/voila.py`` of the repository calls :func:`configure`;
``make serve`` and ``make app`` load it with ``--Voila.config_file_paths=serve``.  It reads:

``NSM_SERVED``     ``1`` for ``make serve`` (a class), unset for ``make app`` (one user)
``NSM_TOKEN``      the token a visitor's first URL carries (``?token=...``); required to serve
``NSM_IDLE``       seconds before an idle kernel is culled (default 600)
``NSM_MAX_SOLVE``  cap on one solve's seconds (default 60), enforced in the kernels
``NSM_POOL``       preheated kernels per app (default: sized to the machine)
``NSM_CULL_INTERVAL``  seconds between two looks of the culler (default: IDLE / 10, 5 to 60)
``NSM_CULL_CONNECTED``  ``1``: cull idle kernels even while a tab is connected (default: no)
``NSM_PREHEAT_DENY``  a regex of the notebooks (full path) that get no preheated kernel
``NSM_PLAIN_WIDGETS``  ``1``: figures carry plotly's widget code in their state (the way
                   before :func:`install_plotly_widget_route`; for comparisons)

The kernels inherit the environment: :mod:`nsmlib.apps._limits` reads ``NSM_SERVED``,
``NSM_MAX_SOLVE``, ``NSM_SOLVE_SLOTS`` and ``NSM_QUEUE_DIR`` there.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import MutableMapping
from typing import Any

from jupyter_server._tz import utcnow
from jupyter_server.services.kernels.kernelmanager import AsyncMappingKernelManager

#: the kernel websocket subprotocol the voila page speaks (jupyter_server >= 2)
V1_PROTOCOL = "v1.kernel.websocket.jupyter.org"

#: bytes of one visitor's kernel with headroom: ``benchmarks/serve.py`` measured 200-260 MiB RSS
KERNEL_BYTES = 400 * 2**20

#: the only files ``/voila/files/...`` serves: images next to the apps (no sources, no data)
FILE_ALLOWLIST = [r"[^/]*\.(png|jpe?g|gif|svg)"]
FILE_DENYLIST = [r".*\.(ipynb|py|json|md|txt|csv|onnx|pt)", r"(.*/)?\..*"]

log = logging.getLogger("nsmlib.serve")


# ------------------------------------------------------------------------------------------
# the websocket guard
# ------------------------------------------------------------------------------------------


def read_header_v1(ws_msg: bytes) -> dict | None:
    """The header of a kernel message in the v1 websocket protocol, ``None`` for anything else.

    A safe replacement of voila 0.5.13's ``read_header_from_binary_message``
    (``voila/tornado/kernel_websocket_handler.py``), which reads the first 8 bytes as the
    number of offsets and builds that many: a message in the legacy protocol (4-byte
    big-endian part count and offsets, as ``serialize_binary_message`` of
    ``jupyter_server/services/kernels/connection/base.py`` writes it for a client that did not
    ask for the v1 subprotocol) reads as ~1e17 offsets, and the server spins at 100 % CPU with
    its memory growing until it dies.  The v1 format and its negotiation: jupyter_server
    "Protocol alignment" https://github.com/jupyter-server/jupyter_server/pull/657; that a v1
    message must start with its offset count: jupyter_server
    https://github.com/jupyter-server/jupyter_server/pull/1508.  No upstream fix in voila as
    of 0.5.13 (the newest release).
    """
    if not isinstance(ws_msg, bytes | bytearray | memoryview):
        return None
    ws_msg = bytes(ws_msg)
    size = len(ws_msg)
    if size < 8:
        return None
    n = int.from_bytes(ws_msg[:8], "little")
    # channel, header, parent_header, metadata, content (and buffers): at least 5 + 1 offsets
    if n < 3 or 8 * (n + 1) > size:
        return None
    offsets = [int.from_bytes(ws_msg[8 * (i + 1) : 8 * (i + 2)], "little") for i in range(3)]
    if not offsets[0] <= offsets[1] <= offsets[2] <= size:
        return None
    try:
        header = json.loads(ws_msg[offsets[1] : offsets[2]].decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        return None
    return header if isinstance(header, dict) else None


def _offered_protocols(handler: Any) -> list[str]:
    raw = handler.request.headers.get("Sec-WebSocket-Protocol", "")
    return [p.strip() for p in raw.split(",") if p.strip()]


def install_websocket_guard() -> None:
    """Refuse kernel websockets that do not offer the v1 subprotocol, and parse binary kernel
    messages safely (see :func:`read_header_v1`); idempotent."""
    from voila.tornado import kernel_websocket_handler as kwh

    handler = kwh.VoilaKernelWebsocketHandler
    kwh.read_header_from_binary_message = read_header_v1  # what write_message calls
    if getattr(handler, "_nsm_guarded", False):
        return
    unguarded_get = handler.get

    async def get(self, kernel_id, *args, **kwargs):
        if V1_PROTOCOL not in _offered_protocols(self):
            self.log.warning(
                "refused a kernel websocket without the %s subprotocol from %s",
                V1_PROTOCOL,
                self.request.remote_ip,
            )
            self.set_status(400)
            self.finish(f"kernel websockets must use the {V1_PROTOCOL} subprotocol")
            return None
        return await unguarded_get(self, kernel_id, *args, **kwargs)

    handler.get = get
    handler._nsm_guarded = True


# ------------------------------------------------------------------------------------------
# plotly's widget code, served as a file
# ------------------------------------------------------------------------------------------

#: where the server offers plotly's widget code (from the server root); the kernels learn it
#: from ``NSM_PLOTLY_WIDGET`` (:mod:`nsmlib.plots._widget`)
PLOTLY_WIDGET_PATH = "nsm/static/widgetbundle.js"
#: JupyterLab extensions the pages do not load
EXTENSION_DENYLIST = ["jupyterlab-plotly"]
#: seconds a browser may keep it (the URL carries plotly's version)
PLOTLY_WIDGET_CACHE_S = 7 * 24 * 3600


def plotly_widget_file() -> str:
    """The path of plotly's widget bundle (``package_data/widgetbundle.js``)."""
    import plotly

    return os.path.join(os.path.dirname(plotly.__file__), "package_data", "widgetbundle.js")


def install_plotly_widget_route() -> None:
    """Serve plotly's widget bundle at :data:`PLOTLY_WIDGET_PATH`, that file only; idempotent.

    Without it every ``FigureWidget`` of every page carries the 5 MB bundle in its widget
    state, sent over the kernel websocket and parsed from JSON before the page shows; with it
    the page imports the file once and the browser caches it (measured in
    ``benchmarks/results/serve-*.md``).
    """
    from jupyter_server.utils import url_path_join
    from tornado import web
    from voila.app import Voila

    if getattr(Voila, "_nsm_widget_route", False):
        return
    folder, name = os.path.split(plotly_widget_file())

    class PlotlyWidgetHandler(web.StaticFileHandler):
        def get_cache_time(self, path, modified, mime_type):  # noqa: ANN001, ANN201
            return PLOTLY_WIDGET_CACHE_S

        def set_extra_headers(self, path):  # noqa: ANN001, ANN201
            self.set_header("Content-Type", "text/javascript; charset=utf-8")

    plain_handlers = Voila.init_handlers

    def init_handlers(self):  # noqa: ANN001, ANN202
        route = url_path_join(self.server_url, PLOTLY_WIDGET_PATH.replace(name, f"({name})"))
        mine = (route.replace(".js)", r"\.js)"), PlotlyWidgetHandler, {"path": folder})
        return [mine, *plain_handlers(self)]

    Voila.init_handlers = init_handlers
    Voila._nsm_widget_route = True


# ------------------------------------------------------------------------------------------
# the kernel manager
# ------------------------------------------------------------------------------------------


class ServeKernelManager(AsyncMappingKernelManager):
    """The kernel manager of ``make serve``: it culls idle kernels (and unconnected ones) as
    jupyter_server does, but never a kernel that waits, preheated, in voila's pool (it would
    leave the pool empty: voila refills it only when a page takes a kernel)."""

    def pooled_kernel_ids(self) -> set[str]:
        """Kernels that wait in voila's pool of preheated kernels."""
        ids = set()
        for pool in getattr(self, "_pools", {}).values():
            for task in pool:
                if task.done() and not task.cancelled() and task.exception() is None:
                    kid = (task.result() or {}).get("kernel_id")
                    if kid:
                        ids.add(kid)
        return ids

    async def cull_kernel_if_idle(self, kernel_id: str) -> None:
        pooled = self.__dict__.setdefault("_nsm_pooled", set())
        if kernel_id in self.pooled_kernel_ids():
            pooled.add(kernel_id)
            return None
        if kernel_id in pooled:
            # a page took it from the pool since the last look: its idle time counts from now,
            # not from when it ran the notebook (else it is culled before the page connects)
            pooled.discard(kernel_id)
            kernel = self._kernels.get(kernel_id)
            if kernel is not None:
                kernel.last_activity = utcnow()
            return None
        return await super().cull_kernel_if_idle(kernel_id)


# ------------------------------------------------------------------------------------------
# the configuration
# ------------------------------------------------------------------------------------------


def cores() -> int:
    """CPU cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def memory_bytes() -> int:
    """Physical memory of the machine (0 when unknown)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return 0


def pool_size(n_apps: int = 5, n_cores: int | None = None, memory: int | None = None) -> int:
    """Preheated kernels per app: one per 4 cores (1 to 4), within a quarter of the memory."""
    n_cores = cores() if n_cores is None else n_cores
    memory = memory_bytes() if memory is None else memory
    size = max(1, min(4, n_cores // 4))
    if memory:
        size = min(size, max(1, int(memory // 4 // (KERNEL_BYTES * max(1, n_apps)))))
    return size


def _number(env: MutableMapping[str, str], name: str, default: float) -> float:
    raw = env.get(name, "")
    if raw == "":
        return default
    try:
        value = float(raw)
    except ValueError:
        raise SystemExit(f"{name} must be a number of seconds, got {raw!r}") from None
    if value <= 0:
        raise SystemExit(f"{name} must be positive, got {raw!r}")
    return value


def configure(c: Any, env: MutableMapping[str, str] | None = None, n_apps: int = 5) -> dict:
    """Fill the voila config ``c`` for ``make app`` (local) or ``make serve`` (``NSM_SERVED=1``
    in ``env``, default ``os.environ``, which the kernels inherit); the settings chosen.

    The token is taken out of ``env``: the kernels never see it."""
    env = os.environ if env is None else env
    install_websocket_guard()
    c.Voila.open_browser = False
    if env.get("NSM_PLAIN_WIDGETS", "") != "1":
        install_plotly_widget_route()
        env["NSM_PLOTLY_WIDGET"] = PLOTLY_WIDGET_PATH  # the kernels' figures import it
        # plotly's mime renderer (4.8 MB of script every page would load): the apps draw
        # only FigureWidgets, whose code comes from PLOTLY_WIDGET_PATH
        c.VoilaConfiguration.extension_denylist = list(EXTENSION_DENYLIST)
    else:
        env.pop("NSM_PLOTLY_WIDGET", None)
    if env.get("NSM_SERVED", "") != "1":
        c.Voila.ip = "127.0.0.1"
        env.pop("NSM_TOKEN", None)
        return {"served": False}

    token = env.pop("NSM_TOKEN", "")
    if not token:
        raise SystemExit(
            "make serve needs a token: TOKEN=$(python -c "
            '"import secrets; print(secrets.token_hex(16))") make serve'
        )
    idle = _number(env, "NSM_IDLE", 600.0)
    max_solve = _number(env, "NSM_MAX_SOLVE", 60.0)
    interval = _number(env, "NSM_CULL_INTERVAL", min(60.0, max(5.0, idle / 10)))
    pool = int(_number(env, "NSM_POOL", pool_size(n_apps)))
    slots = int(_number(env, "NSM_SOLVE_SLOTS", cores()))

    c.Voila.ip = "0.0.0.0"
    c.Voila.token = token
    c.VoilaConfiguration.preheat_kernel = True
    c.VoilaConfiguration.default_pool_size = pool
    c.VoilaConfiguration.show_tracebacks = False
    c.VoilaConfiguration.strip_sources = True
    c.VoilaConfiguration.file_allowlist = list(FILE_ALLOWLIST)
    c.VoilaConfiguration.file_denylist = list(FILE_DENYLIST)
    c.VoilaConfiguration.multi_kernel_manager_class = ServeKernelManager
    c.MappingKernelManager.cull_idle_timeout = int(round(idle))
    c.MappingKernelManager.cull_interval = max(1, int(round(interval)))
    # idle *and* unconnected: a visitor who left (or a client that never opened a websocket);
    # NSM_CULL_CONNECTED=1 culls idle kernels of open tabs too (their page then stops working)
    c.MappingKernelManager.cull_connected = env.get("NSM_CULL_CONNECTED", "") == "1"
    c.MappingKernelManager.cull_busy = False  # never a running solve
    if env.get("NSM_PREHEAT_DENY"):  # notebooks (a regex) that get no preheated kernel
        c.VoilaKernelManager.preheat_denylist = [env["NSM_PREHEAT_DENY"]]
    c.VoilaExecutor.startup_timeout = 120
    c.VoilaExecutor.timeout = 300

    # what the kernels inherit: the limits of nsmlib.apps._limits, one BLAS thread each
    env.update(
        NSM_SERVED="1",
        NSM_MAX_SOLVE=f"{max_solve:g}",
        NSM_SOLVE_SLOTS=str(slots),
        OMP_NUM_THREADS="1",
        OPENBLAS_NUM_THREADS="1",
        MKL_NUM_THREADS="1",
    )
    settings = {
        "served": True,
        "idle": idle,
        "cull_interval": interval,
        "max_solve": max_solve,
        "pool": pool,
        "slots": slots,
    }
    log.info("nsmlib serve: %s", settings)
    return settings
