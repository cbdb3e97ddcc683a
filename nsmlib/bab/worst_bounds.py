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

from nsmlib.bounds.crown import DTYPE, ArrayNet, backward, concretise, layer_bounds, relaxation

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
    prior: tuple[list[np.ndarray], list[np.ndarray]]


def _output_rows(net: ArrayNet, lb, rows_w: np.ndarray, rows_b: np.ndarray):
    r"""Linear lower bounds :math:`\lambda x + c` of the rows ``(B, R, K) @ F(x)``."""
    B, R, K = rows_w.shape
    lam = (rows_w.reshape(B * R, K) @ net.W[-1]).reshape(B, R, -1)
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
    bits = np.array(list(itertools.product((0.0, 1.0), repeat=d)), dtype=DTYPE).reshape(-1, d)
    lo_d = np.take_along_axis(xl, dims, 1)
    w_d = np.take_along_axis(xu - xl, dims, 1)
    verts = lo_d[:, None, :] + bits[None] * w_d[:, None, :]  # (B, V, d)
    index = np.broadcast_to(dims[:, None, :], (B, R, d))
    lam_d = np.take_along_axis(lam, index, 2)
    rest = lam.copy()
    np.put_along_axis(rest, index, 0.0, 2)
    rest_min = concretise(rest, const, xl, xu)  # (B, R): the inputs not enumerated
    return -(rest_min[..., None] + lam_d @ verts.transpose(0, 2, 1)), verts


def node_bounds(
    net: ArrayNet,
    xl: np.ndarray,
    xu: np.ndarray,
    t: np.ndarray,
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
    eye = np.eye(K, dtype=DTYPE)
    rows = np.broadcast_to(np.concatenate([eye, -eye], 0), (B, 2 * K, K))
    lam, const = _output_rows(net, lb, rows, np.zeros((B, 2 * K), dtype=DTYPE))
    val = concretise(lam, const, xl, xu)
    lo_k, up_k = val[:, :K], -val[:, K:]
    pos, neg = lo_k >= t, up_k <= t  # fixed signs
    sigma = pos.astype(DTYPE) - neg.astype(DTYPE)
    s_lam, s_const = _output_rows(
        net, lb, (-sigma)[:, None, :], (sigma * t).sum(-1, keepdims=True)
    )  # a lower bound of -(sigma^T (F - t))
    open_ = ~(pos | neg)
    # rows: the fixed-sign row, then each open output's upper and lower row
    all_lam = np.concatenate([s_lam, lam], 1)
    all_const = np.concatenate([s_const, const - np.concatenate([t, -t])[None]], 1)
    width = xu - xl
    d = min(vertex_dims, n)
    # enumerate the inputs along which the (open and fixed) rows vary most over the box
    openf = open_.astype(DTYPE)
    weight = np.concatenate([np.ones((B, 1), dtype=DTYPE), openf, openf], 1)
    score = (np.abs(all_lam) * weight[..., None]).sum(1) * width
    dims = np.argsort(-score, axis=1, kind="stable")[:, :d]
    vals, verts = _vertex_max(all_lam, all_const, xl, xu, dims)
    # vals: upper bounds of t_k - F_k (rows 1..K), of F_k - t_k (rows K+1..2K), sigma (row 0)
    terms = np.maximum(vals[:, 1 : K + 1], vals[:, K + 1 :])  # (B, K, V)
    terms = np.where(open_[..., None], terms, 0.0)
    g = vals[:, 0] + terms.sum(1)  # (B, V)
    best = g.argmax(1)
    ar = np.arange(B)
    value = g[ar, best]
    vertex = 0.5 * (xl + xu)
    np.put_along_axis(vertex, dims, verts[ar, best], 1)
    # the slope of g at that vertex: the fixed row plus each open output's active side
    pick = vals[ar, 1 : K + 1, best] >= vals[ar, K + 1 :, best]
    sgn = np.concatenate([np.ones((B, 1), dtype=bool), open_ & pick, open_ & ~pick], 1)
    slope = -(sgn.astype(DTYPE)[..., None] * all_lam).sum(1)
    return NodeBounds(value, vertex, slope, (lb.lower, lb.upper))
