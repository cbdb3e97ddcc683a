"""The numbers Ansari, Seidel and Babaei state in "Mixed Integer Neural Inverse Design" (ACM TOG
2022): :data:`PAPER`, one :class:`PaperExperiment` per experiment, each number with what it is
(:data:`STATUSES`) as the paper describes its run.

Only what the paper states is written down; where a figure is plotted but its value is not
stated in the text, the entry has ``value=None`` and says so, rather than a number read off a
plot.  :mod:`nsmlib.course.paper` sets ours beside them.
"""

from __future__ import annotations

from dataclasses import dataclass

PAPER_HARDWARE = "Gurobi on up to 30 cores"

CERTIFIED = "certified"
STOPPED = "stopped"
HEURISTIC = "heuristic"
MEASURED = "measured"
SETTING = "setting"
STATUSES = (CERTIFIED, STOPPED, HEURISTIC, MEASURED, SETTING, "")
"""What a number is, on either side: ``certified`` (the time or value of a solve that proved
its optimum), ``stopped`` (a solve that hit its limit with a gap: its time is the limit, not a
time to certify), ``heuristic`` (no certificate at all: rounding, gradient descent),
``measured`` (a measurement that is not a solve: a bound precomputation's time, a count of
unstable ReLUs), ``setting`` (a chosen size: levels, targets, inks) and ``""`` (not stated)."""

FIG5_ERROR = "Fig. 5 error"
"""The unit of the paper's Fig. 5 errors: the paper's own error measure on its simulators."""


@dataclass(frozen=True)
class PaperNumber:
    """One figure the paper states.

    ``value`` is ``None`` where the paper plots the quantity without stating it; ``text`` is
    how the paper puts it (``"< 1 s"``, ``"grows with depth"``); ``status`` what it is
    (:data:`STATUSES`), as the paper describes the run.
    """

    key: str
    quantity: str
    text: str
    value: float | None = None
    unit: str = ""
    status: str = ""


@dataclass(frozen=True)
class PaperExperiment:
    """One experiment of the paper: where it is, on what it ran, and its stated numbers."""

    key: str
    title: str
    where: str
    hardware: str
    numbers: tuple[PaperNumber, ...]
    network: str = ""

    def number(self, key: str) -> PaperNumber:
        for n in self.numbers:
            if n.key == key:
                return n
        known = ", ".join(n.key for n in self.numbers)
        raise KeyError(f"{self.key}: no stated number {key!r} (known: {known})")


C, S, H, M, E5 = CERTIFIED, STOPPED, HEURISTIC, MEASURED, FIG5_ERROR


def _n(key, quantity, text, value=None, unit="", status="") -> PaperNumber:
    return PaperNumber(key, quantity, text, value, unit, status)


