r"""Train ReLU multilayer perceptrons on samples of a forward process (torch, seeded, CPU).

Besides the mean squared error, three options make the trained network easier to invert
exactly (fewer unstable ReLUs means fewer binaries in the MILP):

``l1``
    weight sparsity, :math:`\lambda_1 \sum_l \|W^l\|_1`;
``stability``
    the ReLU-stability regulariser of Xiao et al. (ICLR 2019),
    :math:`\lambda_s \,\mathrm{mean}_j\, -\tanh(1 + l_j u_j)`, with interval bounds
    :math:`[l_j, u_j]` computed in torch (differentiably) over the whole design box (the box
    the MILP's big-M bounds are computed on) and, with ``stability_eps``, also over small boxes
    of that radius around the batch's designs: it pushes pre-activation intervals away from
    containing zero;
``prune``
    after training, zero the given fraction of smallest-magnitude weights of each layer, then
    fine-tune the rest for ``prune_epochs`` with the pruned weights held at zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nsmlib.network import NetworkDefinition
from nsmlib.torch_threads import uses_torch_threads


@dataclass
class TrainingReport:
    network: NetworkDefinition
    train_rmse: float
    val_rmse: float
    output_std: float
    epochs: int
    history: list[tuple[int, float, float]]
    options: dict = field(default_factory=dict)


def _interval(linears, lo, up):
    """Pre-activation intervals of every hidden layer for the input box ``[lo, up]`` (batched)."""
    import torch

    c, r = (lo + up) / 2, (up - lo) / 2
    out = []
    for i, lin in enumerate(linears[:-1]):
        c = c @ lin.weight.T + lin.bias
        r = r @ lin.weight.abs().T
        l_, u_ = c - r, c + r
        out.append((l_, u_))
        lo, up = torch.relu(l_), torch.relu(u_)
        c, r = (lo + up) / 2, (up - lo) / 2
        del i
    return out


def stability_loss(linears, lo, up):
    r"""Mean of :math:`-\tanh(1 + l u)` over hidden neurons (and boxes)."""
    import torch

    terms = [-torch.tanh(1 + l_ * u_) for l_, u_ in _interval(linears, lo, up)]
    return torch.cat([t.reshape(-1) for t in terms]).mean()


@uses_torch_threads
def fit(
    model,
    X: np.ndarray,
    Y: np.ndarray,
    epochs: int,
    lr: float = 3e-3,
    batch_size: int = 256,
    val_fraction: float = 0.15,
    seed: int = 0,
    name: str = "model",
    progress: bool = True,
    penalty=None,
    after_step=None,
    history: list | None = None,
    first_epoch: int = 0,
    label: str = "training",
    generator=None,
    min_batch: int = 1,
    threads: int | None = 1,
) -> tuple[list[tuple[int, float, float]], np.ndarray]:
    """Adam on the mean squared error of ``model(X) - Y`` plus ``penalty(batch)`` with a cosine
    learning rate, deterministic given ``seed`` (the same split and batch order on every call).

    Returns the history ``(epoch, train RMSE, validation RMSE)`` every 25 epochs and the
    validation indices.  ``after_step()`` runs after every optimiser step (pruning masks);
    ``generator`` (a ``torch.Generator``) carries the batch order on across calls; batches
    smaller than ``min_batch`` are skipped (batch normalisation needs two samples); torch runs
    on ``threads`` threads (:mod:`nsmlib.torch_threads`; ``None``: torch's own setting).
    """
    import torch

    rng = np.random.default_rng(seed)
    n = X.shape[0]
    perm = rng.permutation(n)
    n_val = max(1, int(val_fraction * n))
    val, tr = perm[:n_val], perm[n_val:]
    Xt = torch.as_tensor(X, dtype=torch.float32)
    Yt = torch.as_tensor(Y, dtype=torch.float32)
    gen = generator if generator is not None else torch.Generator().manual_seed(seed)
    tr_t = torch.as_tensor(tr)
    history = [] if history is None else history

    def evaluate(epoch: int) -> None:
        model.eval()
        with torch.no_grad():
            tr_rmse = float(((model(Xt[tr]) - Yt[tr]) ** 2).mean().sqrt())
            va_rmse = float(((model(Xt[val]) - Yt[val]) ** 2).mean().sqrt())
        history.append((epoch, tr_rmse, va_rmse))

    opt = torch.optim.Adam(model.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(epochs, 1))
    it = range(epochs)
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, desc=f"{label} {name}", leave=False)
    for e in it:
        model.train()
        order = tr_t[torch.randperm(tr_t.numel(), generator=gen)]
        for s in range(0, order.numel(), batch_size):
            idx = order[s : s + batch_size]
            if idx.numel() < min_batch:
                continue
            opt.zero_grad()
            loss = ((model(Xt[idx]) - Yt[idx]) ** 2).mean()
            if penalty is not None:
                loss = loss + penalty(Xt[idx])
            loss.backward()
            opt.step()
            if after_step is not None:
                after_step()
        sched.step()
        if e % 25 == 0 or e == epochs - 1:
            evaluate(first_epoch + e)
    model.eval()
    return history, val


def train_mlp(
    X: np.ndarray,
    Y: np.ndarray,
    hidden: list[int],
    epochs: int = 300,
    lr: float = 3e-3,
    batch_size: int = 256,
    val_fraction: float = 0.15,
    seed: int = 0,
    name: str = "mlp",
    progress: bool = True,
    l1: float = 0.0,
    stability: float = 0.0,
    stability_eps: float | None = None,
    box: tuple[np.ndarray, np.ndarray] | None = None,
    prune: float = 0.0,
    prune_epochs: int = 50,
    threads: int | None = 1,
) -> TrainingReport:
    """Fit ``X -> Y`` with Adam on the MSE (plus the chosen regularisers); deterministic given
    ``seed``.

    Parameters
    ----------
    box
        The design box ``(lower, upper)`` for the stability regulariser (default: the data's
        range).
    threads
        torch's threads while training (default 1, as :func:`fit`).
    """
    import torch
    from torch import nn

    torch.manual_seed(seed)
    sizes = [X.shape[1], *hidden, Y.shape[1]]
    mods: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        mods.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            mods.append(nn.ReLU())
    model = nn.Sequential(*mods)
    linears = [m for m in model if isinstance(m, nn.Linear)]
    if box is None:
        box = (X.min(axis=0), X.max(axis=0))
    box_lo = torch.as_tensor(np.asarray(box[0], dtype=np.float32)).reshape(1, -1)
    box_up = torch.as_tensor(np.asarray(box[1], dtype=np.float32)).reshape(1, -1)
    masks: list[torch.Tensor] = []

    def penalty(xb):
        loss = 0.0
        if l1:
            loss = loss + l1 * sum(lin.weight.abs().sum() for lin in linears)
        if stability:
            rs = stability_loss(linears, box_lo, box_up)
            if stability_eps:
                lo = torch.maximum(xb - stability_eps, box_lo)
                up = torch.minimum(xb + stability_eps, box_up)
                rs = rs + stability_loss(linears, lo, up)
            loss = loss + stability * rs
        return loss

    def apply_masks():
        with torch.no_grad():
            for lin, mk in zip(linears, masks, strict=True):
                lin.weight.mul_(mk)

    gen = torch.Generator().manual_seed(seed)
    common = dict(
        batch_size=batch_size, val_fraction=val_fraction, seed=seed, name=name, generator=gen,
        threads=threads,
    )  # fmt: skip
    history, val = fit(model, X, Y, epochs, lr, progress=progress, penalty=penalty, **common)
    if prune > 0:
        with torch.no_grad():
            for lin in linears:
                w = lin.weight.abs().reshape(-1)
                k = int(prune * w.numel())
                thr = w.kthvalue(k).values if k > 0 else torch.tensor(-1.0)
                mk = (lin.weight.abs() > thr).float()
                lin.weight.mul_(mk)
                masks.append(mk)
        fit(
            model, X, Y, prune_epochs, lr / 3, progress=progress, penalty=penalty,
            after_step=apply_masks, history=history, first_epoch=epochs,
            label="fine-tuning", **common,
        )  # fmt: skip
    from nsmlib.io import read_network

    net = read_network(model, name=name)
    return TrainingReport(
        network=net,
        train_rmse=history[-1][1],
        val_rmse=history[-1][2],
        output_std=float(Y[val].std()),
        epochs=epochs,
        history=history,
        options={"l1": l1, "stability": stability, "stability_eps": stability_eps, "prune": prune},
    )
