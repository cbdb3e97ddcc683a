"""The voila configuration of ``make serve`` (a class) and ``make app`` (local)."""

from __future__ import annotations

import logging
import os
from collections.abc import MutableMapping
from typing import Any

from .guard import install_websocket_guard
from .kernels import ServeKernelManager
from .redact import install_request_info_scrubber, remember_secret, scrub_env
from .routes import EXTENSION_DENYLIST, PLOTLY_WIDGET_PATH, install_server_hooks

#: bytes of one visitor's kernel with headroom: ``benchmarks/serve.py`` measured 200-260 MiB RSS
KERNEL_BYTES = 400 * 2**20

#: the only files ``/voila/files/...`` serves: images next to the apps (no sources, no data)
FILE_ALLOWLIST = [r"[^/]*\.(png|jpe?g|gif|svg)"]
FILE_DENYLIST = [r".*\.(ipynb|py|json|md|txt|csv|onnx|pt)", r"(.*/)?\..*"]

log = logging.getLogger("nsmlib.serve")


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


def _culling(c: Any, env: MutableMapping[str, str]) -> tuple[float, float]:
    """Cull kernels idle for ``NSM_IDLE`` seconds (and unconnected), looking every
    ``NSM_CULL_INTERVAL``; never a busy kernel, never one of the pool, never one whose page
    has not connected yet within ``NSM_CONNECT_GRACE`` seconds (default: ``NSM_IDLE``, at
    least 300) of the hand-over."""
    idle = _number(env, "NSM_IDLE", 600.0)
    interval = _number(env, "NSM_CULL_INTERVAL", min(60.0, max(5.0, idle / 10)))
    grace = _number(env, "NSM_CONNECT_GRACE", max(idle, 300.0))
    c.VoilaConfiguration.multi_kernel_manager_class = ServeKernelManager
    # a page that has not connected its websocket yet keeps its kernel this long: a class
    # arriving at once loads slowly, and a kernel culled before its page connects leaves the
    # page as the widgets' text form (ServeKernelManager)
    c.ServeKernelManager.connect_grace = grace
    c.MappingKernelManager.cull_idle_timeout = int(round(idle))
    c.MappingKernelManager.cull_interval = max(1, int(round(interval)))
    # idle *and* unconnected: a visitor who left (or a client that never opened a websocket);
    # NSM_CULL_CONNECTED=1 culls idle kernels of open tabs too (their page then stops working)
    c.MappingKernelManager.cull_connected = env.get("NSM_CULL_CONNECTED", "") == "1"
    c.MappingKernelManager.cull_busy = False  # never a running solve
    return idle, interval


def configure(c: Any, env: MutableMapping[str, str] | None = None, n_apps: int = 5) -> dict:
    """Fill the voila config ``c`` for ``make app`` (local) or ``make serve`` (``NSM_SERVED=1``
    in ``env``, default ``os.environ``, which the kernels inherit); the settings chosen.

    Both cull idle kernels (``NSM_IDLE``, default 600 s: ``make app``'s tabs closed without
    voila's unload signal too).  The token is taken out of ``env`` (``NSM_TOKEN``, and
    ``TOKEN`` or ``MAKEFLAGS`` where ``make serve TOKEN=...`` exported it): the kernels
    never see it."""
    env = os.environ if env is None else env
    install_websocket_guard()
    c.Voila.open_browser = False
    plain_widgets = env.get("NSM_PLAIN_WIDGETS", "") == "1"
    install_server_hooks(plotly_route=not plain_widgets)
    if not plain_widgets:
        env["NSM_PLOTLY_WIDGET"] = PLOTLY_WIDGET_PATH  # the kernels' figures import it
        # plotly's mime renderer (4.8 MB of script every page would load): the apps draw
        # only FigureWidgets, whose code comes from PLOTLY_WIDGET_PATH
        c.VoilaConfiguration.extension_denylist = list(EXTENSION_DENYLIST)
    else:
        env.pop("NSM_PLOTLY_WIDGET", None)
    if env.get("NSM_SERVED", "") != "1":
        c.Voila.ip = "127.0.0.1"
        env.pop("NSM_TOKEN", None)
        idle, interval = _culling(c, env)
        settings = {"served": False, "idle": idle, "cull_interval": interval}
        log.info("nsmlib app: %s", settings)
        return settings

    token = env.pop("NSM_TOKEN", "")
    if not token:
        raise SystemExit(
            "make serve needs a token: TOKEN=$(python -c "
            '"import secrets; print(secrets.token_hex(16))") make serve'
        )
    remember_secret(token)
    scrub_env(env)  # TOKEN=..., MAKEFLAGS=... TOKEN=...: what make exported
    install_request_info_scrubber()
    idle, interval = _culling(c, env)
    max_solve = _number(env, "NSM_MAX_SOLVE", 60.0)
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
    if env.get("NSM_PREHEAT_DENY"):  # notebooks (a regex) that get no preheated kernel
        c.VoilaKernelManager.preheat_denylist = [env["NSM_PREHEAT_DENY"]]
    c.VoilaExecutor.startup_timeout = 120
    c.VoilaExecutor.timeout = 300

    # what the kernels inherit: the limits of nsmlib.apps.limits, one BLAS thread each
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
