"""Many independent targets: :func:`invert_many` and the resumable JSON-lines batch.

Each target :math:`t^i` is its own problem :math:`\\min_x \\|F(x) - t^i\\|_1` (no shared
selection), one task per target on the client's workers.  :func:`run_batch` appends every
finished target to a JSON-lines file at once, as ``{"index": i, ...}`` followed by the keys of
``nsmlib invert --json``, so that an interrupted batch loses nothing: run again with the same
file and the indices already there are skipped.  The file is checked before any work starts and
locked for the batch's whole run (:class:`ResultsFile`): a second batch on the same file is
refused, and lines that cannot be read (a crash, binary junk) are skipped and solved again.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import signal
import stat
import tempfile
import warnings
from pathlib import Path

import numpy as np

from nsmlib.errors import DimensionError, InputError, NsmlibError
from nsmlib.result import InversionResult
from nsmlib.tasks import run_tasks


def _solve_target(item, network, lower, upper, problem_kwargs, solve_kwargs) -> InversionResult:
    """One target's certified inverse design (a pure task: the same input gives the same
    answer); bad input comes back as a result of status ``error``."""
    from nsmlib.problem import InverseProblem

    index, target = item
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):  # no numeric noise on stderr
            warnings.simplefilter("ignore", RuntimeWarning)
            result = InverseProblem(network, target, lower, upper, **problem_kwargs).solve(
                **solve_kwargs
            )
    except NsmlibError as exc:
        result = InversionResult("error", None, None, np.inf, -np.inf, np.inf, 0.0, 0, [])
        result.message, result.target = str(exc), np.asarray(target, dtype=float)
    result.tree = None  # the branch-and-bound's tree stays on the worker
    return result


def _split(options: dict) -> tuple[dict, dict]:
    keys = ("select", "grid", "total", "A_ub", "b_ub", "A_eq", "b_eq", "fixed", "bounds")
    problem = {k: options.pop(k) for k in keys if k in options}
    if "bounds_budget" in options:
        problem["bounds_budget"] = options.pop("bounds_budget")
    return problem, options


def _targets(network, targets) -> np.ndarray:
    from nsmlib.design import check_targets

    t = np.asarray(targets, dtype=np.float64)
    if t.ndim != 2:
        raise DimensionError(f"targets must be a matrix, one target per row; got shape {t.shape}")
    return check_targets(network, t)


def invert_many(
    network, targets, lower=0.0, upper=1.0, client=None, **options
) -> list[InversionResult]:
    """Certified inverse design of every row of ``targets``, each on its own, in order.

    Parameters
    ----------
    network
        Anything :func:`nsmlib.read_network` reads (a shipped surrogate's name too).
    targets
        ``(k, outputs)``: ``k`` independent targets.
    client
        A :class:`distributed.Client` (:func:`nsmlib.scaleout.client_for` makes one); ``None``
        solves here, one target after the other.
    options
        Design constraints and solve options, as :func:`nsmlib.invert` takes them; every target
        gets the same.
    """
    from nsmlib.shipped import read_network

    net = read_network(network)
    t = _targets(net, targets)
    problem, solve = _split(dict(options))
    out: list[InversionResult | None] = [None] * len(t)
    shared = dict(network=net, lower=lower, upper=upper, problem_kwargs=problem, solve_kwargs=solve)
    for i, result in run_tasks(_solve_target, list(enumerate(t)), client, shared):
        out[i] = result
    return out  # type: ignore[return-value]


class BatchLockedError(InputError):
    """Another batch is writing the results file."""


class ResultsFile:
    """A JSON-lines results file, checked, opened for appending and locked for one batch.

    Opening it checks the path before any work starts (not a folder, in a folder that exists,
    a regular file, writable, a device with room), never truncating what is there, and takes an
    exclusive :func:`fcntl.flock` on it, held until :meth:`close`: a second batch on the same
    file is refused (:class:`BatchLockedError`) instead of writing every index twice.  Each
    line is one ``write`` of one complete line, then ``fsync``; SIGINT waits for the line to be
    complete, so an interrupted batch leaves complete lines, and at most one partial last line
    after a crash, which :meth:`done` cuts away.

    Parameters
    ----------
    path
        The ``.jsonl`` file; created when missing (and removed again at :meth:`close` when
        nothing was written to it).
    name
        What the caller calls it (``--out`` on the command line), for the messages.
    """

    def __init__(self, path: str | Path, name: str = "out") -> None:
        self.path = Path(path)
        self.name = name
        self.written = 0
        """Lines written since it was opened."""
        self.ignored = 0
        """Lines the last :meth:`done` could not read (their targets count as not done)."""
        self._fd, self._created = _open_locked(self.path, name)

    def __enter__(self) -> ResultsFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        return self._fd is None

    def done(self, rows: int | None = None) -> set[int]:
        """The indices already written (below ``rows`` when given).

        The file is read as bytes: a line that is not UTF-8, not a JSON object, or has no
        whole-number ``index`` (or no ``status``) is skipped and counted in :attr:`ignored`,
        and its target is solved again.  A last line without its newline (cut short by a
        crash) is cut away, so the next line starts on a line of its own."""
        fd = self._require_open()
        size = os.fstat(fd).st_size
        chunks, offset = [], 0
        while offset < size:
            chunk = os.pread(fd, min(size - offset, 1 << 24), offset)
            if not chunk:
                break
            chunks.append(chunk)
            offset += len(chunk)
        data = _whole_lines(b"".join(chunks), lambda keep: os.ftruncate(fd, keep))
        done, self.ignored = _scan(data, rows)
        return done

    def append(self, row: dict) -> None:
        """Write ``row`` as one complete JSON line and ``fsync`` it."""
        fd = self._require_open()
        line = (json.dumps(row) + "\n").encode("utf-8")
        start = os.fstat(fd).st_size
        sent = 0
        with _sigint_held():
            try:
                while sent < len(line):
                    sent += os.write(fd, line[sent:])
                os.fsync(fd)
            except BaseException as exc:
                if 0 < sent < len(line):  # never leave a partial line behind
                    with contextlib.suppress(OSError):
                        os.ftruncate(fd, start)
                if isinstance(exc, OSError):
                    raise ResultsWriteError(
                        f"{self.name}: cannot write {self.path} ({exc.strerror}); the "
                        f"{self.written} lines written are kept: run again to resume"
                    ) from None
                raise
        self.written += 1

    def close(self) -> None:
        """Release the lock (removing the file if this batch created it and wrote nothing)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            if self._created and os.fstat(fd).st_size == 0:
                with contextlib.suppress(OSError):
                    self.path.unlink()  # still locked: no other batch holds this inode
        finally:
            os.close(fd)

    def _require_open(self) -> int:
        if self._fd is None:
            raise ValueError(f"results file {self.path} is closed")
        return self._fd


class ResultsWriteError(InputError):
    """A results line could not be written (a full disk): the lines before it are kept."""


def open_results(path: str | Path, name: str = "out") -> ResultsFile:
    """Check, open and lock a batch's results file (see :class:`ResultsFile`).

    Raises
    ------
    InputError
        ``path`` is a folder, its folder does not exist, it is not a regular file (``/dev/full``)
        or it cannot be written (``/proc/x``, a full disk).
    BatchLockedError
        Another batch holds the file.
    """
    return ResultsFile(path, name)


def _open_locked(path: Path, name: str) -> tuple[int, bool]:
    """The file descriptor (read, append), locked, and whether this call created the file."""
    if path.is_dir():
        raise InputError(
            f"{name}: {path} is a folder; give a file in it, such as {path / 'results.jsonl'}"
        )
    folder = path.parent
    if not folder.is_dir():
        raise InputError(f"{name}: the folder {folder} of {path.name} does not exist")
    if path.exists() and not path.is_file():
        raise InputError(f"{name}: {path} is not a regular file (a device, pipe or socket)")
    for _ in range(10):
        existed = path.exists()
        flags = os.O_RDWR | os.O_APPEND | os.O_CREAT | getattr(os, "O_CLOEXEC", 0)
        try:
            fd = os.open(path, flags, 0o666)
        except OSError as exc:
            why = exc.strerror
            if exc.errno == errno.ENOENT:  # the folder exists but takes no files: /proc
                why = f"{folder} takes no new files"
            raise InputError(f"{name}: cannot write {path} ({why})") from None
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            os.close(fd)
            raise InputError(f"{name}: {path} is not a regular file (a device, pipe or socket)")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise BatchLockedError(
                f"{name}: another batch is writing {path.name}; let it finish (or stop it), "
                "then run again to resume"
            ) from None
        except OSError as exc:  # a file system without locks
            os.close(fd)
            raise InputError(f"{name}: cannot lock {path} ({exc.strerror})") from None
        try:  # the batch before may have removed (or something replaced) the file meanwhile
            now = os.stat(path)
        except FileNotFoundError:
            now = None
        if now is not None and (now.st_dev, now.st_ino) == (st.st_dev, st.st_ino):
            break
        os.close(fd)
    else:
        raise InputError(f"{name}: {path} keeps changing under this batch")
    created = not existed and st.st_size == 0
    try:
        _probe_space(folder, path, name)
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                path.unlink()
        os.close(fd)
        raise
    return fd, created


def _probe_space(folder: Path, path: Path, name: str) -> None:
    """Write and ``fsync`` a small probe file beside ``path``: a full disk is bad input found
    before the first solve, not after it.  A folder that takes no new files (but a writable
    results file) passes."""
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO):
            raise InputError(f"{name}: cannot write {path} ({exc.strerror})") from None
        return
    try:
        os.write(fd, b"\0" * 4096)
        os.fsync(fd)
    except OSError as exc:
        raise InputError(f"{name}: cannot write {path} ({exc.strerror})") from None
    finally:
        os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(probe)


