r"""Plotly figures of robustness certificates (:mod:`nsmlib.robustness`): what notebook 07 draws.

* :func:`nominal_vs_worst`: nominal error against the certified worst case under perturbation;
* :func:`robustness_curves`: the certified worst case as a function of the tolerance
  :math:`\epsilon`;
* :func:`perturbation_samples`: the deviations of sampled perturbations, below their certified
  bound;
* :func:`robust_bubbles`: the paper's Fig. 7, one bubble per candidate design at its nominal
  error, its area the certified growth of the error within :math:`\epsilon`.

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
from dataclasses import dataclass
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

__all__ = ["nominal_vs_worst", "perturbation_samples", "robust_bubbles", "robustness_curves"]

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


CERTIFIED = "certified"
"""Trace of :func:`robust_bubbles`: designs whose worst case is certified (status ``optimal``)."""
UNCERTIFIED = "not certified"
"""Trace of :func:`robust_bubbles`: a finite bound, not certified (time limit, stopped)."""
WAITING = "waiting"
"""Trace of :func:`robust_bubbles`: no bound yet (or none within the time limit)."""
SELECTED = "selected"
"""Trace of :func:`robust_bubbles`: the outline of the selected design."""
SIZE_KEY = "size key"
"""Trace of :func:`robust_bubbles`: reference bubbles of known deviation, at the right."""
BUBBLE_TRACES = (CERTIFIED, UNCERTIFIED, WAITING, SELECTED, SIZE_KEY)
"""The traces of :func:`robust_bubbles`, always all of them and in this order."""
UNCERTIFIED_COLOUR = "#ff7f0e"
WAITING_COLOUR = "#8c8c8c"
MAX_BUBBLE_PX = 56
"""Diameter in pixels of the bubble of the largest deviation."""
MIN_BUBBLE_PX = 5
"""Smallest bubble radius in pixels (a deviation near zero stays visible)."""


def _deviation(row: Mapping[str, Any]) -> float | None:
    """``bound - objective`` of a row with a finite bound (clipped at 0), else ``None``."""
    bound = finite_or_none(row.get("bound"))
    if bound is None:
        return None
    return max(bound - float(row["objective"]), 0.0)


def _bubble_text(row: Mapping[str, Any], place: int, n: int) -> str:
    def num(key: str) -> str:
        v = finite_or_none(row.get(key))
        return "–" if v is None else f"{v:.5g}"

    lines = [f"<b>design {row.get('index', place - 1)}</b> (place {place} of {n} by nominal)"]
    lines.append(f"nominal ‖F(x) − t‖₁ {float(row['objective']):.5g}")
    status = row.get("status")
    if finite_or_none(row.get("bound")) is None:
        if status in (None, "waiting"):
            lines.append("waiting for its worst case")
        elif status == "stopped":
            lines.append("stopped before its worst case")
        else:
            lines.append(f"no finite bound ({str(status).replace('_', ' ')})")
            lines.append(f"worst attained {num('worst')}")
    else:
        dev = _deviation(row)
        gap = finite_or_none(row.get("gap"))
        lines += [
            f"worst attained {num('worst')}",
            f"certified bound {num('bound')} (growth ≤ {dev:.5g})",
            "gap " + ("–" if gap is None else f"{100.0 * gap:.2f} %"),
            str(status or "").replace("_", " "),
        ]
    seconds = finite_or_none(row.get("seconds"))
    extra = [f"{seconds:.2f} s" if seconds is not None else "", str(row.get("method") or "")]
    extra = [e for e in extra if e]
    if extra:
        lines.append(" · ".join(extra))
    return "<br>".join(lines)


def _nice(v: float) -> float:
    """``v`` rounded down to 1, 2 or 5 times a power of ten."""
    if not v > 0:
        return 0.0
    p = 10.0 ** np.floor(np.log10(v))
    return float(max(m for m in (1.0, 2.0, 5.0) if m * p <= v * (1 + 1e-12)) * p)


def robust_bubbles(
    rows: Sequence[Mapping[str, Any]],
    eps: float,
    title: str = "",
    selected: int | None = None,
    *,
    height: int = 460,
    width: int | None = None,
) -> go.Figure:
    r"""The paper's Fig. 7: candidate designs at their nominal error, sized by robustness.

    One bubble per design: at ``x`` its place when the designs are sorted by nominal error
    (``1 .. N``), at ``y`` its nominal error :math:`\|F(\hat x) - t\|_1`, its **area**
    proportional to the certified deviation ``bound - objective``: the most the error can grow
    when every input moves by up to :math:`\epsilon`
    (:math:`W_\epsilon(\hat x) - \|F(\hat x) - t\|_1`, eq. 9).  Small bubbles are robust
    designs.  A size key at the right shows three reference deviations on the same scale.

    Parameters
    ----------
    rows
        Mappings as :func:`nsmlib.robustness.rank_designs` returns them: ``objective`` (the
        nominal error, required), ``index`` (names the design; default its position in
        ``rows``), ``worst`` (the worst case attained), ``bound`` (no perturbation exceeds it),
        ``gap``, ``status`` (``optimal`` = certified), and optionally ``seconds`` and
        ``method``.  A row without a finite ``bound`` (its worst case not computed yet, or no
        bound within the time limit) is drawn as a small hollow marker; its ``status`` may be
        ``"waiting"`` or ``"stopped"``.  May be empty (every trace empty).
    eps
        The tolerance :math:`\epsilon` of the worst cases, for the title.
    title
        The title; empty: one naming ``eps``.
    selected
        The ``index`` of a row to outline (``None``: none).
    height, width
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        The traces :data:`BUBBLE_TRACES` in order, always all of them: ``certified`` (green
        bubbles), ``not certified`` (orange bubbles: finite bound, gap open), ``waiting``
        (hollow markers), ``selected`` (a ring around the selected bubble) and ``size key``
        (reference bubbles on a small axis of their own).  Bubble traces use
        ``marker.sizemode = "area"`` with one shared ``sizeref``; ``marker.size`` is the
        deviation itself; ``customdata`` holds each point's row ``index``, ``text`` its hover.

    Raises
    ------
    InputError
        For a row without ``objective``, a non-positive ``eps`` or an unknown ``selected``.
    """
    e = _checked_bubble_input(rows, eps, selected)
    b = _Bubbles.of(rows)
    fig = new_figure(
        title=heading(
            title or f"robust designs (eps = {e:g}): bubble area = certified growth of the error"
        ),
        xaxis_title="design, by nominal error",
        yaxis_title="nominal L1 error ‖F(x) − t‖₁",
        height=height,
        width=width,
        legend={"orientation": "h", "yanchor": "top", "y": -0.16, "x": 0.0,
                "itemsizing": "constant"},
        margin={"l": 60, "r": 15, "t": 50, "b": 100},
        hovermode="closest",
    )  # fmt: skip
    _add_design_bubbles(fig, b)
    _add_selected_ring(fig, b, selected)
    _add_size_key(fig, b)
    _bubble_axes(fig, b)
    return fig


def _checked_bubble_input(
    rows: Sequence[Mapping[str, Any]], eps: float, selected: int | None
) -> float:
    """``eps`` as a float, after :func:`robust_bubbles`'s checks of its input
    (:class:`InputError` for a non-positive ``eps``, a row without ``objective`` or an unknown
    ``selected``)."""
    e = finite_or_none(eps)
    if e is None or e <= 0:
        raise InputError(f"eps must be a positive number, got {eps!r}")
    if any("objective" not in r for r in rows):
        raise InputError("every row needs its nominal 'objective'")
    ids = [int(r.get("index", i)) for i, r in enumerate(rows)]
    if selected is not None and int(selected) not in ids:
        raise InputError(f"no row with index {selected!r}; the rows have {sorted(ids)}")
    return e


@dataclass
class _Bubbles:
    """The rows of :func:`robust_bubbles` placed and sized: ``ids`` names each row, ``order``
    sorts them by nominal error, ``place`` is each row's place (from 1), ``devs`` its certified
    deviation (``None`` without a finite bound), ``dmax`` the largest; bubble areas share
    ``sizeref``, and ``floor`` stands for a deviation of 0 (plotly hides a size of exactly 0)."""

    rows: Sequence[Mapping[str, Any]]
    ids: list[int]
    order: list[int]
    place: dict[int, int]
    devs: dict[int, float | None]
    dmax: float
    sizeref: float
    floor: float

    @classmethod
    def of(cls, rows: Sequence[Mapping[str, Any]]) -> _Bubbles:
        ids = [int(r.get("index", i)) for i, r in enumerate(rows)]
        n = len(rows)
        order = sorted(range(n), key=lambda i: (float(rows[i]["objective"]), ids[i]))
        place = {i: p + 1 for p, i in enumerate(order)}
        devs = {i: _deviation(rows[i]) for i in range(n)}
        known = [d for d in devs.values() if d is not None]
        dmax = max(known, default=0.0)
        scale = dmax if dmax > 0 else 1.0
        sizeref = 2.0 * scale / MAX_BUBBLE_PX**2
        floor = 1e-9 * scale  # plotly hides a size of exactly 0; sizemin then shows it
        return cls(rows, ids, order, place, devs, dmax, sizeref, floor)

    @property
    def n(self) -> int:
        return len(self.rows)

    @property
    def bubble(self) -> dict:
        """The marker settings every bubble shares."""
        return {"sizemode": "area", "sizeref": self.sizeref, "sizemin": MIN_BUBBLE_PX}

    def group(self, ids_in: list[int]) -> dict:
        """``x``, ``y``, ``customdata`` and ``text`` of a trace of the rows ``ids_in``."""
        rows, place = self.rows, self.place
        return {
            "x": [place[i] for i in ids_in],
            "y": [float(rows[i]["objective"]) for i in ids_in],
            "customdata": [self.ids[i] for i in ids_in],
            "text": [_bubble_text(rows[i], place[i], self.n) for i in ids_in],
        }


_BUBBLE_HOVER = "%{text}<extra></extra>"


def _add_design_bubbles(fig: go.Figure, b: _Bubbles) -> None:
    """The traces ``certified`` and ``not certified`` (bubbles) and ``waiting`` (hollow
    markers for the rows without a finite bound)."""
    drawn = [i for i in b.order if b.devs[i] is not None]
    certified = [i for i in drawn if b.rows[i].get("status") == "optimal"]
    uncertified = [i for i in drawn if b.rows[i].get("status") != "optimal"]
    waiting = [i for i in b.order if b.devs[i] is None]
    for name, members, colour in (
        (CERTIFIED, certified, CERTIFIED_COLOUR),
        (UNCERTIFIED, uncertified, UNCERTIFIED_COLOUR),
    ):
        fig.add_scatter(
            **b.group(members),
            mode="markers",
            name=name,
            hovertemplate=_BUBBLE_HOVER,
            marker={
                **b.bubble,
                "size": [max(b.devs[i], b.floor) for i in members],
                "color": colour,
                "opacity": 0.7,
                "line": {"color": "white", "width": 1},
            },
        )
    fig.add_scatter(
        **b.group(waiting),
        mode="markers",
        name=WAITING,
        hovertemplate=_BUBBLE_HOVER,
        marker={
            "symbol": "circle-open",
            "size": 12,
            "color": WAITING_COLOUR,
            "line": {"width": 2, "color": WAITING_COLOUR},
        },
    )


def _add_selected_ring(fig: go.Figure, b: _Bubbles, selected: int | None) -> None:
    """The trace ``selected``: a ring around the selected row's bubble (empty without one)."""
    sel = [i for i in range(b.n) if selected is not None and b.ids[i] == int(selected)]
    floor, devs = b.floor, b.devs
    ring_sizes = [1.8 * max(devs[i], floor) if devs[i] is not None else 2.0 * floor for i in sel]
    fig.add_scatter(
        **b.group(sel),
        mode="markers",
        name=SELECTED,
        hovertemplate=_BUBBLE_HOVER,
        marker={"symbol": "circle-open", "size": ring_sizes, "sizemode": "area",
                "sizeref": b.sizeref, "sizemin": MIN_BUBBLE_PX + 8, "color": "black",
                "line": {"width": 3, "color": "black"}},
    )  # fmt: skip


