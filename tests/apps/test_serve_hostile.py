"""``make serve`` and ``make app`` against hostile or careless visitors, on a real served voila
(no browser unless marked): malformed kernel websocket frames, the token kept out of the
kernels and the log, template paths, culling in ``make app``, and pages that fetch nothing
from outside the server."""

from __future__ import annotations

import asyncio
import json
import time
import uuid

import pytest

from nsmlib.serve import V1_PROTOCOL, check_frame_v1

pytest.importorskip("voila")
psutil = pytest.importorskip("psutil")

from _served import (  # noqa: E402 (tests/apps is on sys.path)
    message_header,
    process_environ,
    render,
    run_async,
    start_served,
    stop_served,
    write_tiny_apps,
)

#: the most seconds the server may take to answer one poll while it is attacked
POLL_ANSWER_S = 2.0


def _frame(n_claimed: int, size: int = 96) -> bytes:
    """A binary frame that claims ``n_claimed`` offsets and is ``size`` bytes long."""
    return n_claimed.to_bytes(8, "little") + b"\x07" * (size - 8)


def _v1(msg_type: str, content: dict, session: str, channel: str = "shell") -> bytes:
    from jupyter_server.services.kernels.connection.base import serialize_msg_to_ws_v1

    header = message_header(msg_type, session)
    parts = [json.dumps(p).encode() for p in (header, {}, {}, content)]
    return serialize_msg_to_ws_v1(parts, channel)


def test_client_frames_are_judged_in_bounded_time():
    """The check is cheap whatever the frame claims, and passes what JupyterLab writes."""
    session = uuid.uuid4().hex
    good = _v1("kernel_info_request", {}, session)
    assert check_frame_v1(good) is None
    offsets_then_data = bytearray(good)
    bad = {
        "30 million offsets": _frame(30_000_000),
        "2**60 offsets": _frame(2**60),
        "2**64 - 1 offsets": _frame(2**64 - 1),
        "short": b"\x06\x00",
        "text": "{}",
        "too few": _frame(2, size=64),
    }
    # a kernel_info_request has 6 offsets (the channel, 4 parts, the end) at bytes 8 to 56
    assert int.from_bytes(good[:8], "little") == 6
    past = bytearray(offsets_then_data)
    past[48:56] = (len(good) + 50).to_bytes(8, "little")  # the end, past the end
    bad["past the end"] = bytes(past)
    backwards = bytearray(offsets_then_data)
    backwards[16:24] = (len(good) - 1).to_bytes(8, "little")  # the header ends near the end
    bad["backwards"] = bytes(backwards)
    inside = bytearray(offsets_then_data)
    inside[8:16] = (8).to_bytes(8, "little")  # the channel starts inside the offsets
    bad["inside the table"] = bytes(inside)
    for what, frame in bad.items():
        t0 = time.perf_counter()
        reason = check_frame_v1(frame)
        assert reason is not None, what
        assert time.perf_counter() - t0 < 0.05, what


@pytest.fixture(scope="module")
def served_tiny(tmp_path_factory):
    work = tmp_path_factory.mktemp("hostile")
    apps = write_tiny_apps(work / "apps")
    server = start_served(work, apps, NSM_IDLE="600", NSM_POOL="1", NSM_PREHEAT_DENY=".*")
    try:
        yield server
    finally:
        stop_served(server)


async def _poll(served, kernel_id: str, stop: asyncio.Event, latencies: list) -> None:
    """GET a light authenticated endpoint every 0.2 s until ``stop``: each answer's seconds
    (``inf`` for none within :data:`POLL_ANSWER_S` + 8)."""
    from tornado.httpclient import AsyncHTTPClient, HTTPClientError

    client = AsyncHTTPClient(force_instance=True)
    url = f"{served.url}/api/kernels/{kernel_id}?token={served.token}"
    try:
        while not stop.is_set():
            t0 = time.monotonic()
            try:
                response = await client.fetch(url, request_timeout=POLL_ANSWER_S + 8)
                latencies.append(time.monotonic() - t0 if response.code == 200 else float("inf"))
            except (HTTPClientError, OSError):
                latencies.append(float("inf"))
            await asyncio.sleep(0.2)
    finally:
        client.close()


