"""The numpy gradient search: its hand gradient against autograd, convergence on reachable
targets, the linear rows, the numpy/torch Adam, and that neither module loads torch."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nsmlib.design.rows import LinearRows
from nsmlib.heuristics.adam import Adam
from nsmlib.heuristics.gradient import gradient_search, loss_and_grad
from nsmlib.network import random_mlp

REPO = Path(__file__).resolve().parents[2]


def _autograd(net, X, t):
    torch = pytest.importorskip("torch")
    x = torch.tensor(X, dtype=torch.float64, requires_grad=True)
    loss = (net.to_torch(torch.float64)(x) - torch.as_tensor(t)).abs().sum(dim=1)
    loss.sum().backward()
    return loss.detach().numpy(), x.grad.numpy()


@pytest.mark.parametrize("sizes", [[3, 16, 16, 4], [5, 7, 3]])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_hand_gradient_matches_autograd(sizes, seed):
    net = random_mlp(sizes, seed=seed)
    rng = np.random.default_rng(seed + 10)
    X = rng.uniform(-1.0, 1.0, (32, sizes[0]))
    t = net.forward(rng.uniform(-1.0, 1.0, sizes[0]))
    loss, grad = loss_and_grad(net.layers, X, t)
    want_loss, want_grad = _autograd(net, X, t)
    assert loss.shape == (32,) and grad.shape == X.shape
    np.testing.assert_allclose(loss, want_loss, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(grad, want_grad, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(loss, np.abs(net.forward(X) - t).sum(axis=1), atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_search_reaches_a_reachable_target_deterministically(seed):
    net = random_mlp([3, 16, 16, 4], seed=seed)
    lo, up = np.full(3, -1.0), np.full(3, 1.0)
    t = net.forward(np.random.default_rng(seed).uniform(-1.0, 1.0, 3))
    a = gradient_search(net, t, lo, up, seed=seed, time_budget=30.0)
    b = gradient_search(net, t, lo, up, seed=seed, time_budget=30.0)
    assert a.objective < 1e-2
    assert np.all(a.x >= lo) and np.all(a.x <= up)
    assert a.objective == pytest.approx(np.abs(net.forward(a.x) - t).sum(), abs=1e-12)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.iterations == b.iterations and a.starts == 64


@pytest.mark.parametrize("seed", [0, 1])
def test_search_keeps_a_fixed_total(seed):
    n = 4
    net = random_mlp([n, 12, 12, 3], seed=seed)
    rows = LinearRows(np.ones((1, n)), np.array([1.0]), np.array([1.0]))
    lo, up = np.zeros(n), np.ones(n)
    x_star = np.random.default_rng(seed).dirichlet(np.ones(n))
    t = net.forward(x_star)
    g = gradient_search(net, t, lo, up, seed=seed, iterations=100, time_budget=30.0, rows=rows)
    assert rows.feasible(g.x[None])[0]
    assert g.x.sum() == pytest.approx(1.0, abs=1e-9)
    assert np.all(g.x >= lo) and np.all(g.x <= up)
    free = gradient_search(net, t, lo, up, seed=seed, iterations=100, time_budget=30.0)
    assert not rows.feasible(free.x[None])[0]  # the rows do bind on this target


def test_project_unit_numpy_in_place_matches_torch():
    torch = pytest.importorskip("torch")
    rows = LinearRows(np.array([[1.0, 1.0, 1.0], [1.0, -1.0, 0.0]]), np.array([1.0, -np.inf]),
                      np.array([1.0, 0.0]))  # fmt: skip
    lo, up = np.array([0.0, -1.0, 0.0]), np.array([2.0, 1.0, 1.0])
    u = np.random.default_rng(0).random((5, 3))
    ut = torch.as_tensor(u.copy())
    out = rows.project_unit(u, lo, up)
    assert out is u
    assert rows.feasible(lo + u * (up - lo)).all()
    rows.project_unit(ut, lo, up)
    np.testing.assert_allclose(ut.numpy(), u, atol=1e-12)


def test_adam_numpy_converges_on_a_quadratic():
    rng = np.random.default_rng(0)
    c = rng.normal(size=(4, 3))
    p = np.zeros((4, 3))
    opt = Adam([p], lr=0.05)
    for _ in range(2000):
        opt.step([2.0 * (p - c)])
    np.testing.assert_allclose(p, c, atol=1e-4)
    q = np.zeros(2)
    up = Adam([q], lr=0.1)
    for _ in range(500):
        up.ascend([-2.0 * (q - 1.0)])  # maximise -(q - 1)^2
    np.testing.assert_allclose(q, 1.0, atol=1e-3)


def test_adam_torch_iterates_match_numpy():
    torch = pytest.importorskip("torch")
    c = np.random.default_rng(1).normal(size=5)
    p_np = np.zeros(5)
    p_t = torch.zeros(5, dtype=torch.float64, requires_grad=True)
    opt_np, opt_t = Adam([p_np], lr=0.1), Adam([p_t], lr=0.1)
    for _ in range(50):
        opt_np.step([2.0 * (p_np - c) + np.cos(p_np)])
        opt_t.zero_grad()
        ((p_t - torch.as_tensor(c)) ** 2 + torch.sin(p_t)).sum().backward()
        opt_t.step()  # its .grad
        np.testing.assert_allclose(p_t.detach().numpy(), p_np, rtol=1e-12, atol=1e-14)
    assert p_t.requires_grad and p_t.is_leaf


def _fresh_python(code: str) -> None:
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO, timeout=120)


def test_modules_do_not_import_torch():
    # the package's own __init__ files are bypassed, so the check is of these modules alone
    _fresh_python(
        "import sys, types\n"
        "for name in ('nsmlib', 'nsmlib.heuristics', 'nsmlib.design'):\n"
        "    mod = types.ModuleType(name)\n"
        "    mod.__path__ = [name.replace('.', '/')]\n"
        "    sys.modules[name] = mod\n"
        "import numpy as np\n"
        "import nsmlib.heuristics.gradient as g, nsmlib.heuristics.adam, nsmlib.design.rows as r\n"
        "class Net:\n"
        "    input_size = 2\n"
        "    layers = [types.SimpleNamespace(weight=np.eye(2), bias=np.zeros(2),\n"
        "                                    activation='linear')]\n"
        "    forward = staticmethod(lambda x: x)\n"
        "rows = r.LinearRows(np.ones((1, 2)), np.ones(1), np.ones(1))\n"
        "g.gradient_search(Net(), np.array([0.2, 0.8]), np.zeros(2), np.ones(2), rows=rows)\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )


def test_importing_the_gradient_search_does_not_import_torch():
    _fresh_python(
        "import sys, nsmlib.heuristics.gradient, nsmlib.heuristics.adam\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
