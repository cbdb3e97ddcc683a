"""``make serve``'s server (``serve/voila.py``, :mod:`nsmlib.serve`), no browser: the token,
the file allowlist, the configuration, and the regression test of the websocket hang (a kernel
websocket in the legacy protocol made voila 0.5.13 spin at 100 % CPU)."""

from __future__ import annotations

import asyncio
import json
import re
import time
import uuid

import pytest

from nsmlib.serve import V1_PROTOCOL, configure, pool_size, read_header_v1

pytest.importorskip("voila")
psutil = pytest.importorskip("psutil")

from _served import TINY_NOTEBOOK as NOTEBOOK  # noqa: E402 (tests/apps is on sys.path)
from _served import message_header, start_served, stop_served  # noqa: E402


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    work = tmp_path_factory.mktemp("served")
    apps = work / "apps"
    apps.mkdir()
    (apps / "tiny.ipynb").write_text(json.dumps(NOTEBOOK))
    (apps / "logo.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    server = start_served(work, apps, NSM_IDLE="600", NSM_POOL="1", NSM_PREHEAT_DENY=".*")
    try:
        yield server
    finally:
        stop_served(server)


def _run(coro):
    """``asyncio.run(coro)`` in a thread of its own (a browser fixture's loop may run here)."""
    import concurrent.futures

    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


def _render(served) -> tuple[str, str]:
    """Render the tiny app: its kernel's id and the Image widget's model id."""
    status, body = served.get("/voila/render/tiny.ipynb", timeout=180)
    assert status == 200, body[:500]
    kernel = re.search(rb'"kernelId": "([0-9a-f-]{36})"', body)
    model = re.search(rb'model_id&#34;: &#34;([0-9a-f]{32})|"model_id": "([0-9a-f]{32})"', body)
    assert kernel and model, body[:2000]
    return kernel.group(1).decode(), (model.group(1) or model.group(2)).decode()


def _message(msg_type: str, content: dict, session: str) -> dict:
    return {
        "header": message_header(msg_type, session),
        "parent_header": {},
        "metadata": {},
        "content": content,
        "channel": "shell",
    }


def _widget_messages(session: str, model_id: str) -> list[dict]:
    """Ask the Image widget for its state: the kernel answers with its bytes as a binary
    buffer, which the server writes to every websocket of the kernel."""
    ask = _message("comm_msg", {"comm_id": model_id, "data": {"method": "request_state"}}, session)
    return [ask]


async def _legacy_attempt(served, kernel_id: str, model_id: str) -> str:
    """Connect without the v1 subprotocol and send legacy binary messages; what happened."""
    from jupyter_server.services.kernels.connection.base import serialize_binary_message
    from tornado.httpclient import HTTPClientError
    from tornado.websocket import WebSocketClosedError, websocket_connect

    session = uuid.uuid4().hex
    url = served.url.replace("http", "ws", 1)
    url += f"/api/kernels/{kernel_id}/channels?session_id={session}&token={served.token}"
    try:
        ws = await websocket_connect(url, connect_timeout=20)
    except (HTTPClientError, ConnectionError, OSError) as exc:
        return f"refused: {exc}"
    try:
        for msg in _widget_messages(session, model_id):
            msg["buffers"] = [b"\x00\x01\x02\x03"]  # shaped like the legacy binary protocol
            await ws.write_message(serialize_binary_message(msg), binary=True)
        try:
            await asyncio.wait_for(ws.read_message(), timeout=3)
        except (TimeoutError, WebSocketClosedError):
            pass
        return "accepted"
    finally:
        ws.close()


async def _v1_round_trip(served, kernel_id: str, model_id: str) -> bool:
    """The page's protocol still works: the control comm answers over a v1 websocket."""
    from jupyter_server.services.kernels.connection.base import (
        deserialize_msg_from_ws_v1,
        serialize_msg_to_ws_v1,
    )
    from tornado.websocket import websocket_connect

    session = uuid.uuid4().hex
    url = served.url.replace("http", "ws", 1)
    url += f"/api/kernels/{kernel_id}/channels?session_id={session}&token={served.token}"
    ws = await websocket_connect(url, connect_timeout=20, subprotocols=[V1_PROTOCOL])
    try:
        assert ws.selected_subprotocol == V1_PROTOCOL
        for msg in _widget_messages(session, model_id):
            parts = [
                json.dumps(msg[k]).encode() for k in ("header", "parent_header", "metadata")
            ] + [json.dumps(msg["content"]).encode()]
            await ws.write_message(serialize_msg_to_ws_v1(parts, "shell"), binary=True)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            raw = await asyncio.wait_for(ws.read_message(), timeout=60)
            if isinstance(raw, bytes):
                channel, parts = deserialize_msg_from_ws_v1(raw)
                header = json.loads(parts[0])
                content = json.loads(parts[3])
                if (
                    channel == "iopub"
                    and header["msg_type"] == "comm_msg"
                    and content.get("comm_id") == model_id
                    and content.get("data", {}).get("method") == "update"
                ):
                    return len(parts) > 4  # the Image's bytes came as a buffer
        return False
    finally:
        ws.close()


@pytest.mark.slow
def test_legacy_websocket_does_not_hang_the_server(served):
    kernel_id, model_id = _render(served)
    outcome = _run(_legacy_attempt(served, kernel_id, model_id))
    assert outcome.startswith("refused"), outcome
    assert "400" in outcome
    # the server answers at once, and is not spinning
    t0 = time.monotonic()
    status, _ = served.get("/voila/tree", timeout=5)
    assert status == 200 and time.monotonic() - t0 < 5
    assert served.cpu_percent(2.0) < 50.0, served.log()
    # the page's own protocol still carries binary buffers both ways
    assert _run(_v1_round_trip(served, kernel_id, model_id))
    status, _ = served.get("/voila/tree", timeout=5)
    assert status == 200
    assert "refused a kernel websocket without" in served.log(400)


def test_legacy_header_is_not_read_as_v1():
    from jupyter_server.services.kernels.connection.base import (
        serialize_binary_message,
        serialize_msg_to_ws_v1,
    )

    msg = _message("comm_msg", {"comm_id": "x", "data": {}}, "s")
    msg["buffers"] = [b"\x00" * 16]
    legacy = serialize_binary_message(msg)
    t0 = time.monotonic()
    assert read_header_v1(legacy) is None
    assert read_header_v1(b"") is None and read_header_v1(b"\xff" * 64) is None
    assert time.monotonic() - t0 < 0.5
    parts = [json.dumps(msg[k]).encode() for k in ("header", "parent_header", "metadata")]
    v1 = serialize_msg_to_ws_v1([*parts, b"{}", b"buf"], "iopub")
    assert read_header_v1(v1)["msg_type"] == "comm_msg"


@pytest.mark.slow
def test_pages_need_the_token(served):
    status, _ = served.get("/voila/tree", token=False)
    assert status in (302, 403)  # to the login page, or refused
    status, _ = served.get("/voila/render/tiny.ipynb", token=False)
    assert status in (302, 403)
    status, body = served.get("/voila/tree")
    assert status == 200 and b"Voil" in body


@pytest.mark.slow
def test_no_sources_under_files(served):
    assert served.get("/voila/files/logo.png")[0] == 200
    for path in ("tiny.ipynb", "../serve/voila.py", "x.py", ".hidden.png"):
        assert served.get(f"/voila/files/{path}")[0] in (403, 404), path


@pytest.mark.slow
def test_plotly_widget_code_is_served_once_as_a_file(served):
    """The figures import plotly's widget code from the server instead of carrying it."""
    import plotly

    from nsmlib.serve import PLOTLY_WIDGET_PATH, plotly_widget_file

    status, body = served.get(f"/{PLOTLY_WIDGET_PATH}?v={plotly.__version__}", token=False)
    assert status == 200 and body == open(plotly_widget_file(), "rb").read()
    # that file only: not plotly's other package data
    for other in ("plotly.min.js", "../package_data/plotly.min.js", "templates/plotly.json"):
        assert served.get(f"/nsm/static/{other}", token=False)[0] == 404, other


def test_served_figures_carry_a_small_module(monkeypatch):
    import plotly.graph_objects as go

    from nsmlib.plots import _widget

    monkeypatch.delenv(_widget.ENV, raising=False)
    plain = _widget.figure_widget()
    esm = plain.get_state(["_esm"])["_esm"]
    assert type(plain).__name__ == "FigureWidget" and len(esm) > 1_000_000  # the whole bundle
    monkeypatch.setenv(_widget.ENV, "nsm/static/widgetbundle.js")
    fig = _widget.figure_widget(go.Figure(go.Scatter(x=[1, 2], y=[3, 4])))
    esm = fig.get_state(["_esm"])["_esm"]
    assert isinstance(fig, go.FigureWidget) and len(esm) < 1_000
    assert "nsm/static/widgetbundle.js?v=" in esm and list(fig.data[0].y) == [3, 4]


# ------------------------------------------------------------------------------------------
# the configuration, without a server
# ------------------------------------------------------------------------------------------


def test_configure_for_a_class():
    from traitlets.config import Config

    c, env = Config(), {"NSM_SERVED": "1", "NSM_TOKEN": "abc", "NSM_IDLE": "20"}
    got = configure(c, env)
    assert got["served"] and got["idle"] == 20 and got["max_solve"] == 60
    assert "NSM_TOKEN" not in env  # the kernels never see the token
    assert env["NSM_MAX_SOLVE"] == "60" and env["OMP_NUM_THREADS"] == "1"
    assert c.Voila.ip == "0.0.0.0" and c.Voila.token == "abc"
    assert c.VoilaConfiguration.preheat_kernel is True
    assert c.VoilaConfiguration.show_tracebacks is False
    assert c.VoilaConfiguration.strip_sources is True
    assert c.MappingKernelManager.cull_idle_timeout == 20
    assert c.MappingKernelManager.cull_connected is False  # idle and unconnected
    assert c.MappingKernelManager.cull_interval == 5


def test_configure_needs_a_token_and_keeps_make_app_local():
    from traitlets.config import Config

    with pytest.raises(SystemExit, match="token"):
        configure(Config(), {"NSM_SERVED": "1"})
    c, env = Config(), {"NSM_TOKEN": "abc"}
    got = configure(c, env)
    assert got["served"] is False and "NSM_TOKEN" not in env
    assert c.Voila.ip == "127.0.0.1"


def test_make_app_culls_idle_kernels_too():
    """``make app`` (one user) culls kernels idle and unconnected for ``IDLE`` seconds (tabs
    closed without voila's unload signal), with the kernel manager of ``make serve``."""
    from traitlets.config import Config

    from nsmlib.serve import ServeKernelManager

    c = Config()
    got = configure(c, {})
    assert got == {"served": False, "idle": 600, "cull_interval": 60}
    assert c.MappingKernelManager.cull_idle_timeout == 600
    assert c.MappingKernelManager.cull_interval == 60
    assert c.MappingKernelManager.cull_connected is False
    assert c.MappingKernelManager.cull_busy is False
    assert c.VoilaConfiguration.multi_kernel_manager_class is ServeKernelManager
    assert c.ServeKernelManager.connect_grace == 600  # a page still loading keeps its kernel
    c = Config()
    assert configure(c, {"NSM_IDLE": "30"})["idle"] == 30
    assert c.MappingKernelManager.cull_idle_timeout == 30
    assert c.MappingKernelManager.cull_interval == 5
    assert c.ServeKernelManager.connect_grace == 300
    with pytest.raises(SystemExit, match="NSM_IDLE"):
        configure(Config(), {"NSM_IDLE": "soon"})


def test_configure_takes_the_token_out_of_what_make_exported():
    """``make serve TOKEN=...`` exports ``TOKEN`` and ``MAKEFLAGS`` to voila, whose kernels
    inherit its environment."""
    from traitlets.config import Config

    token = "f00dfeedc0ffee0123456789abcdef99"
    env = {
        "NSM_SERVED": "1",
        "NSM_TOKEN": token,
        "TOKEN": token,
        "MAKEFLAGS": f" -- TOKEN={token} IDLE=600",
        "HOME": "/home/x",
    }
    configure(Config(), env)
    assert token not in repr(env)
    assert "TOKEN" not in env and "NSM_TOKEN" not in env
    assert env["HOME"] == "/home/x" and "IDLE=600" in env["MAKEFLAGS"]


def test_pool_is_sized_to_the_machine():
    gib = 2**30
    assert pool_size(5, n_cores=2, memory=128 * gib) == 1
    assert pool_size(5, n_cores=16, memory=128 * gib) == 4
    assert pool_size(5, n_cores=16, memory=4 * gib) == 1
