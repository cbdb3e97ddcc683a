"""The numbers Ansari, Seidel and Babaei state in "Mixed Integer Neural Inverse Design" (ACM TOG
2022) (:data:`PAPER`, in :mod:`nsmlib.course.stated`), and a table that sets ours beside them
so that a student cannot misread it.

Only what the paper states is written down; where a figure is plotted but its value is not
stated in the text, the entry has ``value=None`` and says so, rather than a number read off a
plot.  The paper's exact solves ran on Gurobi with up to 30 cores, its robustness bound
precomputation on a 256-core cluster; ours run HiGHS or nsmlib's branch-and-bound on the
machine that executes the notebook (:func:`this_machine`).

Every number, the paper's and ours, says what it is (:data:`STATUSES`): a *certified* result,
a solve *stopped* at its limit with a gap, a *heuristic* answer without a certificate, a
*measured* quantity that is not a solve, or a *setting*.  The paper's side follows how the
paper describes its runs (Gurobi solved to optimality, except the hybrid runs of section 4.4,
stopped with a gap, and the gradient baselines, which certify nothing); ours says so through
:class:`Ours`::

    beside("selection", {"seconds": Ours.of(result), "library": Ours.setting(44)})

:func:`beside` draws a bar (:meth:`Beside.figure`) only where both numbers measure the same
thing: the same unit (seconds, minutes and hours convert to one another), and both certified,
or ours explicitly marked ``comparable=True``.  Every other number stays in the table, whose
last column says why it has no bar.  One axis has one unit, with its title, and the legend and
the table name the hardware of each side.
"""

from __future__ import annotations

import html
import math
import os
import platform
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace

from nsmlib.course.stated import (  # the paper's side
    CERTIFIED,
    HEURISTIC,
    MEASURED,
    PAPER,
    SETTING,
    STATUSES,
    STOPPED,
    PaperExperiment,
    PaperNumber,
)

TIME_UNITS = {"ms": 1e-3, "s": 1.0, "min": 60.0, "h": 3600.0}
"""Units of time, in seconds: a time in any of them converts to any other."""


def this_machine() -> str:
    """A line saying where our numbers ran: cores and processor of this machine."""
    cpu = platform.processor() or platform.machine() or "unknown processor"
    return f"this machine: {os.cpu_count()} cores ({cpu}), HiGHS or nsmlib's branch-and-bound"


def _is_number(v: object) -> bool:
    try:
        return not isinstance(v, bool | str) and math.isfinite(float(v))  # numpy scalars too
    except (TypeError, ValueError):
        return False


def _pct(gap: float | None) -> str:
    if gap is None:
        return ""
    g = float(gap)
    return f"gap {100 * g:.3g} %" if math.isfinite(g) else "no bound yet"


