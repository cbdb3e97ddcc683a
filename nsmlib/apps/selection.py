r"""App 2: material selection, as an ipywidgets app.

Choose a spectral library surrogate, the number of inks ``D`` and some target pixels of a
painting (click them, pick random ones, or upload a small spectral image), press *Solve*: the
shared selection (every target its own coverages, one selection of at most ``D`` inks for all,
eq. 6 of Ansari et al. 2022) runs in a background thread
(:meth:`nsmlib.problem.InverseProblem.solve` with ``select=D``, method ``auto``) while the
incumbent and the bound stream into a figure.  ``auto`` decomposes it
(:mod:`nsmlib.methods.decomposition`: every ink subset bounded at once, the survivors by the
branch-and-bound) when the library has few enough subsets (2 of 44 inks: 946), else it runs the
MILP; the status line says which.  The result shows the chosen inks as swatches, whether they are
the painting's ground-truth pair, and each target spectrum against its reproduction.

With ``targets=k`` every synthetic painting comes with ``k`` target pixels where both of its
true inks show (:meth:`SelectionApp.pick_both_inks`), so that *Solve* works at once and the
chosen pair can be the true one (the notebook's default); the verdict says in words what
matched and, where another ink stood in for a true one, why (:func:`explain_verdict`).

The notebook ``apps/02-material-selection.ipynb`` only creates and displays
:class:`SelectionApp`; the logic lives here and runs without a browser::

    app = SelectionApp(time_limit=60, targets=3)
    res = app.solve(blocking=True)
    assert len(res.selected) <= 2
"""

from __future__ import annotations

import html
from typing import Any

import ipywidgets as w
import numpy as np

from nsmlib import surrogates
from nsmlib.apps.export import ExportBar
from nsmlib.apps.figure import AppBox, FigureWatchdog
from nsmlib.apps.inks import (
    MAX_SIDE,
    N_BANDS,
    UploadError,
    reproduction_html,
    selection_figure,
    spectral_libraries,
    swatches_html,
    validate_upload,
)
from nsmlib.apps.limits import clamp_threads, clamp_time
from nsmlib.apps.runner import BackgroundRun, RunControls, done_html, live_html, state_html
from nsmlib.apps.settings import Part, row_layout
from nsmlib.apps.typed import TypedEntry
from nsmlib.methods import SolveOptions, choose
from nsmlib.physics import halftone
from nsmlib.physics.colorimetry import spectra_to_hex, spectra_to_srgb
from nsmlib.problem import InverseProblem
from nsmlib.result import InversionResult, TracePoint

__all__ = [
    "MAX_SIDE",
    "SelectionApp",
    "UploadError",
    "spectral_libraries",
    "swatches_html",
    "validate_upload",
]

DEFAULT_LIBRARY = "spectral-44ink"
DEFAULT_TIME_LIMIT = 60.0
"""Seconds per solve: the default painting case (3 pixels, 2 of 44 inks) certifies well within."""
DEFAULT_K = 3
#: the coverage of each true ink at the default target pixels (see ``pick_both_inks``)
BOTH_INKS_MIN = 0.25
#: seconds for fitting the painting's true pair to the targets (the verdict's comparison)
TRUTH_FIT_S = 10.0
PAINTING_SHAPE = (24, 32)
REFRESH_S = 0.25


