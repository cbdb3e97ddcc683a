"""A real Dask scheduler and two real workers on 127.0.0.1, started from the project's venv."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

DASK = Path(sys.executable).with_name("dask")


class DaskCluster:
    """A scheduler and workers as separate processes (``dask scheduler``, ``dask worker``)."""

    def __init__(self, folder: Path, workers: int = 2) -> None:
        self.folder = folder
        self.file = folder / "scheduler.json"
        env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
        env.pop(SCHEDULER_ENV, None)
        self.env = env
        self.scheduler = self._start(
            [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(self.file)],
            "scheduler",
        )  # fmt: skip
        deadline = time.time() + 60
        while not self.file.exists() and time.time() < deadline:
            time.sleep(0.1)
        self.address = json.loads(self.file.read_text())["address"]
        self.workers = [self.add_worker(f"w{i}") for i in range(workers)]
        self.wait_for(workers)

    def _start(self, cmd, name):
        log = open(self.folder / f"{name}.log", "w")  # noqa: SIM115 - closed with the process
        return subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, env=self.env, start_new_session=True
        )

    def add_worker(self, name: str) -> subprocess.Popen:
        return self._start(
            [str(DASK), "worker", self.address, "--nthreads", "1", "--nworkers", "1",
             "--no-nanny", "--no-dashboard", "--dashboard-address", "127.0.0.1:0",
             "--host", "127.0.0.1", "--name", name,
             "--local-directory", str(self.folder / name)],
            name,
        )  # fmt: skip

    def wait_for(self, n: int) -> None:
        from distributed import Client

        with Client(self.address, timeout="30s") as c:
            c.wait_for_workers(n, timeout=120)

    def kill(self, proc: subprocess.Popen) -> None:
        """SIGKILL: the worker dies mid-task, as a machine that loses power."""
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)

    def close(self) -> None:
        """Stop the workers at once (SIGKILL: a test's worker keeps nothing worth a graceful
        close, which waits seconds per worker), then the scheduler (SIGTERM)."""
        for p in self.workers:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
        if self.scheduler.poll() is None:
            os.killpg(self.scheduler.pid, signal.SIGTERM)
        for p in [*self.workers, self.scheduler]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=20)


SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    cluster = DaskCluster(tmp_path_factory.mktemp("dask"))
    yield cluster
    cluster.close()


@pytest.fixture
def fresh_cluster(tmp_path):
    """A cluster of its own, for tests that kill a worker."""
    cluster = DaskCluster(tmp_path)
    yield cluster
    cluster.close()


@pytest.fixture
def client(dask_cluster):
    from distributed import Client

    with Client(dask_cluster.address, timeout="30s") as c:
        yield c
