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


def start_served(workdir: Path, apps_dir: Path | None = None, **settings: str) -> Served:
    """Start voila on a free port as ``make serve`` does; ``settings`` are ``NSM_*``
    variables (``NSM_IDLE="20"``...).  Wait until it answers."""
    apps_dir = apps_dir or REPO_ROOT / "apps"
    port, token = free_port(), secrets.token_hex(16)
    log_path = workdir / "voila-served.log"
    env = dict(os.environ)
    for var in ("NSM_SERVED", "NSM_MAX_SOLVE", "NSM_SOLVE_SLOTS", "NSM_QUEUE_DIR"):
        env.pop(var, None)
    env.update(
        NSM_SERVED="1",
        NSM_TOKEN=token,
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