@dataclass(frozen=True)
class Ours:
    """One of our numbers, with what it is.

    Build it with a constructor that says so: :meth:`certified`, :meth:`stopped`,
    :meth:`heuristic`, :meth:`measured`, :meth:`setting`, or :meth:`of` (from solve results,
    which know whether they certified).  A plain number or text passed to :func:`beside` is an
    ``Ours`` with no status: it shows "not stated" and gets no bar.

    Attributes
    ----------
    value
        A number, a text (``"3 of 4"``) or ``None`` (not measured).
    status
        One of :data:`STATUSES`.
    unit
        Our unit where it is not the paper's (``"min"``, ``"L1, our simulator"``); ``None``:
        the paper's.  Times convert (:data:`TIME_UNITS`); other units must match for a bar.
    gap
        Where ``stopped``: the relative gap it stopped at (``1.0`` is 100 %).
    detail
        A few words on how it was obtained (``"3 of 4 certified"``, ``"median of 4"``).
    comparable
        Draw a bar although the two are not both certified: the notebook vouches that they
        measure the same thing (e.g. both sides' gradient descent times).
    """

    value: object = None
    status: str = ""
    unit: str | None = None
    gap: float | None = None
    detail: str = ""
    comparable: bool = False

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status {self.status!r} is not one of {STATUSES}")

    @classmethod
    def certified(cls, value, unit: str | None = None, detail: str = "") -> Ours:
        """The time or value of a solve that proved its optimum (or a bound that is proven)."""
        return cls(value, CERTIFIED, unit, None, detail)

    @classmethod
    def stopped(cls, value, gap: float | None = None, unit: str | None = None,
                detail: str = "") -> Ours:  # fmt: skip
        """A solve that stopped at its limit with a gap: its time is the limit."""
        return cls(value, STOPPED, unit, gap, detail)

    @classmethod
    def heuristic(cls, value, unit: str | None = None, detail: str = "",
                  comparable: bool = False) -> Ours:  # fmt: skip
        """An answer with no certificate at all (rounding, gradient descent, a GA)."""
        return cls(value, HEURISTIC, unit, None, detail, comparable)

    @classmethod
    def measured(cls, value, unit: str | None = None, detail: str = "",
                 comparable: bool = False) -> Ours:  # fmt: skip
        """A measurement that is not a solve (a bound precomputation's time, an RMSE)."""
        return cls(value, MEASURED, unit, None, detail, comparable)

    @classmethod
    def setting(cls, value, unit: str | None = None, detail: str = "") -> Ours:
        """A chosen size (levels of the ramp, targets, inks): never drawn as a result."""
        return cls(value, SETTING, unit, None, detail)

    @classmethod
    def of(cls, results, what: str = "seconds", how: str = "median",
           unit: str | None = None) -> Ours:  # fmt: skip
        """A number of one solve result, or of several: certified when every one certified,
        else stopped at the largest gap, saying how many certified.

        ``what`` is the attribute (``"seconds"``, in ``unit``, ``"s"`` by default; or
        ``"objective"``, in ``unit``, the paper's by default), ``how`` the statistic over
        several (``median``, ``mean``, ``max``, ``min`` or ``sum``).  A result is anything
        with that attribute and a ``status`` (``"optimal"`` is certified) and, where stopped,
        a ``gap``: an :class:`~nsmlib.result.InversionResult`, a
        :class:`~nsmlib.robustness.RobustnessResult`.
        """
        many = isinstance(results, Iterable) and not hasattr(results, what)
        rs = list(results) if many else [results]
        if not rs:
            return cls(None)
        if what == "seconds":
            unit = unit or "s"
        scale = TIME_UNITS[unit] if what == "seconds" else 1.0
        values = [float(getattr(r, what)) / scale for r in rs]
        stats = {"median": _median, "mean": lambda v: sum(v) / len(v), "max": max, "min": min,
                 "sum": sum}  # fmt: skip
        value = stats[how](values)
        done = [getattr(r, "status", "") == "optimal" for r in rs]
        detail = f"{how} of {len(rs)}, " if many else ""
        if all(done):
            return cls.certified(value, unit, detail + "all certified" if many else "")
        gaps = [float(r.gap) for r, d in zip(rs, done, strict=True) if not d and r.gap is not None]
        gap = max(gaps) if gaps else None
        count = f"{sum(done)} of {len(rs)} certified"
        return cls.stopped(value, gap, unit, detail + count if many else "")

    def derived(self, value, unit: str | None = None, detail: str | None = None) -> Ours:
        """Another number from the same solves, with their status (an extrapolation: the
        ramp's hours from the seconds per target)."""
        return replace(self, value=value, unit=unit if unit is not None else self.unit,
                       detail=self.detail if detail is None else detail)  # fmt: skip


def _median(v: list[float]) -> float:
    s = sorted(v)
    k = len(s) // 2
    return s[k] if len(s) % 2 else (s[k - 1] + s[k]) / 2


def _status_text(status: str, gap: float | None = None, detail: str = "", number=True) -> str:
    if not status and not number:  # a text, such as an architecture: nothing to certify
        return "—"
    text = {
        CERTIFIED: "yes",
        STOPPED: "no: stopped at its limit" + (f", {_pct(gap)}" if gap is not None else ""),
        HEURISTIC: "no: a heuristic, no certificate",
        MEASURED: "not a solve (a measurement)",
        SETTING: "a setting, not a result",
        "": "not stated",
    }[status]
    return f"{text} ({detail})" if detail else text


