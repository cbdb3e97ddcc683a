"""The surrogate picker of Apps 1, 3 and 4: a shipped surrogate, a target preset and a seed.

:class:`SurrogatePicker` holds the surrogate dropdown and its description, the preset dropdown
and the seed box, computes the target a preset gives for the selected surrogate and hands it
to the app (``on_target(target, new_surrogate)``).  Its presets (:data:`LABELS`): flat gray
levels for reflectance surrogates (``gray``), the surrogate's own prediction at a seeded random
design (``reachable``), that prediction perturbed out of reach (``unreachable``), the analytic
process there (``simulated``), the middle of the output range (``flat``), a seeded bump
(``bump``) and ``custom`` (a target set by hand; no computation).

The picker's own state (:attr:`~SurrogatePicker.surrogate`, :attr:`~SurrogatePicker.preset`,
:attr:`~SurrogatePicker.seed`) is set first and the widgets follow it; their observers act only
on a value that differs from that state, i.e. a user's edit.
"""

from __future__ import annotations

import html
from collections.abc import Callable, Sequence
from typing import Any

import ipywidgets as w
import numpy as np

from nsmlib import surrogates
from nsmlib.apps.settings import RANGE_SAMPLES, RANGE_SEED, row_layout

#: flat gray targets offered for reflectance surrogates
GRAY_LEVELS = (0.2, 0.45, 0.7)
#: std of the perturbation of the "unreachable" preset, relative to the output range
NOISE = 0.15
CUSTOM = "custom"
#: every preset a picker can offer: key -> label (``gray`` stands for the gray levels)
LABELS: dict[str, str] = {
    "simulated": "simulated design (random, seeded)",
    "reachable": "surrogate prediction at a random design (reachable)",
    "unreachable": "that prediction, perturbed (not reachable)",
    "flat": "flat level",
    "bump": "smooth bump",
    CUSTOM: "custom (edited sliders)",
}
#: a line under the picker per preset
HINTS = {
    "simulated": "the analytic process at a random design: reachable up to the surrogate's error",
    "reachable": "the surrogate's own output at a random design: objective 0",
    "unreachable": "the surrogate's output at a random design, perturbed: not reachable",
    "flat": "one level everywhere: usually not reachable",
    "bump": "a smooth bump: usually not reachable exactly",
    CUSTOM: "edited by hand",
}


def check_surrogate(name: str, names: Sequence[str], what: str = "shipped surrogate") -> str:
    """``name``, checked to be one of the surrogates ``names`` an app offers.

    Raises
    ------
    ValueError
        Naming the surrogates offered (``what``: what the app calls them), when ``name`` is
        not one of them.
    """
    if name not in names:
        raise ValueError(f"no {what} {name!r}; choose one of {list(names)}")
    return name


def output_axis(s: Any) -> np.ndarray:
    """The surrogate's output axis (wavelengths, ...), ``0, 1, ...`` where it has none."""
    n = s.network.output_size
    try:
        axis = s.output_axis
    except (KeyError, TypeError, ValueError):
        axis = None
    return np.arange(n, dtype=float) if axis is None or axis.size != n else axis


def sample_designs(s: Any, m: int, seed: int) -> np.ndarray:
    """``m`` seeded designs ``(m, n_inputs)`` as the surrogate's simulator samples them (in
    distribution), uniform in the box when it has none; clipped to the box."""
    n = s.network.input_size
    try:
        xs = np.asarray(s.simulator.sample(m, seed=seed), dtype=np.float64)
    except Exception:  # no simulator registered: uniform in the box
        xs = None
    if xs is None or xs.shape != (m, n) or not np.all(np.isfinite(xs)):
        xs = np.random.default_rng(seed).uniform(s.lower, s.upper, size=(m, n))
    return np.clip(xs, s.lower, s.upper)


