import threading
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from nets import small_nets

from nsmlib import InverseProblem, invert, read_network
from nsmlib.errors import DimensionError, InputError
from nsmlib.methods.enumeration import enumerate_patterns
from nsmlib.network import random_mlp


def _target(net, seed):
    rng = np.random.default_rng(seed)
    return net.forward(rng.random(net.input_size)) + rng.normal(0, 0.3, net.output_size)


@pytest.mark.parametrize("bounds", ["ibp", "lp"])
@pytest.mark.parametrize("start", ["gradient", None])
@pytest.mark.parametrize("index", range(len(small_nets())))
def test_milp_equals_enumeration(index, start, bounds, solve_options):
    net = small_nets()[index]
    t = _target(net, index)
    _, best, pieces = enumerate_patterns(net, t, 0, 1)
    res = invert(net, t, 0, 1, bounds=bounds, start=start, mip_gap=1e-9, **solve_options)
    assert pieces > 0
    assert res.status == "optimal" and res.gap == 0.0
    assert abs(res.objective - best) <= 1e-6
    assert res.bound <= best + 1e-6


def test_tiny_net_reaches_zero(tiny_net, solve_options):
    res = invert(tiny_net, [0.25], 0, 1, method="milp", **solve_options)
    assert res.status == "optimal" and res.method == "milp"
    assert res.objective <= 1e-9
    assert res.binaries == 2


def test_auto_picks_branch_and_bound_for_few_inputs_and_says_so(tiny_net, solve_options):
    res = invert(tiny_net, [0.25], 0, 1, **solve_options)
    assert res.status == "optimal" and res.method == "bab" and res.objective <= 1e-9
    assert res.binaries == 0 and len(res.unstable) == 1 and res.nodes >= 1
    wide = random_mlp([9, 8, 2], seed=0)
    assert invert(wide, [0.1, 0.2], 0, 1, **solve_options).method == "milp"


def test_bab_falls_back_to_the_milp_for_selection_and_says_why(solve_options):
    net = random_mlp([4, 8, 2], seed=1)
    res = invert(net, [0.1, 0.2], 0, 1, select=2, method="bab", **solve_options)
    assert res.method == "milp" and res.status == "optimal"
    assert "'select' needs the decomposition or the MILP; the MILP answered" in res.message


@pytest.mark.parametrize("seed", [0, 1])
def test_result_is_resimulated_through_torch(seed, solve_options):
    net = random_mlp([3, 12, 12, 5], seed=seed)
    t = _target(net, seed)
    res = invert(net, t, -1, 1, **solve_options)
    with torch.no_grad():
        pred = net.to_torch()(torch.as_tensor(res.x)).numpy()
    np.testing.assert_allclose(res.prediction, pred, atol=1e-9)
    assert abs(res.objective - np.abs(pred - t).sum()) <= 1e-6
    assert np.all(res.x >= -1) and np.all(res.x <= 1)
    assert res.bound <= res.objective + 1e-6
    d = res.to_dict()
    assert d["status"] == res.status and len(d["x"]) == 3 and d["trace"]


def _hard_problem():
    net = random_mlp([6, 60, 60, 60, 20], seed=9)
    return net, _target(net, 9) + 2.0


def test_time_limit_returns_best_design_bound_and_gap():
    net, t = _hard_problem()
    limit = 3.0
    t0 = time.perf_counter()
    res = invert(net, t, 0, 1, bounds="ibp", time_limit=limit, threads=1)
    wall = time.perf_counter() - t0
    assert res.status == "time_limit"
    assert res.x is not None and np.all((res.x >= 0) & (res.x <= 1))
    assert np.isfinite(res.objective) and res.bound <= res.objective + 1e-6
    assert 0 < res.gap <= 1 and np.isfinite(res.gap)
    assert wall < limit + 5.0  # honoured, with room for start-up on a busy machine


@pytest.mark.parametrize("method", ["milp", "bab"])
def test_stop_event_interrupts_and_keeps_design(method):
    net, t = _hard_problem()
    stop = threading.Event()
    seen = []

    def on_progress(pt):
        seen.append(pt)
        if pt.source == method:
            stop.set()

    res = invert(
        net,
        t,
        0,
        1,
        bounds="ibp",
        time_limit=120,
        threads=1,
        on_progress=on_progress,
        stop=stop,
        method=method,
    )
    assert res.method == method
    assert res.status in ("interrupted", "optimal")
    assert res.x is not None and np.isfinite(res.objective)
    assert seen and res.seconds < 60


def test_given_start_is_used(solve_options):
    net = random_mlp([2, 6, 6, 2], seed=0)
    t = _target(net, 0)
    x0 = np.array([0.5, 0.5])
    res = invert(net, t, 0, 1, start=x0, method="milp", **solve_options)
    assert res.trace[0].source == "start"
    assert abs(res.trace[0].incumbent - np.abs(net.forward(x0) - t).sum()) < 1e-9


def test_bad_input_is_named():
    net = random_mlp([2, 4, 3])
    with pytest.raises(DimensionError, match="target has 2 entries but the network has 3 outputs"):
        InverseProblem(net, [0, 0])
    with pytest.raises(InputError, match="NaN"):
        InverseProblem(net, [0, np.nan, 0])
    with pytest.raises(InputError, match="above upper bound"):
        InverseProblem(net, [0, 0, 0], lower=[0, 1], upper=[1, 0.5])
    for method in ("milp", "bab"):
        with pytest.raises(DimensionError, match="start has 3 entries"):
            invert(net, [0, 0, 0], start=np.zeros(3), method=method)
    with pytest.raises(InputError, match="time limit"):
        invert(net, [0, 0, 0], time_limit=0)