def _dimension(unit: str) -> str:
    return "time" if unit in TIME_UNITS else unit


def _convert(value: float, unit: str, to: str) -> float | None:
    """``value`` in ``unit`` expressed in ``to``; ``None`` where the units differ in kind."""
    if unit in TIME_UNITS and to in TIME_UNITS:
        return value * TIME_UNITS[unit] / TIME_UNITS[to]
    return value if unit == to else None


def _fmt(v: object) -> str:
    if v is None:
        return "—"
    if _is_number(v) and not isinstance(v, int):
        return f"{float(v):,.4g}"
    return str(v)


def _unit_name(unit: str) -> str:
    return unit or "a plain count"


def _no_bar(n: PaperNumber, o: Ours, unit: str) -> str:
    """Why ``n`` and ``o`` get no bar; ``""`` where they do."""
    if o.value is None:
        return "we did not measure it"
    if not _is_number(o.value):
        return "ours is not a number"
    if n.value is None:
        return "the paper states no number"
    if _convert(1.0, unit, n.unit) is None:
        return f"different units: the paper's in {_unit_name(n.unit)}, ours in {_unit_name(unit)}"
    if SETTING in (n.status, o.status):
        return "a setting, not a result"
    if o.comparable:
        return ""
    ours_why = {
        STOPPED: "ours stopped at its limit with a gap: its time is the limit, not a time to "
        "certify",
        HEURISTIC: "ours is a heuristic, not a certificate",
        MEASURED: "ours is a measurement not marked comparable",
        "": "ours does not say whether it is certified",
    }
    if o.status != CERTIFIED:
        return ours_why[o.status]
    paper_why = {
        STOPPED: "the paper's run stopped at its limit with a gap",
        HEURISTIC: "the paper's is a heuristic, not a certificate",
        MEASURED: "the paper's is a measurement, ours not marked comparable",
        "": "the paper does not say whether it is certified",
    }
    if n.status != CERTIFIED:
        return paper_why[n.status]
    return ""


@dataclass(frozen=True)
class Row:
    """One stated number of the paper beside ours.

    ``paper`` and ``ours`` are the texts shown, ``paper_certified`` and ``ours_certified`` the
    "certified?" column of each side, ``why`` is ``""`` where the pair has a bar and otherwise
    says why not; ``paper_value``, ``ours_value`` (in the paper's ``unit``) are the numbers
    drawn.
    """

    key: str
    quantity: str
    paper: str
    paper_certified: str
    ours: str
    ours_certified: str
    why: str
    paper_value: float | None = None
    ours_value: float | None = None
    unit: str = ""

    @property
    def bar(self) -> bool:
        return not self.why

    @property
    def figure_text(self) -> str:
        return "yes" if self.bar else f"no: {self.why}"


def _plain(text: str) -> str:
    """Text safe in plotly's HTML subset (which shows quotes as they are)."""
    return html.escape(text, quote=False)


_AXIS = {"time": "time", "%": "gap", "": "count"}


def _axis(dimension: str, values_s: list[float]) -> tuple[str, float]:
    """The unit of one axis and the factor from the rows' unit to it; its title."""
    if dimension == "time":
        unit = "h" if min(values_s) >= 3600 else "s"
        return unit, 1.0 / TIME_UNITS[unit]
    return dimension, 1.0


