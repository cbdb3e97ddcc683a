"""The kernel manager of ``make serve`` and ``make app``: culling that spares voila's pool of
preheated kernels and the pages still connecting, and kernels started without the class token
in their environment."""

from __future__ import annotations

import os
from datetime import datetime, timedelta
from typing import Any

from jupyter_server._tz import utcnow
from jupyter_server.services.kernels.kernelmanager import AsyncMappingKernelManager
from traitlets import Float

from .redact import scrub_env


class ServeKernelManager(AsyncMappingKernelManager):
    """It culls idle kernels (and unconnected ones) as jupyter_server does, but never

    - a kernel that waits, preheated, in voila's pool (it would leave the pool empty: voila
      refills it only when a page takes a kernel);
    - a kernel handed to a page whose websocket has not connected yet, for
      :attr:`connect_grace` seconds from the hand-over.  Else a page that takes long to load
      (a class arriving at once on a loaded machine) finds its kernel culled: its
      ``GET /api/kernels/<id>`` answers 404, voila's widget manager plugin then registers no
      widget renderer, and the page shows the app's text form (``AppBox(children=...``) for
      good.  A pooled kernel is the first at risk: its idle time counts from its preheat.

    Every kernel starts with its environment scrubbed of the token
    (:func:`nsmlib.serve.redact.scrub_env`).
    """

    connect_grace = Float(
        300.0,
        config=True,
        help="Seconds a kernel handed to a page may wait for the page's first websocket"
        " before the idle culler may take it (a client that never connects is culled then).",
    )

    async def start_kernel(self, *args: Any, **kwargs: Any) -> str:
        """Start a kernel as jupyter_server does, its environment scrubbed first: voila's
        handler and pool both start theirs here (``VoilaKernelManager`` subclasses this)."""
        env = kwargs.get("env")
        kwargs["env"] = scrub_env(dict(os.environ) if env is None else dict(env))
        return await super().start_kernel(*args, **kwargs)

    def _nsm(self, name: str) -> Any:
        return self.__dict__.setdefault(f"_nsm_{name}", {} if name == "handed" else set())

    def notify_connect(self, kernel_id: str) -> None:
        """A websocket connected to the kernel: its page is there."""
        self._nsm("connected").add(kernel_id)
        return super().notify_connect(kernel_id)

    async def shutdown_kernel(self, kernel_id: str, *args: Any, **kwargs: Any) -> Any:
        for name in ("pooled", "connected"):
            self._nsm(name).discard(kernel_id)
        self._nsm("handed").pop(kernel_id, None)
        return await super().shutdown_kernel(kernel_id, *args, **kwargs)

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

    def awaits_its_page(self, kernel_id: str, now: datetime | None = None) -> bool:
        """Whether the kernel was handed to a page (or started for one) less than
        :attr:`connect_grace` seconds ago and no websocket ever connected to it."""
        if kernel_id in self._nsm("connected") or self._kernel_connections.get(kernel_id, 0):
            return False
        now = now or utcnow()
        handed = self._nsm("handed").setdefault(kernel_id, now)  # first look outside the pool
        return now - handed < timedelta(seconds=self.connect_grace)

    async def cull_kernel_if_idle(self, kernel_id: str) -> None:
        pooled = self._nsm("pooled")
        if kernel_id in self.pooled_kernel_ids():
            pooled.add(kernel_id)
            return None
        now = utcnow()
        if kernel_id in pooled:
            # a page took it from the pool since the last look: its idle time counts from now,
            # not from when it ran the notebook
            pooled.discard(kernel_id)
            self._nsm("handed")[kernel_id] = now
            kernel = self._kernels.get(kernel_id)
            if kernel is not None:
                kernel.last_activity = now
            return None
        if self.awaits_its_page(kernel_id, now):
            return None
        return await super().cull_kernel_if_idle(kernel_id)
