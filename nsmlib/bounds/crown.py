r"""CROWN: backward linear relaxation bounds, intersected with interval bounds.

Each layer's pre-activation :math:`z^k = W^k h^{k-1} + b^k` is bounded by back-substituting the
linear relaxations :math:`\alpha z \le \max(z, 0) \le \tfrac{u}{u - l} (z - l)` of the earlier
unstable ReLUs down to the input and minimising the resulting linear function over the box,

.. math::

    l^k = \max\Big(l^k_{\mathrm{IBP}},\ \min_{x \in [\underline x, \overline x]}
    \Lambda^k x + c^k\Big),

(and symmetrically for :math:`u^k`), computed in float64 by :mod:`nsmlib.bab.crown`; never
looser than :func:`~nsmlib.bounds.interval.interval_bounds`, milliseconds on the shipped nets.
"""

from __future__ import annotations

import time

import numpy as np

from nsmlib.bounds.base import NetworkBounds, check_box


def crown_bounds(network, lower, upper, **_) -> NetworkBounds:
    """Sound pre-activation bounds of every layer (the output included) by CROWN."""
    import torch

    from nsmlib.bab.crown import DTYPE, TorchNet, layer_bounds

    t0 = time.perf_counter()
    lo, up = check_box(network, lower, upper)
    with torch.no_grad():
        b = layer_bounds(
            TorchNet(network),
            torch.as_tensor(lo[None], dtype=DTYPE),
            torch.as_tensor(up[None], dtype=DTYPE),
            output=True,
        )
    lows = [np.asarray(t[0].numpy(), dtype=np.float64).copy() for t in b.lower]
    ups = [np.asarray(t[0].numpy(), dtype=np.float64).copy() for t in b.upper]
    return NetworkBounds(lows, ups, lo, up, method="crown", seconds=time.perf_counter() - t0)