def test_paper_net_certified_inversion(paper_nets_dir):
    """The paper's real 4 -> 100 -> 100 -> 201 net, reachable targets: certified optimum 0."""
    from nsmlib.io import read_network

    net = read_network(paper_nets_dir / "photonic_net_smallertst.ckpt")
    rng = np.random.default_rng(0)
    for _ in range(2):
        t = net.forward(rng.random(4))
        res = invert(net, t, 0, 1, time_limit=120, threads=1)
        assert res.status == "optimal" and res.gap == 0.0
        assert res.objective <= 1e-6
        np.testing.assert_allclose(res.prediction, net.forward(res.x), atol=1e-12)


def test_network_without_unstable_relus_is_an_lp_and_solves():
    """All ReLUs stable (a near-dead network): the MILP is an LP; a start must not break it."""
    from nsmlib.network import mlp

    net = random_mlp([8, *[50] * 6, 31], seed=0)
    dead = mlp(
        [l.weight * 1e-7 for l in net.layers[:-1]] + [net.layers[-1].weight],
        [l.bias for l in net.layers],
    )
    for start in (None, "gradient"):
        res = invert(dead, np.full(31, 0.3), 0, 1, bounds="ibp", start=start, time_limit=20)
        assert res.binaries == 0 and res.status == "optimal"


SHALLOW_NET = Path(__file__).resolve().parent / "data" / "shallow-8-100-31.onnx"
"""8 -> [100] -> 31 on the 8-ink halftone box, trained plain (the first ``scaling-width-100``,
kept here because the tests below were measured on it: 31 unstable ReLUs under LP bounds)."""


def _shallow():
    from nsmlib.surrogates import load

    s = load("scaling-width-100")  # the same simulator's box
    return read_network(SHALLOW_NET), s.lower, s.upper


@pytest.mark.slow
def test_auto_hands_over_from_the_branch_and_bound_to_the_milp():
    """A shallow 8-input net where input splitting stalls (measured: 18,000 nodes, gap 9 % in
    6 s) and HiGHS certifies in seconds: ``auto`` gives the search half the time, then the MILP
    starts from its design, and the better of the two valid bounds is kept."""
    net, lower, upper = _shallow()
    rng = np.random.default_rng(0)
    x = lower + rng.random(8) * (upper - lower)
    t = net.forward(x[None])[0] + 0.05 * np.sin(np.linspace(0, 6, 31))
    alone = InverseProblem(net, t, lower, upper).solve(time_limit=3, threads=1, method="bab")
    res = InverseProblem(net, t, lower, upper).solve(time_limit=8, threads=1)
    assert not alone.certified
    assert res.method == "bab+milp" and "then the MILP" in res.message
    assert res.objective <= alone.objective + 1e-9 and res.bound >= 0
    assert res.bound <= res.objective + 1e-9
    bounds = [p.bound for p in res.trace]
    assert all(a <= b + 1e-12 for a, b in zip(bounds, bounds[1:], strict=False))
    pred = net.forward(res.x[None])[0]
    assert abs(res.objective - np.abs(pred - t).sum()) < 1e-9


def test_auto_hands_over_at_once_when_the_search_bound_stays_at_zero():
    """A target just off the range of the one-hidden-layer net (the benchmark's unreachable
    kind): the search's bound is still 0 after the stall time, so ``auto`` hands over then,
    well before half the limit, and HiGHS certifies."""
    from nsmlib.methods.auto import STALL_SECONDS

    net, lower, upper = _shallow()
    rng = np.random.default_rng(0)
    x = lower + rng.random(8) * (upper - lower)
    y = net.forward(x[None])[0]
    prng = np.random.default_rng(1)
    u = np.linspace(0.0, 1.0, 31)
    wave = sum(
        prng.normal() / f * np.sin(2 * np.pi * f * u + prng.uniform(0, 2 * np.pi))
        for f in (1, 2, 3)
    )
    t = y + 0.05 * np.ptp(y) * wave / np.abs(wave).max()
    res = InverseProblem(net, t, lower, upper).solve(time_limit=20, threads=1)
    assert res.method == "bab+milp" and "gap 100 %" in res.message, res.message
    assert res.timings["bab"] <= STALL_SECONDS + 1.5 < 0.5 * 20
    assert res.status == "optimal"
    assert abs(res.objective - np.abs(net.forward(res.x[None])[0] - t).sum()) < 1e-9


def test_auto_keeps_the_search_on_a_deep_net_and_stops_at_the_limit():
    """On a net of ``DEEP_LAYERS`` hidden layers the search keeps the whole limit; when it has
    not certified by then, ``auto`` returns its answer instead of starting the MILP's bound
    tightening and build with no time left (which overran a 15 s limit by 4 s on
    ``scaling-depth-6``)."""
    from nsmlib.methods.auto import DEEP_LAYERS

    net, t = _hard_problem()
    assert len(net.hidden_sizes) >= DEEP_LAYERS
    limit = 4.0
    t0 = time.perf_counter()
    res = invert(net, t, 0, 1, time_limit=limit, threads=1)
    wall = time.perf_counter() - t0
    assert res.status == "time_limit" and res.bound > 0, res.message
    assert res.method == "bab" and "bounds" not in res.timings, (res.method, res.timings)
    assert wall < limit + 1.5, wall
    assert abs(res.objective - np.abs(net.forward(res.x[None])[0] - t).sum()) < 1e-9
