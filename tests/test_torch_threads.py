"""torch's threads around nsmlib's gradient work: one by default, restored afterwards."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from nsmlib.baselines.adjoint import neural_adjoint  # noqa: E402
from nsmlib.baselines.tandem import train_tandem  # noqa: E402
from nsmlib.errors import InputError  # noqa: E402
from nsmlib.heuristics.adjoint import adjoint_search  # noqa: E402
from nsmlib.network import random_mlp  # noqa: E402
from nsmlib.torch_threads import torch_threads, uses_torch_threads  # noqa: E402
from nsmlib.validate import cores  # noqa: E402


@pytest.fixture
def two_threads():
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(before)


def test_the_block_runs_on_the_threads_asked_and_restores_them(two_threads):
    with torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == 2
    with torch_threads(None):
        assert torch.get_num_threads() == 2
    with pytest.raises(RuntimeError), torch_threads(1):
        raise RuntimeError("restored on an error too")
    assert torch.get_num_threads() == 2


@pytest.mark.parametrize("bad", [0, -1, 1.5, "two"])
def test_a_bad_thread_count_is_refused_by_name(bad):
    with pytest.raises(InputError, match="threads"), torch_threads(bad):
        pass


def test_the_decorator_reads_the_functions_own_argument(two_threads):
    @uses_torch_threads
    def inside(x, threads: int | None = 1):
        return torch.get_num_threads()

    assert inside(0) == 1 and inside(0, threads=None) == 2 and inside(0, 2) == min(2, cores())
    assert torch.get_num_threads() == 2


def test_the_descent_runs_on_one_thread_by_default(two_threads):
    net = random_mlp([3, 16, 4], seed=0)
    seen = []
    adjoint_search(
        net, np.zeros((1, 4)), np.zeros(3), np.ones(3), starts=4, max_iter=50,
        on_improve=lambda j, x, obj: seen.append(torch.get_num_threads()),
    )  # fmt: skip
    assert seen and set(seen) == {1}
    assert torch.get_num_threads() == 2
    neural_adjoint(net, np.zeros(4), 0, 1, starts=4, max_iter=20, threads=None)
    assert torch.get_num_threads() == 2


def test_the_tandem_trains_on_the_threads_asked(two_threads, monkeypatch):
    seen = []
    real = torch.randperm

    def watched(*args, **kwargs):
        seen.append(torch.get_num_threads())
        return real(*args, **kwargs)

    monkeypatch.setattr(torch, "randperm", watched)
    net = random_mlp([3, 16, 4], seed=0)
    train_tandem(net, 0, 1, hidden=(8,), samples=64, epochs=2)
    assert seen and set(seen) == {1}
    assert torch.get_num_threads() == 2