async def _attack(served, kernel_id: str) -> dict:
    """Send each malformed frame on a v1 websocket of its own while polling the server; how
    each socket ended, the poll latencies, and whether a well-formed request still works."""
    from jupyter_server.services.kernels.connection.base import deserialize_msg_from_ws_v1
    from tornado.websocket import websocket_connect

    stop, latencies = asyncio.Event(), []
    poller = asyncio.ensure_future(_poll(served, kernel_id, stop, latencies))
    base = served.url.replace("http", "ws", 1) + f"/api/kernels/{kernel_id}/channels"
    ended = {}
    try:
        await asyncio.sleep(1.0)  # polls before
        for what, frame in {
            "30 million": _frame(30_000_000),
            "2**60": _frame(2**60),
            "past the end": _frame(7, size=72),
        }.items():
            url = f"{base}?session_id={uuid.uuid4().hex}&token={served.token}"
            ws = await websocket_connect(url, connect_timeout=30, subprotocols=[V1_PROTOCOL])
            assert ws.selected_subprotocol == V1_PROTOCOL
            await ws.write_message(frame, binary=True)
            t0 = time.monotonic()
            # the server closes it: read_message gives None (kernel status messages may come
            # first)
            while time.monotonic() - t0 < 30:
                msg = await asyncio.wait_for(ws.read_message(), timeout=30)
                if msg is None:
                    break
            ended[what] = (ws.close_code, time.monotonic() - t0)
            ws.close()
        await asyncio.sleep(2.0)  # polls after
        # a well-formed message on a fresh socket: the kernel answers
        session = uuid.uuid4().hex
        ws = await websocket_connect(
            f"{base}?session_id={session}&token={served.token}",
            connect_timeout=30,
            subprotocols=[V1_PROTOCOL],
        )
        await ws.write_message(_v1("kernel_info_request", {}, session), binary=True)
        answered = False
        t0 = time.monotonic()
        while not answered and time.monotonic() - t0 < 60:
            raw = await asyncio.wait_for(ws.read_message(), timeout=60)
            if isinstance(raw, bytes):
                channel, parts = deserialize_msg_from_ws_v1(raw)
                answered = json.loads(parts[0])["msg_type"] == "kernel_info_reply"
        ws.close()
    finally:
        stop.set()
        await poller
    return {"ended": ended, "latencies": latencies, "answered": answered}


@pytest.mark.slow
def test_malformed_frames_close_their_socket_and_never_stall_the_server(served_tiny):
    kernel_id, _ = render(served_tiny)
    got = run_async(_attack(served_tiny, kernel_id))
    latencies = got["latencies"]
    assert len(latencies) >= 10, got
    assert max(latencies) < POLL_ANSWER_S, (sorted(latencies)[-5:], served_tiny.log(40))
    for what, (code, seconds) in got["ended"].items():
        assert code == 1008, (what, code, served_tiny.log(40))  # closed by the server
        assert seconds < 10, what
    assert got["answered"], served_tiny.log(40)
    log = served_tiny.log(400)
    assert log.count("a malformed message") >= 3, log
    assert "Traceback" not in log
    status, _ = served_tiny.get("/voila/tree", timeout=5)
    assert status == 200


@pytest.mark.slow
def test_template_paths_answer_404(served_tiny):
    assert served_tiny.get("/voila/templates/lab/static/voila.js")[0] == 200  # a real one
    for path in (
        "",
        "x",
        "lab",
        "lab/",
        "lab/static",
        "lab/static/",
        "lab/nostatic/voila.js",
        "lab/static/no-such-file.js",
        "../../etc/passwd",
        "lab/static/../../../../../../etc/passwd",
        "%2e%2e/static/x",
    ):
        status, body = served_tiny.get(f"/voila/templates/{path}")
        assert status == 404, (path, status, body[:200])
    log = served_tiny.log(400)
    assert "Traceback" not in log and " 500 " not in log, log


