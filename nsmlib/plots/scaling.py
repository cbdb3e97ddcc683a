"""Pictures of scalability (the paper's Fig. 8): time to certify and unstable ReLUs against the
depth or the width of a family of networks.

A family is a few networks that differ in one size (hidden layers, or neurons of the one hidden
layer), each inverted on the same targets by one or more methods with a time limit per solve.
The left panel draws, per method, the median over targets of the seconds to certify (a solve
that did not certify counts at the time limit) with the spread over targets (smallest to
largest) as error bars; the right panel the unstable ReLUs of every network on its whole design
box under each bound method (one count per network: the MILP's binaries).  Where solves stop at
the limit, the time panel is flat at the limit and says little: a middle panel then draws the
final relative gap (median and range, in %), which keeps growing with the size.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots._style import LEGEND_TOP, colour_at, heading, styled


def spread(seconds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median, smallest and largest value of each row of ``seconds`` ``(nets, targets)``."""
    a = np.asarray(seconds, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] == 0:
        raise DimensionError(f"seconds must be (nets, targets) with targets >= 1, got {a.shape}")
    return np.median(a, axis=1), a.min(axis=1), a.max(axis=1)


def scaling_figure(
    sizes: Sequence[float],
    seconds: Mapping[str, object],
    unstable: Mapping[str, Sequence[float]],
    *,
    certified: Mapping[str, object] | None = None,
    gaps: Mapping[str, object] | None = None,
    size_title: str = "hidden layers",
    time_limit: float | None = None,
    log_time: bool = True,
    title: str | None = None,
    height: int = 380,
) -> go.Figure:
    """Time to certify (median and spread over targets) and unstable ReLUs against size.

    Parameters
    ----------
    sizes
        One number per network of the family (its depth or width), in order.
    seconds
        ``{method: (nets, targets) array}``: wall seconds each solve took to certify; a solve
        that did not certify should hold the time limit (it is drawn there, as the paper does).
    unstable
        ``{bound method: one count per network}``: unstable ReLUs on the whole design box.
    certified
        ``{method: (nets, targets) booleans}``: how many targets each network certified (shown
        in the hover text and the legend).
    gaps
        ``{method: (nets, targets) array}``: each solve's final relative gap in ``[0, 1]``
        (0 where it certified); drawn in a middle panel, in %.
    size_title
        Title of both horizontal axes.
    time_limit
        Draw the per-solve limit as a dotted line.
    log_time
        Logarithmic seconds axis.

    Returns
    -------
    plotly.graph_objects.Figure
        Traces: one per method (``"<method>: time to certify"``), then one per method of
        ``gaps`` (``"<method>: final gap"``), then one per bound method
        (``"<bound>: unstable ReLUs"``), then ``time limit`` where given.

    Raises
    ------
    InputError
        If no method or no bound method is given.
    DimensionError
        If a method's array or a bound method's counts do not have one row per network.
    """
    x = np.asarray(sizes, dtype=np.float64).reshape(-1)
    if not seconds or not unstable:
        raise InputError("give at least one method's seconds and one bound method's counts")
    titles = ["seconds to certify (median, range over targets)", "unstable ReLUs on the design box"]
    if gaps:
        titles.insert(1, "final gap, % (median, range)")
    ucol = len(titles)
    fig = make_subplots(rows=1, cols=ucol, horizontal_spacing=0.12 if ucol == 2 else 0.08,
                        subplot_titles=titles)  # fmt: skip
    _add_time_traces(fig, x, seconds, certified, size_title)
    _add_gap_traces(fig, x, gaps or {}, list(seconds), size_title)
    _add_unstable_traces(fig, x, unstable, len(seconds), ucol)
    if time_limit is not None:
        fig.add_scatter(
            x=[x.min(), x.max()], y=[time_limit, time_limit], mode="lines", name="time limit",
            line={"dash": "dot", "color": "gray"}, row=1, col=1,
        )  # fmt: skip
    fig.update_xaxes(title_text=size_title, tickvals=list(x))
    fig.update_yaxes(title_text="seconds", type="log" if log_time else None, row=1, col=1)
    if gaps:
        fig.update_yaxes(title_text="gap %", range=[0, 105], row=1, col=2)
    fig.update_yaxes(title_text="unstable ReLUs", rangemode="tozero", row=1, col=ucol)
    return styled(fig, title=heading(title), height=height, legend=LEGEND_TOP,
                  margin={"l": 60, "r": 15, "t": 90, "b": 45})  # fmt: skip


