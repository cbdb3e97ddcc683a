r"""Plotly figures of robustness certificates (:mod:`nsmlib.robustness`): what notebook 07 draws.

* :func:`nominal_vs_worst`: nominal error against the certified worst case under perturbation;
* :func:`robustness_curves`: the certified worst case as a function of the tolerance
  :math:`\epsilon`;
* :func:`perturbation_samples`: the deviations of sampled perturbations, below their certified
  bound.

Every builder returns a :class:`plotly.graph_objects.Figure` and refuses inconsistent input with
:class:`~nsmlib.errors.InputError` or :class:`~nsmlib.errors.DimensionError`.  Non-finite values
(a bound a solver did not reach) are left out of the markers.

Examples
--------
>>> from nsmlib.plots import robustness as rb
>>> rows = [{"index": 0, "objective": 0.05, "worst": 0.11, "bound": 0.12}]
>>> rb.nominal_vs_worst(rows, eps=0.02).show()  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go

from nsmlib.errors import InputError
from nsmlib.plots._style import (
    SAMPLED_COLOUR,
    as_vector,
    colour_at,
    finite_or_none,
    heading,
    labels_for,
    new_figure,
)

__all__ = ["nominal_vs_worst", "perturbation_samples", "robustness_curves"]

CERTIFIED_COLOUR = "#2ca02c"
"""The certified bound (no perturbation exceeds it)."""
ATTAINED_COLOUR = "#d62728"
"""The worst case a perturbed design attains."""
NOMINAL_COLOUR = "#1f77b4"
"""The nominal (unperturbed) error."""


def nominal_vs_worst(
    rows: Sequence[Mapping[str, Any]],
    labels: Sequence[str] | None = None,
    sampled_max: Sequence[float] | None = None,
    *,
    eps: float | None = None,
    title: str | None = None,
    height: int = 440,
) -> go.Figure:
    """Nominal error against the certified worst case under perturbation, one design each.

    Parameters
    ----------
    rows
        As returned by :func:`nsmlib.robustness.rank_designs`: mappings with ``objective`` (the
        nominal error), ``worst`` (the worst case attained by a perturbed design) and ``bound``
        (no perturbation exceeds it); ``index`` names the design unless ``labels`` is given.
        The certified interval ``[worst, bound]`` is drawn as an error bar.
    labels
        One label per row.
    sampled_max
        Per row, the largest deviation among sampled perturbations (must lie below ``bound``).
    eps
        The tolerance, for the title.
    title, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        A marker trace for the certified worst case (with its interval), one for the sampled
        maximum if given, and the diagonal ``worst = nominal``.
    """
    if not rows:
        raise InputError("nominal_vs_worst needs at least one design")
    names = (
        labels_for(labels, len(rows), "design")
        if labels is not None
        else [f"design {r.get('index', i)}" for i, r in enumerate(rows)]
    )
    nominal = np.array([float(r["objective"]) for r in rows])
    worst = np.array([float(r["worst"]) for r in rows])
    bound = np.array([float(r["bound"]) for r in rows])
    shown = np.where(np.isfinite(bound), bound, np.nan)
    status = [str(r.get("status", "")) for r in rows]
    fig = new_figure(
        title=heading(
            title
            or "nominal error vs certified worst case"
            + (f" (eps = {eps:g})" if eps is not None else "")
        ),
        xaxis_title="nominal L1 error",
        yaxis_title="L1 error under perturbation",
        height=height,
    )
    fig.add_scatter(
        x=nominal,
        y=worst,
        mode="markers+text",
        name="worst case attained (certified interval up to the bound)",
        text=names,
        textposition="middle right",
        marker={"size": 12, "color": ATTAINED_COLOUR},
        error_y={
            "type": "data",
            "symmetric": False,
            "array": np.nan_to_num(shown - worst, nan=0.0),
            "arrayminus": np.zeros(len(rows)),
            "color": CERTIFIED_COLOUR,
            "thickness": 2,
            "width": 8,
        },
        customdata=np.column_stack([shown, np.array(status, dtype=object)]),
        hovertemplate="%{text}: nominal %{x:.4g}, worst %{y:.4g}, bound %{customdata[0]:.4g} "
        "(%{customdata[1]})<extra></extra>",
    )
    if sampled_max is not None:
        s = as_vector(sampled_max, "sampled_max", len(rows))
        fig.add_scatter(
            x=nominal,
            y=s,
            mode="markers",
            name="largest sampled perturbation",
            marker={"symbol": "diamond-open", "size": 11, "color": SAMPLED_COLOUR},
            hovertemplate="sampled max %{y:.4g}<extra></extra>",
        )
    top = np.nanmax(np.concatenate([shown, worst, nominal]))
    fig.add_scatter(
        x=[0.0, top],
        y=[0.0, top],
        mode="lines",
        name="worst = nominal",
        line={"color": "#bbbbbb", "dash": "dot"},
        hoverinfo="skip",
    )
    return fig


def robustness_curves(
    eps: Sequence[float],
    bounds: Mapping[str, Sequence[float]],
    attained: Mapping[str, Sequence[float]] | None = None,
    nominal: Mapping[str, float] | None = None,
    *,
    eps_name: str = "eps",
    title: str | None = None,
    height: int = 420,
) -> go.Figure:
    """Certified worst case against the tolerance, one line per design.

    Parameters
    ----------
    eps
        The tolerances.
    bounds
        Design label -> certified bound per tolerance (solid lines; non-finite values are gaps).
    attained
        Design label -> worst case attained per tolerance (dotted, same colour).
    nominal
        Design label -> nominal error, drawn at ``eps = 0``.
    eps_name, title, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        One solid line per design, and one dotted line per design in ``attained``.
    """
    e = as_vector(eps, "eps")
    if not bounds:
        raise InputError("robustness_curves needs at least one design")
    fig = new_figure(
        title=heading(
            title or "certified worst case vs tolerance (lines that cross: ranks change)"
        ),
        xaxis_title=eps_name,
        yaxis_title="worst-case L1 error",
        height=height,
    )
    for i, (name, vals) in enumerate(bounds.items()):
        colour = colour_at(i)
        v = as_vector(vals, f"bounds[{name!r}]", e.size)
        xs, ys = e, np.where(np.isfinite(v), v, np.nan)
        if nominal is not None and name in nominal:
            xs, ys = np.concatenate([[0.0], xs]), np.concatenate([[float(nominal[name])], ys])
        fig.add_scatter(
            x=xs,
            y=ys,
            mode="lines+markers",
            name=f"{name} · certified bound",
            legendgroup=str(name),
            line={"color": colour, "width": 2.5},
            hovertemplate=f"{name}: {eps_name} %{{x:.3g}}, bound %{{y:.4g}}<extra></extra>",
        )
        if attained is not None and name in attained:
            a = as_vector(attained[name], f"attained[{name!r}]", e.size)
            fig.add_scatter(
                x=e,
                y=a,
                mode="lines+markers",
                name=f"{name} · attained",
                legendgroup=str(name),
                line={"color": colour, "dash": "dot"},
                marker={"symbol": "circle-open"},
                hovertemplate=f"{name}: {eps_name} %{{x:.3g}}, attained %{{y:.4g}}<extra></extra>",
            )
    return fig


def perturbation_samples(
    samples: Mapping[str, Sequence[float]],
    bounds: Mapping[str, float],
    attained: Mapping[str, float] | None = None,
    nominal: Mapping[str, float] | None = None,
    *,
    title: str | None = None,
    height: int = 420,
) -> go.Figure:
    """The deviations of sampled perturbations per design, under their certified bound.

    Parameters
    ----------
    samples
        Design label -> L1 errors of sampled perturbed designs (a box plot each).
    bounds
        Design label -> certified bound (a green bar marker; none where not finite).
    attained
        Design label -> worst case the MILP attained (a red star).
    nominal
        Design label -> nominal error (a blue circle).
    title, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        One ``go.Box`` per design, then marker traces for bounds, attained and nominal values.
    """
    if not samples:
        raise InputError("perturbation_samples needs at least one design")
    missing = set(samples) - set(bounds)
    if missing:
        raise InputError(f"no bound for {sorted(missing)}")
    names = [str(k) for k in samples]
    fig = new_figure(
        title=heading(title or "sampled perturbations never exceed the certified bound"),
        yaxis_title="L1 error under perturbation",
        height=height,
        showlegend=True,
    )
    for name, vals in samples.items():
        fig.add_box(
            y=as_vector(vals, f"samples[{name!r}]"),
            name=str(name),
            marker_color="#9e9e9e",
            boxpoints=False,
            showlegend=False,
        )

    def markers(values: Mapping[str, float], label: str, style: dict) -> None:
        keys = [k for k in samples if k in values and finite_or_none(values[k]) is not None]
        if keys:
            fig.add_scatter(
                x=[str(k) for k in keys],
                y=[float(values[k]) for k in keys],
                mode="markers",
                name=label,
                marker=style,
                hovertemplate=f"{label}: %{{y:.5g}}<extra></extra>",
            )

    markers(
        bounds,
        "certified bound",
        {"symbol": "line-ew", "size": 30, "line": {"width": 4, "color": CERTIFIED_COLOUR}},
    )
    if attained is not None:
        markers(
            attained,
            "worst case attained",
            {"symbol": "star", "size": 13, "color": ATTAINED_COLOUR},
        )
    if nominal is not None:
        markers(nominal, "nominal", {"symbol": "circle", "size": 10, "color": NOMINAL_COLOUR})
    fig.update_xaxes(categoryorder="array", categoryarray=names)
    return fig