# ------------------------------------------------------------------------------------------
# the token: never in a kernel's environment, never in the log
# ------------------------------------------------------------------------------------------


async def _request_info(served, kernel_id: str) -> str:
    """What voila's request-info socket hands a preheated kernel: its cached message, or ``""``
    when there is none (voila caches it only when the kernel was not yet listening; when it
    was, the kernel took it, and its environment is checked below)."""
    from tornado.websocket import websocket_connect

    url = served.url.replace("http", "ws", 1) + f"/voila/query/{kernel_id}?token={served.token}"
    ws = await websocket_connect(url, connect_timeout=30)
    try:
        return str(await asyncio.wait_for(ws.read_message(), timeout=10))
    except TimeoutError:
        return ""
    finally:
        ws.close()


@pytest.mark.slow
def test_the_token_reaches_no_kernel_and_no_log(tmp_path):
    apps = write_tiny_apps(tmp_path / "apps", "tiny.ipynb", "plain.ipynb")
    served = start_served(
        tmp_path,
        apps,
        export_token=True,  # TOKEN=... and MAKEFLAGS, as `make serve TOKEN=...` exports them
        NSM_IDLE="600",
        NSM_POOL="1",
        NSM_PREHEAT_DENY=".*plain",  # tiny.ipynb from the pool, plain.ipynb started per page
    )
    token = served.token.encode()
    try:
        assert token in process_environ(served.proc.pid)  # the server has it, as make's child
        pooled, _ = render(served, "tiny.ipynb")  # the pool's kernel, refilled after
        plain, _ = render(served, "plain.ipynb")  # a kernel started for the request
        assert token not in run_async(_request_info(served, pooled)).encode()
        served.get("/voila/render/no-such.ipynb")
        served.get("/voila/templates/x")
        served.get("/api/kernels")

        # the refilled pool's kernel starts a second after the first visit took the pool's
        def kernels() -> list[int]:
            pids = served.kernel_pids()
            return pids if len(pids) >= 3 else []

        deadline = time.monotonic() + 120
        while not kernels():
            assert time.monotonic() < deadline, served.log(60)
            time.sleep(0.5)
        time.sleep(1.0)
        pids = served.kernel_pids()
        environs = {pid: process_environ(pid) for pid in pids}
        assert all(environs.values()), environs.keys()
        for pid, environ in environs.items():
            assert token not in environ, (pid, [v for v in environ.split(b"\0") if token in v])
        # the kernels still know the page they serve, without the token
        urls = [
            v for e in environs.values() for v in e.split(b"\0") if v.startswith(b"VOILA_REQUEST")
        ]
        assert urls and all(b"/voila/render/" in u for u in urls), urls
    finally:
        stop_served(served)
    log = served.log_path.read_bytes()
    assert b"GET /voila/render/no-such.ipynb" in log  # the access log is there (4xx)...
    assert token not in log  # ...without the token


# ------------------------------------------------------------------------------------------
# a page that connects late keeps its kernel (the text form of a class arriving at once)
# ------------------------------------------------------------------------------------------


async def _connect_and_leave(served, kernel_id: str) -> bool:
    """A page's websocket: connect, ask the kernel for its info, leave; whether it answered."""
    from jupyter_server.services.kernels.connection.base import deserialize_msg_from_ws_v1
    from tornado.websocket import websocket_connect

    session = uuid.uuid4().hex
    url = served.url.replace("http", "ws", 1)
    url += f"/api/kernels/{kernel_id}/channels?session_id={session}&token={served.token}"
    ws = await websocket_connect(url, connect_timeout=30, subprotocols=[V1_PROTOCOL])
    try:
        await ws.write_message(_v1("kernel_info_request", {}, session), binary=True)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60:
            raw = await asyncio.wait_for(ws.read_message(), timeout=60)
            if raw is None:
                return False
            if isinstance(raw, bytes):
                _, parts = deserialize_msg_from_ws_v1(raw)
                if json.loads(parts[0])["msg_type"] == "kernel_info_reply":
                    return True
        return False
    finally:
        ws.close()


