r"""Certified inverse design by branch-and-bound over input boxes and ReLU phases, with CROWN
bounds in numpy.

The problem is :math:`\min_{x \in \mathcal X} \|F(x) - t\|_1` over a box
:math:`\mathcal X = [\underline x, \overline x]` (inputs may be fixed or on grids).
A *node* is a sub-box :math:`[l, u] \subseteq \mathcal X`.

**Lower bound of a node.**

1. Pre-activation bounds :math:`\underline z^k \le z^k(x) \le \overline z^k` of every layer, by
   backward linear relaxation (CROWN, :mod:`nsmlib.bounds.crown`): each unstable ReLU
   (:math:`\underline z < 0 < \overline z`) is replaced by
   :math:`\alpha z \le \max(z, 0) \le \tfrac{\overline z}{\overline z - \underline z}
   (z - \underline z)`, :math:`\alpha = [\overline z > -\underline z]`, back-substituted to the
   input and minimised over the box, intersected with interval bounds and with the parent's
   bounds; one batch of nodes at a time, in float64.
2. For any :math:`s \in [-1, 1]^K`,

   .. math::

       \min_{x \in [l, u]} \|F(x) - t\|_1 \;\ge\; \min_{x \in [l, u]} s^\top F(x) - s^\top t
       \;\ge\; \lambda^{+\top} l + \lambda^{-\top} u + c(s),

   where :math:`\lambda^\top x + c(s)` is the backward linear lower bound of :math:`s^\top F`.
   :math:`s` starts at :math:`\mathrm{sign}(F(m) - t)` at the box centre :math:`m` (or at the
   parent's best :math:`s`) and takes a few projected gradient steps (with the final pass's
   lower slopes :math:`\alpha`); the node's bound is the best iterate, at least 0 and at
   least its parent's bound.
3. A node on which every ReLU is stable is one linear piece, :math:`F(x) = A x + c`: its
   exact minimum is one LP (:func:`nsmlib.heuristics.polish.solve_piece`), status ``piece``.

**Upper bounds.** :math:`F` is evaluated at every node's centre and at the corner minimising
its linear bound; whenever the incumbent improves it is polished
(:func:`nsmlib.heuristics.polish.polish`: exact LPs on its linear piece and the neighbours).

**Branching.** The open node of least bound is split (best first, ``batch`` at a time) along
the input maximising :math:`|\lambda_i| (u_i - l_i)` (the widest relative width if all vanish),
at the midpoint; a gridded input is split between neighbouring grid points,
:math:`[l, g_k]` and :math:`[g_{k+1}, u]`.  Nodes with :math:`\beta \ge f^* -
\max(\epsilon_{abs}, \epsilon_{rel} |f^*|)` are pruned, and the search is certified when every
open bound is there.  A node without free continuous inputs and with few grid points is
evaluated at all of them (status ``point``).

**ReLU splitting** (``split="relu"``, and with ``split="auto"`` on boxes of more than
:data:`~nsmlib.bab.search.RELU_SPLIT_INPUTS` free continuous inputs, where boxes shrink too
slowly to become linear).  A node may instead split an unstable neuron :math:`z^k_i` into its
two phases on the same box, :math:`z^k_i \le 0` and :math:`z^k_i \ge 0`, choosing the neuron
with the largest :math:`|\lambda^k_i| \, (-\underline z \overline z) / (\overline z -
\underline z)` (its coefficient in the node's bound times its relaxation's gap).  On a node with
fixed phases the neuron's bounds are clamped at 0 (so it is stable, the identity or zero), a
phase that cannot hold closes the node ``infeasible``, and each constraint
:math:`\phi_i z_i \ge 0` enters the bound of step 2 with a multiplier :math:`\beta_i \ge 0`
(beta-CROWN, Wang et al. 2021): :math:`s^\top (F - t) - \sum_i \beta_i \phi_i z_i` is below
:math:`s^\top (F - t)` on the node, and :math:`\beta` is ascended with :math:`s` and
:math:`\alpha`.  A node whose every neuron is stable or fixed is one linear piece, solved
exactly by its LP.

**Linear rows.** A fixed total, :math:`A_{ub} x \le b_{ub}` and :math:`A_{eq} x = b_{eq}`
narrow every box by propagation (boxes they cannot meet are closed ``infeasible``), enter each
node's bound through a Lagrangian over the box and the rows, and hold for every candidate design
(projected onto them and the grid first); see :mod:`nsmlib.bab.search`.

Selection raises :class:`UnsupportedByBab`: :mod:`nsmlib.methods.decomposition` searches one
subset of inputs at a time instead.

**Robustness.** :func:`worst_bab` (:mod:`nsmlib.bab.worst`, returning a :class:`WorstResult`)
is the same input-splitting search maximising :math:`\|F(x) - t\|_1` over a box, for
:func:`nsmlib.robustness.worst_case`.

**One core.** The four searches (input splitting here, :func:`worst_bab`, the phase search
and :mod:`nsmlib.methods.decomposition`) keep their frontier, incumbent, tolerance, stop rule
and trace in :class:`nsmlib.bab.core.BranchAndBound` and supply only their node bound (one
hook, :meth:`nsmlib.bab.core.Search.bound`), branching and candidate step; every answer is a
:class:`nsmlib.result.Certificate`.

**For teaching.** :mod:`nsmlib.bab.phases` is the paper's branching on the binaries alone: each
node fixes some phases :math:`z` and is bounded by the LP relaxation of the big-M MILP, a small
readable search that notebook 14 draws beside the input splitting above.
"""

from __future__ import annotations

from nsmlib.bab.solver import (
    BabResult,
    BabSettings,
    UnsupportedByBab,
    branch_and_bound,
    solve_box,
)
from nsmlib.bab.tree import Node, Tree
from nsmlib.bab.worst import WorstResult, worst_bab

__all__ = [
    "BabResult",
    "BabSettings",
    "Node",
    "Tree",
    "UnsupportedByBab",
    "WorstResult",
    "branch_and_bound",
    "solve_box",
    "worst_bab",
]
