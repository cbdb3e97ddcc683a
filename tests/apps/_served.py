"""A voila server started as ``make serve`` starts it (``serve/voila.py``, ``NSM_SERVED=1``),
for the serving tests; the token, the culler's timing and the pool are the test's."""

from __future__ import annotations

import os
import secrets
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
START_TIMEOUT_S = 120.0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def tail(path: Path, n: int = 60) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return "<no log>"


@dataclass
class Served:
    """A running served voila: its process, URL, token and log."""

    proc: subprocess.Popen
    url: str
    token: str
    log_path: Path
    env: dict = field(default_factory=dict)

    def get(self, path: str, token: bool = True, timeout: float = 10.0) -> tuple[int, bytes]:
        """``(status, body)`` of a GET of ``path`` (with the token in the query by default);
        redirects are not followed."""
        url = self.url + path
        if token:
            url += ("&" if "?" in url else "?") + f"token={self.token}"

        class NoRedirect(urllib.request.HTTPRedirectHandler):
            def redirect_request(self, *args, **kwargs):
                return None

        opener = urllib.request.build_opener(NoRedirect)
        try:
            with opener.open(url, timeout=timeout) as r:
                return r.status, r.read()
        except urllib.error.HTTPError as exc:
            return exc.code, exc.read()

    def kernel_pids(self) -> list[int]:
        """Process ids of the server's kernels (its ipykernel children)."""
        import psutil

        try:
            children = psutil.Process(self.proc.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            return []
        out = []
        for p in children:
            try:
                if "ipykernel" in " ".join(p.cmdline()):
                    out.append(p.pid)
            except psutil.Error:
                pass
        return out

    def cpu_percent(self, seconds: float = 1.0) -> float:
        """CPU use of the server process (not its kernels) over ``seconds``."""
        import psutil

        p = psutil.Process(self.proc.pid)
        p.cpu_percent(None)
        time.sleep(seconds)
        return p.cpu_percent(None)

    def log(self, n: int = 60) -> str:
        return tail(self.log_path, n)


def start_served(
    workdir: Path,
    apps_dir: Path | None = None,
    *,
    served: bool = True,
    export_token: bool = False,
    **settings: str,
) -> Served:
    """Start voila on a free port as ``make serve`` does (``make app`` with
    ``served=False``: no token, local); ``settings`` are ``NSM_*`` variables
    (``NSM_IDLE="20"``...).  ``export_token``: the server's environment also holds ``TOKEN``
    and ``MAKEFLAGS`` with the token, as ``make serve TOKEN=...`` exports them.  Wait until
    it answers."""
    apps_dir = apps_dir or REPO_ROOT / "apps"
    port, token = free_port(), secrets.token_hex(16)
    log_path = workdir / "voila-served.log"
    env = dict(os.environ)
    for var in ("NSM_SERVED", "NSM_MAX_SOLVE", "NSM_SOLVE_SLOTS", "NSM_QUEUE_DIR"):
        env.pop(var, None)
    env.update(
        NSM_QUEUE_DIR=str(workdir / "queue"),  # not the machine's: tests run side by side
        MPLBACKEND="Agg",
        JUPYTER_PLATFORM_DIRS="1",
        PYDEVD_DISABLE_FILE_VALIDATION="1",
        JUPYTER_RUNTIME_DIR=str(workdir / "runtime"),
        PYTHONUNBUFFERED="1",
    )
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO_ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    )
    if served:
        env.update(NSM_SERVED="1", NSM_TOKEN=token)
    else:
        env.pop("NSM_TOKEN", None)
    if export_token:
        env.update(TOKEN=token, MAKEFLAGS=f" -- TOKEN={token} IDLE=600")
    env.update(settings)
    cmd = [
        sys.executable,
        "-m",
        "voila",
        "--no-browser",
        f"--port={port}",
        "--Voila.port_retries=0",
        f"--Voila.config_file_paths={REPO_ROOT / 'serve'}",
        str(apps_dir),
    ]
    log = open(log_path, "wb")
    proc = subprocess.Popen(
        cmd,
        cwd=str(apps_dir),
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )
    log.close()
    served = Served(proc, f"http://127.0.0.1:{port}", token, log_path, env)
    deadline = time.monotonic() + START_TIMEOUT_S
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"voila exited with {proc.returncode}:\n{tail(log_path)}")
        try:
            status, _ = served.get("/voila/tree", timeout=2)
            if status == 200:
                return served
        except (TimeoutError, urllib.error.URLError, ConnectionError):
            pass
        if time.monotonic() > deadline:
            stop_served(served)
            raise RuntimeError(f"voila did not answer in {START_TIMEOUT_S} s:\n{tail(log_path)}")
        time.sleep(0.2)


def stop_served(served: Served) -> None:
    """SIGTERM the server's process group (it shuts its kernels down), SIGKILL if it hangs."""
    proc = served.proc
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)
    except ProcessLookupError:
        return
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=5)


# ------------------------------------------------------------------------------------------
# a tiny app, rendered without a browser
# ------------------------------------------------------------------------------------------

#: a tiny app whose kernel sends binary buffers (an Image widget's bytes) when asked
TINY_NOTEBOOK = {
    "cells": [
        {
            "cell_type": "code",
            "execution_count": None,
            "id": "c1",
            "metadata": {},
            "outputs": [],
            "source": [
                "import ipywidgets as w\n",
                "img = w.Image(value=bytes(range(256)) * 64, format='png')\n",
                "img",
            ],
        }
    ],
    "metadata": {
        "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"}
    },
    "nbformat": 4,
    "nbformat_minor": 5,
}


def message_header(msg_type: str, session: str) -> dict:
    """The header of a client's kernel message (Jupyter messaging 5.3)."""
    import uuid

    return {
        "msg_id": uuid.uuid4().hex,
        "msg_type": msg_type,
        "username": "test",
        "session": session,
        "date": "2026-12-15T00:00:00Z",
        "version": "5.3",
    }


def write_tiny_apps(folder: Path, *names: str) -> Path:
    """``folder`` with the tiny app under each name (default ``tiny.ipynb``)."""
    import json

    folder.mkdir(parents=True, exist_ok=True)
    for name in names or ("tiny.ipynb",):
        (folder / name).write_text(json.dumps(TINY_NOTEBOOK))
    return folder


def render(served: Served, name: str = "tiny.ipynb", timeout: float = 180) -> tuple[str, bytes]:
    """GET ``/voila/render/<name>`` with the token: its kernel's id and the page."""
    import re

    status, body = served.get(f"/voila/render/{name}", timeout=timeout)
    assert status == 200, body[:500]
    kernel = re.search(rb'"kernelId": "([0-9a-f-]{36})"', body)
    assert kernel, body[:2000]
    return kernel.group(1).decode(), body


def run_async(coro):
    """``asyncio.run(coro)`` in a thread of its own (a browser fixture's loop may run here)."""
    import asyncio
    import concurrent.futures

    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


def process_environ(pid: int) -> bytes:
    """The environment a process started with (``/proc/PID/environ``), ``b""`` if gone."""
    try:
        return Path(f"/proc/{pid}/environ").read_bytes()
    except OSError:
        return b""
