"""Every teaching notebook under ``notebooks/`` runs top to bottom with papermill.

Each notebook gets the quick parameters of :data:`QUICK` (keyed by file name, default none:
its own parameters cell) injected after its cell tagged ``parameters``, runs in a kernel named
``python3`` that sees this checkout of ``nsmlib`` (through ``PYTHONPATH``), and fails the test
if any cell raises: the notebooks' ``assert`` cells are part of the test suite.  The executed
copy goes to a temporary directory; the committed notebook is never touched.

A second test keeps the committed notebooks clean: no outputs, no execution counts, a
``python3`` kernelspec and a ``parameters`` cell.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = REPO / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))

QUICK: dict[str, dict] = {
    "01-relu-network-is-a-milp.ipynb": {"GRID_2D": 100, "GRID_CHECK": 200, "TIME_LIMIT": 10.0},
    "02-surrogates-of-physical-processes.ipynb": {
        "N_TRAIN": 1500,
        "N_TRAIN_NANO": 200,
        "EPOCHS": 5,
        "N_HELD_OUT": 200,
        "N_HELD_OUT_NANO": 60,
    },
    "03-spectral-separation.ipynb": {"N_TARGETS": 3, "TIME_LIMIT": 4.0},
    "04-bounds-and-stable-neurons.ipynb": {
        "T_MAX": 0.01,
        "N_SAMPLES": 5000,
        "N_TARGETS": 1,
        "TIME_LIMIT": 2.0,
    },
    "05-material-selection.ipynb": {
        "TIME_LIMIT": 10.0,
        "N_CANDIDATES": 6,
        "GA_POPULATION": 6,
        "GA_GENERATIONS": 4,
        "REPRO_STRIDE": 8,
    },
    "06-integer-constrained-design.ipynb": {
        "N_PHOTONICS": 2,
        "N_CONTONING": 2,
        "TIME_LIMIT": 3.0,
        "TIME_LIMIT_INTEGER": 4.0,
        "T_MAX": 0.02,
        "SEARCH_STEPS": 100,
        "N_STACKS": 2,
        "N_RANDOM": 2000,
    },
    "07-robustness.ipynb": {
        "N_STARTS": 12,
        "N_DESIGNS": 2,
        "EPS_CURVE": [0.01],
        "TIME_LIMIT": 8.0,
        "N_SAMPLES": 3000,
    },
    "08-gradient-vs-milp.ipynb": {
        "N_GRAY": 2,
        "NA_STARTS": 16,
        "NA_MAX_ITER": 300,
        "TANDEM_SAMPLES": 1024,
        "TANDEM_EPOCHS": 40,
        "TIME_LIMIT": 4.0,
    },
    "09-the-hybrid.ipynb": {
        "GRAY_LEVELS": [0.45],
        "TIME_LIMIT": 15.0,
        "TIME_LIMIT_REACHABLE": 12.0,
    },
    "10-branch-and-bound-seen.ipynb": {"N_GRAY": 1, "TIME_LIMIT": 10.0, "SAMPLES_PER_NODE": 50},
    "11-many-targets-at-once.ipynb": {"QUICK": True, "TIME_LIMIT": 20.0},
    "12-robust-designs.ipynb": {"QUICK": True},
}
"""Parameters that keep each notebook's test run short (file name -> papermill parameters)."""

TIMEOUT_S: dict[str, float] = {"01-relu-network-is-a-milp.ipynb": 180.0}
"""Wall seconds one notebook may take (file name -> seconds); others get DEFAULT_TIMEOUT_S."""

DEFAULT_TIMEOUT_S = 600.0


def _params(notebooks: list[Path]) -> list:
    return [
        pytest.param(
            nb,
            id=nb.name,
            marks=pytest.mark.timeout(TIMEOUT_S.get(nb.name, DEFAULT_TIMEOUT_S) + 60.0),
        )
        for nb in notebooks
    ]


def _load(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


@pytest.mark.parametrize("notebook", _params(NOTEBOOKS))
def test_notebook_runs(notebook: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pm = pytest.importorskip(
        "papermill", reason="papermill is not installed (pip install -e '.[test]')"
    )
    pytest.importorskip("ipykernel", reason="ipykernel is not installed: no python3 kernel")
    # the kernel inherits this environment: make it import this checkout of nsmlib
    paths = [str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])]
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(paths))
    monkeypatch.setenv("JUPYTER_PLATFORM_DIRS", "1")
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    timeout = TIMEOUT_S.get(notebook.name, DEFAULT_TIMEOUT_S)
    out = tmp_path / notebook.name
    pm.execute_notebook(
        str(notebook),
        str(out),
        parameters=QUICK.get(notebook.name, {}),
        kernel_name="python3",
        cwd=str(notebook.parent),
        execution_timeout=int(timeout),  # per cell; the whole run is bounded by the mark
        progress_bar=False,
        log_output=False,
    )
    executed = _load(out)
    errors = [
        o
        for cell in executed["cells"]
        for o in cell.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors, errors


@pytest.mark.parametrize("notebook", [pytest.param(nb, id=nb.name) for nb in NOTEBOOKS])
def test_notebook_is_committed_clean(notebook: Path) -> None:
    nb = _load(notebook)
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    for cell in code:
        assert cell.get("outputs") == [], f"{notebook.name}: outputs committed (nbstripout it)"
        assert cell.get("execution_count") is None, f"{notebook.name}: execution count committed"
    tagged = [c for c in code if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1, f"{notebook.name}: needs exactly one cell tagged 'parameters'"
    unknown = set(QUICK.get(notebook.name, {})) - {
        line.split("=")[0].strip()
        for line in "".join(tagged[0]["source"]).splitlines()
        if "=" in line and not line.lstrip().startswith("#")
    }
    assert not unknown, (
        f"{notebook.name}: quick parameters {unknown} are not in its parameters cell"
    )