def output_range(s: Any) -> tuple[float, float]:
    """(low, high) of the surrogate's outputs over seeded sampled designs."""
    ys = s.network.forward(sample_designs(s, RANGE_SAMPLES, RANGE_SEED))
    return float(np.min(ys)), float(np.max(ys))


def description_html(s: Any) -> str:
    """The surrogate's name, the first words of its description, its network and its box."""
    meta, net = s.metadata, s.network
    rmse = meta.get("val_rmse")
    rmse_txt = f" · val RMSE {rmse:.3g}" if isinstance(rmse, int | float) else ""
    full = str(meta.get("description", ""))
    short = full.split("; ")[0].split(": ")[0]
    if len(short) > 110:
        short = short[:107].rsplit(" ", 1)[0] + "…"
    if net.input_size <= 4:
        box = ", ".join(
            f"{html.escape(n)} ∈ [{lo:g}, {hi:g}]"
            for n, lo, hi in zip(s.input_names, s.lower, s.upper, strict=False)
        )
    else:
        box = f"{net.input_size} inputs in [{np.min(s.lower):g}, {np.max(s.upper):g}]"
    return (
        f"<div style='line-height:1.35' title='{html.escape(full, quote=True)}'>"
        f"<b>{html.escape(s.name)}</b>: {html.escape(short)}<br>"
        f"<span style='color:#555'>ReLU network {net.input_size} → "
        f"{net.hidden_sizes} → {net.output_size} ({net.num_relus} ReLUs){rmse_txt}"
        f" · box: {box}</span></div>"
    )


