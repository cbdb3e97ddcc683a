"""Targets of an inverse problem: one row per target, one entry per network output."""

from __future__ import annotations

import numpy as np

from nsmlib import validate
from nsmlib.errors import DimensionError, InputError


def check_targets(network, target) -> np.ndarray:
    """Targets as a ``(k, outputs)`` float64 array.

    Raises
    ------
    DimensionError
        When ``target`` is not a vector or a matrix, or its width is not the network's output
        count.
    InputError
        When it holds NaN or infinite values, or one of magnitude above
        :data:`nsmlib.validate.VALUE_MAX`.
    """
    t = np.asarray(target, dtype=np.float64)
    if t.ndim > 2:
        raise DimensionError(f"targets must be a vector or a matrix, got shape {t.shape}")
    t2 = np.atleast_2d(t)
    if t2.shape[1] != network.output_size:
        raise DimensionError(
            f"target has {t2.shape[1]} entries but the network has {network.output_size} outputs"
        )
    if not np.all(np.isfinite(t2)):
        raise InputError("the target holds NaN or infinite values")
    validate.magnitude(t2, "target")  # |t| <= validate.VALUE_MAX
    return t2
