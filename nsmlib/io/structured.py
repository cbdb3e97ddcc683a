r"""Convolutions, pooling and per-channel maps as the affine maps they are, in numpy.

A tensor of one sample, shape :math:`(C, S_1, \dots, S_d)` with :math:`d \in \{1, 2\}`, is the
vector of its entries in C order (channels first, the last axis fastest), as ``torch.flatten``
and ONNX ``Flatten`` lay it out.  A convolution with weight :math:`w` of shape
:math:`(C_o, C_i / g, K_1, \dots, K_d)`, stride :math:`s`, padding :math:`p` (begin) and dilation
:math:`\delta` is the matrix with entries

.. math::

    M_{(o, q), (c, u)} = \sum_{k\,:\; u = q s - p + k \delta} w_{o,\, c - \gamma(o),\, k},
    \qquad \gamma(o) = \lfloor o / (C_o / g) \rfloor \, C_i / g,

for input channels :math:`c` of the output channel's group; zero padding simply drops the terms
whose :math:`u` falls outside the input.  A transposed convolution is the same sum read the other
way (input position :math:`q`, output position :math:`u = q s - p + k \delta`).  Matrices are
dense: the formulations keep only their nonzeros.

Strides, dilations and groups must be at least 1 and pads at least 0; every matrix is sized
from the shapes and checked against :mod:`nsmlib.io.limits` before it is built.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

import nsmlib.io.limits as limits
from nsmlib.errors import DimensionError, InputError


def per_axis(value, d: int) -> tuple[int, ...]:
    """A size, stride or padding as ``d`` integers, one per spatial axis (an int repeats)."""
    if isinstance(value, (int, np.integer)):
        return (int(value),) * d
    t = tuple(int(v) for v in value)
    if len(t) == 1 and d > 1:
        return t * d
    if len(t) != d:
        raise DimensionError(f"expected {d} values, got {t}")
    return t


def _grid(shape: Sequence[int]) -> np.ndarray:
    """All multi-indices of ``shape`` as an ``(prod, d)`` array in C order."""
    return np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1).reshape(
        -1, len(shape)
    )


def _ravel(idx: np.ndarray, shape: Sequence[int]) -> np.ndarray:
    out = np.zeros(idx.shape[:-1], dtype=np.int64)
    for a, n in enumerate(shape):
        out = out * n + idx[..., a]
    return out


def _positive(values: Sequence[int], what: str, minimum: int = 1) -> None:
    if any(int(v) < minimum for v in values):
        raise InputError(f"{what} {tuple(int(v) for v in values)} must be at least {minimum}")


def _check_window(
    kernel: Sequence[int], stride, dilation, pads, groups: int = 1, output_padding=None
) -> None:
    """Refuse zero or negative kernels, strides, dilations and groups and negative pads."""
    _positive(kernel, "kernel shape")
    _positive(stride, "strides")
    _positive(dilation, "dilations")
    _positive((groups,), "group")
    _positive((*pads[0], *pads[1]), "pads", 0)
    if output_padding is not None:
        _positive(output_padding, "output_padding", 0)


def _check_grid(n_out: int, n_kernel: int, d: int, what: str) -> None:
    """The index arrays of every (output position, kernel offset) pair, before they exist."""
    limits.check_entries(n_out * n_kernel * max(d, 1), what, "kernel positions")


def conv_output_size(size, kernel, stride, pad_begin, pad_end, dilation, ceil=False) -> int:
    span = size + pad_begin + pad_end - dilation * (kernel - 1) - 1
    n = (-(-span // stride) if ceil else span // stride) + 1
    if ceil and (n - 1) * stride >= size + pad_begin:
        n -= 1  # the last window must start inside the input or its left padding
    return int(n)


def conv_matrix(
    weight: np.ndarray,
    in_shape: Sequence[int],
    stride=1,
    pads: tuple[Sequence[int], Sequence[int]] | None = None,
    dilation=1,
    groups: int = 1,
) -> tuple[np.ndarray, tuple[int, ...]]:
    """The matrix of a convolution (no bias) on one sample of shape ``in_shape``.

    Returns ``(M, out_shape)`` with ``M`` of shape ``(prod(out_shape), prod(in_shape))``.
    ``pads`` is ``(begin, end)``, one entry per spatial axis.
    """
    w = np.asarray(weight, dtype=np.float64)
    d = w.ndim - 2
    c_in, spatial = int(in_shape[0]), tuple(int(s) for s in in_shape[1:])
    if len(spatial) != d:
        raise DimensionError(f"a {d}-D kernel on a tensor of shape {tuple(in_shape)}")
    c_out, c_in_g = w.shape[:2]
    _positive((groups,), "group")
    if c_in_g * groups != c_in or c_out % groups:
        raise DimensionError(
            f"weight {w.shape} with groups={groups} does not take {c_in} input channels"
        )
    k_shape = w.shape[2:]
    s, dil = per_axis(stride, d), per_axis(dilation, d)
    pb, pe = (tuple(pads[0]), tuple(pads[1])) if pads is not None else ((0,) * d, (0,) * d)
    _check_window(k_shape, s, dil, (pb, pe), groups)
    out = tuple(
        conv_output_size(spatial[a], k_shape[a], s[a], pb[a], pe[a], dil[a]) for a in range(d)
    )
    if min(out) < 1:
        raise DimensionError(f"the kernel {k_shape} does not fit the input {tuple(in_shape)}")
    limits.check_matrix(c_out * limits.size(out), c_in * limits.size(spatial), "the convolution")
    _check_grid(limits.size(out), limits.size(k_shape), d, "the convolution")
    q, k = _grid(out), _grid(k_shape)  # (P, d), (Kp, d)
    u = q[:, None, :] * np.array(s) - np.array(pb) + k[None, :, :] * np.array(dil)  # (P, Kp, d)
    valid = np.all((u >= 0) & (u < np.array(spatial)), axis=-1)
    pi, ki = np.nonzero(valid)
    cols_sp = _ravel(u[pi, ki], spatial)
    rows_sp = pi
    n_in_sp, n_out_sp = int(np.prod(spatial)), int(np.prod(out))
    M = np.zeros((c_out * n_out_sp, c_in * n_in_sp))
    per_group = c_out // groups
    wk = w.reshape(c_out, c_in_g, -1)
    for o in range(c_out):
        base = (o // per_group) * c_in_g
        for cl in range(c_in_g):
            np.add.at(
                M,
                (o * n_out_sp + rows_sp, (base + cl) * n_in_sp + cols_sp),
                wk[o, cl, ki],
            )
    return M, (c_out, *out)


def conv_transpose_matrix(
    weight: np.ndarray,
    in_shape: Sequence[int],
    stride=1,
    pads: tuple[Sequence[int], Sequence[int]] | None = None,
    output_padding=0,
    dilation=1,
    groups: int = 1,
) -> tuple[np.ndarray, tuple[int, ...]]:
    r"""The matrix of a transposed convolution (no bias); ``weight`` has torch's layout
    :math:`(C_i, C_o / g, K_1, \dots)`.  The output length per axis is
    :math:`(S - 1) s - p_b - p_e + \delta (K - 1) + p_{out} + 1`."""
    w = np.asarray(weight, dtype=np.float64)
    d = w.ndim - 2
    c_in, spatial = int(in_shape[0]), tuple(int(s) for s in in_shape[1:])
    if len(spatial) != d:
        raise DimensionError(f"a {d}-D kernel on a tensor of shape {tuple(in_shape)}")
    _positive((groups,), "group")
    if w.shape[0] != c_in or c_in % groups:
        raise DimensionError(f"weight {w.shape} with groups={groups} does not take {c_in} channels")
    c_out_g = w.shape[1]
    c_out = c_out_g * groups
    k_shape = w.shape[2:]
    s, dil, op = per_axis(stride, d), per_axis(dilation, d), per_axis(output_padding, d)
    pb, pe = (tuple(pads[0]), tuple(pads[1])) if pads is not None else ((0,) * d, (0,) * d)
    _check_window(k_shape, s, dil, (pb, pe), groups, op)
    out = tuple(
        (spatial[a] - 1) * s[a] - pb[a] - pe[a] + dil[a] * (k_shape[a] - 1) + op[a] + 1
        for a in range(d)
    )
    if min(out) < 1:
        raise DimensionError(f"a transposed convolution with no output on {tuple(in_shape)}")
    limits.check_matrix(
        c_out * limits.size(out), c_in * limits.size(spatial), "the transposed convolution"
    )
    _check_grid(limits.size(spatial), limits.size(k_shape), d, "the transposed convolution")
    q, k = _grid(spatial), _grid(k_shape)
    u = q[:, None, :] * np.array(s) - np.array(pb) + k[None, :, :] * np.array(dil)
    valid = np.all((u >= 0) & (u < np.array(out)), axis=-1)
    qi, ki = np.nonzero(valid)
    rows_sp = _ravel(u[qi, ki], out)
    n_in_sp, n_out_sp = int(np.prod(spatial)), int(np.prod(out))
    M = np.zeros((c_out * n_out_sp, c_in * n_in_sp))
    per_group = c_in // groups
    wk = w.reshape(c_in, c_out_g, -1)
    for c in range(c_in):
        base = (c // per_group) * c_out_g
        for ol in range(c_out_g):
            np.add.at(M, ((base + ol) * n_out_sp + rows_sp, c * n_in_sp + qi), wk[c, ol, ki])
    return M, (c_out, *out)


def pool_windows(
    in_shape: Sequence[int],
    kernel,
    stride=None,
    pads: tuple[Sequence[int], Sequence[int]] | None = None,
    dilation=1,
    ceil: bool = False,
) -> tuple[list[np.ndarray], np.ndarray, tuple[int, ...]]:
    """The flat input indices of every pooling window, channel by channel.

    Returns ``(windows, padded_counts, out_shape)``: ``windows[j]`` lists the entries of output
    ``j`` that lie inside the input, ``padded_counts[j]`` how many of its positions lie inside the
    padded input (average pooling with ``count_include_pad`` divides by it).
    """
    c, spatial = int(in_shape[0]), tuple(int(s) for s in in_shape[1:])
    d = len(spatial)
    k_shape = per_axis(kernel, d)
    s = per_axis(stride if stride is not None else k_shape, d)
    dil = per_axis(dilation, d)
    pb, pe = (tuple(pads[0]), tuple(pads[1])) if pads is not None else ((0,) * d, (0,) * d)
    _check_window(k_shape, s, dil, (pb, pe))
    out = tuple(
        conv_output_size(spatial[a], k_shape[a], s[a], pb[a], pe[a], dil[a], ceil) for a in range(d)
    )
    if min(out) < 1:
        raise DimensionError(f"the pooling window {k_shape} does not fit {tuple(in_shape)}")
    # every window's output row of the pooling map (or of the first max-pooling level)
    limits.check_matrix(c * limits.size(out), c * limits.size(spatial), "the pooling")
    _check_grid(limits.size(out), limits.size(k_shape), d, "the pooling")
    q, k = _grid(out), _grid(k_shape)
    u = q[:, None, :] * np.array(s) - np.array(pb) + k[None, :, :] * np.array(dil)
    inside = np.all((u >= 0) & (u < np.array(spatial)), axis=-1)
    in_pad = np.all((u >= -np.array(pb)) & (u < np.array(spatial) + np.array(pe)), axis=-1)
    flat = _ravel(np.where(u >= 0, u, 0), spatial)
    n_sp = int(np.prod(spatial))
    windows, counts = [], []
    for ch in range(c):
        for j in range(len(q)):
            windows.append(ch * n_sp + flat[j][inside[j]])
            counts.append(int(in_pad[j].sum()))
    return windows, np.asarray(counts), (c, *out)


def average_matrix(windows: list[np.ndarray], divisors: np.ndarray, width: int) -> np.ndarray:
    """The affine map of average pooling: output ``j`` is the sum of its window over its
    divisor."""
    limits.check_matrix(len(windows), width, "the average pooling")
    divisors = np.asarray(divisors, dtype=np.float64)
    if len(divisors) != len(windows) or np.any(~(divisors > 0)):
        raise InputError("an average pooling window holds no input (it lies in the padding)")
    M = np.zeros((len(windows), width))
    for j, win in enumerate(windows):
        np.add.at(M[j], win, 1.0 / float(divisors[j]))
    return M


def channel_affine(
    scale: np.ndarray, shift: np.ndarray, shape: Sequence[int], diagonal: bool = False
):
    """``y[c, ...] = scale[c] x[c, ...] + shift[c]`` (a folded batch normalisation) as a diagonal
    map on the flat tensor: a dense matrix, or with ``diagonal=True`` a
    :class:`~nsmlib.io._assemble.Sparse` diagonal that the readers compose without the dense
    ``n x n``."""
    per = limits.size(shape[1:]) if len(shape) > 1 else 1
    if len(scale) != int(shape[0]):
        raise DimensionError(f"{len(scale)} channel scales for a tensor of shape {tuple(shape)}")
    if diagonal:
        from nsmlib.io._assemble import Sparse

        return Sparse.diagonal(np.repeat(scale, per)), np.repeat(shift, per)
    limits.check_matrix(len(scale) * per, len(scale) * per, "the per-channel map")
    return np.diag(np.repeat(scale, per)), np.repeat(shift, per)


def transpose_matrix(shape: Sequence[int], perm: Sequence[int]) -> np.ndarray:
    """The permutation matrix of ``x.transpose(perm)`` on the flat tensor of ``shape``."""
    n = limits.size(shape)
    idx = transpose_index(shape, perm)
    limits.check_matrix(n, n, "the transpose")
    P = np.zeros((n, n))
    P[np.arange(n), idx] = 1.0
    return P


def transpose_index(shape: Sequence[int], perm: Sequence[int]) -> np.ndarray:
    """``x.transpose(perm).reshape(-1) == x.reshape(-1)[index]``; ``perm`` must be a
    permutation of the axes of ``shape``."""
    perm = [int(p) for p in perm]
    if sorted(perm) != list(range(len(shape))):
        raise DimensionError(f"perm={perm} is not a permutation of the {len(shape)} axes")
    n = limits.size(shape)
    limits.check_entries(n, "the transpose")
    return np.arange(n).reshape(tuple(int(v) for v in shape)).transpose(tuple(perm)).reshape(-1)
