r"""The benchmark's problems: networks with their design boxes and constraints, and seeded targets.

A *problem* is a network of the paper's architectures with its own design space: the small
``demo-peaks-2`` / ``demo-peaks-4`` nets (where OMLT certifies too: the cross-check), the shipped
surrogates (``spectral-4ink``, ``spectral-8ink``, ``spectral-44ink``, ``photonics-4shell``,
``contoning-11ink`` and the ``scaling-depth-*`` / ``scaling-width-*`` set) with their boxes and
:meth:`~nsmlib.surrogates.Surrogate.design_constraints`, and the paper authors' real checkpoints
in ``../shared/paper-nets/`` (box :math:`[0, 1]^n`), which are skipped where that folder is
absent.

Targets come in three kinds, ``count`` of each (default 3, ``--quick`` 1):

- ``gray``: the gray ramp :math:`t = g\,\mathbf 1_K` at levels :math:`g = i / (\text{count}+1)`
  (reflectance outputs only: the spectral, scaling and contoning surrogates);
- ``reachable``: :math:`t = F(x)` at seeded uniform random designs :math:`x` of the design space
  (on the grid and on the sum where the domain asks for it), so the optimum is 0;
- ``unreachable``: the same predictions plus a seeded smooth perturbation
  :math:`t = F(x) + a \sum_{f=1}^{3} c_f \sin(2\pi f u + \varphi_f)`, :math:`u \in [0, 1]` along
  the outputs, scaled to 5 % of the prediction's range, which leaves the network's image.
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nsmlib import read_network, surrogates

HERE = Path(__file__).resolve().parent
PAPER_NETS = HERE.parents[1] / "shared" / "paper-nets"

#: Shipped surrogates of the paper's architectures, in report order; the small ``demo-peaks-*``
#: nets come first as the cross-check that OMLT and nsmlib certify the same optimum.
SURROGATE_PREFIXES = ("demo-", "spectral-", "photonics-", "contoning-", "scaling-")
#: The authors' checkpoints (``../shared/paper-nets/<file>.ckpt``), smallest first.
PAPER_FILES = ("photonic_net_smallertst", "photonic_net_smaller", "photonic_net")
KINDS = ("gray", "reachable", "unreachable")


@dataclass
class Problem:
    """A network with its design space, as the peers receive it.

    Attributes
    ----------
    name
        ``spectral-4ink``, ... or ``paper:photonic_net_smallertst`` for a checkpoint.
    network
        The :class:`nsmlib.network.NetworkDefinition`.
    lower, upper
        The design box.
    constraints
        Keywords of :class:`nsmlib.InverseProblem` (``grid``, ``total``).
    load_seconds
        Seconds to read the network from its file (counted in every peer's wall time).
    reflectance
        Whether the outputs are a reflectance spectrum (gray targets make sense).
    """

    name: str
    network: object
    lower: np.ndarray
    upper: np.ndarray
    constraints: dict = field(default_factory=dict)
    load_seconds: float = 0.0
    reflectance: bool = False
    source: str = "surrogate"

    @property
    def shape(self) -> str:
        sizes = [self.network.input_size, *self.network.hidden_sizes, self.network.output_size]
        return "-".join(str(s) for s in sizes)

    @property
    def hidden(self) -> list[int]:
        return list(self.network.hidden_sizes)

    def random_designs(self, rng: np.random.Generator, k: int) -> np.ndarray:
        """``k`` seeded designs of the design space (grid points and the sum where asked)."""
        n = self.network.input_size
        lo, up = self.lower, self.upper
        grid = self.constraints.get("grid")
        total = self.constraints.get("total")
        xs = np.empty((k, n))
        for j in range(k):
            if total is not None and grid is not None:
                # integer counts summing to the total: a seeded multinomial draw
                steps = (up - lo) / np.maximum(grid, 1)
                units = int(round((total - lo.sum()) / steps[0]))
                counts = rng.multinomial(units, np.full(n, 1.0 / n))
                counts = np.minimum(counts, grid)
                while counts.sum() < units:  # put back what the caps removed
                    free = np.flatnonzero(counts < grid)
                    counts[rng.choice(free)] += 1
                xs[j] = lo + counts * steps
            elif grid is not None:
                xs[j] = lo + rng.integers(0, np.asarray(grid) + 1) * (up - lo) / np.maximum(grid, 1)
            else:
                xs[j] = lo + (up - lo) * rng.random(n)
        return xs


@dataclass
class Target:
    """A seeded target of a problem."""

    kind: str
    index: int
    vector: np.ndarray
    design: np.ndarray | None = None  # the design it came from (reachable, unreachable)


def _timed_load(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def surrogate_names() -> list[str]:
    """Shipped surrogates: the demo nets, then the paper's architectures."""

    def natural(name: str):
        return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]

    names = sorted(surrogates.names(), key=natural)
    return [n for pre in SURROGATE_PREFIXES for n in names if n.startswith(pre)]


