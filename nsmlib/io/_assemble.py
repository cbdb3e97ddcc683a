r"""Turn a flat list of read operations into a :class:`~nsmlib.network.NetworkDefinition`.

Readers emit steps:

- ``("affine", W, b, kind, shape)``: an affine map; consecutive ones (a convolution and the
  batch normalisation after it, MatMul then Add, ...) are composed into one, exactly;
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
"""

from __future__ import annotations

import numpy as np

from nsmlib.errors import InputError
from nsmlib.network import AffineLayer, NetworkDefinition

Step = tuple


def affine(
    weight: np.ndarray, bias: np.ndarray, kind: str = "dense", shape: tuple | None = None
) -> Step:
    w = np.asarray(weight, dtype=np.float64)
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
    def __init__(self, name: str, shape: tuple | None):
        self.name = name
        self.layers: list[AffineLayer] = []
        self.w: np.ndarray | None = None
        self.b: np.ndarray | None = None
        self.kinds: list[str] = []
        self.shape = shape  # of the running values, as the next reader sees them
        self.layer_shape = shape  # as the last affine map made them (before any reshape)

    def width(self) -> int | None:
        if self.w is not None:
            return self.w.shape[0]
        if self.layers:
            return self.layers[-1].out_features
        return int(np.prod(self.shape)) if self.shape is not None else None

    def compose(self, sw: np.ndarray, sb: np.ndarray, kind: str, shape: tuple | None) -> None:
        if self.w is None:
            self.w, self.b, self.kinds = sw, sb, [kind]
        else:
            if sw.shape[1] != self.w.shape[0]:
                raise InputError(
                    f"an affine map takes {sw.shape[1]} inputs after one giving {self.w.shape[0]}"
                )
            self.w, self.b = sw @ self.w, sw @ self.b + sb
            self.kinds.append(kind)
        self.shape = tuple(shape) if shape is not None else (sw.shape[0],)
        self.layer_shape = self.shape

    def close(self, activation: str, shape: tuple | None = None, kind: str | None = None) -> None:
        shp = shape if shape is not None else self.layer_shape
        if shp is not None and int(np.prod(shp)) != self.w.shape[0]:
            shp = None
        k = kind or _join(self.kinds)
        self.layers.append(AffineLayer(self.w, self.b, activation, kind=k, shape=shp))
        self.w = self.b = None
        self.kinds = []

    def identity_if_open(self, what: str) -> bool:
        """Make the running values an explicit affine map; ``True`` if they are known >= 0."""
        if self.w is not None:
            return False
        n = self.width()
        if n is None:
            raise InputError(f"the model starts with {what}; its input width is unknown")
        self.compose(np.eye(n), np.zeros(n), "", self.shape)
        return bool(self.layers)  # after a ReLU the values are >= 0

    def leaky(self, a: float) -> None:
        if a == 0.0:
            self.relu()
            return
        if self.w is None and self.layers:
            return  # a leaky ReLU of values >= 0 is the identity
        self.identity_if_open("a LeakyReLU")
        n, shape = self.w.shape[0], self.shape
        self.w, self.b = np.vstack([self.w, -self.w]), np.concatenate([self.b, -self.b])
        self.close("relu", shape=(2, *shape) if shape else None, kind=_join(self.kinds) + "+leaky")
        self.compose(np.hstack([np.eye(n), -a * np.eye(n)]), np.zeros(n), "leaky", shape)

    def maxpool(self, windows: list[np.ndarray], shape: tuple) -> None:
        nonneg = self.identity_if_open("a max pooling")
        levels, select = _tournament(windows, self.w.shape[0], signed=not nonneg)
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
            self.compose(np.eye(n), np.zeros(n), "", self.shape)
        self.close("linear")
        return NetworkDefinition(tuple(self.layers), name=self.name)


def assemble(
    steps: list[Step], name: str, input_size: int | None = None, input_shape: tuple | None = None
) -> NetworkDefinition:
    """Compose consecutive affine maps and pair each with the ReLU that follows it.

    A ReLU that ends the model gets an identity output layer after it, so the description
    always ends in an affine layer without activation.
    """
    if input_shape is None and input_size is not None:
        input_shape = (int(input_size),)
    bld = _Builder(name, input_shape)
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