class SelectionApp:
    """Choose a library, ``D`` and targets, solve the shared selection; see :attr:`widget`.

    Attributes
    ----------
    image : numpy.ndarray
        The current painting ``(h, w, 31)``.
    truth : tuple of str or None
        The painting's ground-truth ink pair (``None`` for an uploaded image).
    points : list of (row, col)
        The target pixels.
    result : InversionResult or None
        The last finished result.
    runner, controls, watch
        The app's parts (:class:`~nsmlib.apps.runner.BackgroundRun`,
        :class:`~nsmlib.apps.runner.RunControls`,
        :class:`~nsmlib.apps.figure.FigureWatchdog`).
    """

    def __init__(
        self,
        library: str = DEFAULT_LIBRARY,
        D: int = 2,
        time_limit: float = DEFAULT_TIME_LIMIT,
        seed: int = 0,
        threads: int | None = None,
        targets: int = 0,
    ) -> None:
        libs = spectral_libraries()
        if library not in libs:
            raise ValueError(f"no spectral library {library!r}; choose one of {libs}")
        self.threads = threads
        self.auto_targets = max(0, int(targets))
        self.points: list[tuple[int, int]] = []
        self.result: InversionResult | None = None
        self.error: BaseException | None = None
        self.truth: tuple[str, str] | None = None
        self.coverages: np.ndarray | None = None
        #: the painting's true pair fitted to the last solve's targets (``None``: not fitted)
        self._truth_fit: InversionResult | None = None
        #: the last verdict in words (what matched, what did not and why)
        self.explanation = ""
        self._solve_args: tuple[np.ndarray, int] = (np.zeros((0, N_BANDS)), int(D))
        self._limit = float(time_limit)
        self._stage = ""
        self.runner = BackgroundRun(
            self._draw_live, self._finish, self._fail, redraw_s=REFRESH_S, name="nsm-selection"
        )
        stop_tip = "stop the solver; the best selection so far is kept"
        self.controls = RunControls(self.runner, "Solve", self.solve, None, time_limit, stop_tip)
        self.watch = FigureWatchdog(selection_figure, clicks={"painting": self._on_image_click})
        self._build(libs, library, D, seed)
        self.select_library(library)

    # -- widgets -------------------------------------------------------------------------------
    def _build(self, libs: list[str], library: str, D: int, seed: int) -> None:
        def cls(widget: Any, name: str) -> Any:
            widget.add_class(name)
            return widget

        self.library_picker = cls(
            w.Dropdown(options=libs, value=library, description="Library"), "nsm-library"
        )
        self.d_slider = cls(
            w.IntSlider(value=D, min=1, max=4, description="D (inks)", continuous_update=False),
            "nsm-d",
        )
        # the slider's own readout would clamp a typed 9 in silence: a box that says it
        self.d_entry = TypedEntry(self.d_slider, fmt="d", width="40px", name="D")
        self.d_entry.text.add_class("nsm-d-typed")
        self.seed_box = cls(
            w.BoundedIntText(
                value=seed, min=0, max=2**31 - 1, description="seed", layout=w.Layout(width="160px")
            ),
            "nsm-seed",
        )
        self.k_box = cls(
            w.BoundedIntText(
                value=self.auto_targets or DEFAULT_K,
                min=1,
                max=12,
                description="k",
                layout=w.Layout(width="130px"),
            ),
            "nsm-k",
        )
        self.random_button = cls(
            w.Button(
                description="pick k random points", icon="random", layout=w.Layout(width="190px")
            ),
            "nsm-random",
        )
        self.clear_button = cls(w.Button(description="clear targets", icon="times"), "nsm-clear")
        self.upload = cls(
            w.FileUpload(accept=".npy", multiple=False, description="upload .npy"), "nsm-upload"
        )
        self.targets_html = cls(w.HTML(), "nsm-targets")
        self.swatches = cls(w.HTML(), "nsm-swatches")
        self.reproduction = cls(w.HTML(), "nsm-reproduction")
        c = self.controls
        self.solve_button, self.stop_button = c.buttons
        self.time_limit_slider, self.status = c.time_limit_slider, c.status
        c.lock(self.library_picker, self.d_slider, self.seed_box, self.k_box)
        c.lock(self.random_button, self.clear_button, self.upload)

        self.library_picker.observe(lambda c: self.select_library(c["new"]), names="value")
        self.seed_box.observe(lambda c: self._new_painting(), names="value")
        self.random_button.on_click(lambda _b: self.pick_random(int(self.k_box.value)))
        self.clear_button.on_click(lambda _b: self.clear_targets())
        self.upload.observe(self._on_upload, names="value")

        self.export = ExportBar(self._export_context)
        self.widget = AppBox(
            [
                w.HBox(
                    [
                        self.library_picker,
                        self.d_slider,
                        self.d_entry.text,
                        self.seed_box,
                        self.d_entry.message,
                    ],
                    layout=row_layout(),
                ),
                w.HBox(
                    [self.k_box, self.random_button, self.clear_button, self.upload],
                    layout=row_layout(),
                ),
                self.targets_html,
                c.row(margin="4px 0 0 0"),
                c.status,
                self.watch.box,
                w.HTML("<b>chosen inks</b>"),
                self.swatches,
                self.reproduction,
                self.export.row,
            ],
            self.watch,
            "nsm-selection-app",
        )

    def _repr_mimebundle_(self, **kwargs: Any) -> dict:
        return self.widget._repr_mimebundle_(**kwargs)

    figure = Part("watch", "figure", "The app's FigureWidget (see ``_inks.selection_figure``).")
    time_limit = Part("controls", "time_limit", "The solver time limit in seconds.")

    # -- library, painting, targets --------------------------------------------------------------
    def select_library(self, name: str) -> None:
        """Load library surrogate ``name`` and paint a new seeded painting with its inks."""
        self.runner.require_idle()
        if self.library_picker.value != name:
            self.library_picker.value = name  # re-enters through the observer
            return
        self.surrogate = surrogates.load(name)
        self.d_slider.max = min(4, self.surrogate.network.input_size)
        self._new_painting()

    def _new_painting(self) -> None:
        p = halftone.synthetic_painting(
            self.surrogate.simulator, shape=PAINTING_SHAPE, seed=int(self.seed_box.value)
        )
        self.set_image(p.image, truth=p.ink_names)
        self.coverages = np.asarray(p.coverages, dtype=float)
        if self.auto_targets:
            self.pick_both_inks(int(self.k_box.value))
            self.controls.show_idle(
                f"synthetic painting {self.image.shape[0]}×{self.image.shape[1]} with "
                f"{len(self.points)} targets where both of its inks show (so the chosen pair "
                "can be the true one): press <b>Solve</b>, or pick others"
            )

    def pick_both_inks(self, k: int) -> None:
        """Replace the targets by ``k`` pixels of the synthetic painting where both of its
        true inks show (each at least :data:`BOTH_INKS_MIN` coverage), their mixing ratios
        spread from one ink's side to the other's: pixels that tell the true pair from
        others (a pixel of one ink alone lets any second ink match it)."""
        self.runner.require_idle()
        cov = getattr(self, "coverages", None)
        if cov is None or self.truth is None:
            raise ValueError("pixels of both inks need a synthetic painting")
        k = max(1, int(k))
        both = np.zeros(0, dtype=int)
        for floor in (BOTH_INKS_MIN, 0.15, 0.05, 0.0):
            both = np.argwhere(cov.min(axis=2) >= floor)
            if len(both) >= k:
                break
        share = cov[both[:, 0], both[:, 1], 0] / np.maximum(
            cov[both[:, 0], both[:, 1]].sum(1), 1e-12
        )
        order = np.argsort(share, kind="stable")
        picks = (
            np.round(np.linspace(0.15, 0.85, k) * (len(order) - 1)).astype(int)
            if k > 1
            else [len(order) // 2]
        )
        chosen: list[tuple[int, int]] = []
        for j in picks:
            p = (int(both[order[j], 0]), int(both[order[j], 1]))
            if p not in chosen:
                chosen.append(p)
        self.points = chosen
        self._draw_points()

    def set_image(self, image: np.ndarray, truth: tuple[str, str] | None = None) -> None:
        """Replace the painting by ``image`` ``(h, w, 31)``; clears the targets and result."""
        self.runner.require_idle()
        self.image = np.asarray(image, dtype=np.float64)
        self.truth = None if truth is None else tuple(truth)
        srgb = np.clip(np.asarray(spectra_to_srgb(self.image)), 0.0, 1.0)
        with self.watch.edit() as fig:
            fig.data[0].z = np.round(255 * srgb).astype(np.uint8)
        self.points = []
        self._clear_result()
        self._draw_points()
        src = "synthetic painting" if self.truth is not None else "uploaded image"
        self.controls.show_idle(
            f"{src} {self.image.shape[0]}×{self.image.shape[1]}: pick targets, "
            "choose D and press <b>Solve</b>"
        )

    def toggle_point(self, row: int, col: int) -> None:
        """Add pixel ``(row, col)`` as a target, or remove it if already one."""
        h, wd = self.image.shape[:2]
        p = (int(row), int(col))
        if not (0 <= p[0] < h and 0 <= p[1] < wd) or self.runner.running:
            return
        if p in self.points:
            self.points.remove(p)
        else:
            self.points.append(p)
        self._draw_points()

    def pick_random(self, k: int, seed: int | None = None) -> None:
        """Replace the targets by ``k`` distinct seeded random pixels (seed: the seed box)."""
        self.runner.require_idle()
        seed = int(self.seed_box.value if seed is None else seed)
        _, pos = halftone.sample_targets(
            self.image, min(int(k), self.image.shape[0] * self.image.shape[1]), seed=seed
        )
        self.points = [(int(r), int(c)) for r, c in pos]
        self._draw_points()

    def clear_targets(self) -> None:
        """Remove all targets."""
        self.points = []
        self._draw_points()

    @property
    def targets(self) -> np.ndarray:
        """The target spectra, ``(k, 31)``."""
        return np.array([self.image[r, c] for r, c in self.points]).reshape(-1, self.image.shape[2])

    def _draw_points(self) -> None:
        with self.watch.edit() as fig:
            tr = fig.data[1]
            tr.x = [c for _, c in self.points]
            tr.y = [r for r, _ in self.points]
            tr.text = [str(i + 1) for i in range(len(self.points))]
        if not self.points:
            self.targets_html.value = "<i>no targets yet: click pixels or pick random points</i>"
            return
        hexes = spectra_to_hex(self.targets)
        items = "".join(
            f"<span class='nsm-target' style='margin-right:10px'>"
            f"<span style='display:inline-block;width:12px;height:12px;background:{c};"
            f"border:1px solid #444'></span> {i + 1}: ({r}, {col})</span>"
            for i, ((r, col), c) in enumerate(zip(self.points, hexes, strict=True))
        )
        self.targets_html.value = f"<b>{len(self.points)} targets</b> (row, col): {items}"

    def _on_image_click(self, _trace: Any, points: Any, _state: Any) -> None:
        xs, ys = list(getattr(points, "xs", []) or []), list(getattr(points, "ys", []) or [])
        if xs and ys:
            self.toggle_point(int(round(ys[0])), int(round(xs[0])))

    def _on_upload(self, change: dict) -> None:
        files = change["new"]
        if not files:
            return
        f = files[0] if isinstance(files, list | tuple) else next(iter(files.values()))
        self.load_upload(f.get("name", "?"), f.get("content", b""))

    def load_upload(self, name: str, content: bytes) -> bool:
        """Validate an upload; on success it replaces the painting, else the status says why."""
        if self.runner.running:
            self._error("stop the running solve first")
            return False
        try:
            img = validate_upload(name, content)
        except UploadError as exc:
            self._error(f"upload rejected: {html.escape(str(exc))}")
            return False
        self.set_image(img, truth=None)
        self.controls.show_idle(
            f"loaded {html.escape(name)} ({img.shape[0]}×{img.shape[1]} pixels)"
        )
        return True

    # -- solving --------------------------------------------------------------------------------
    def solve(self, blocking: bool = False) -> InversionResult | None:
        """Solve the shared selection for the current targets in a background thread; with
        ``blocking`` wait for the result (``None`` if the solve failed: see :attr:`error`)."""
        self.runner.require_idle()
        if not self.points:
            self._error("no targets: click pixels or pick random points first")
            return None
        s, tg, D = self.surrogate, self.targets, int(self.d_slider.value)
        limit, threads = clamp_time(self.time_limit), clamp_threads(self.threads)

        truth = self._truth_indices()

        def solve(**run: Any) -> InversionResult:
            self._truth_fit = None
            problem = InverseProblem(s.network, tg, s.lower, s.upper, select=D)
            res = problem.solve(time_limit=limit, threads=threads, **run)
            if truth is not None and res.selected is not None and not _stopped(run):
                # the true pair with its best coverages: what the verdict compares against
                self._truth_fit = fit_pair(s, tg, truth, min(TRUTH_FIT_S, limit), threads)
            return res

        self._clear_result()
        self._solve_args, self._limit = (tg, D), limit
        self._stage = _stage(InverseProblem(s.network, tg, s.lower, s.upper, select=D))
        self.runner.start(solve)
        return self.runner.wait() if blocking else None

    stop = Part(
        "controls", "stop", "Ask the running solve to stop; the best selection so far is kept."
    )
    wait = Part("runner", "wait", "``wait(timeout=None)``: the result once the solve ended.")

    def _truth_indices(self) -> list[int] | None:
        if self.truth is None:
            return None
        names = list(self.surrogate.input_names)
        if not all(n in names for n in self.truth):
            return None
        return [names.index(n) for n in self.truth]

    def _fail(self, err: BaseException) -> None:
        self.error = err
        self.controls.show_error(err)

    def _finish(self, res: InversionResult) -> None:
        self.result = res
        self._draw_gap(res.trace, until=res.seconds)
        self._draw_result(res)
        self.export.refresh()

    def _export_context(self) -> dict[str, Any] | None:
        if self.result is None:
            return None
        tg, D = self._solve_args
        title = f"{self.surrogate.name}: at most {D} inks for {len(tg)} targets"
        return {"result": self.result, "target": tg, "surrogate": self.surrogate, "title": title}

    # -- rendering ------------------------------------------------------------------------------
    def _error(self, text: str) -> None:
        self.controls.show(f"{state_html('error', 'error')} · {text}")

    def _draw_live(self, trace: list[TracePoint], elapsed: float) -> None:
        self._draw_gap(trace, until=elapsed)
        stage = "stopping…" if self.runner.stopping else self._stage
        self.controls.show(live_html("solving", trace, elapsed, self._limit, stage))

    def _clear_result(self) -> None:
        self.result, self.error = None, None
        self.export.refresh()
        self.swatches.value = "<i>solve to choose inks</i>"
        self.reproduction.value = ""
        self._draw_gap([])
        with self.watch.edit() as fig:
            for tr in fig.data[4:6]:
                tr.x, tr.y = [], []

    def _draw_gap(self, trace: list[TracePoint], until: float | None = None) -> None:
        """Best incumbent and best bound so far as steps, held until ``until`` seconds."""
        series = []
        for key, best in (("incumbent", min), ("bound", max)):
            xs, ys, cur = [], [], None
            for p in trace:
                v = float(getattr(p, key))
                if np.isfinite(v):
                    cur = v if cur is None else best(cur, v)
                    xs.append(float(p.seconds))
                    ys.append(cur)
            if xs and until is not None and until > xs[-1]:
                xs.append(float(until))
                ys.append(ys[-1])
            series.append((xs, ys))
        with self.watch.edit() as fig:
            for tr, (xs, ys) in zip(fig.data[2:4], series, strict=True):
                tr.x, tr.y = xs, ys

    def _draw_result(self, res: InversionResult) -> None:
        s = self.surrogate
        tg, D = self._solve_args
        sel = list(res.selected or [])
        names = [s.input_names[i] for i in sel]
        colors = [s.simulator.extras["colors"][i] for i in sel]
        truth = set(self.truth) if self.truth is not None else None
        verdict = ""
        if truth is not None:
            ok = set(names) == truth
            self.explanation = explain_verdict(self.truth, names, res, self._truth_fit)
            verdict = (
                f"<div class='nsm-verdict' data-match='{str(ok).lower()}'>ground truth: "
                f"{html.escape(' + '.join(self.truth))} · "
                f"<b style='color:{'#2ca02c' if ok else '#ff7f0e'}'>"
                f"{'match' if ok else 'no match'}</b>"
                f"<div class='nsm-verdict-why' style='color:#444;margin-top:4px'>"
                f"{html.escape(self.explanation)}</div></div>"
            )
        self.swatches.value = swatches_html(names, colors, truth) + verdict
        self.controls.show(
            f"{done_html(res)} · {len(sel)} of at most {D} inks · {len(tg)} targets · "
            f"{html.escape(res.method)}"
        )
        if res.prediction is None:
            return
        pred = np.atleast_2d(res.prediction)
        axis = np.asarray(s.output_axis, dtype=float)

        def joined(rows: np.ndarray) -> tuple[list, list]:
            xs, ys = [], []
            for r in rows:
                xs += [*axis.tolist(), None]
                ys += [*r.tolist(), None]
            return xs, ys

        with self.watch.edit() as fig:
            fig.data[4].x, fig.data[4].y = joined(tg)
            fig.data[5].x, fig.data[5].y = joined(pred)
        self.reproduction.value = reproduction_html(tg, pred)


def _stopped(run: dict) -> bool:
    stop = run.get("stop")
    return bool(stop is not None and stop.is_set())


def fit_pair(
    s: Any, targets: np.ndarray, inks: list[int], time_limit: float, threads: int | None
) -> InversionResult:
    """The best coverages of ``inks`` alone (every other ink at zero) for ``targets``."""
    upper = np.zeros_like(np.asarray(s.upper, dtype=float))
    upper[inks] = np.asarray(s.upper, dtype=float)[inks]
    lower = np.minimum(np.asarray(s.lower, dtype=float), upper)
    problem = InverseProblem(s.network, targets, lower, upper)
    return problem.solve(time_limit=time_limit, threads=threads)


def explain_verdict(
    truth: tuple[str, ...], chosen: list[str], res: InversionResult, truth_fit: Any
) -> str:
    r"""The verdict in words: the true pair, the chosen inks, and why they differ (if so).

    ``truth_fit``: the true pair's best fit to the same targets (:func:`fit_pair`), or
    ``None``.  The objectives are :math:`\sum_j \|F(x^j) - t^j\|_1` over the targets'
    31 bands each.
    """
    true, pick = " + ".join(truth), " + ".join(chosen) or "no ink"
    if set(chosen) == set(truth):
        return (
            f"the painting's true pair is {true}; the MILP chose it: these pixels' spectra are "
            f"reproduced to {res.objective:.3g} in total (L1 over all bands), and no other "
            f"choice of inks does better{'' if res.status == 'optimal' else ' found so far'}."
        )
    missing = sorted(set(truth) - set(chosen))
    extra = sorted(set(chosen) - set(truth))
    swap = f"{', '.join(extra) or 'nothing'} in place of {', '.join(missing)}"
    if truth_fit is None or truth_fit.x is None:
        return f"the painting's true pair is {true}; the MILP chose {pick} ({swap})."
    diff = float(np.max(np.abs(np.atleast_2d(res.prediction) - truth_fit.prediction)))
    if res.objective <= truth_fit.objective + 1e-9:
        return (
            f"the painting's true pair is {true}; the MILP chose {pick}: {swap} reproduces "
            f"these pixels' spectra within {diff:.3g} (per band) of the true pair's best "
            f"reproduction, and fits them better ({res.objective:.3g} against "
            f"{truth_fit.objective:.3g}: the surrogate is not the painting's simulator), so "
            "these pixels cannot tell them apart; pick pixels where both true inks show."
        )
    return (
        f"the painting's true pair is {true}; the MILP chose {pick} ({swap}), which fits "
        f"worse ({res.objective:.3g} against the true pair's {truth_fit.objective:.3g}): the "
        f"solve stopped ({res.status}) before it found the true pair."
    )


def _stage(problem: InverseProblem) -> str:
    """What the running solve does, for the status line (the method ``auto`` picks)."""
    if choose(problem, SolveOptions()) == "decomposition":
        return "decomposition: every ink subset bounded, the rest by branch and bound…"
    return "shared-selection MILP…"