@dataclass(repr=False)
class Beside:
    """The paper's stated numbers of one experiment beside ours, as a table.

    ``rows`` holds one :class:`Row` per stated number; :attr:`pairs` the ones drawn.  In a
    notebook the object shows as an HTML table; :meth:`figure` draws the pairs, one axis per
    unit.
    """

    experiment: PaperExperiment
    rows: list[Row]
    ours_setting: str = ""
    note: str = ""

    @property
    def pairs(self) -> list[tuple[str, float, float, str]]:
        """``(quantity, paper value, our value in the paper's unit, unit)`` of each bar."""
        return [(r.quantity, r.paper_value, r.ours_value, r.unit) for r in self.rows if r.bar]

    RULE = (
        "A bar only where both sides measure the same thing: the same unit, and both "
        "certified (or ours marked comparable); the last column says why the others have none."
    )

    def _repr_html_(self) -> str:
        e = self.experiment
        esc = html.escape
        head = (
            f"<b>The paper beside us: {esc(e.title)}</b> ({esc(e.where)})<br>"
            f"<small>the paper: {esc(e.hardware)}"
            + (f"; network {esc(e.network)}" if e.network else "")
            + f"<br>ours: {esc(self.ours_setting)}</small>"
        )
        cols = (
            "quantity",
            f"the paper<br><small>{esc(e.hardware)}</small>",
            "certified?",
            f"ours<br><small>{esc(self.ours_setting)}</small>",
            "certified?",
            "in the figure?",
        )
        body = "".join(
            "<tr>"
            + "".join(
                f"<td>{esc(c)}</td>"
                for c in (
                    r.quantity,
                    r.paper,
                    r.paper_certified,
                    r.ours,
                    r.ours_certified,
                    r.figure_text,
                )  # fmt: skip
            )
            + "</tr>"
            for r in self.rows
        )
        note = f"<p><small>{esc(self.note)}</small></p>" if self.note else ""
        return (
            f"<div class='nsm-paper'>{head}<table><thead><tr>"
            + "".join(f"<th>{c}</th>" for c in cols)
            + f"</tr></thead><tbody>{body}</tbody></table>{note}"
            f"<p><small>{esc(self.RULE)}</small></p></div>"
        )

    def __str__(self) -> str:
        w = max(len(r.quantity) for r in self.rows)
        lines = [f"The paper beside us: {self.experiment.title} ({self.experiment.where})"]
        lines += [
            f"  {r.quantity:<{w}}  paper {r.paper:>16} (certified? {r.paper_certified})  "
            f"ours {r.ours} (certified? {r.ours_certified}); bar: {r.figure_text}"
            for r in self.rows
        ]
        lines.append(f"  the paper: {self.experiment.hardware}; ours: {self.ours_setting}")
        if self.note:
            lines.append(f"  {self.note}")
        return "\n".join(lines)

    __repr__ = __str__  # a plain-text frontend shows the table, not the dataclass

    def figure(self):
        """Bars of the pairs that measure the same thing, one axis per unit (with its title;
        times in one unit, log scale when they span 100 x or more), the hardware of each side
        in the legend, and the numbers without a bar listed under the chart with why."""
        import plotly.graph_objects as go
        from plotly.subplots import make_subplots

        e = self.experiment
        groups: dict[str, list[Row]] = {}
        for r in self.rows:
            if r.bar:
                groups.setdefault(_dimension(r.unit), []).append(r)
        left = [r for r in self.rows if not r.bar and r.why != "we did not measure it"]
        paper_name = f"the paper: {e.hardware}"
        ours_name = f"ours: {self.ours_setting}"
        k = max(len(groups), 1)
        fig = make_subplots(rows=k, cols=1, vertical_spacing=0.25 / k if k > 1 else 0.1)
        for i, (dim, rs) in enumerate(groups.items(), start=1):
            to_s = [_convert(v, r.unit, "s") if dim == "time" else v
                    for r in rs for v in (r.paper_value, r.ours_value)]  # fmt: skip
            unit, _ = _axis(dim, [v for v in to_s if v is not None])

            def conv(v, r, unit=unit):
                return _convert(v, r.unit, unit)

            names = [r.quantity for r in rs]
            for side, color, get, text in (
                (paper_name, "#888", lambda r: r.paper_value, lambda r: r.paper),
                (ours_name, "#1f77b4", lambda r: r.ours_value, lambda r: r.ours),
            ):
                fig.add_trace(
                    go.Bar(name=side, y=names, x=[conv(get(r), r) for r in rs], orientation="h",
                           marker_color=color, legendgroup=side, showlegend=i == 1,
                           hovertext=[text(r) for r in rs], hoverinfo="text+y"),
                    row=i, col=1,
                )  # fmt: skip
            values = [conv(v, r) for r in rs for v in (r.paper_value, r.ours_value)]
            positive = [v for v in values if v > 0]
            log = bool(positive) and max(positive) / min(positive) >= 100
            title = f"{_AXIS.get(dim, dim)} ({unit})" if unit else _AXIS.get(dim, dim)
            fig.update_xaxes(title_text=title, type="log" if log else "linear", row=i, col=1)
        if not groups:
            fig.update_xaxes(visible=False)
            fig.update_yaxes(visible=False)
        listed = "<br>".join(
            _plain(f"no bar for {r.quantity}: {r.why}") for r in left
        )  # fmt: skip
        if not groups:
            listed = "Nothing to draw: no pair of numbers measures the same thing.<br>" + listed
        if listed:
            fig.add_annotation(text=listed, xref="paper", yref="paper", x=0, y=0,
                               yshift=-60, yanchor="top", xanchor="left", showarrow=False,
                               align="left", font={"size": 11})  # fmt: skip
        fig.update_layout(
            barmode="group",
            title={
                "text": f"{e.title}<br><sup>the paper: {_plain(e.hardware)} | ours: "
                f"{_plain(self.ours_setting)}</sup>",
                "y": 0.99,
                "yanchor": "top",
            },
            height=(
                220
                + sum(90 + 50 * len(rs) for rs in groups.values())
                + 16 * len(left)
                + (0 if groups else 60)
            ),  # fmt: skip
            margin={"l": 10, "r": 10, "t": 140, "b": 80 + 16 * len(left)},
            legend={"orientation": "h", "y": 1.02, "yanchor": "bottom", "x": 0},
        )
        return fig


