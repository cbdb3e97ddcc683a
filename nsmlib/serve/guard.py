"""The kernel websocket guard: only the v1 subprotocol, and binary frames checked before
jupyter_server decodes them (both directions)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

#: the kernel websocket subprotocol the voila page speaks (jupyter_server >= 2)
V1_PROTOCOL = "v1.kernel.websocket.jupyter.org"

#: the most offsets a client frame may carry: the channel, header, parent header, metadata,
#: content, the end, and up to 1000 binary buffers (a widget message carries a handful)
MAX_OFFSETS = 1006
#: the fewest: the channel, the four parts of a message (header ... content) and the end
MIN_OFFSETS = 6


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


def check_frame_v1(ws_msg: Any) -> str | None:
    """Why the client-to-server frame ``ws_msg`` is not a well-formed v1 kernel message
    (``None`` when it is), in time bounded by :data:`MAX_OFFSETS`, whatever the frame claims.

    jupyter_server's decoder (``deserialize_msg_from_ws_v1`` in
    ``jupyter_server/services/kernels/connection/base.py``) builds one Python int per claimed
    offset on the event loop: a 100-byte frame claiming 30 million offsets stalls the whole
    server for half a minute, one claiming 2**60 for good.  A well-formed frame (as
    ``serialize_msg_to_ws_v1`` and JupyterLab write it) is the offset count ``n``, ``n``
    offsets, then the channel and the parts: ``8 (n + 1) <= len``, the first offset at or
    after the table, the offsets non-decreasing (a part may be empty) and inside the frame.
    """
    if isinstance(ws_msg, str):
        return "a text frame on the binary v1 protocol"
    if not isinstance(ws_msg, bytes | bytearray | memoryview):
        return f"a frame of type {type(ws_msg).__name__}"
    size = len(ws_msg)
    if size < 8:
        return f"{size} bytes, shorter than the offset count"
    n = int.from_bytes(bytes(ws_msg[:8]), "little")
    if 8 * (n + 1) > size:
        return f"claims {n} offsets in {size} bytes"
    if not MIN_OFFSETS <= n <= MAX_OFFSETS:
        return f"claims {n} offsets (a kernel message has {MIN_OFFSETS} to {MAX_OFFSETS})"
    offsets = np.frombuffer(ws_msg, dtype="<u8", count=n, offset=8)
    if int(offsets[0]) < 8 * (n + 1):
        return "the first part starts inside the offset table"
    if int(offsets[-1]) > size:
        return f"an offset past the end of the {size}-byte frame"
    if n > 1 and bool(np.any(offsets[1:] < offsets[:-1])):
        return "offsets not in increasing order"
    try:
        bytes(ws_msg[int(offsets[0]) : int(offsets[1])]).decode("utf-8")
    except UnicodeDecodeError:
        return "a channel name that is not UTF-8"
    return None


def _offered_protocols(handler: Any) -> list[str]:
    raw = handler.request.headers.get("Sec-WebSocket-Protocol", "")
    return [p.strip() for p in raw.split(",") if p.strip()]


def install_websocket_guard() -> None:
    """Refuse kernel websockets that do not offer the v1 subprotocol, close those that send a
    malformed frame (see :func:`check_frame_v1`) before jupyter_server decodes it, and parse
    the server's binary messages safely (see :func:`read_header_v1`); idempotent.

    The hooks: ``VoilaKernelWebsocketHandler.get`` (the upgrade request) and its
    ``on_message``, which jupyter_server's ``KernelWebsocketHandler`` hands, unchecked, to
    ``ZMQChannelsWebsocketConnection.handle_incoming_message`` and so to
    ``deserialize_msg_from_ws_v1``.
    """
    from voila.tornado import kernel_websocket_handler as kwh

    handler = kwh.VoilaKernelWebsocketHandler
    kwh.read_header_from_binary_message = read_header_v1  # what write_message calls
    if getattr(handler, "_nsm_guarded", False):
        return
    unguarded_get = handler.get
    unguarded_on_message = handler.on_message

    async def get(self, kernel_id, *args, **kwargs):  # noqa: ANN001, ANN202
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

    def on_message(self, ws_message):  # noqa: ANN001, ANN202
        if getattr(self, "_nsm_refused", False):
            return None  # closing: whatever still arrives is dropped
        if self.selected_subprotocol == V1_PROTOCOL:
            reason = check_frame_v1(ws_message)
        else:  # get() lets no other protocol through; be safe anyway
            reason = "not the v1 subprotocol"
        if reason is not None:
            self._nsm_refused = True
            self.log.warning(
                "closed the kernel websocket of kernel %s from %s: a malformed message (%s)",
                getattr(self, "kernel_id", "?"),
                self.request.remote_ip,
                reason,
            )
            self.close(1008, "malformed kernel message")
            return None
        return unguarded_on_message(self, ws_message)

    handler.get = get
    handler.on_message = on_message
    handler._nsm_guarded = True
