r"""App 1's bound-method picker and its picture: stable and unstable ReLUs per layer.

Every unstable ReLU (its pre-activation bounds :math:`\ell < 0 < u`) costs the MILP one binary
and a big-M pair; a stable one costs none.  The picker chooses how the bounds are computed
(:data:`BOUND_CHOICES`, :func:`nsmlib.bounds.compute_bounds`) and, for any choice but ``auto``,
solves the MILP on those bounds, so the binaries and the time follow them (``auto`` lets the
portfolio pick, and the branch-and-bound brings its own node bounds).  After each solve the
chart adds the counts per layer of the bounds the answer was found on (those the status line
counts), beside the methods tried before on the same surrogate, over the floor that sampled
designs prove unstable (no sound bound can go below it).  Where ``auto`` picked the
branch-and-bound, which builds no MILP (so 0 binaries), that is CROWN on the whole box, its
root node, labelled ``auto (bab: CROWN root)``.
"""

from __future__ import annotations

from typing import Any

import ipywidgets as w

from nsmlib.apps._presets import sample_designs
from nsmlib.apps._settings import _row

#: bound methods offered: label -> method of :func:`nsmlib.bounds.compute_bounds`
BOUND_CHOICES: dict[str, str] = {
    "auto": "auto",
    "interval": "ibp",
    "LP": "lp",
    "CROWN": "crown",
    "MILP (Alg. 1)": "milp",
}
BOUND_TIPS = {
    "auto": "CROWN, then LP tightening for at most 5 s (the default)",
    "ibp": "interval bound propagation: instant, loose on deep nets",
    "lp": "one LP per unstable neuron: tighter, seconds",
    "crown": "backward linear relaxation: milliseconds, tighter than interval",
    "milp": "the paper's Algorithm 1: one MILP per neuron (a quarter of the time limit)",
}
#: designs sampled for the floor of the chart
FLOOR_SAMPLES = 2000
FLOOR_SEED = 7
CHART_HEIGHT = 300
#: wide enough for the longest label, "MILP (Alg. 1)", at the notebook's 13 px font
BUTTON_WIDTH = "120px"
CHART_WIDTH = 1220


class BoundsView:
    """The bound-method toggle and the stability chart (a FigureWidget, updated in place).

    Attributes
    ----------
    toggle : ipywidgets.ToggleButtons
        The method (``toggle.value`` is a key of :func:`nsmlib.bounds.compute_bounds`).
    tried : dict
        ``{method: NetworkBounds}`` of the solves on the current surrogate, in order.
    """

    def __init__(self) -> None:
        self.toggle = w.ToggleButtons(
            options=list(BOUND_CHOICES.items()),
            value="auto",
            description="bounds",
            tooltips=[BOUND_TIPS[m] for m in BOUND_CHOICES.values()],
            style={"button_width": BUTTON_WIDTH, "description_width": "50px"},
        )
        self.toggle.add_class("nsm-bounds-method")
        self.tried: dict[str, Any] = {}
        self.labels: dict[str, str] = {}
        self._floor: list[int] | None = None
        self._network: Any = None
        self.chart: Any = None  # built on first use (plotly is slow to import)
        self.box = w.VBox([], layout=w.Layout(margin="4px 0 0 0"))
        self.box.add_class("nsm-stability")
        self.row = w.HBox([self.toggle], layout=_row())

    @property
    def method(self) -> str:
        return str(self.toggle.value)

    @method.setter
    def method(self, value: str) -> None:
        if value not in BOUND_CHOICES.values():
            raise ValueError(
                f"unknown bound method {value!r}; one of {list(BOUND_CHOICES.values())}"
            )
        self.toggle.value = value

    def reset(self, surrogate: Any) -> None:
        """A new surrogate: forget the methods tried, hide the chart."""
        self.tried, self.labels = {}, {}
        self._floor, self._network = None, surrogate.network
        self._surrogate = surrogate
        self.box.children = ()

    def floor(self) -> list[int]:
        """Per hidden layer, the neurons that seeded sampled designs prove unstable."""
        if self._floor is None:
            from nsmlib.plots.bounds import sampled_unstable

            xs = sample_designs(self._surrogate, FLOOR_SAMPLES, FLOOR_SEED)
            self._floor = sampled_unstable(self._network.pre_activations(xs))
        return self._floor

    def add(self, method: str, bounds: Any, label: str | None = None) -> None:
        """The bounds a solve used (under ``method``, shown as ``method (label)``): add or
        replace its bars and redraw."""
        self.tried.pop(method, None)
        self.tried[method] = bounds
        self.labels[method] = method if not label else f"{method} ({label})"
        self.draw()

    def named(self) -> dict[str, Any]:
        """``{label: NetworkBounds}`` as drawn."""
        return {self.labels.get(m, m): b for m, b in self.tried.items()}

    def counts(self) -> dict[str, list[dict[str, int]]]:
        """``{method: per layer {active, inactive, unstable}}`` of the methods tried."""
        return {m: b.counts() for m, b in self.tried.items()}

    def draw(self) -> None:
        """Redraw the chart from :attr:`tried` (shown once there is something to show)."""
        if not self.tried or self._network is None or not self._network.hidden_sizes:
            self.box.children = ()
            return
        from nsmlib.plots._widget import figure_widget
        from nsmlib.plots.bounds import stability_by_layer

        fig = stability_by_layer(
            self.named(), self.floor(), height=CHART_HEIGHT, title=self._title()
        )
        fig.update_layout(width=CHART_WIDTH, margin={"t": 40, "b": 40})
        if self.chart is None:
            self.chart = figure_widget(fig)
        else:
            with self.chart.batch_update():
                for old, new in zip(self.chart.data, fig.data, strict=True):
                    old.update(x=new.x, y=new.y, text=new.text)
                self.chart.layout.title.text = fig.layout.title.text
        if self.box.children != (self.chart,):
            self.box.children = (self.chart,)

    def _title(self) -> str:
        totals = ", ".join(
            f"{m}: {b.num_unstable} = {' + '.join(map(str, b.unstable_per_layer()))}"
            for m, b in self.named().items()
        )
        return (
            "ReLUs per layer: stable cost nothing, each unstable one costs the MILP a binary"
            f" ({totals})"
        )
