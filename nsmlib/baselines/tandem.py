r"""The tandem network (Liu et al. 2018): an inverse network trained through the frozen surrogate.

An inverse network :math:`G_\phi: y \mapsto x` ends in a sigmoid scaled to the design box,
:math:`G_\phi(y) = \underline x + \sigma(\cdot) \odot (\overline x - \underline x)`, so every
design it proposes lies in the box.  It is trained with the forward surrogate :math:`F` frozen,

.. math::

    \min_\phi \; \frac1N \sum_{i=1}^N \big\|F(G_\phi(y_i)) - y_i\big\|_1,
    \qquad y_i = F(x_i),\ x_i \sim \mathcal U(\underline x, \overline x),

on performances the surrogate can reach (the tandem sidesteps the one-to-many ambiguity of
inverse design because it never regresses on :math:`x_i` itself).  A query is one forward pass
per target; targets far from the training manifold (gray levels the inks cannot print exactly)
are where it suffers, the paper's point in its Fig. 2.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from nsmlib.baselines.adjoint import baseline_result
from nsmlib.design import as_design_space
from nsmlib.heuristics.adam import Adam
from nsmlib.heuristics.adjoint import torch_device
from nsmlib.shipped import read_network
from nsmlib.torch_threads import uses_torch_threads


@dataclass
class TandemModel:
    """A trained inverse network with the forward surrogate and design space it belongs to."""

    network: object
    inverse: object
    space: object
    train_loss: float
    seconds: float
    device: str = "cpu"

    def propose(self, targets) -> np.ndarray:
        """Raw box designs ``(k, n)`` for targets ``(k, outputs)``."""
        import torch

        t = np.atleast_2d(np.asarray(targets, dtype=np.float64))
        lo, up = self.space.lower, self.space.upper
        with torch.no_grad():
            u = self.inverse(torch.as_tensor(t, dtype=torch.float32, device=self.device))
        return np.clip(lo + u.double().cpu().numpy() * (up - lo), lo, up)

    def invert(self, target):
        """One :class:`~nsmlib.result.InversionResult` per target (``method="tandem"``), the
        design repaired onto the constraints and re-simulated (a list for a matrix)."""
        from nsmlib.design import check_targets

        t0 = time.perf_counter()
        raw = np.asarray(target, dtype=np.float64)
        targets = check_targets(self.network, raw)
        xs = self.propose(targets)
        out = []
        for x, t in zip(xs, targets, strict=True):
            if not self.space.is_box:
                from nsmlib.heuristics.start import repair_designs

                rx, _ = repair_designs(self.network, x[None, :], t[None, :], self.space, False)
                x = None if rx is None else rx[0]
            out.append(baseline_result(self.network, x, t, time.perf_counter() - t0, "tandem"))
        return out if raw.ndim == 2 else out[0]


@uses_torch_threads
def train_tandem(
    network,
    lower=0.0,
    upper=1.0,
    design=None,
    hidden: tuple[int, ...] = (128, 128),
    samples: int = 4096,
    epochs: int = 200,
    batch: int = 256,
    lr: float = 1e-3,
    seed: int = 0,
    device: str = "cpu",
    progress: bool = False,
    threads: int | None = 1,
    **constraints,
) -> TandemModel:
    """Train the inverse network of the tandem through the frozen ``network``.

    Parameters
    ----------
    hidden
        Widths of the inverse network's hidden ReLU layers.
    samples
        Random designs in the box whose predictions form the training targets.
    epochs, batch, lr
        Adam training schedule.
    progress
        Show a tqdm bar over epochs.
    threads
        torch's threads while training (default 1; ``None``: torch's own setting,
        :mod:`nsmlib.torch_threads`).
    """
    import torch
    from torch import nn

    t0 = time.perf_counter()
    net = read_network(network)
    space = as_design_space(net, lower, upper, design, **constraints)
    dev = torch_device(device)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    lo, up = space.lower, space.upper
    X = lo + rng.random((samples, net.input_size)) * (up - lo)
    Y = torch.as_tensor(net.forward(X), dtype=torch.float32, device=dev)
    layers: list = []
    width = net.output_size
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers += [nn.Linear(width, net.input_size), nn.Sigmoid()]
    inverse = nn.Sequential(*layers).to(dev)
    forward = net.to_torch(torch.float32).to(dev)
    for p in forward.parameters():
        p.requires_grad_(False)
    lo_t = torch.as_tensor(lo, dtype=torch.float32, device=dev)
    span_t = torch.as_tensor(up - lo, dtype=torch.float32, device=dev)
    opt = Adam(inverse.parameters(), lr=lr)
    gen = torch.Generator().manual_seed(seed)
    epochs_iter = range(epochs)
    if progress:
        from tqdm.auto import tqdm

        epochs_iter = tqdm(epochs_iter, desc="tandem")
    loss_value = float("nan")
    for _ in epochs_iter:
        order = torch.randperm(samples, generator=gen).to(dev)
        total = 0.0
        for i in range(0, samples, batch):
            y = Y[order[i : i + batch]]
            opt.zero_grad()
            loss = (forward(lo_t + inverse(y) * span_t) - y).abs().sum(dim=1).mean()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(y)
        loss_value = total / samples
    inverse.eval()
    return TandemModel(net, inverse, space, loss_value, time.perf_counter() - t0, str(dev))