def _whole_lines(data: bytes, truncate) -> bytes:
    """``data`` without a last line cut short by a crash (no newline), which ``truncate(size)``
    also cuts from the file, so that the next line starts on a line of its own."""
    if data and not data.endswith(b"\n"):
        keep = data.rfind(b"\n") + 1
        truncate(keep)
        return data[:keep]
    return data


def _scan(data: bytes, rows: int | None = None) -> tuple[set[int], int]:
    """The indices of the readable lines of ``data`` and how many lines could not be read."""
    done: set[int] = set()
    ignored = 0
    for raw in data.split(b"\n"):
        if not raw.strip():
            continue
        try:
            row = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            ignored += 1
            continue
        index = row.get("index") if isinstance(row, dict) else None
        if (
            type(index) is not int
            or index < 0
            or (rows is not None and index >= rows)
            or not isinstance(row.get("status"), str)
        ):
            ignored += 1
            continue
        done.add(index)
    return done, ignored


@contextlib.contextmanager
def _sigint_held():
    """SIGINT waits (in this thread) until the block is done: a line is written whole."""
    block = getattr(signal, "pthread_sigmask", None)
    if block is None:  # pragma: no cover - not POSIX
        yield
        return
    old = block(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        block(signal.SIG_SETMASK, old)


def done_indices(path: Path) -> set[int]:
    """Indices already written to ``path``; a last line cut short by a crash is removed.

    Lines that cannot be read (not UTF-8, not a JSON object with a whole-number ``index``)
    are skipped: their targets count as not done.  :meth:`ResultsFile.done` is the same under
    the batch's lock."""
    path = Path(path)
    if not path.is_file():
        return set()
    data = _whole_lines(path.read_bytes(), lambda keep: os.truncate(path, keep))
    return _scan(data)[0]


def run_batch(
    network,
    targets,
    out: str | Path | ResultsFile,
    lower=0.0,
    upper=1.0,
    client=None,
    progress: bool = True,
    **options,
) -> tuple[int, int]:
    """Solve every row of ``targets`` not yet in ``out`` and append one JSON line per target as
    it finishes; returns ``(written, skipped)``.

    Parameters
    ----------
    out
        The results file, or a :class:`ResultsFile` already opened (and locked) with
        :func:`open_results`, which stays open.  A path is checked and locked here for the
        batch's whole run: a second batch on the same file raises :class:`BatchLockedError`.
    """
    from nsmlib.shipped import read_network

    net = read_network(network)
    t = _targets(net, targets)
    own = not isinstance(out, ResultsFile)
    results = open_results(out) if own else out
    bar = None
    try:
        done = results.done(len(t))
        todo = [i for i in range(len(t)) if i not in done]
        problem, solve = _split(dict(options))
        shared = dict(
            network=net, lower=lower, upper=upper, problem_kwargs=problem, solve_kwargs=solve
        )
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(t), initial=len(t) - len(todo), desc="targets", unit="target")
        written = 0
        tasks = [(i, t[i]) for i in todo]
        for k, result in run_tasks(_solve_target, tasks, client if tasks else None, shared):
            row = {"index": todo[k], **result.to_dict()}
            results.append(row)
            written += 1
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"last: {row['status']}")
    finally:
        if bar is not None:
            bar.close()
        if own:
            results.close()
    return written, len(t) - len(todo)
