"""Shipped surrogates, loaded by name: ``nsmlib.surrogates.load("demo-peaks-2")``.

Each surrogate is three files in ``data/``: ``<name>.pt`` (a state dict of Linear layers),
``<name>.onnx`` (the same network as Gemm/Relu nodes) and ``<name>.json`` (metadata: domain,
input names and ranges, output axis, errors against its generator, seed, recipe).  A
convolutional surrogate (``metasurface-8cyl``) ships only its ``.onnx``, whose ``Conv`` and
``ConvTranspose`` nodes hold the kernels (a dense state dict would hold their matrices).

The registry lists whatever ``data/`` holds, so a new surrogate appears in every picker without
code changes.  Rebuild them with ``python -m nsmlib.surrogates.build`` (deterministic given the
seeds); the build's comparison of training variants is in ``nsmlib/surrogates/REPORT.md``.
"""

from __future__ import annotations

from nsmlib.shipped import DATA, Surrogate, catalogue, load, names

__all__ = ["DATA", "Surrogate", "catalogue", "load", "names"]
