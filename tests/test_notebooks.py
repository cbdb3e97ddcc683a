"""Every teaching notebook under ``notebooks/`` runs top to bottom with papermill.

Each notebook runs in its own quick mode (``QUICK = True`` injected after its cell tagged
``parameters``; its next cell sets the quick values), in a kernel named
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

QUICK = {"QUICK": True}
"""What every notebook runs with here: its own quick mode (the values of its ``if QUICK:``
cell, right after the parameters cell), as a student would set it for a class exercise."""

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
        parameters=QUICK,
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
    lines = "".join(tagged[0]["source"]).splitlines()
    assert lines[0].startswith("QUICK = False  # True: "), (
        f"{notebook.name}: the parameters cell opens with QUICK = False and the run time of"
        " each mode"
    )
    assert " s" in lines[0] and "@" not in lines[0], f"{notebook.name}: state the run times"
