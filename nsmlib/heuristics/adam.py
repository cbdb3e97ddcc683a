r"""Adam (Kingma and Ba, 2015) on a list of tensors, in place.

.. math::

    m \leftarrow \beta_1 m + (1 - \beta_1) g, \quad
    v \leftarrow \beta_2 v + (1 - \beta_2) g^2, \quad
    p \leftarrow p \mp \eta \, \frac{m / (1 - \beta_1^t)}{\sqrt{v / (1 - \beta_2^t)} + \epsilon}.

The same update as ``torch.optim.Adam``, without its first-use cost: importing the optimiser
pulls in torch's compiler stack, about a second per process, which every short gradient search
(starting designs, the neural adjoint, the branch-and-bound's bound ascent) would otherwise pay.
"""

from __future__ import annotations

import torch


class Adam:
    """Adam steps on ``params`` (descent by default; ``maximise=True`` ascends)."""

    def __init__(self, params, lr: float = 1e-3, betas=(0.9, 0.999), eps: float = 1e-8) -> None:
        self.params = list(params)
        self.lr, self.betas, self.eps = float(lr), betas, float(eps)
        self.m = [torch.zeros_like(p) for p in self.params]
        self.v = [torch.zeros_like(p) for p in self.params]
        self.t = 0

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self, grads=None, maximise: bool = False) -> None:
        """One update with ``grads`` (default: each parameter's ``.grad``)."""
        if grads is None:
            grads = [p.grad for p in self.params]
        self.t += 1
        b1, b2 = self.betas
        c1, c2 = 1 - b1**self.t, 1 - b2**self.t
        sign = 1.0 if maximise else -1.0
        for p, g, m, v in zip(self.params, grads, self.m, self.v, strict=True):
            if g is None:
                continue
            m.mul_(b1).add_(g, alpha=1 - b1)
            v.mul_(b2).addcmul_(g, g, value=1 - b2)
            p.add_(sign * self.lr * (m / c1) / ((v / c2).sqrt() + self.eps))

    def ascend(self, grads) -> None:
        """One ascent step (for maximising a bound)."""
        self.step(grads, maximise=True)
