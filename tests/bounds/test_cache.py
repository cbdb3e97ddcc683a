"""The bounds cache: atomic writes under concurrent writers, and entries that heal when damaged."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from nsmlib.bounds import compute_bounds
from nsmlib.bounds.cache import bounds_key, cache_dir
from nsmlib.network import random_mlp

NET = ([3, 12, 12, 2], 7)


def _entry(method="lp"):
    net = random_mlp(NET[0], seed=NET[1])
    return net, cache_dir() / f"{method}-{bounds_key(net, 0.0, 1.0, method, {})}.npz"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NSMLIB_CACHE", str(tmp_path))
    return tmp_path


def _same(a, b):
    for x, y in zip(a.lower + a.upper, b.lower + b.upper, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize(
    "damage",
    [
        lambda p: p.write_bytes(b"not a zip file at all"),
        lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]),
        lambda p: p.write_bytes(b""),
        lambda p: np.savez(p.open("wb"), layers=3),  # a zip without the arrays
    ],
    ids=["garbage", "truncated", "empty", "missing-arrays"],
)
def test_a_damaged_entry_is_deleted_and_recomputed(cache, damage):
    net, path = _entry()
    fresh = compute_bounds(net, 0, 1, "lp")
    assert path.is_file() and not fresh.info.get("cached")
    damage(path)
    again = compute_bounds(net, 0, 1, "lp")
    assert not again.info.get("cached")  # recomputed, not read
    _same(fresh, again)
    third = compute_bounds(net, 0, 1, "lp")  # and the healed entry is read again
    assert third.info.get("cached")
    _same(fresh, third)


WORKER = textwrap.dedent(
    """
    import sys, numpy as np
    from nsmlib.bounds import compute_bounds
    from nsmlib.bounds.cache import _store, bounds_key, cache_dir
    from nsmlib.network import random_mlp
    net = random_mlp({sizes}, seed={seed})
    ref = compute_bounds(net, 0, 1, "lp", cache=False)
    path = cache_dir() / ("lp-" + bounds_key(net, 0.0, 1.0, "lp", {{}}) + ".npz")
    for i in range({rounds}):
        _store(path, ref)  # every process writes the same key, again and again
        b = compute_bounds(net, 0, 1, "lp")  # and reads it back in between
        for x, y in zip(b.lower + b.upper, ref.lower + ref.upper):
            assert np.array_equal(x, y), "a reader saw a wrong entry"
    print("ok")
    """
)


def test_concurrent_writers_of_one_key_never_damage_it(cache):
    script = WORKER.format(sizes=NET[0], seed=NET[1], rounds=40)
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", script],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(4)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    for p, (out, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0 and out.strip() == "ok", err[-2000:]
    net, path = _entry()
    b = compute_bounds(net, 0, 1, "lp")
    assert b.info.get("cached")
    assert sorted(f.name for f in cache.iterdir()) == [path.name]  # no temporary file left
