"""An inversion result as plain data: one JSON object, and CSV tables of design, prediction, trace.

:func:`result_json` writes everything of :meth:`~nsmlib.result.InversionResult.to_dict` plus what
a reader of the file alone needs: the target, the residual :math:`F(x) - t`, the design by input
name, the output axis, the surrogate's name and the nsmlib version.  Non-finite numbers become
``null`` (strict JSON, which ``json.loads`` of any language reads back).

:func:`result_csv` gives three tables (header row first, floats written to round-trip):

* ``design``: ``input,value[,lower,upper]``;
* ``prediction``: ``axis,target,prediction,residual``;
* ``trace``: ``time,incumbent,bound,gap,source``.

A result of several targets (``x`` of shape ``(m, n)``) adds a leading ``row`` column to the
design and prediction tables, and its JSON ``design`` maps each name to a list of ``m`` values.
A missing value (no design found, no incumbent yet) is an empty CSV field.

Examples
--------
>>> from nsmlib import invert, surrogates
>>> from nsmlib.report import result_csv, result_json
>>> s = surrogates.load("demo-peaks-2")
>>> t = s.network.forward([0.3, 0.7])
>>> res = invert(s.network, t, s.lower, s.upper)  # doctest: +SKIP
>>> text = result_json(res, t, surrogate=s)  # doctest: +SKIP
>>> tables = result_csv(res, t, input_names=s.input_names)  # doctest: +SKIP
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from nsmlib.errors import DimensionError

__all__ = ["result_csv", "result_json"]


# --------------------------------------------------------------------------------------------
# shared with nsmlib.report.html_report
# --------------------------------------------------------------------------------------------


def clean(value: Any) -> Any:
    """``value`` with every non-finite float as ``None`` and numpy scalars/arrays as Python."""
    if isinstance(value, Mapping):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return clean(value.tolist())
    if isinstance(value, list | tuple):
        return [clean(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        f = float(value)
        return f if np.isfinite(f) else None
    return value


def rows(v: Any) -> np.ndarray | None:
    """``v`` as a float matrix of one row per target (``None`` stays ``None``)."""
    if v is None:
        return None
    return np.atleast_2d(np.asarray(v, dtype=np.float64))


def surrogate_of(surrogate: Any) -> tuple[str | None, Any]:
    """``(name, Surrogate or None)`` of a :class:`~nsmlib.surrogates.Surrogate` or a name (a
    shipped surrogate's name gives that surrogate: its names, axis, box and units)."""
    if surrogate is None:
        return None, None
    if isinstance(surrogate, str):
        from nsmlib import surrogates

        return surrogate, surrogates.load(surrogate) if surrogate in surrogates.names() else None
    return str(getattr(surrogate, "name", surrogate)), surrogate


def context(
    result: Any,
    target: Any,
    input_names: Sequence[str] | None,
    output_axis: Any,
    surrogate: Any = None,
    network: Any = None,
) -> dict[str, Any]:
    """What every export reads: target, design, prediction and residual as row matrices, the
    input names and the output axis (filled from ``surrogate`` where not given)."""
    name, sur = surrogate_of(surrogate)
    if sur is not None:
        input_names = sur.input_names if input_names is None else input_names
        output_axis = sur.output_axis if output_axis is None else output_axis
    t = rows(target if target is not None else getattr(result, "target", None))
    x = rows(result.x)
    if x is not None and network is not None:
        p = rows(network.forward(x))
    else:
        p = rows(result.prediction) if x is not None else None
    n_in = x.shape[1] if x is not None else (len(input_names) if input_names is not None else 0)
    names = [f"x{i}" for i in range(n_in)] if input_names is None else [str(s) for s in input_names]
    if x is not None and len(names) != x.shape[1]:
        raise DimensionError(f"{len(names)} input names for {x.shape[1]} inputs")
    n_out = next((a.shape[1] for a in (p, t) if a is not None), 0)
    axis = np.arange(n_out, dtype=float) if output_axis is None else np.ravel(output_axis)
    if p is not None and t is not None and p.shape[0] != t.shape[0] and t.shape[0] == 1:
        t = np.repeat(t, p.shape[0], axis=0)
    res = p - t if p is not None and t is not None and p.shape == t.shape else None
    return {
        "target": t,
        "x": x,
        "prediction": p,
        "residual": res,
        "names": names,
        "axis": np.asarray(axis, dtype=float),
        "surrogate": name,
        "surrogate_object": sur,
        "several": max((a.shape[0] for a in (x, t) if a is not None), default=1) > 1,
    }


def box_vector(v: Any, n: int) -> np.ndarray | None:
    """A box bound (a number or one value per input) as ``n`` floats; ``None`` stays ``None``."""
    if v is None:
        return None
    a = np.ravel(np.asarray(v, dtype=np.float64))
    return np.broadcast_to(a, (n,)).copy() if a.size == 1 else a


def version() -> str:
    from nsmlib import __version__

    return __version__


# --------------------------------------------------------------------------------------------
# JSON
# --------------------------------------------------------------------------------------------


def _flat(a: np.ndarray | None, several: bool) -> Any:
    if a is None:
        return None
    return a.tolist() if several else a[0].tolist()


def result_json(
    result: Any,
    target: Any,
    *,
    input_names: Sequence[str] | None = None,
    output_axis: Any = None,
    surrogate: Any = None,
    extra: Mapping[str, Any] | None = None,
) -> str:
    """One JSON object describing ``result``: certificate, design, prediction, trace.

    Parameters
    ----------
    result
        An :class:`~nsmlib.result.InversionResult`.
    target
        The target :math:`t` (``None``: the result's own ``target``).
    input_names
        Names of the inputs (``x0, x1, ...`` by default, or the surrogate's).
    output_axis
        x values of the outputs (``0..K-1`` by default, or the surrogate's).
    surrogate
        A :class:`~nsmlib.surrogates.Surrogate` (its name, names and axis) or just a name.
    extra
        More top-level keys (they override the ones above).

    Returns
    -------
    str
        Keys of :meth:`~nsmlib.result.InversionResult.to_dict` (``status``, ``objective``,
        ``bound``, ``gap``, ``x``, ``prediction``, ``timings``, ``unstable``, ``binaries``,
        ``method``, ``bounds_method``, ...) plus ``certified``, ``target``, ``residual``,
        ``design`` (``{name: value}``), ``output_axis``, ``surrogate``, ``nsmlib_version``, and
        ``trace`` as ``{time, seconds, incumbent, bound, gap, source, nodes}`` entries.
        Strict JSON: NaN and infinities are ``null``.
    """
    c = context(result, target, input_names, output_axis, surrogate)
    out = result.to_dict()
    several = c["several"]
    x = c["x"]
    if x is None:
        design = None
    elif several:
        design = {n: x[:, i].tolist() for i, n in enumerate(c["names"])}
    else:
        design = {n: float(x[0, i]) for i, n in enumerate(c["names"])}
    out.update(
        certified=bool(result.certified),
        target=_flat(c["target"], several),
        residual=_flat(c["residual"], several),
        input_names=c["names"],
        design=design,
        output_axis=c["axis"].tolist(),
        surrogate=c["surrogate"],
        nsmlib_version=version(),
        trace=[{"time": float(p.seconds), **p.as_dict()} for p in result.trace],
    )
    if extra:
        out.update(extra)
    return json.dumps(clean(out), allow_nan=False)


# --------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------


def exact_number(v: Any) -> str:
    """A float as the shortest text that reads back exactly; empty when missing or non-finite."""
    if v is None:
        return ""
    f = float(v)
    return repr(f) if np.isfinite(f) else ""


def csv_table(header: list[str], body: list[list[Any]]) -> str:
    """A CSV table, one line per row: the ``header`` row, then the rows of ``body``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(body)
    return buf.getvalue()


def result_csv(
    result: Any,
    target: Any,
    *,
    input_names: Sequence[str] | None = None,
    output_axis: Any = None,
    lower: Any = None,
    upper: Any = None,
) -> dict[str, str]:
    """The design, the prediction and the trace of ``result`` as CSV texts.

    Parameters
    ----------
    result, target, input_names, output_axis
        See :func:`result_json`.
    lower, upper
        The design box (numbers or one value per input): adds ``lower`` and ``upper`` columns
        to the design table.

    Returns
    -------
    dict
        ``{"design": "input,value[,lower,upper]\\n...", "prediction":
        "axis,target,prediction,residual\\n...", "trace":
        "time,incumbent,bound,gap,source\\n..."}``; with several targets the design and
        prediction tables start with a ``row`` column.
    """
    c = context(result, target, input_names, output_axis)
    names, several = c["names"], c["several"]
    lo, hi = box_vector(lower, len(names)), box_vector(upper, len(names))
    box = lo is not None and hi is not None
    lead = ["row"] if several else []

    x = c["x"]
    m = x.shape[0] if x is not None else max(1, 0 if c["target"] is None else len(c["target"]))
    design = []
    for r in range(m):
        for i, n in enumerate(names):
            row = [r] if several else []
            row += [n, exact_number(None if x is None else x[r, i])]
            design.append(row + ([exact_number(lo[i]), exact_number(hi[i])] if box else []))
    header = [*lead, "input", "value", *(["lower", "upper"] if box else [])]

    t, p, res = c["target"], c["prediction"], c["residual"]
    pred = []
    m_out = max((a.shape[0] for a in (t, p) if a is not None), default=0)
    for r in range(m_out):
        for k, a in enumerate(c["axis"]):
            row = [r] if several else []
            row.append(exact_number(a))
            for mat in (t, p, res):
                row.append(exact_number(mat[r, k]) if mat is not None and r < len(mat) else "")
            pred.append(row)

    trace = [
        [
            exact_number(pt.seconds),
            exact_number(pt.incumbent),
            exact_number(pt.bound),
            exact_number(pt.gap),
            pt.source,
        ]
        for pt in result.trace
    ]
    return {
        "design": csv_table(header, design),
        "prediction": csv_table([*lead, "axis", "target", "prediction", "residual"], pred),
        "trace": csv_table(["time", "incumbent", "bound", "gap", "source"], trace),
    }
