r"""Upper bounds of :math:`\max_{x \in [l, u]} \|F(x) - t\|_1` on batches of boxes, for the
worst-case search :mod:`nsmlib.bab.worst` (whose docstring states the bound).

One backward pass of :mod:`nsmlib.bounds.crown` with the identity as the output specification
gives :math:`\ell_k(x) \le F_k(x) \le \upsilon_k(x)`; the outputs whose sign is fixed on the
box are summed into one row :math:`\sigma^\top F` and bounded by a second pass; the convex
function :math:`g(x) \ge \|F(x) - t\|_1` assembled from them is maximised at the box's vertices
over the :data:`VERTEX_DIMS` inputs that move it most, term by term over the others.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import torch

from nsmlib.bounds.crown import DTYPE, TorchNet, backward, concretise, layer_bounds, relaxation

VERTEX_DIMS = 6
"""Inputs whose box vertices are enumerated in a node's bound (:math:`2^6` vertices at most)."""


@dataclass
class NodeBounds:
    """Upper bounds of a batch of boxes (:func:`node_bounds`).

    Attributes
    ----------
    value
        ``(B,)`` upper bounds of :math:`\\max \\|F(x) - t\\|_1` on each box.
    vertex
        ``(B, n)`` the vertex maximising the bound (inputs not enumerated at the box centre).
    slope
        ``(B, n)`` the gradient of the bounding function :math:`g` at that vertex.
    prior
        ``(lows, ups)``: the boxes' hidden-layer bounds, valid on their sub-boxes.
    """

    value: np.ndarray
    vertex: np.ndarray
    slope: np.ndarray
    prior: tuple[list[torch.Tensor], list[torch.Tensor]]


def _output_rows(net: TorchNet, lb, rows_w: torch.Tensor, rows_b: torch.Tensor):
    r"""Linear lower bounds :math:`\lambda x + c` of the rows ``(B, R, K) @ F(x)``."""
    lam = rows_w @ net.W[-1]
    const = rows_w @ net.b[-1]
    if net.num_layers == 1:
        return lam, const + rows_b
    relax = [relaxation(lo, up) for lo, up in zip(lb.lower, lb.upper, strict=True)]
    return backward(net, lam, const + rows_b, relax, net.num_layers - 2)


def _vertex_max(lam, const, xl, xu, dims):
    r"""Upper bounds :math:`h_r = -(\lambda_r x + c_r)` at every vertex over ``dims``, the
    other inputs maximised row by row: ``(B, R, 2^d)``, and the vertices ``(B, 2^d, d)``."""
    B, R, _ = lam.shape
    d = dims.shape[1]
    bits = torch.as_tensor(list(itertools.product((0.0, 1.0), repeat=d)), dtype=DTYPE)
    lo_d, w_d = torch.gather(xl, 1, dims), torch.gather(xu - xl, 1, dims)
    verts = lo_d.unsqueeze(1) + bits.unsqueeze(0) * w_d.unsqueeze(1)  # (B, V, d)
    index = dims.unsqueeze(1).expand(B, R, d)
    lam_d = torch.gather(lam, 2, index)
    rest = lam.scatter(2, index, 0.0)
    rest_min = concretise(rest, const, xl, xu)  # (B, R): the inputs not enumerated
    return -(rest_min.unsqueeze(-1) + lam_d @ verts.transpose(1, 2)), verts


def node_bounds(
    net: TorchNet,
    xl: torch.Tensor,
    xu: torch.Tensor,
    t: torch.Tensor,
    prior=None,
    vertex_dims: int = VERTEX_DIMS,
) -> NodeBounds:
    r"""Upper bounds of :math:`\max_{x \in [x_l, x_u]} \|F(x) - t\|_1` on a batch of boxes
    (see the module docstring).

    Parameters
    ----------
    xl, xu
        Boxes ``(B, n)``.
    t
        Target ``(K,)``.
    prior
        Hidden-layer bounds valid on enclosing boxes (a parent's :attr:`NodeBounds.prior`).
    vertex_dims
        How many inputs to enumerate at most.
    """
    B, n = xl.shape
    K = t.shape[0]
    lb = layer_bounds(net, xl, xu, prior=prior)
    eye = torch.eye(K, dtype=DTYPE)
    rows = torch.cat([eye, -eye], 0).expand(B, -1, -1)
    lam, const = _output_rows(net, lb, rows, torch.zeros(B, 2 * K, dtype=DTYPE))
    val = concretise(lam, const, xl, xu)
    lo_k, up_k = val[:, :K], -val[:, K:]
    pos, neg = lo_k >= t, up_k <= t  # fixed signs
    sigma = pos.to(DTYPE) - neg.to(DTYPE)
    s_lam, s_const = _output_rows(
        net, lb, (-sigma).unsqueeze(1), (sigma * t).sum(-1, keepdim=True)
    )  # a lower bound of -(sigma^T (F - t))
    open_ = ~(pos | neg)
    # rows: the fixed-sign row, then each open output's upper and lower row
    all_lam = torch.cat([s_lam, lam], 1)
    all_const = torch.cat([s_const, const - torch.cat([t, -t]).unsqueeze(0)], 1)
    width = xu - xl
    d = min(vertex_dims, n)
    # enumerate the inputs along which the (open and fixed) rows vary most over the box
    weight = torch.cat([torch.ones(B, 1, dtype=DTYPE), open_.to(DTYPE), open_.to(DTYPE)], 1)
    score = ((all_lam.abs() * weight.unsqueeze(-1)).sum(1)) * width
    dims = torch.topk(score, d, dim=1).indices
    vals, verts = _vertex_max(all_lam, all_const, xl, xu, dims)
    # vals: upper bounds of t_k - F_k (rows 1..K), of F_k - t_k (rows K+1..2K), sigma (row 0)
    terms = torch.maximum(vals[:, 1 : K + 1], vals[:, K + 1 :])  # (B, K, V)
    terms = torch.where(open_.unsqueeze(-1), terms, torch.zeros_like(terms))
    g = vals[:, 0] + terms.sum(1)  # (B, V)
    value, best = g.max(1)
    vertex = 0.5 * (xl + xu)
    vertex.scatter_(1, dims, verts[torch.arange(B), best])
    # the slope of g at that vertex: the fixed row plus each open output's active side
    pick = vals[torch.arange(B), 1 : K + 1, best] >= vals[torch.arange(B), K + 1 :, best]
    sgn = torch.cat([torch.ones(B, 1, dtype=DTYPE), open_ & pick, open_ & ~pick], 1).to(DTYPE)
    slope = -(sgn.unsqueeze(-1) * all_lam).sum(1)
    return NodeBounds(
        value.numpy().copy(),
        vertex.numpy().copy(),
        slope.numpy().copy(),
        (lb.lower, lb.upper),
    )