_EXPERIMENTS = (
    PaperExperiment(
        "architectures",
        "The paper's surrogates",
        "sections 4.1-4.6",
        "trained by the authors; ours are trained by nsmlib.surrogates.build",
        (
            _n("spectral-4ink", "CMYK printer surrogate", "4 -> [100]*4 -> 31"),
            _n("spectral-44ink", "44-ink printer surrogate", "44 -> [50]*2 -> 31"),
            _n("spectral-8ink", "8-ink surrogate (the hybrid, section 4.4)", "8 -> [150]*4 -> 31"),
            _n("photonics", "nanosphere surrogate (the authors' net)", "4 -> 100 -> 100 -> 201"),
            _n("contoning", "contone surrogate", "11 -> [50]*3 -> 31"),
            _n("metasurface", "metasurface surrogate",
               "8 -> 4 x 500 + BN -> 3 ConvTranspose + Conv -> 300"),
        ),
    ),
    PaperExperiment(
        "gray-ramp",
        "Spectral separation of the perfect gray ramp",
        "section 4.1",
        PAPER_HARDWARE,
        (
            _n("seconds_4ink", "seconds per gray target, 4 inks", "~256 s", 256.0, "s", C),
            _n("hours_ramp", "hours for the 901-target ramp, 4 inks", "~64 h", 64.0, "h", C),
            _n("seconds_44ink", "seconds per gray target, 44 inks", "~840 s", 840.0, "s", C),
            _n("levels", "levels of the ramp", "901", 901.0, "", SETTING),
        ),
        "4 -> [100]*4 -> 31; 44 -> [50]*2 -> 31",
    ),
    PaperExperiment(
        "gradient",
        "Gradient baselines on the gray ramp (Fig. 2)",
        "Fig. 2, section 4.1",
        "the authors' own runs of the gradient methods; Gurobi for the MILP",
        (
            _n("na_seconds_a", "neural adjoint, seconds (first printer)", "62 s", 62.0, "s", H),
            _n("na_seconds_b", "neural adjoint, seconds (second printer)", "99 s", 99.0, "s", H),
            _n("tandem_seconds", "tandem network, seconds", "< 1 s", 1.0, "s", H),
            _n("error_sums", "error sums over the ramp", "plotted in Fig. 2, not stated",
               status=H),
            _n("certified", "gradient answers certified", "none", 0.0, "", H),
        ),
    ),
    PaperExperiment(
        "selection",
        "Material selection for a painting (eq. 6)",
        "section 4.2",
        PAPER_HARDWARE,
        (
            _n("seconds", "seconds for the painting's selection", "4,998 s", 4998.0, "s", C),
            _n("library", "inks in the library", "44", 44.0, "", SETTING),
        ),
        "44 inks, choose D",
    ),
    PaperExperiment(
        "integer",
        "Integer designs vs rounded continuous optima (Fig. 5)",
        "Fig. 5, section 4.3",
        PAPER_HARDWARE,
        (
            _n("photonics_integer", "nanospheres: mean error, integer optimum",
               "19.47", 19.47, E5, C),
            _n("photonics_rounded", "nanospheres: mean error, rounded continuous",
               "30.30", 30.30, E5, H),
            _n("photonics_seconds", "nanospheres: seconds per target", "44 s", 44.0, "s", C),
            _n("contoning_integer", "contoning: mean error, integer optimum", "1.14", 1.14, E5, C),
            _n("contoning_rounded", "contoning: mean error, rounded continuous",
               "1.72", 1.72, E5, H),
            _n("contoning_seconds", "contoning: seconds per target", "40 s", 40.0, "s", C),
        ),
        "4 -> 100 -> 100 -> 201; 11 -> [50]*3 -> 31",
    ),
    PaperExperiment(
        "hybrid",
        "The hybrid: gradient designs inside the MILP",
        "section 4.4, Fig. 6",
        "Gurobi, 8 threads",
        (
            _n("gap_min", "final gap, best target", "6 %", 6.0, "%", S),
            _n("gap_max", "final gap, worst target", "88 %", 88.0, "%", S),
            _n("seconds_min", "seconds run, shortest", "2,000 s", 2000.0, "s", S),
            _n("seconds_max", "seconds run, longest", "4,700 s", 4700.0, "s", S),
        ),
        "8 -> [150]*4 -> 31",
    ),
    PaperExperiment(
        "robustness",
        "Robust designs: the certified worst case (Fig. 7)",
        "section 4.5, Fig. 7",
        "Gurobi; the bound precomputation on a 256-core cluster",
        (
            _n("seconds_per_design", "seconds per design's worst case", "~64 s", 64.0, "s", C),
            _n("bounds_hours", "hours of bound precomputation", "3.64 h", 3.64, "h", M),
        ),
        "8 -> 4 x 500 + BN -> 3 ConvTranspose + Conv -> 300",
    ),
    PaperExperiment(
        "scalability",
        "Scalability in depth and width (Fig. 8)",
        "section 4.6, Fig. 8, section 5",
        PAPER_HARDWARE,
        (
            _n("trend_depth", "time to certify against depth (6-12 x 50)", "grows with depth",
               status=C),
            _n("trend_width", "time to certify against width (100-400)", "grows with width",
               status=C),
            _n("unstable", "unstable ReLUs against depth and width", "grow with both",
               status=M),
            _n("seconds_12x50", "seconds for the 12 x 50 net (section 5)", "under a minute",
               60.0, "s", C),
            _n("targets", "targets per net", "10", 10.0, "", SETTING),
        ),
        "8 -> [50]*6..12 -> 31; 8 -> [100..400] -> 31",
    ),
)  # fmt: skip

del C, S, H, M, E5

PAPER: dict[str, PaperExperiment] = {e.key: e for e in _EXPERIMENTS}
"""The paper's experiments by key: ``architectures``, ``gray-ramp``, ``gradient``,
``selection``, ``integer``, ``hybrid``, ``robustness``, ``scalability``."""
