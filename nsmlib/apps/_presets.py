"""Target presets and surrogate selection shared by App 3 (gap watch) and App 4 (explorer).

:class:`PresetMixin` builds the surrogate, preset, seed and time-limit controls, offers the
presets (flat gray levels for reflectance surrogates, the surrogate's own prediction at a
seeded random design, or that prediction perturbed out of reach) and applies them.  An app
supplies ``_set_target(values)`` (store a checked target and clear what it showed) and may
override ``_fallback_preset`` (the default preset where no gray level is offered) and
``_surrogate_loaded()`` (work on a newly selected surrogate before its preset is applied).
"""

from __future__ import annotations

from typing import Any

import ipywidgets as w
import numpy as np

from nsmlib import surrogates

#: flat gray targets offered for reflectance surrogates
GRAY_LEVELS = (0.2, 0.45, 0.7)
#: std of the perturbation of the "unreachable" preset, relative to the output range
NOISE = 0.15


class PresetMixin:
    """Surrogate picker, target presets and seed of Apps 3 and 4 (see the module)."""

    #: the default preset of surrogates without gray levels
    _fallback_preset = "reachable"

    def _build_preset_widgets(self, names: list[str]) -> None:
        """The surrogate picker, its description, the preset picker, the seed box and the
        time-limit slider, their callbacks connected."""
        d = self._defaults
        self.surrogate_picker = w.Dropdown(
            options=names, value=d["surrogate"], description="Surrogate"
        )
        self.surrogate_picker.layout = w.Layout(width="260px")
        self.surrogate_picker.add_class("nsm-surrogate")
        self.description = w.HTML(layout=w.Layout(margin="0 0 0 12px", flex="1 1 0%"))
        self.description.add_class("nsm-description")
        self.preset_picker = w.Dropdown(description="Target", layout=w.Layout(width="420px"))
        self.preset_picker.add_class("nsm-preset")
        self.seed_box = w.BoundedIntText(
            value=d["seed"],
            min=0,
            max=2**31 - 1,
            description="seed",
            layout=w.Layout(width="150px"),
            style={"description_width": "40px"},
        )
        self.seed_box.add_class("nsm-seed")
        self.time_limit_slider = w.FloatSlider(
            value=d["time_limit"],
            min=1.0,
            max=max(120.0, d["time_limit"]),
            step=1.0,
            description="time limit (s)",
            readout_format=".0f",
            continuous_update=False,
            style={"description_width": "90px"},
            layout=w.Layout(width="360px"),
        )
        self.time_limit_slider.add_class("nsm-time-limit")
        self.surrogate_picker.observe(self._on_surrogate_change, names="value")
        self.preset_picker.observe(self._on_preset_change, names="value")
        self.seed_box.observe(self._on_seed_change, names="value")

    @property
    def target(self) -> np.ndarray:
        """The current target (a copy)."""
        return self._target.copy()

    @property
    def time_limit(self) -> float:
        return float(self.time_limit_slider.value)

    @time_limit.setter
    def time_limit(self, value: float) -> None:
        self.time_limit_slider.max = max(self.time_limit_slider.max, float(value))
        self.time_limit_slider.value = float(value)

    def presets(self) -> dict[str, str]:
        """Target presets of the selected surrogate: key -> label."""
        out = {}
        if str(self.surrogate.metadata.get("output_name", "")) == "reflectance":
            out.update({f"gray-{g:g}": f"flat gray {g:g}" for g in GRAY_LEVELS})
        out["reachable"] = "surrogate prediction at a random design (reachable)"
        out["unreachable"] = "that prediction, perturbed (not reachable)"
        return out

    def _default_preset(self) -> str:
        gray = f"gray-{GRAY_LEVELS[1]:g}"
        return gray if gray in self.presets() else self._fallback_preset

    def preset_target(self, name: str, seed: int | None = None) -> np.ndarray:
        """The target of a preset (does not apply it); sets :attr:`preset_design` for
        ``reachable``."""
        s = self.surrogate
        seed = int(self.seed_box.value if seed is None else seed)
        self.preset_design = None
        if name.startswith("gray-") and name in self.presets():
            return np.full(s.network.output_size, float(name[5:]))
        if name in ("reachable", "unreachable"):
            x = self.sample_designs(1, seed)[0]
            y = s.network.forward(x)
            if name == "reachable":
                self.preset_design = x
                return y
            lo, hi = self.output_range
            noise = np.random.default_rng(seed + 1).normal(size=y.size)
            return y + NOISE * (hi - lo) * noise
        raise ValueError(f"unknown preset {name!r}; choose one of {list(self.presets())}")

    def set_target_preset(self, name: str, seed: int | None = None) -> np.ndarray:
        """Apply a preset (``gray-0.45``, ``reachable``, ``unreachable``); returns the target."""
        self._require_idle()
        if seed is not None and int(seed) != self.seed_box.value:
            self._syncing = True
            try:
                self.seed_box.value = int(seed)
            finally:
                self._syncing = False
        target = self.preset_target(name)
        self._syncing = True
        try:
            self.preset_picker.value = name
        finally:
            self._syncing = False
        self._set_target(self._checked_target(target))
        return self.target

    def _checked_target(self, values: Any) -> np.ndarray:
        """``values`` as a flat float array, one finite value per output (the app idle)."""
        self._require_idle()
        v = np.asarray(values, dtype=np.float64).reshape(-1)
        if v.size != self.surrogate.network.output_size or not np.all(np.isfinite(v)):
            raise ValueError(f"need {self.surrogate.network.output_size} finite values")
        return v

    def _set_target(self, values: np.ndarray) -> None:
        """Store a checked target and clear what the app showed for the previous one."""
        raise NotImplementedError

    def _surrogate_loaded(self) -> None:
        """Hook: the surrogate just selected, before its preset is applied."""

    def select_surrogate(self, name: str, preset: str | None = None) -> None:
        """Select a surrogate and apply a preset (default: its default preset)."""
        self._require_idle()
        if self.surrogate_picker.value != name:
            self._syncing = True
            try:
                self.surrogate_picker.value = name
            finally:
                self._syncing = False
        self.surrogate = surrogates.load(name)
        self.output_axis = self._output_axis()
        self.output_range = self._output_range()
        self.description.value = self._description_html()
        options = self.presets()
        preset = preset if preset in options else self._default_preset()
        self._syncing = True
        try:
            self.preset_picker.options = [(label, key) for key, label in options.items()]
            self.preset_picker.value = preset
        finally:
            self._syncing = False
        self.error = None
        self.state = "idle"
        self._surrogate_loaded()
        self.set_target_preset(preset)

    def _on_surrogate_change(self, change: dict) -> None:
        if self._syncing:
            return
        try:
            self.select_surrogate(change["new"])
        except Exception as exc:
            self.error, self.state = exc, "error"
            self._render_status()

    def _on_preset_change(self, change: dict) -> None:
        if not self._syncing and change["new"] is not None:
            self.set_target_preset(change["new"])

    def _on_seed_change(self, change: dict) -> None:
        if not self._syncing and self.preset_picker.value is not None:
            self.set_target_preset(self.preset_picker.value)