def _add_time_traces(
    fig: go.Figure,
    x: np.ndarray,
    seconds: Mapping[str, object],
    certified: Mapping[str, object] | None,
    size_title: str,
) -> None:
    """Left panel: per method, the median seconds to certify with the range over targets as
    error bars, and the number of targets certified in the hover."""
    for i, (method, secs) in enumerate(seconds.items()):
        med, lo, hi = spread(secs)
        if med.size != x.size:
            raise DimensionError(f"{method}: {med.size} rows of seconds for {x.size} networks")
        n_targets = np.asarray(secs).shape[1]
        if certified is not None and method in certified:
            done = np.asarray(certified[method], dtype=bool).reshape(med.size, -1).sum(axis=1)
        else:
            done = np.full(med.size, n_targets)
        fig.add_scatter(
            x=x, y=med, mode="lines+markers", name=f"{method}: time to certify",
            marker={"color": colour_at(i), "size": 8}, line={"color": colour_at(i)},
            error_y={"type": "data", "symmetric": False, "array": hi - med,
                     "arrayminus": med - lo, "color": colour_at(i)},
            customdata=np.stack([lo, hi, done], axis=1),
            hovertemplate=(f"{method}<br>{size_title} %{{x}}<br>median %{{y:.3g}} s<br>"
                           "range %{customdata[0]:.3g} to %{customdata[1]:.3g} s<br>"
                           f"certified %{{customdata[2]:.0f}} of {n_targets}<extra></extra>"),
            row=1, col=1,
        )  # fmt: skip


def _add_gap_traces(
    fig: go.Figure,
    x: np.ndarray,
    gaps: Mapping[str, object],
    methods: list[str],
    size_title: str,
) -> None:
    """Middle panel: per method of ``gaps``, the median final gap in % with its range, in the
    colour of the same method's times (``methods``, the methods of the left panel)."""
    for i, (method, gap) in enumerate(gaps.items()):
        med, lo, hi = (100 * v for v in spread(np.clip(np.asarray(gap, dtype=float), 0, 1)))
        if med.size != x.size:
            raise DimensionError(f"{method}: {med.size} rows of gaps for {x.size} networks")
        fig.add_scatter(
            x=x, y=med, mode="lines+markers", name=f"{method}: final gap",
            marker={"color": colour_at(methods.index(method) if method in methods else i),
                    "size": 8, "symbol": "diamond"},
            line={"color": colour_at(methods.index(method) if method in methods else i),
                  "dash": "dot"},
            error_y={"type": "data", "symmetric": False, "array": hi - med,
                     "arrayminus": med - lo},
            hovertemplate=f"{method}<br>{size_title} %{{x}}<br>median gap %{{y:.3g}} %"
            "<extra></extra>",
            row=1, col=2,
        )  # fmt: skip


def _add_unstable_traces(
    fig: go.Figure, x: np.ndarray, unstable: Mapping[str, Sequence[float]], first: int, ucol: int
) -> None:
    """Right panel (column ``ucol``): per bound method, the unstable ReLUs of every network,
    coloured from the ``first`` colour on."""
    for k, (name, counts) in enumerate(unstable.items()):
        c = np.asarray(counts, dtype=np.float64).reshape(-1)
        if c.size != x.size:
            raise DimensionError(f"{name}: {c.size} counts for {x.size} networks")
        fig.add_scatter(
            x=x, y=c, mode="lines+markers", name=f"{name}: unstable ReLUs",
            marker={"symbol": "square", "color": colour_at(first + k)},
            line={"dash": "dash", "color": colour_at(first + k)}, row=1, col=ucol,
        )  # fmt: skip
