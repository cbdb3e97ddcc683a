r"""The linear regions of small ReLU networks, and readable names of what the MILP holds.

A ReLU network is affine on each set of designs that share an *activation pattern*
:math:`s = (s^1, \dots, s^{L-1})`, :math:`s^l_j = [a^l_j(x) > 0]`; these sets are its linear
regions (pieces).  This module finds them exactly on a line (:func:`breakpoints_1d`, by walking
from piece to piece with :func:`nsmlib.heuristics.polish.piece_maps`) and on a grid in the plane
(:func:`region_grid`, a :class:`RegionGrid` that also holds the objective
:math:`\|F(x) - t\|_1`), and names the columns and rows of a big-M MILP
(:func:`milp_column_names`, :func:`milp_row_names`).

Every function takes the library's own objects (:class:`~nsmlib.network.NetworkDefinition`,
:class:`~nsmlib.formulation.matrix.MilpMatrices`) and returns arrays or strings; the figures
are drawn by :mod:`nsmlib.plots.regions`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nsmlib.errors import DimensionError, InputError
from nsmlib.heuristics.polish import piece_maps

__all__ = [
    "RegionGrid",
    "activation_codes",
    "breakpoints_1d",
    "milp_column_names",
    "milp_row_names",
    "pattern_string",
    "region_grid",
    "region_labels",
    "split_pattern",
]


# -- activation patterns -------------------------------------------------------------------
def activation_codes(network, X: np.ndarray) -> np.ndarray:
    r"""Activation pattern of every ReLU at each design, concatenated over layers.

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition`.
    X
        Designs, shape ``(m, n)``.

    Returns
    -------
    numpy.ndarray
        Boolean ``(m, R)`` with ``R = network.num_relus``; entry ``[i, r]`` is
        :math:`a_r(x_i) > 0` (a pre-activation of exactly zero counts as off, as in
        :meth:`~nsmlib.network.NetworkDefinition.activation_pattern`).
    """
    pre = network.pre_activations(np.atleast_2d(np.asarray(X, dtype=np.float64)))[:-1]
    if not pre:
        return np.zeros((np.atleast_2d(X).shape[0], 0), dtype=bool)
    return np.concatenate([a > 0.0 for a in pre], axis=1)


def region_labels(network, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Label each design by its activation pattern.

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition`.
    X
        Designs, shape ``(m, n)``.

    Returns
    -------
    labels : numpy.ndarray
        Integer ``(m,)``: designs with equal labels lie in the same linear region.
    codes : numpy.ndarray
        Boolean ``(r, R)``: the pattern of each of the ``r`` regions found, in lexicographic
        order (``codes[labels[i]]`` is the pattern of ``X[i]``).
    """
    codes = activation_codes(network, X)
    unique, labels = np.unique(codes, axis=0, return_inverse=True)
    return labels.reshape(-1), unique


def split_pattern(code: np.ndarray, sizes: Sequence[int]) -> list[np.ndarray]:
    """Split a concatenated pattern into one boolean array per ReLU layer.

    Parameters
    ----------
    code
        Boolean pattern of all ReLUs (a row of :func:`activation_codes`).
    sizes
        Width of each ReLU layer (``network.hidden_sizes``).

    Returns
    -------
    list of numpy.ndarray
        The per-layer pattern that :func:`nsmlib.heuristics.polish.piece_maps` and
        :func:`nsmlib.heuristics.polish.solve_piece` take.
    """
    code = np.asarray(code, dtype=bool).reshape(-1)
    if code.size != sum(sizes):
        raise DimensionError(f"pattern has {code.size} entries but the layers have {sum(sizes)}")
    return np.split(code, np.cumsum(sizes)[:-1])


def pattern_string(code: np.ndarray, sizes: Sequence[int]) -> str:
    """``"101|0110"``: one digit per ReLU, layers separated by ``|``.

    Parameters
    ----------
    code
        Boolean pattern of all ReLUs, concatenated over layers (a row of
        :func:`activation_codes`).
    sizes
        Width of each ReLU layer (``network.hidden_sizes``).

    Returns
    -------
    str
    """
    return "|".join("".join("1" if b else "0" for b in p) for p in split_pattern(code, sizes))


def breakpoints_1d(network, lower: float, upper: float, max_pieces: int = 100_000) -> np.ndarray:
    r"""Exact breakpoints of a network with one input: where some pre-activation changes sign.

    Starting at ``lower``, take the activation pattern just to the right of the current point;
    on that piece every pre-activation is affine, :math:`a = A x + c`
    (:func:`nsmlib.heuristics.polish.piece_maps`), so the piece ends at the smallest root
    :math:`-c_j / A_j` to the right.  Step there and repeat until ``upper``.  Pieces narrower
    than :math:`10^{-9}` times the interval's length (floating-point slivers) are stepped over.

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition` with ``input_size == 1``.
    lower, upper
        The interval.
    max_pieces
        Safety stop.

    Returns
    -------
    numpy.ndarray
        Sorted breakpoints strictly inside ``(lower, upper)``.  A breakpoint is a kink of
        :math:`F` unless the neuron that switches there has no effect on the output.
    """
    if network.input_size != 1:
        raise DimensionError(
            f"breakpoints_1d needs one input, the network has {network.input_size}"
        )
    lower, upper = float(lower), float(upper)
    if not lower < upper:
        raise InputError(f"empty interval [{lower:g}, {upper:g}]")
    eps = 1e-9 * max(upper - lower, 1.0)
    points: list[float] = []
    x = lower
    for _ in range(max_pieces):
        pattern = network.activation_pattern([min(x + eps, upper)])
        roots = []
        for A, c in piece_maps(network, pattern)[:-1]:
            slope = A[:, 0]
            moving = np.abs(slope) > 1e-300
            r = -c[moving] / slope[moving]
            roots.append(r[r > x + 0.5 * eps])
        ahead = np.concatenate(roots) if roots else np.zeros(0)
        nxt = float(ahead.min()) if ahead.size else np.inf
        if nxt >= upper - 0.5 * eps:
            break
        points.append(nxt)
        x = nxt
    return np.asarray(points, dtype=np.float64)


# -- 2-D -----------------------------------------------------------------------------------
@dataclass
class RegionGrid:
    """A two-input network evaluated on the cell centres of a regular grid over its box.

    Attributes
    ----------
    x, y
        Cell-centre coordinates of inputs 0 and 1, shapes ``(nx,)`` and ``(ny,)``.
    labels
        Region label of every cell, ``(ny, nx)`` (row ``i`` is ``y[i]``).
    codes
        Pattern of each region found, ``(r, R)`` (see :func:`region_labels`).
    values
        :math:`F` at every cell centre, ``(ny, nx, k)``.
    sizes
        ``network.hidden_sizes``.
    lower, upper
        The box.
    """

    x: np.ndarray
    y: np.ndarray
    labels: np.ndarray
    codes: np.ndarray
    values: np.ndarray
    sizes: list[int]
    lower: np.ndarray
    upper: np.ndarray

    @property
    def num_regions(self) -> int:
        """Number of linear regions that contain at least one cell centre."""
        return int(self.codes.shape[0])

    @property
    def designs(self) -> np.ndarray:
        """All cell centres as designs, ``(ny * nx, 2)``, in the order of ``labels.ravel()``."""
        gx, gy = np.meshgrid(self.x, self.y)
        return np.column_stack([gx.ravel(), gy.ravel()])

    def boundaries(self) -> np.ndarray:
        """Boolean ``(ny, nx)``: cells whose right or upper neighbour lies in another region."""
        b = np.zeros(self.labels.shape, dtype=bool)
        b[:, :-1] |= self.labels[:, :-1] != self.labels[:, 1:]
        b[:-1, :] |= self.labels[:-1, :] != self.labels[1:, :]
        return b

    def objective(self, target: np.ndarray) -> np.ndarray:
        r""":math:`\|F(x) - t\|_1` at every cell, ``(ny, nx)``."""
        t = np.asarray(target, dtype=np.float64).reshape(1, 1, -1)
        return np.abs(self.values - t).sum(axis=-1)

    def minimum(self, target: np.ndarray) -> tuple[np.ndarray, float]:
        """The cell centre with the smallest objective and that objective."""
        obj = self.objective(target)
        i, j = np.unravel_index(int(np.argmin(obj)), obj.shape)
        return np.array([self.x[j], self.y[i]]), float(obj[i, j])

    def pattern(self, region: int) -> list[np.ndarray]:
        """Per-layer activation pattern of one region (see :func:`split_pattern`)."""
        return split_pattern(self.codes[region], self.sizes)

    def region_strings(self) -> list[str]:
        """:func:`pattern_string` of every region."""
        return [pattern_string(c, self.sizes) for c in self.codes]


def region_grid(network, lower, upper, resolution: int = 200) -> RegionGrid:
    """Evaluate a two-input network on a ``resolution x resolution`` grid of cell centres.

    Cell centres are sampled, not the box's edges; with an even ``resolution`` no centre lies on
    the box's mid-lines either (e.g. :math:`x_0 = 0` on a symmetric box), where hand-made
    networks like to put boundaries.  A sample exactly on a boundary has a pre-activation of
    zero, counts as off and may show up as a region of its own that has no area.  Regions
    thinner than a cell can be missed: the count is a lower bound on the regions in the box.

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition` with ``input_size == 2``.
    lower, upper
        The box: a number or one value per input.
    resolution
        Cells per side.

    Returns
    -------
    RegionGrid
    """
    from nsmlib.bounds import check_box

    if network.input_size != 2:
        raise DimensionError(f"region_grid needs two inputs, the network has {network.input_size}")
    if resolution < 2:
        raise InputError(f"resolution must be at least 2, got {resolution}")
    lo, up = check_box(network, lower, upper)
    steps = (np.arange(resolution) + 0.5) / resolution
    x = lo[0] + (up[0] - lo[0]) * steps
    y = lo[1] + (up[1] - lo[1]) * steps
    gx, gy = np.meshgrid(x, y)
    X = np.column_stack([gx.ravel(), gy.ravel()])
    labels, codes = region_labels(network, X)
    values = network.forward(X).reshape(resolution, resolution, -1)
    return RegionGrid(
        x, y, labels.reshape(resolution, resolution), codes, values, network.hidden_sizes, lo, up
    )


# -- the MILP ------------------------------------------------------------------------------
_KIND = re.compile(r"^(?P<name>\w+?)(\[(?P<layer>\d+)\])?$")


def _network_copy(milp):
    """The (first) network copy of an :class:`~nsmlib.formulation.design_rows.InverseMilp`, or
    the :class:`~nsmlib.formulation.matrix.MilpMatrices` itself."""
    return milp.copies[0] if hasattr(milp, "copies") else milp


def milp_column_names(milp) -> list[str]:
    """A readable name for every column of a MILP.

    Parameters
    ----------
    milp
        A :class:`~nsmlib.formulation.matrix.MilpMatrices`, or an inverse problem's
        :class:`~nsmlib.formulation.design_rows.InverseMilp` (named after its first network
        copy; its design columns get ``q[i]`` / ``k[i]``).

    Returns
    -------
    list of str
        ``x[i]``, ``h[l][j]``, ``z[l][j]``, ``y[k]``, ``e[k]`` per column, in column order.
    """
    names = [""] * milp.num_cols
    full, milp = milp, _network_copy(milp)
    for i, c in enumerate(getattr(full, "q_cols", [])):
        if c >= 0:
            names[c] = f"q[{i}]"
    for i, c in enumerate(getattr(full, "k_cols", [np.zeros(0, int)])[0]):
        if c >= 0:
            names[c] = f"k[{i}]"
    for i, c in enumerate(milp.x_cols):
        names[c] = f"x[{i}]"
    for l, (hc, zc) in enumerate(zip(milp.h_cols, milp.z_cols, strict=True)):
        for j in np.flatnonzero(hc >= 0):
            names[hc[j]] = f"h[{l}][{j}]"
        for j in np.flatnonzero(zc >= 0):
            names[zc[j]] = f"z[{l}][{j}]"
    for k, c in enumerate(milp.y_cols):
        names[c] = f"y[{k}]"
    for k, c in enumerate(milp.e_cols):
        names[c] = f"e[{k}]"
    return names


def milp_row_names(milp) -> list[str]:
    """A readable name for every row of a MILP.

    Parameters
    ----------
    milp
        As for :func:`milp_column_names`.

    Returns
    -------
    list of str
        Per row, its kind (``relu_active``, ``relu_lower``, ``relu_upper``, ``relu_on``,
        ``output``, ``l1_above``, ``l1_below``), layer and neuron or output index, e.g.
        ``relu_on[0][3]``.
    """
    names = []
    kinds, milp = milp.row_kinds, _network_copy(milp)
    for kind, start, stop in kinds:
        m = _KIND.match(kind)
        if m is None or m["layer"] is None:
            names += [f"{kind}[{k}]" for k in range(stop - start)]
            continue
        l = int(m["layer"])
        hc, zc = milp.h_cols[l], milp.z_cols[l]
        if m["name"] in ("active", "relu_active"):
            neurons = np.flatnonzero((hc >= 0) & (zc < 0))
        else:
            neurons = np.flatnonzero(zc >= 0)
        names += [f"{m['name']}[{l}][{j}]" for j in neurons[: stop - start]]
    return names
