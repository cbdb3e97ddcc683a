r"""Adam (Kingma and Ba, 2015) on a list of numpy arrays or torch tensors, in place.

.. math::

    m \leftarrow \beta_1 m + (1 - \beta_1) g, \quad
    v \leftarrow \beta_2 v + (1 - \beta_2) g^2, \quad
    p \leftarrow p \mp \eta \, \frac{m / (1 - \beta_1^t)}{\sqrt{v / (1 - \beta_2^t)} + \epsilon}.

The same update as ``torch.optim.Adam``, without its first-use cost: importing the optimiser
pulls in torch's compiler stack, about a second per process, which every short gradient search
(starting designs, the neural adjoint, the branch-and-bound's bound ascent) would otherwise pay.
The module does not import torch at all; torch is touched only when a parameter is a tensor
(it is imported by then), so the numpy searches never load it.
"""

from __future__ import annotations

import numpy as np


def _is_tensor(p) -> bool:
    return type(p).__module__.startswith("torch")


def _zeros_like(p):
    if _is_tensor(p):
        import torch

        return torch.zeros_like(p)
    return np.zeros_like(p)


class Adam:
    """Adam steps on ``params`` (descent by default; ``maximise=True`` ascends).

    Parameters
    ----------
    params
        Floating-point numpy arrays or torch tensors (leaves), updated in place.
    """

    def __init__(self, params, lr: float = 1e-3, betas=(0.9, 0.999), eps: float = 1e-8) -> None:
        self.params = list(params)
        self.lr, self.betas, self.eps = float(lr), betas, float(eps)
        self.m = [_zeros_like(p) for p in self.params]
        self.v = [_zeros_like(p) for p in self.params]
        self.t = 0
        self._torch = any(_is_tensor(p) for p in self.params)

    def zero_grad(self) -> None:
        for p in self.params:
            if _is_tensor(p):
                p.grad = None

    def step(self, grads=None, maximise: bool = False) -> None:
        """One update with ``grads`` (default: each parameter's ``.grad``, torch only)."""
        if grads is None:
            grads = [p.grad for p in self.params]
        if self._torch:
            import torch

            with torch.no_grad():
                self._update(grads, maximise)
        else:
            self._update(grads, maximise)

    def _update(self, grads, maximise: bool) -> None:
        self.t += 1
        b1, b2 = self.betas
        c1, c2 = 1 - b1**self.t, 1 - b2**self.t
        step = (1.0 if maximise else -1.0) * self.lr
        for p, g, m, v in zip(self.params, grads, self.m, self.v, strict=True):
            if g is None:
                continue
            m *= b1
            m += (1 - b1) * g
            v *= b2
            v += (1 - b2) * (g * g)
            p += step * (m / c1) / ((v / c2) ** 0.5 + self.eps)

    def ascend(self, grads) -> None:
        """One ascent step (for maximising a bound)."""
        self.step(grads, maximise=True)