class SurrogatePicker:
    """Surrogate dropdown, description, target preset dropdown, seed box and preset hint.

    Parameters
    ----------
    names
        The surrogates offered.
    presets
        Preset keys offered, in order (see :data:`LABELS`; ``gray``: the gray levels, for
        reflectance surrogates only).
    default
        The preset of a newly selected surrogate; where it is not offered, ``fallback``.
    keep_preset
        A newly selected surrogate keeps the current preset (when offered and not ``custom``).
    seed
        Initial seed of the random presets.
    on_target
        ``on_target(target, new_surrogate)``: a preset gave a new target (``new_surrogate``:
        after a surrogate was selected).
    on_error
        Called with the exception when a change in the widgets failed.
    guard
        Called before any change (the app raises there while it runs).
    """

    def __init__(
        self,
        names: Sequence[str],
        presets: Sequence[str],
        default: str,
        on_target: Callable[[np.ndarray, bool], None],
        on_error: Callable[[BaseException], None],
        fallback: str = "reachable",
        keep_preset: bool = False,
        seed: int = 0,
        guard: Callable[[], None] = lambda: None,
        preset_width: str = "420px",
    ) -> None:
        self.names = list(names)
        #: surrogates offered beyond the registry (App 1's uploads): name -> Surrogate
        self.extra: dict[str, Any] = {}
        self.offered = tuple(presets)
        self.default, self.fallback, self.keep_preset = default, fallback, keep_preset
        self.on_target, self.on_error, self.guard = on_target, on_error, guard
        self.surrogate: Any = None
        self._quiet = False  # set while the code itself changes the dropdown
        self.output_axis = np.zeros(0)
        self.output_range = (0.0, 1.0)
        #: the selected preset and seed
        self.preset, self.seed = default, int(seed)
        #: the random design behind a ``reachable`` or ``simulated`` target, else ``None``
        self.preset_design: np.ndarray | None = None
        self.dropdown = w.Dropdown(
            options=self.names, description="Surrogate", layout=w.Layout(width="260px")
        )
        self.dropdown.add_class("nsm-surrogate")
        self.description = w.HTML(layout=w.Layout(margin="0 0 0 12px", flex="1 1 0%"))
        self.description.add_class("nsm-description")
        self.preset_picker = w.Dropdown(description="Target", layout=w.Layout(width=preset_width))
        self.preset_picker.add_class("nsm-preset")
        self.seed_box = w.BoundedIntText(
            value=self.seed,
            min=0,
            max=2**31 - 1,
            description="seed",
            layout=w.Layout(width="150px"),
            style={"description_width": "40px"},
        )
        self.seed_box.add_class("nsm-seed")
        self.hint = w.HTML(layout=w.Layout(margin="0 0 0 12px"))
        self.dropdown.observe(self._on_name, names="value")
        self.preset_picker.observe(self._on_preset, names="value")
        self.seed_box.observe(self._on_seed, names="value")

    @property
    def controls(self) -> tuple[w.Widget, ...]:
        """The widgets an app disables while it runs."""
        return self.dropdown, self.preset_picker, self.seed_box

    def rows(self, hint: bool = True) -> list[w.HBox]:
        """Two rows: the surrogate and its description; the preset, the seed (and the hint)."""
        return [
            w.HBox([self.dropdown, self.description], layout=row_layout()),
            w.HBox(
                [self.preset_picker, self.seed_box, *([self.hint] if hint else [])],
                layout=row_layout(),
            ),
        ]

    # -- presets -----------------------------------------------------------------------------
    def presets(self) -> dict[str, str]:
        """Target presets of the selected surrogate: key -> label."""
        out = {}
        for key in self.offered:
            if key != "gray":
                out[key] = LABELS[key]
            elif str(self.surrogate.metadata.get("output_name", "")) == "reflectance":
                out.update({f"gray-{g:g}": f"flat gray {g:g}" for g in GRAY_LEVELS})
        return out

    def default_preset(self) -> str:
        """The preset a newly selected surrogate starts with."""
        return self.default if self.default in self.presets() else self.fallback

    def sample_designs(self, m: int, seed: int) -> np.ndarray:
        """``m`` seeded designs of the selected surrogate (see :func:`sample_designs`)."""
        return sample_designs(self.surrogate, m, seed)

    def preset_target(self, name: str, seed: int | None = None) -> np.ndarray:
        """The target preset ``name`` gives for the selected surrogate (not applied).

        Sets :attr:`preset_design` to the random design of ``reachable`` and ``simulated``
        (else ``None``).  ``seed``: of the random design or bump (default :attr:`seed`).
        """
        s = self.surrogate
        seed = self.seed if seed is None else int(seed)
        n = s.network.output_size
        lo, hi = self.output_range
        span = hi - lo
        self.preset_design = None
        if name not in self.presets() or name == CUSTOM:
            choices = [k for k in self.presets() if k != CUSTOM]
            raise ValueError(f"unknown preset {name!r}; choose one of {choices}")
        if name.startswith("gray-"):
            return np.full(n, float(name[5:]))
        if name == "flat":
            return np.full(n, lo + 0.5 * span)
        if name == "bump":
            axis = self.output_axis
            a0, width = float(axis.min()), max(float(axis.max() - axis.min()), 1e-9)
            centre = a0 + np.random.default_rng(seed).uniform(0.25, 0.75) * width
            bump = np.exp(-((axis - centre) ** 2) / (2 * (0.12 * width) ** 2))
            return lo + 0.1 * span + 0.6 * span * bump
        x = self.sample_designs(1, seed)[0]
        y = s.network.forward(x)
        if name == "unreachable":
            return y + NOISE * span * np.random.default_rng(seed + 1).normal(size=y.size)
        self.preset_design = x
        if name == "simulated":
            try:
                sim = np.asarray(s.simulate(x[None, :]), dtype=np.float64).reshape(-1)
            except Exception:  # no generator: fall back to the surrogate itself
                sim = np.full(n, np.nan)
            if sim.size == n and np.all(np.isfinite(sim)):
                return sim
        return y

    # -- changes -----------------------------------------------------------------------------
    def select(self, name: str, preset: str | None = None, seed: int | None = None) -> None:
        """Select surrogate ``name`` and apply ``preset`` (default: the current one where
        ``keep_preset``, else :meth:`default_preset`)."""
        self.guard()
        check_surrogate(name, self.names)
        s = self.extra[name] if name in self.extra else surrogates.load(name)
        self.surrogate = s
        self.output_axis, self.output_range = output_axis(s), output_range(s)
        self.description.value = description_html(s)
        options = self.presets()
        if preset not in options or preset == CUSTOM:
            keep = self.keep_preset and self.preset in options and self.preset != CUSTOM
            preset = self.preset if keep else self.default_preset()
        self.preset = preset
        if seed is not None:
            self.seed = int(seed)
        self.dropdown.value = name  # its observer sees the surrogate selected: no-op
        items = [(label, key) for key, label in options.items()]
        if list(self.preset_picker.options) != items:
            self.preset_picker.index = None  # new options select nothing: no interim preset
            self.preset_picker.options = items
        target = self.preset_target(preset)
        self._show_choice()
        self.on_target(target, True)

    def add(self, surrogate: Any, select: bool = True) -> None:
        """Offer ``surrogate`` (a :class:`~nsmlib.surrogates.Surrogate` not in the registry,
        e.g. an upload) in the dropdown, replacing one of the same name; ``select``: select it."""
        self.guard()
        name = surrogate.name
        self.extra[name] = surrogate
        if name not in self.names:
            self.names.append(name)
            self._quiet = True  # new options reset the value: not a user's choice
            try:
                self.dropdown.options = list(self.names)
                if self.surrogate is not None:
                    self.dropdown.value = self.surrogate.name
            finally:
                self._quiet = False
        if select:
            self.select(name)

    def apply(self, name: str, seed: int | None = None) -> np.ndarray | None:
        """Apply preset ``name`` (a key or a label; ``seed``: a new seed) and hand its target
        to the app; ``custom`` only marks the target as set by hand (returns ``None``)."""
        self.guard()
        labels = {label: key for key, label in self.presets().items()}
        name = labels.get(name, name)
        if name not in self.presets():
            raise ValueError(f"unknown preset {name!r}; choose one of {list(self.presets())}")
        if seed is not None:
            self.seed = int(seed)
        self.preset = name
        target = None if name == CUSTOM else self.preset_target(name)
        self._show_choice()
        if target is not None:
            self.on_target(target, False)
        return target

    def check(self, values: Any) -> np.ndarray:
        """``values`` as a target of the selected surrogate: flat floats, one finite value per
        output (else :class:`ValueError`)."""
        self.guard()
        v = np.asarray(values, dtype=np.float64).reshape(-1)
        n = self.surrogate.network.output_size
        if v.size != n or not np.all(np.isfinite(v)):
            raise ValueError(f"need {n} finite values")
        return v

    def mark_custom(self) -> None:
        """The target was set by hand: show ``custom`` where offered, forget the design."""
        self.preset_design = None
        if CUSTOM in self.offered:
            self.preset = CUSTOM
            self._show_choice()

    def _show_choice(self) -> None:
        self.seed_box.value = self.seed
        self.preset_picker.value = self.preset
        self.hint.value = (
            f"<span style='color:#666;font-size:90%'>{HINTS.get(self.preset, '')}</span>"
        )

    # -- the user's edits --------------------------------------------------------------------
    def _user(self, change: Callable[[], Any]) -> None:
        try:
            change()
        except Exception as exc:  # a broken surrogate file: say so instead of freezing
            self.on_error(exc)

    def _on_name(self, change: dict) -> None:
        if self._quiet:
            return
        if self.surrogate is None or change["new"] != self.surrogate.name:
            self._user(lambda: self.select(change["new"]))

    def _on_preset(self, change: dict) -> None:
        if change["new"] is not None and change["new"] != self.preset:
            self._user(lambda: self.apply(change["new"]))

    def _on_seed(self, change: dict) -> None:
        if change["new"] != self.seed:
            self._user(lambda: self.apply(self.preset, seed=change["new"]))
