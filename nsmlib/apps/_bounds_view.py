r"""App 1's bound-method picker and its picture: stable and unstable ReLUs per layer.

Every unstable ReLU (its pre-activation bounds :math:`\ell < 0 < u`) costs the MILP one binary
and a big-M pair; a stable one costs none.  The picker chooses how the bounds are computed
(:func:`nsmlib.bounds.compute_bounds`; its buttons are the entries of the registry
:data:`nsmlib.bounds.BOUND_METHODS`, with their labels and descriptions as tooltips, so a method
registered in Python is a button too) and, for any choice but ``auto``,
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

from nsmlib.apps.presets import sample_designs
from nsmlib.apps.settings import row_layout
from nsmlib.bounds import BOUND_METHODS

#: the method picked when the view is built
DEFAULT_METHOD = "auto"
#: designs sampled for the floor of the chart
FLOOR_SAMPLES = 2000
FLOOR_SEED = 7
CHART_HEIGHT = 300
#: the narrowest button: wide enough for "MILP (Alg. 1)" at the notebook's 13 px font; a
#: longer registered label widens them all (:func:`button_width`)
BUTTON_WIDTH = "120px"
CHART_WIDTH = 1220


def bound_options() -> list[tuple[str, str]]:
    """The picker's ``(label, method)`` pairs: every entry of
    :data:`nsmlib.bounds.BOUND_METHODS`, in its order, as the registry is now."""
    return BOUND_METHODS.menu()


def bound_tips() -> list[str]:
    """The buttons' tooltips: each entry's one-line description, in the same order."""
    return [e.description for e in BOUND_METHODS.entries()]


def button_width(labels: list[str]) -> str:
    """The button width that fits the longest of ``labels`` (8 px a character and 16 px of
    padding), never narrower than :data:`BUTTON_WIDTH`."""
    least = int(BUTTON_WIDTH.removesuffix("px"))
    return f"{max([least, *(8 * len(label) + 16 for label in labels)])}px"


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
        options = bound_options()
        self.toggle = w.ToggleButtons(
            options=options,
            value=DEFAULT_METHOD,
            description="bounds",
            tooltips=bound_tips(),
            style={
                "button_width": button_width([label for label, _ in options]),
                "description_width": "50px",
            },
        )
        self.toggle.add_class("nsm-bounds-method")
        self.tried: dict[str, Any] = {}
        self.labels: dict[str, str] = {}
        self._floor: list[int] | None = None
        self._network: Any = None
        self.chart: Any = None  # built on first use (plotly is slow to import)
        self.box = w.VBox([], layout=w.Layout(margin="4px 0 0 0"))
        self.box.add_class("nsm-stability")
        self.row = w.HBox([self.toggle], layout=row_layout())

    @property
    def method(self) -> str:
        return str(self.toggle.value)

    @method.setter
    def method(self, value: str) -> None:
        if value not in BOUND_METHODS:
            raise ValueError(f"unknown bound method {value!r}; one of {', '.join(BOUND_METHODS)}")
        if value not in {m for _, m in self.toggle.options}:
            self.refresh()  # registered since the view was built
        self.toggle.value = value

    def refresh(self) -> None:
        """Rebuild the buttons from :data:`nsmlib.bounds.BOUND_METHODS` as it is now (a method
        registered or removed since the view was built), keeping the method picked if it is
        still registered (else :data:`DEFAULT_METHOD`)."""
        options = bound_options()
        if list(self.toggle.options) == options:
            return
        picked = self.toggle.value
        names = [m for _, m in options]
        with self.toggle.hold_trait_notifications():
            self.toggle.options = options
            self.toggle.tooltips = bound_tips()
            self.toggle.style.button_width = button_width([label for label, _ in options])
            self.toggle.value = picked if picked in names else DEFAULT_METHOD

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
