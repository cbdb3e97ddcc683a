r"""Convolutional surrogates: a dense encoder and a transposed-convolution decoder.

The architecture of the paper's metasurface surrogate (§4.5, after Nadell et al. 2019): the
design passes fully connected layers with batch normalisation and ReLU,

.. math:: v^{l} = \max(\mathrm{BN}(W^l v^{l-1} + b^l), 0),

the last of which is read as a short signal of :math:`C_0` channels and length :math:`L_0`;
transposed convolutions with ReLU upsample it to the spectrum's length and a final convolution
maps the channels to the spectrum.  Training runs on inputs scaled to :math:`[0, 1]` and outputs
standardised by one scalar mean and deviation, so both maps fold exactly into the first
``Linear`` and the last ``Conv1d``; the shipped ONNX file keeps the convolutions as ``Conv`` /
``ConvTranspose`` nodes (their kernels, not their matrices), and :mod:`nsmlib.io` reads it into
the plain network description every formulation uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nsmlib.network import NetworkDefinition


@dataclass(frozen=True)
class Decoder:
    """Sizes of the architecture: ``fc`` widths (the last one is ``start[0] * start[1]``),
    the start signal ``(C_0, L_0)``, the transposed convolutions as ``(channels, kernel,
    stride, padding)`` and the final convolution's kernel."""

    fc: tuple[int, ...]
    start: tuple[int, int]
    up: tuple[tuple[int, int, int, int], ...]
    kernel: int = 3

    @classmethod
    def from_dict(cls, d: dict) -> Decoder:
        return cls(tuple(d["fc"]), tuple(d["start"]), tuple(tuple(u) for u in d["up"]), d["kernel"])

    def as_dict(self) -> dict:
        return {"fc": list(self.fc), "start": list(self.start), "up": [list(u) for u in self.up],
                "kernel": self.kernel}  # fmt: skip

    def length(self) -> int:
        n = self.start[1]
        for _, k, s, p in self.up:
            n = (n - 1) * s - 2 * p + k
        return n


def decoder_module(n_in: int, arch: Decoder, seed: int = 0):
    """The untrained ``torch.nn.Sequential`` of ``arch`` for ``n_in`` inputs."""
    import torch
    from torch import nn

    if arch.fc[-1] != arch.start[0] * arch.start[1]:
        raise ValueError(
            f"the last dense width {arch.fc[-1]} is not {arch.start[0]} x {arch.start[1]}"
        )
    torch.manual_seed(seed)
    mods: list[nn.Module] = []
    prev = n_in
    for w in arch.fc:
        mods += [nn.Linear(prev, w), nn.BatchNorm1d(w), nn.ReLU()]
        prev = w
    mods.append(nn.Unflatten(1, tuple(arch.start)))
    ch = arch.start[0]
    for c, k, s, p in arch.up:
        mods += [nn.ConvTranspose1d(ch, c, k, stride=s, padding=p), nn.ReLU()]
        ch = c
    mods += [nn.Conv1d(ch, 1, arch.kernel, padding=arch.kernel // 2), nn.Flatten()]
    return nn.Sequential(*mods)


def fold_scaling(model, lo: np.ndarray, span: np.ndarray, mean: float, std: float) -> None:
    r"""Fold :math:`u = (x - lo) / span` into the first ``Linear`` and :math:`y = \sigma z + \mu`
    into the last ``Conv1d`` of ``model``, in place (exact)."""
    import torch
    from torch import nn

    first = next(m for m in model if isinstance(m, nn.Linear))
    last = [m for m in model if isinstance(m, nn.Conv1d)][-1]
    with torch.no_grad():
        sp = torch.as_tensor(span, dtype=first.weight.dtype)
        lo_t = torch.as_tensor(lo, dtype=first.weight.dtype)
        first.weight.div_(sp)
        first.bias.sub_(first.weight @ lo_t)
        last.weight.mul_(std)
        last.bias.mul_(std).add_(mean)


def train_decoder(
    X: np.ndarray,
    Y: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    arch: Decoder,
    epochs: int,
    lr: float = 2e-3,
    batch_size: int = 128,
    seed: int = 0,
    name: str = "decoder",
    progress: bool = True,
    threads: int | None = 1,
):
    """Train ``arch`` on designs ``X`` (in the simulator's units) and spectra ``Y``; returns the
    trained module in original units (normalisation folded, eval mode) and the training history
    on the normalised scale; torch runs on ``threads`` threads (as
    :func:`~nsmlib.surrogates.training.fit`)."""
    from nsmlib.surrogates.training import fit

    lo, span = np.asarray(lower, float), np.asarray(upper, float) - np.asarray(lower, float)
    mean, std = float(Y.mean()), float(Y.std()) + 1e-12
    if arch.length() != Y.shape[1]:
        raise ValueError(f"the decoder makes {arch.length()} outputs, the data has {Y.shape[1]}")
    model = decoder_module(X.shape[1], arch, seed)
    history, _ = fit(
        model, (X - lo) / span, (Y - mean) / std, epochs, lr, batch_size=batch_size, seed=seed,
        name=name, progress=progress, min_batch=2, threads=threads,
    )  # fmt: skip
    model.eval()
    fold_scaling(model, lo, span, mean, std)
    return model, history, std


def read_module(model, n_in: int, name: str, path=None) -> NetworkDefinition:
    """Write ``model`` as ONNX (to ``path`` if given) and read it back: the shipped network."""
    from nsmlib.io.export import module_to_onnx
    from nsmlib.io.onnx_graph import read_onnx

    proto = module_to_onnx(model, n_in, path)
    return read_onnx(proto, name=name)