def paper_names() -> list[str]:
    """``paper:<file>`` for the checkpoints present in ``../shared/paper-nets`` (else none)."""
    if not PAPER_NETS.is_dir():
        return []
    return [f"paper:{f}" for f in PAPER_FILES if (PAPER_NETS / f"{f}.ckpt").is_file()]


def all_names() -> list[str]:
    return surrogate_names() + paper_names()


def load_problem(name: str) -> Problem:
    """One problem by name: a shipped surrogate or ``paper:<checkpoint>``."""
    if name.startswith("paper:"):
        path = PAPER_NETS / f"{name.split(':', 1)[1]}.ckpt"
        if not path.is_file():
            raise FileNotFoundError(f"{path} is absent (../shared/paper-nets not here)")
        net, secs = _timed_load(lambda: read_network(path))
        n = net.input_size
        return Problem(name, net, np.zeros(n), np.ones(n), {}, secs, False, "paper")
    # the registry caches its loads; time an uncached read of the same files
    s, secs = _timed_load(lambda: surrogates.load.__wrapped__(name))
    meta = s.metadata
    reflectance = meta.get("output_name") == "reflectance"
    return Problem(
        name,
        s.network,
        s.lower,
        s.upper,
        s.design_constraints(),
        secs,
        reflectance,
        "surrogate",
    )


def smooth_perturbation(rng: np.random.Generator, size: int) -> np.ndarray:
    """A seeded smooth curve over the outputs with maximum absolute value 1."""
    u = np.linspace(0.0, 1.0, size)
    p = np.zeros(size)
    for f in (1, 2, 3):
        p += rng.normal() / f * np.sin(2 * np.pi * f * u + rng.uniform(0, 2 * np.pi))
    return p / max(np.abs(p).max(), 1e-12)


def make_targets(problem: Problem, count: int = 3, seed: int = 0, kinds=KINDS) -> list[Target]:
    """``count`` seeded targets of each kind (gray only for reflectance outputs)."""
    out: list[Target] = []
    K = problem.network.output_size
    if "gray" in kinds and problem.reflectance:
        for i in range(count):
            g = (i + 1) / (count + 1)
            out.append(Target("gray", i, np.full(K, g)))
    rng = np.random.default_rng(seed)
    xs = problem.random_designs(rng, count)
    ys = problem.network.forward(xs)
    if "reachable" in kinds:
        for i in range(count):
            out.append(Target("reachable", i, ys[i].copy(), xs[i].copy()))
    if "unreachable" in kinds:
        prng = np.random.default_rng(seed + 1)
        for i in range(count):
            amp = 0.05 * max(float(np.ptp(ys[i])), 1e-3)
            t = ys[i] + amp * smooth_perturbation(prng, K)
            out.append(Target("unreachable", i, t, xs[i].copy()))
    return out


def iter_problems(names: list[str]) -> Iterator[Problem]:
    """Load each named problem, skipping paper nets whose files are absent."""
    for name in names:
        if name.startswith("paper:") and not PAPER_NETS.is_dir():
            continue
        yield load_problem(name)
