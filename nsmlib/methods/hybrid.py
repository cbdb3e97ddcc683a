r"""The NA + MILP hybrid (the paper's section 4.4): gradient designs feed a running MILP.

The neural adjoint (:mod:`nsmlib.baselines.adjoint`) runs in a **separate process** beside the
HiGHS solve of the same problem (HiGHS holds Python's interpreter lock while it runs, so a
thread would starve; a process gets the second core).  It descends round after round from fresh
random starts; whenever the best design of a target improves it is polished exactly on its
linear piece and the pieces next to it (:func:`nsmlib.heuristics.polish.polish`: the neural
adjoint alone stops at residuals of 1e-6 to 1e-3 on reachable targets, polishing reaches the
piece's exact optimum), repaired onto the design constraints
(:func:`nsmlib.heuristics.start.repair_designs`), and sent to the solver process.

There, HiGHS asks for user solutions through its ``kCallbackMipUserSolution`` callback; every
design that beats the MILP's incumbent is handed over with ``setSolution`` during the solve,
so it also prunes the tree.  The trace records both curves: the MILP's own incumbents (source
``milp``), the injected ones (``adjoint``) and the dual bound, with timestamps.  The certificate
is the MILP's: the dual bound holds for every design, whoever found the incumbent.
"""

from __future__ import annotations

import os
import pickle
import struct
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np


def _worker(network, targets, space, options, send, stop) -> None:
    """Body of the adjoint process: rounds of the neural adjoint, polished designs to ``send``."""
    import torch

    torch.set_num_threads(1)
    from nsmlib.heuristics.adjoint import adjoint_search
    from nsmlib.heuristics.polish import polish
    from nsmlib.heuristics.start import repair_designs

    targets = np.atleast_2d(targets)
    k = len(targets)
    best = np.full(k, np.inf)
    best_x = [None] * k
    sent = np.inf
    do_polish = options.get("polish", True)
    rounds = int(options.get("rounds", 1000))
    seed = int(options.get("seed", 0))

    def on_improve(j: int, x: np.ndarray, obj: float) -> None:
        nonlocal sent
        if stop.is_set() or obj >= best[j] - 1e-12:
            return
        if do_polish and space.grid is None:
            p = polish(network, x, targets[j], space.lower, space.upper, max_pieces=5)
            if p.objective < obj:
                x, obj = p.x, p.objective
        best[j], best_x[j] = obj, x
        if any(b is None for b in best_x):
            return
        xs, total = repair_designs(network, np.array(best_x), targets, space, do_polish)
        if xs is not None and total < sent - 1e-12:
            sent = total
            send((time.time(), xs, total))

    for r in range(rounds):
        if stop.is_set():
            break
        adjoint_search(
            network,
            targets,
            space.lower,
            space.upper,
            starts=int(options.get("starts", 50)),
            init=options.get("init", "random") if r == 0 else "random",
            lr=float(options.get("lr", 0.01)),
            max_iter=int(options.get("max_iter", 2000)),
            seed=seed + 7919 * r,
            on_improve=on_improve,
            stop=stop,
            rows=_rows(space),
        )


def _child_main() -> None:
    """Entry of ``python -m nsmlib.methods.hybrid FD``: the problem arrives pickled on stdin,
    designs leave as length-prefixed pickles on file descriptor ``FD``; closing stdin stops it.
    A terminal's Ctrl-C reaches the whole process group: the child ignores it and leaves the
    decision to the parent, whose solve stops and closes the pipe (no traceback of ours)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    fd = int(sys.argv[1])
    spec = pickle.load(sys.stdin.buffer)
    stop = threading.Event()

    def watch() -> None:
        sys.stdin.buffer.read()  # returns at EOF: the parent closed the pipe
        stop.set()

    threading.Thread(target=watch, daemon=True).start()
    out = os.fdopen(fd, "wb", buffering=0)

    def send(item) -> None:
        data = pickle.dumps(item)
        out.write(struct.pack("<Q", len(data)) + data)

    _worker(spec["network"], spec["targets"], spec["space"], spec["options"], send, stop)
    send(None)
    out.close()


class AdjointStream:
    """The neural adjoint running in its own process, read without blocking.

    A fresh interpreter (``python -m nsmlib.methods.hybrid``) runs it, so nothing of the caller's
    script is re-run and no thread state is copied; it starts in about a second (torch's
    import) while the caller computes bounds and builds the MILP.

    Parameters
    ----------
    network, targets, space
        The problem (a :class:`~nsmlib.network.NetworkDefinition`, ``(k, outputs)`` targets and
        a :class:`~nsmlib.design.DesignSpace`).
    options
        ``starts`` (50), ``init`` (first round: ``"random"`` or ``"informed"``), ``lr``,
        ``max_iter``, ``rounds``, ``seed``, ``polish`` (True).
    """

    def __init__(self, network, targets, space, options: dict | None = None) -> None:
        self.best: tuple[np.ndarray, float] | None = None
        self.received = 0
        self.finished = False
        self._buf = b""
        read_fd, write_fd = os.pipe()
        os.set_blocking(read_fd, False)
        self._fd = read_fd
        self._err = tempfile.TemporaryFile()
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        env.setdefault("OMP_NUM_THREADS", "1")
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "nsmlib.methods.hybrid", str(write_fd)],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=self._err,
            pass_fds=(write_fd,),
            env=env,
        )
        os.close(write_fd)
        spec = {
            "network": network,
            "targets": np.atleast_2d(targets),
            "space": space,
            "options": dict(options or {}),
        }
        try:
            self._proc.stdin.write(pickle.dumps(spec))
            self._proc.stdin.flush()
        except OSError:
            pass

    def _read(self) -> list:
        items = []
        while True:
            try:
                chunk = os.read(self._fd, 1 << 16)
            except BlockingIOError:
                break
            except OSError:
                break
            if not chunk:
                break
            self._buf += chunk
        while len(self._buf) >= 8:
            (size,) = struct.unpack("<Q", self._buf[:8])
            if len(self._buf) < 8 + size:
                break
            items.append(pickle.loads(self._buf[8 : 8 + size]))
            self._buf = self._buf[8 + size :]
        return items

    def poll(self) -> tuple[np.ndarray, float, float] | None:
        """The best new design set since the last poll, ``(xs, objective, wall time)``, or
        ``None``; never blocks."""
        found = None
        if self._fd is None:
            return None
        for item in self._read():
            if item is None:
                self.finished = True
                continue
            stamp, xs, obj = item
            self.received += 1
            if self.best is None or obj < self.best[1]:
                self.best = (xs, obj)
                found = (xs, obj, stamp)
        return found

    @property
    def error(self) -> str:
        """What the process wrote to stderr (its traceback, if it failed)."""
        self._err.seek(0)
        return self._err.read().decode(errors="replace")

    def close(self, timeout: float = 2.0) -> None:
        """Stop the process (it returns within one descent step), collecting what it sent."""
        if self._fd is None:
            return
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        deadline = time.time() + timeout
        while self._proc.poll() is None and time.time() < deadline:
            self.poll()
            time.sleep(0.02)
        if self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait(1.0)
        self.poll()
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> AdjointStream:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close(timeout=0.2)
        except Exception:
            pass


def _rows(space):
    from nsmlib.heuristics.start import design_rows

    return design_rows(space)


if __name__ == "__main__":
    _child_main()
