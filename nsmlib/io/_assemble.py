r"""Turn a flat list of read operations into a :class:`~nsmlib.network.NetworkDefinition`.

Readers emit steps:

- ``("affine", W, b, kind, shape)``: an affine map; consecutive ones (a convolution and the
  batch normalisation after it, MatMul then Add, ...) are composed into one, exactly.  ``W``
  is a dense matrix or a :class:`Sparse` one (a scaling, a permutation: elementwise constants
  and transposes), which is composed without ever being made dense unless it becomes a
  layer of its own;
- ``("relu",)``;
- ``("leaky", a)``: a leaky ReLU, rewritten exactly with two ReLUs per neuron,

  .. math:: \mathrm{leaky}_a(z) = \max(z, 0) - a \max(-z, 0);

- ``("maxpool", windows, shape)``: the maximum over each window of flat indices, rewritten
  exactly as a tournament of ReLU layers, one per halving of the window,

  .. math:: \max(u, v) = \max(u - v, 0) + \max(v, 0) - \max(-v, 0),

  where the last term is dropped when :math:`v \ge 0` is known (after a ReLU);
- ``("reshape", shape)``: the same values seen with another shape.

Every rewrite keeps the network a plain alternation of affine maps and ReLUs, so every
formulation, bound and search reads it unchanged; the layers keep the kind they came from.

:func:`assemble` takes the steps one at a time (a generator's are freed once composed) and
checks every matrix it is about to build against :mod:`nsmlib.io.limits` first.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

import nsmlib.io.limits as limits
from nsmlib.errors import InputError
from nsmlib.network import AffineLayer, NetworkDefinition

Step = tuple


class Sparse:
    """A matrix given by its nonzeros ``M[rows[i], cols[i]] = vals[i]`` (no duplicates).

    Readers use it for maps with one nonzero per row and per column (an elementwise scaling,
    the identity of a bias, a permutation) and the ``[I, -aI]`` of a leaky ReLU: composing
    them with a dense map is a row or column selection, the very numbers the dense product
    gives (one term per sum), without the dense ``n x n``.
    """

    __slots__ = ("shape", "rows", "cols", "vals")

    def __init__(self, shape: tuple[int, int], rows, cols, vals) -> None:
        self.shape = (int(shape[0]), int(shape[1]))
        self.rows = np.asarray(rows, dtype=np.int64)
        self.cols = np.asarray(cols, dtype=np.int64)
        self.vals = np.asarray(vals, dtype=np.float64)

    @classmethod
    def diagonal(cls, d) -> Sparse:
        d = np.asarray(d, dtype=np.float64).reshape(-1)
        idx = np.arange(len(d))
        return cls((len(d), len(d)), idx, idx, d)

    @classmethod
    def identity(cls, n: int) -> Sparse:
        return cls.diagonal(np.ones(int(n)))

    @classmethod
    def permutation(cls, index) -> Sparse:
        """``y = x[index]``."""
        index = np.asarray(index, dtype=np.int64).reshape(-1)
        return cls((len(index), len(index)), np.arange(len(index)), index, np.ones(len(index)))

    def _one_per(self, axis: np.ndarray, n: int) -> bool:
        return len(axis) == n and bool(np.array_equal(np.sort(axis), np.arange(n)))

    def one_per_row(self) -> bool:
        return self._one_per(self.rows, self.shape[0])

    def one_per_col(self) -> bool:
        return self._one_per(self.cols, self.shape[1])

    def dense(self, what: str = "a map") -> np.ndarray:
        limits.check_matrix(*self.shape, what)
        M = np.zeros(self.shape)
        np.add.at(M, (self.rows, self.cols), self.vals)
        return M

    def __matmul__(self, v: np.ndarray) -> np.ndarray:  # a vector
        out = np.zeros(self.shape[0])
        np.add.at(out, self.rows, self.vals * np.asarray(v, dtype=np.float64)[self.cols])
        return out


def _dense(w, what: str) -> np.ndarray:
    return w.dense(what) if isinstance(w, Sparse) else w


def matmul(a, b, what: str = "a composed map"):
    """``a @ b`` of dense or :class:`Sparse` matrices, checked against the cap on matrices
    before the product exists; the result is :class:`Sparse` only when both are."""
    rows, cols = a.shape[0], b.shape[1]
    if isinstance(a, Sparse) and a.one_per_row():
        if isinstance(b, Sparse) and b.one_per_row():
            order = np.argsort(b.rows)  # b's entry of each row
            pick = order[a.cols[np.argsort(a.rows)]]
            ar = np.sort(a.rows)
            av = a.vals[np.argsort(a.rows)]
            return Sparse((rows, cols), ar, b.cols[pick], av * b.vals[pick])
        b = _dense(b, what)
        limits.check_matrix(rows, cols, what)
        order = np.argsort(a.rows)
        out = b[a.cols[order]]  # a copy: scaled in place
        out *= a.vals[order][:, None]
        return out
    a = _dense(a, what)
    if isinstance(b, Sparse) and b.one_per_col():
        limits.check_matrix(rows, cols, what)
        picked = a[:, b.rows]  # a copy: scaled in place
        picked *= b.vals
        if np.array_equal(b.cols, np.arange(cols)):
            return picked
        out = np.empty((rows, cols))
        out[:, b.cols] = picked
        return out
    b = _dense(b, what)
    limits.check_matrix(rows, cols, what)
    return a @ b


def affine(weight, bias: np.ndarray, kind: str = "dense", shape: tuple | None = None) -> Step:
    w = weight if isinstance(weight, Sparse) else np.asarray(weight, dtype=np.float64)
    return ("affine", w, np.asarray(bias, dtype=np.float64), kind, shape)


RELU: Step = ("relu",)


def step_shape(step: Step, shape: tuple | None) -> tuple | None:
    """The shape of one sample after ``step`` (``None``: unknown)."""
    if step[0] == "affine":
        return tuple(step[4]) if len(step) > 4 and step[4] is not None else (step[1].shape[0],)
    if step[0] in ("maxpool", "reshape"):
        return tuple(step[2] if step[0] == "maxpool" else step[1])
    return shape


def _join(kinds: list[str]) -> str:
    seen: list[str] = []
    for k in kinds:
        if k and k not in seen and k not in ("bias", "reshape"):
            seen.append(k)
    return "+".join(seen) or "dense"


def _tournament(windows: list[np.ndarray], width: int, signed: bool):
    """ReLU layers computing the maximum of each window of a vector of ``width`` values.

    Returns ``(levels, select)``: each level is ``(D, C)``, the ReLU layer's map ``D`` from the
    current values and ``C`` from its ReLUs to the next values; ``select`` picks the windows'
    maxima from the last values.
    """
    entries = [list(map(int, w)) for w in windows]
    if any(not e for e in entries):
        raise InputError("a pooling window holds no input (it lies in the padding)")
    levels = []
    cur = width
    while any(len(e) > 1 for e in entries):
        rows: list[dict[int, float]] = []
        comb: list[list[tuple[int, float]]] = []
        nxt = []
        for e in entries:
            ne = []
            for i in range(0, len(e) - 1, 2):
                a, b = e[i], e[i + 1]
                r = len(rows)
                rows += [{a: 1.0, b: -1.0} if a != b else {}, {b: 1.0}]
                terms = [(r, 1.0), (r + 1, 1.0)]
                if signed:
                    rows.append({b: -1.0})
                    terms.append((r + 2, -1.0))
                ne.append(len(comb))
                comb.append(terms)
            if len(e) % 2:
                r = len(rows)
                rows.append({e[-1]: 1.0})
                terms = [(r, 1.0)]
                if signed:
                    rows.append({e[-1]: -1.0})
                    terms.append((r + 1, -1.0))
                ne.append(len(comb))
                comb.append(terms)
            nxt.append(ne)
        limits.check_matrix(len(rows), cur, "a level of its max pooling")
        limits.check_matrix(len(comb), len(rows), "a level of its max pooling")
        D = np.zeros((len(rows), cur))
        for i, row in enumerate(rows):
            for j, v in row.items():
                D[i, j] += v
        C = np.zeros((len(comb), len(rows)))
        for i, terms in enumerate(comb):
            for j, v in terms:
                C[i, j] += v
        levels.append((D, C))
        entries, cur = nxt, len(comb)  # a maximum of signed values stays signed
    select = np.zeros((len(entries), cur))
    select[np.arange(len(entries)), [e[0] for e in entries]] = 1.0
    return levels, select


class _Builder:
    def __init__(self, name: str, shape: tuple | None, where: Callable[[], str] | None = None):
        self.name = name
        self.layers: list[AffineLayer] = []
        self.w: np.ndarray | Sparse | None = None
        self.b: np.ndarray | None = None
        self.kinds: list[str] = []
        self.shape = shape  # of the running values, as the next reader sees them
        self.layer_shape = shape  # as the last affine map made them (before any reshape)
        self.where = where or (lambda: "")
        self.origins: list[str] = []  # where the steps of the open map were read
        self.total = 0  # weights and biases of the closed layers

    def width(self) -> int | None:
        if self.w is not None:
            return self.w.shape[0]
        if self.layers:
            return self.layers[-1].out_features
        return limits.size(self.shape) if self.shape is not None else None

    def _what(self) -> str:
        """The reader's position of the open map, for refusals."""
        seen = [o for i, o in enumerate(self.origins) if o and o not in self.origins[:i]]
        if not seen:
            at = self.where()
            return f"the map at {at}" if at else "an affine map of the model"
        if len(seen) == 1:
            return f"the map read from {seen[0]}"
        return f"the map composed from {seen[0]} to {seen[-1]}"

    def compose(self, sw, sb: np.ndarray, kind: str, shape: tuple | None) -> None:
        at = self.where()
        if self.w is None:
            self.w, self.b, self.kinds, self.origins = sw, sb, [kind], [at]
        else:
            if sw.shape[1] != self.w.shape[0]:
                raise InputError(
                    f"an affine map takes {sw.shape[1]} inputs after one giving {self.w.shape[0]}"
                    + (f" (at {at})" if at else "")
                )
            self.origins.append(at)
            what = self._what()
            with np.errstate(all="ignore"):
                w, b = matmul(sw, self.w, what), sw @ self.b + sb
                finite = bool(np.all(np.isfinite(b))) and bool(
                    np.all(np.isfinite(w.vals if isinstance(w, Sparse) else w))
                )
            if not finite:
                raise InputError(f"{what} overflows float64 (its weights multiply past 1e308)")
            self.w, self.b = w, b
            self.kinds.append(kind)
        self.shape = tuple(shape) if shape is not None else (sw.shape[0],)
        self.layer_shape = self.shape

    def close(self, activation: str, shape: tuple | None = None, kind: str | None = None) -> None:
        shp = shape if shape is not None else self.layer_shape
        if shp is not None and limits.size(shp) != self.w.shape[0]:
            shp = None
        k = kind or _join(self.kinds)
        what = self._what()
        rows, cols = self.w.shape
        limits.check_matrix(rows, cols, what)
        limits.check_total(self.total + rows * cols + rows, what)
        w = _dense(self.w, what)
        self.layers.append(AffineLayer(w, self.b, activation, kind=k, shape=shp))
        self.total += rows * cols + rows
        self.w = self.b = None
        self.kinds, self.origins = [], []

    def identity_if_open(self, what: str) -> bool:
        """Make the running values an explicit affine map; ``True`` if they are known >= 0."""
        if self.w is not None:
            return False
        n = self.width()
        if n is None:
            raise InputError(f"the model starts with {what}; its input width is unknown")
        self.compose(Sparse.identity(n), np.zeros(n), "", self.shape)
        return bool(self.layers)  # after a ReLU the values are >= 0

    def leaky(self, a: float) -> None:
        if a == 0.0:
            self.relu()
            return
        if self.w is None and self.layers:
            return  # a leaky ReLU of values >= 0 is the identity
        self.identity_if_open("a LeakyReLU")
        n, shape = self.w.shape[0], self.shape
        what = self._what() + " and its LeakyReLU"
        limits.check_matrix(2 * n, self.w.shape[1], what)
        w = _dense(self.w, what)
        self.w, self.b = np.vstack([w, -w]), np.concatenate([self.b, -self.b])
        self.close("relu", shape=(2, *shape) if shape else None, kind=_join(self.kinds) + "+leaky")
        idx = np.arange(n)
        pos_neg = Sparse(
            (n, 2 * n), np.concatenate([idx, idx]), np.concatenate([idx, idx + n]),
            np.concatenate([np.ones(n), np.full(n, -a)]),
        )  # fmt: skip
        self.compose(pos_neg, np.zeros(n), "leaky", shape)

    def maxpool(self, windows: list[np.ndarray], shape: tuple) -> None:
        nonneg = self.identity_if_open("a max pooling")
        at = self.where()
        try:
            levels, select = _tournament(windows, self.w.shape[0], signed=not nonneg)
        except InputError as exc:  # a window in the padding, a level over the caps
            raise limits.reworded(exc, f"{at}: " if at else "") from None
        for i, (D, C) in enumerate(levels):
            self.compose(D, np.zeros(D.shape[0]), "", None)
            self.close("relu", kind=_join([*self.kinds, f"maxpool level {i + 1}/{len(levels)}"]))
            self.compose(C, np.zeros(C.shape[0]), "maxpool", None)
        self.compose(select, np.zeros(select.shape[0]), "maxpool", shape)

    def relu(self) -> None:
        if self.w is None:
            if not self.layers:
                raise InputError("the model starts with a ReLU; nsmlib needs an affine map first")
            return  # ReLU after ReLU is the same ReLU
        self.close("relu")

    def finish(self) -> NetworkDefinition:
        if self.w is None:
            if not self.layers:
                raise InputError("the model holds no affine layer")
            n = self.layers[-1].out_features
            self.compose(Sparse.identity(n), np.zeros(n), "", self.shape)
        self.close("linear")
        return NetworkDefinition(tuple(self.layers), name=self.name)