def _add_size_key(fig: go.Figure, b: _Bubbles) -> None:
    """The trace ``size key``: three reference deviations on an axis of their own (none when
    no deviation is positive)."""
    dmax = b.dmax
    key_values = [_nice(dmax), _nice(dmax) / 2.0, _nice(dmax) / 4.0] if dmax > 0 else []
    fig.add_scatter(
        x=[1.0] * len(key_values), y=[2.0, 1.0, 0.0][: len(key_values)],
        text=[f"{v:.3g}" for v in key_values], customdata=[-1] * len(key_values),
        mode="markers+text", textposition="middle right", name=SIZE_KEY, showlegend=False,
        hoverinfo="skip", hovertemplate=None, cliponaxis=False, xaxis="x2", yaxis="y2",
        marker={**b.bubble, "size": key_values, "color": "#cccccc", "line": {"color": "#888"}},
    )  # fmt: skip


def _bubble_axes(fig: go.Figure, b: _Bubbles) -> None:
    """The designs' axis (one tick per place), the size key's hidden axes and its caption."""
    n = b.n
    caption = "growth of the error<br>within eps (area)"
    if not b.dmax > 0:
        caption = "bubble area:<br>growth within eps"
    fig.update_layout(
        xaxis={"domain": [0.0, 0.84], "tickmode": "array", "tickvals": list(range(1, n + 1)),
               "range": [0.4, max(n, 1) + 0.6], "zeroline": False},
        xaxis2={"domain": [0.86, 1.0], "visible": False, "range": [0.0, 3.0], "fixedrange": True},
        yaxis2={"anchor": "x2", "domain": [0.1, 0.7], "visible": False, "range": [-0.8, 2.8],
                "fixedrange": True},
        annotations=[
            {"text": caption, "xref": "paper", "yref": "paper", "x": 1.0, "y": 0.78,
             "xanchor": "right", "yanchor": "bottom", "showarrow": False, "align": "right",
             "font": {"size": 11, "color": "#555"}}
        ],
    )  # fmt: skip
