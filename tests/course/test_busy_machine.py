"""The busy processes of ``NSM_TEST_LOAD``: they spin while the block runs, and are gone after."""

from __future__ import annotations

import time

import pytest

psutil = pytest.importorskip("psutil")

from nsmlib.course.load import LOAD_ENV, MAX_LOAD, busy, load_from_env  # noqa: E402


@pytest.mark.parametrize(
    ("raw", "n"), [(None, 0), ("", 0), (" 2 ", 2), ("0", 0), (str(MAX_LOAD), MAX_LOAD)]
)
def test_the_load_asked_for(raw, n) -> None:
    env = {} if raw is None else {LOAD_ENV: raw}
    assert load_from_env(env) == n


@pytest.mark.parametrize(("raw", "says"), [("two", "whole number"), ("-1", "0 to"), ("99", "0 to")])
def test_a_bad_load_is_refused_with_its_value(raw, says) -> None:
    with pytest.raises(ValueError, match=says) as err:
        load_from_env({LOAD_ENV: raw})
    assert LOAD_ENV in str(err.value)


def test_busy_processes_use_the_cpu_and_stop_after_the_block() -> None:
    with busy(2) as procs:
        assert len(procs) == 2
        handles = [psutil.Process(p.pid) for p in procs]
        # each spins: its own CPU time grows while we wait for it (however loaded the machine)
        for h in handles:
            start = h.cpu_times().user
            while h.cpu_times().user <= start:
                time.sleep(0.05)
        assert all(p.poll() is None for p in procs)
    assert all(p.poll() is not None for p in procs)


def test_busy_stops_its_processes_on_an_error() -> None:
    with pytest.raises(RuntimeError), busy(1) as procs:
        raise RuntimeError("the block failed")
    assert procs[0].poll() is not None


def test_zero_is_a_quiet_machine() -> None:
    with busy(0) as procs:
        assert procs == []
    with pytest.raises(ValueError, match="0 to"):
        busy(MAX_LOAD + 1).__enter__()