def assemble(
    steps: Iterable[Step],
    name: str,
    input_size: int | None = None,
    input_shape: tuple | None = None,
    where: Callable[[], str] | None = None,
) -> NetworkDefinition:
    """Compose consecutive affine maps and pair each with the ReLU that follows it.

    A ReLU that ends the model gets an identity output layer after it, so the description
    always ends in an affine layer without activation.  ``steps`` may be a generator: each
    step is composed as it comes and then dropped.  ``where()``, when given, names the
    reader's current position (an ONNX node) in refusals of a matrix over the caps of
    :mod:`nsmlib.io.limits`.
    """
    if input_shape is None and input_size is not None:
        input_shape = (int(input_size),)
    bld = _Builder(name, input_shape, where)
    for step in steps:
        if step[0] == "affine":
            kind = step[3] if len(step) > 3 else "dense"
            shape = step[4] if len(step) > 4 else None
            bld.compose(step[1], step[2], kind, shape)
        elif step[0] == "relu":
            bld.relu()
        elif step[0] == "leaky":
            bld.leaky(float(step[1]))
        elif step[0] == "maxpool":
            bld.maxpool(step[1], tuple(step[2]))
        elif step[0] == "reshape":
            bld.shape = tuple(step[1])
        else:  # pragma: no cover - readers emit only the steps above
            raise InputError(f"unknown read step {step[0]!r}")
    net = bld.finish()
    if input_size is not None and net.input_size != input_size:
        raise InputError(
            f"model declares {input_size} inputs but its first layer takes {net.input_size}"
        )
    return net
