r"""The record of a branch-and-bound search: one :class:`Node` per box it looked at.

Node :math:`i` holds a box :math:`[\underline x^i, \overline x^i]` inside its parent's box, a
certified lower bound :math:`\beta_i \le \min_{x \in \text{box}_i} \|F(x) - t\|_1`, and what became
of it:

``branched``
    split in two along ``split_dim`` at ``split_value``;
``pruned``
    its bound reached the incumbent (less the tolerance), so it cannot hold a better design;
``piece``
    every ReLU was stable on the box: one linear piece, solved exactly by one LP;
``point``
    no free input was left (or only a few grid points): evaluated exactly;
``infeasible``
    held no design;
``open``
    still waiting when the search stopped.

The leaves of the tree cover the design box, so :math:`\min_i \beta_i` over the leaves (with
the incumbent) is the certified bound the search reports.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nsmlib.bab.core import stop_status  # noqa: F401  (its old home)

STATUSES = ("branched", "pruned", "piece", "point", "infeasible", "open")


@dataclass
class Node:
    r"""One box of the search.

    Attributes
    ----------
    id, parent, depth
        Identity and place in the tree (``parent`` is ``-1`` for the root).
    lower, upper
        The box.
    bound
        Certified lower bound of the objective on the box.
    best_x, best_value
        The best design evaluated inside the box and its objective.
    status
        One of :data:`STATUSES`.
    seconds
        When its bound was computed, in seconds from the start of the search.
    split_dim, split_value
        The branching choice (``-1`` / ``nan`` unless branched); the children are the boxes with
        ``x[split_dim] <= split_value`` and ``>=`` it (on grids: the next grid point).
    split_relu
        ``(layer, neuron)`` when the node was branched on a ReLU instead (``split_dim`` stays
        ``-1``): the children share its box, the first with that pre-activation
        :math:`z \le 0`, the second with :math:`z \ge 0`.
    unstable
        Unstable ReLUs under the node's pre-activation bounds.
    target
        Index of the target (row of ``targets``) the search belonged to.
    """

    id: int
    parent: int
    depth: int
    lower: np.ndarray
    upper: np.ndarray
    bound: float = 0.0
    best_x: np.ndarray | None = None
    best_value: float = float("inf")
    status: str = "open"
    seconds: float = 0.0
    split_dim: int = -1
    split_value: float = float("nan")
    split_relu: tuple[int, int] | None = None
    unstable: int = 0
    target: int = 0

    def as_dict(self) -> dict:
        return {
            "id": self.id,
            "parent": self.parent,
            "depth": self.depth,
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "width": float(np.max(self.upper - self.lower)) if self.lower.size else 0.0,
            "bound": float(self.bound),
            "best_value": float(self.best_value),
            "best_x": None if self.best_x is None else self.best_x.tolist(),
            "status": self.status,
            "seconds": float(self.seconds),
            "split_dim": int(self.split_dim),
            "split_value": float(self.split_value),
            "split_relu": None if self.split_relu is None else list(self.split_relu),
            "unstable": int(self.unstable),
            "target": int(self.target),
        }


class NodeTable:
    """What a search tree offers over its ``nodes`` (each with a ``status`` among the class's
    ``statuses`` and an ``as_dict()``): length, indexing, leaves, counts and a table.  Shared
    by :class:`Tree` and :class:`nsmlib.bab.phases.PhaseTree`."""

    nodes: list
    statuses: tuple[str, ...] = STATUSES

    def __len__(self) -> int:
        return len(self.nodes)

    def __getitem__(self, i: int):
        return self.nodes[i]

    def leaves(self) -> list:
        return [n for n in self.nodes if n.status != "branched"]

    def counts(self) -> dict[str, int]:
        """Number of nodes of each status."""
        out = dict.fromkeys(self.statuses, 0)
        for n in self.nodes:
            out[n.status] += 1
        return out

    def to_frame(self):
        """A ``pandas.DataFrame`` with one row per node (a list of dicts without pandas)."""
        rows = [n.as_dict() for n in self.nodes]
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - pandas ships with the project's extras
            return rows
        return pd.DataFrame(rows)


@dataclass
class Tree(NodeTable):
    """All nodes of a search, by id (ids are positions in :attr:`nodes`).

    ``inputs`` names the design inputs that the boxes' coordinates are (``None``: all of them,
    in order); a search that eliminated equality rows (:mod:`nsmlib.bab.reduce`) splits only
    the inputs that remain."""

    nodes: list[Node] = field(default_factory=list)
    inputs: list[int] | None = None

    def add(self, node: Node) -> Node:
        node.id = len(self.nodes)
        self.nodes.append(node)
        return node

    def children(self, i: int) -> list[Node]:
        """The nodes whose parent is node ``i``."""
        if not hasattr(self, "_kids") or self._kids_n != len(self.nodes):
            kids: dict[int, list[int]] = {}
            for n in self.nodes:
                kids.setdefault(n.parent, []).append(n.id)
            self._kids, self._kids_n = kids, len(self.nodes)
        return [self.nodes[j] for j in self._kids.get(i, [])]

    def path(self, i: int) -> list[Node]:
        """The nodes from the root of node ``i``'s search down to node ``i``."""
        out = []
        while i >= 0:
            out.append(self.nodes[i])
            i = self.nodes[i].parent
        return out[::-1]

    def phases(self, i: int) -> list[tuple[int, int, int]]:
        """The ReLU phases fixed on node ``i``: ``(layer, neuron, sign)`` for every ReLU split
        on its path (sign ``-1``: :math:`z \\le 0`, ``+1``: :math:`z \\ge 0`).  The node's bound
        holds on the points of its box where they all hold."""
        out = []
        path = self.path(i)
        for parent, child in zip(path[:-1], path[1:], strict=True):
            if parent.split_relu is not None:
                first = self.children(parent.id)[0].id == child.id
                out.append((*parent.split_relu, -1 if first else 1))
        return out