def beside(
    experiment: str,
    ours: Mapping[str, object],
    *,
    ours_setting: str | None = None,
    note: str = "",
) -> Beside:
    """The paper's stated numbers of ``experiment`` with ours next to them.

    Parameters
    ----------
    experiment
        A key of :data:`PAPER`.
    ours
        Our value per stated number's key: an :class:`Ours` that says what it is
        (``Ours.of(result)``, ``Ours.stopped(6.0, gap=1.0)``, ``Ours.heuristic(0.3)``, ...), or
        a plain number or text (its status then shows "not stated", and it gets no bar).
        Numbers the paper states that we did not measure show ``—``.  A key the paper does
        not state is an error (our extra figures belong in the notebook's own cells).
    ours_setting
        Where ours ran; :func:`this_machine` by default.
    note
        One line under the table (how our setting differs from the paper's).
    """
    if experiment not in PAPER:
        raise KeyError(f"no experiment {experiment!r}; the paper's: {', '.join(PAPER)}")
    e = PAPER[experiment]
    known = {n.key for n in e.numbers}
    extra = sorted(set(ours) - known)
    if extra:
        raise KeyError(f"{experiment}: the paper states no {extra}; it states {sorted(known)}")
    rows = []
    for n in e.numbers:
        mine = ours.get(n.key)
        o = mine if isinstance(mine, Ours) else Ours(mine)
        unit = n.unit if o.unit is None else o.unit
        number = _is_number(o.value)
        shown = _fmt(o.value) + (f" {unit}" if unit and number else "")
        why = _no_bar(n, o, unit)
        rows.append(
            Row(
                n.key,
                n.quantity,
                n.text,
                _status_text(n.status, number=n.value is not None),
                shown,
                "—" if o.value is None else _status_text(o.status, o.gap, o.detail, number),
                why,
                n.value,
                _convert(float(o.value), unit, n.unit) if not why else None,
                n.unit,
            )
        )
    return Beside(e, rows, ours_setting or this_machine(), note)