@pytest.mark.slow
def test_a_page_that_connects_late_keeps_its_kernel(tmp_path):
    """A class arriving at once loads slowly: a page may connect its websocket long after it
    took its kernel (from the pool, whose idle time counts from the preheat).  Culled before
    that, the page's ``GET /api/kernels/<id>`` answers 404, voila's widget manager registers
    no widget renderer, and the page shows the app's text form for good."""
    idle = 3
    apps = write_tiny_apps(tmp_path / "apps")
    served = start_served(tmp_path, apps, NSM_IDLE=str(idle), NSM_CULL_INTERVAL="1", NSM_POOL="1")
    try:
        _wait_log(served, "is filled", 120)
        time.sleep(idle + 3)  # the culler has seen the preheated kernel, idle since its preheat
        kernel_id, _ = render(served)  # the page takes it; its browser is slow to connect
        assert f"Using pre-heated kernel: {kernel_id}" in served.log(400)
        time.sleep(4 * idle + 2)
        status, _ = served.get(f"/api/kernels/{kernel_id}")
        assert status == 200, served.log(40)  # still there when the page connects
        assert run_async(_connect_and_leave(served, kernel_id))
        # once its page has come and gone, it is culled as any idle kernel
        deadline = time.monotonic() + 60
        while served.get(f"/api/kernels/{kernel_id}")[0] != 404:
            assert time.monotonic() < deadline, served.log(40)
            time.sleep(0.5)
    finally:
        stop_served(served)


def _wait_log(served, text: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while text not in served.log(400):
        assert time.monotonic() < deadline, served.log(40)
        time.sleep(0.3)


# ------------------------------------------------------------------------------------------
# make app: idle kernels culled too
# ------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_make_app_culls_a_kernel_left_idle(tmp_path):
    apps = write_tiny_apps(tmp_path / "apps")
    served = start_served(
        tmp_path, apps, served=False, NSM_IDLE="4", NSM_CULL_INTERVAL="1", NSM_CONNECT_GRACE="4"
    )
    try:
        assert served.get("/voila/tree", token=False)[0] == 200  # make app: no token
        kernel_id, _ = render(served)  # a page that never connects (a tab closed at once)
        assert served.get(f"/api/kernels/{kernel_id}", token=False)[0] == 200
        deadline = time.monotonic() + 90
        while served.get(f"/api/kernels/{kernel_id}", token=False)[0] != 404:
            assert time.monotonic() < deadline, served.log(60)
            time.sleep(1.0)
        assert "Culling" in served.log(400)
    finally:
        stop_served(served)


# ------------------------------------------------------------------------------------------
# pages fetch nothing from outside the server (browser)
# ------------------------------------------------------------------------------------------


def test_an_app_page_fetches_only_from_the_server(page, open_app, voila_server):
    """App 1 as ``make app`` serves it: every request the page makes goes to 127.0.0.1."""
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    open_app("01-inversion.ipynb", ready=".nsm-solve", timeout_s=240)
    page.wait_for_function(  # the figure drawn
        "() => !!document.querySelector('.nsm-figure .main-svg')", timeout=120_000
    )
    page.wait_for_timeout(2000)  # late fetches: fonts, lazy modules
    assert len(requests) > 5, requests
    outside = [u for u in requests if not u.startswith(voila_server + "/")]
    outside = [u for u in outside if not u.startswith(("data:", "blob:"))]
    assert not outside, outside
