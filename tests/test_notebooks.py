"""Every teaching notebook under ``notebooks/`` runs top to bottom with papermill.

Each notebook runs in its own quick mode (``QUICK = True`` injected after its cell tagged
``parameters``; its next cell sets the quick values) with its exercises answered by their
hidden solution cells (``SOLUTIONS = True``, and ``NSM_REQUIRE_ANSWERS=1`` so that an exercise
left without a solution fails its check), in a kernel named
``python3`` that sees this checkout of ``nsmlib`` (through ``PYTHONPATH``), and fails the test
if any cell raises: the notebooks' ``assert`` cells are part of the test suite.  The executed
copy goes to a temporary directory; the committed notebook is never touched.

With ``NSM_TEST_LOAD=n`` (``make test`` sets 2) the notebooks run beside ``n`` CPU-bound
processes (:func:`nsmlib.course.load.busy`), as on a class server during a lab: no notebook's
check may depend on having the machine to itself.

A second test keeps the committed notebooks clean: no outputs, no execution counts, a
``python3`` kernelspec and a ``parameters`` cell.  A third checks that each is a lesson: two or
more exercises (a cell tagged ``exercise`` with a ``...`` to replace, a hidden cell tagged
``solution`` that runs only under ``SOLUTIONS``, then a check cell) and a cell tagged ``paper``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from nsmlib.course.load import busy, load_from_env

REPO = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = REPO / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))

QUICK = {"QUICK": True, "SOLUTIONS": True}
"""What every notebook runs with here: its own quick mode (the values of its ``if QUICK:``
cell, right after the parameters cell), as a student would set it for a class exercise, and
its exercises answered by the hidden solution cells."""

TIMEOUT_S: dict[str, float] = {"01-relu-network-is-a-milp.ipynb": 180.0}
"""Wall seconds one notebook may take (file name -> seconds); others get DEFAULT_TIMEOUT_S."""

DEFAULT_TIMEOUT_S = 600.0


def _params(notebooks: list[Path]) -> list:
    return [
        pytest.param(
            nb,
            id=nb.name,
            marks=[
                pytest.mark.timeout(TIMEOUT_S.get(nb.name, DEFAULT_TIMEOUT_S) + 60.0),
                pytest.mark.slow,  # make test-fast leaves the notebooks out
            ],
        )
        for nb in notebooks
    ]


@pytest.fixture(scope="module")
def machine_load():
    """``NSM_TEST_LOAD`` busy processes beside the notebooks of this module (none when unset).

    Under pytest-xdist the suite's other workers count: ``make test`` hands the notebooks to one
    worker early, while the other runs the CPU-bound rest of the suite (the class load test
    first), so ``NSM_TEST_LOAD=2`` on two workers starts one busy process of its own."""
    others = max(0, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")) - 1)
    with busy(max(0, load_from_env() - others)) as procs:
        yield procs


def _load(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


@pytest.mark.parametrize("notebook", _params(NOTEBOOKS))
def test_notebook_runs(
    notebook: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, machine_load: list
) -> None:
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
    monkeypatch.setenv("NSM_REQUIRE_ANSWERS", "1")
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
    assert all(p.poll() is None for p in machine_load), "a busy process stopped during the run"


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
    assert any(line.startswith("SOLUTIONS = False") for line in lines), (
        f"{notebook.name}: the parameters cell sets SOLUTIONS = False (the students' default)"
    )


@pytest.mark.parametrize("notebook", [pytest.param(nb, id=nb.name) for nb in NOTEBOOKS])
def test_papermill_reads_every_parameter(notebook: Path) -> None:
    pm = pytest.importorskip("papermill")
    cell = next(c for c in _load(notebook)["cells"] if "parameters" in _tags(c))
    names = {
        line.split("=")[0].strip()
        for line in "".join(cell["source"]).splitlines()
        if line[:1].isidentifier() and "=" in line
    }
    found = set(pm.inspect_notebook(str(notebook)))
    assert names <= found, f"{notebook.name}: papermill cannot read {sorted(names - found)}"


def _tags(cell: dict) -> list[str]:
    return cell.get("metadata", {}).get("tags", [])


@pytest.mark.parametrize("notebook", [pytest.param(nb, id=nb.name) for nb in NOTEBOOKS])
def test_notebook_is_a_lesson(notebook: Path) -> None:
    cells = _load(notebook)["cells"]
    src = ["".join(c["source"]) for c in cells]
    exercises = [i for i, c in enumerate(cells) if "exercise" in _tags(c)]
    assert len(exercises) >= 2, f"{notebook.name}: needs two or more cells tagged 'exercise'"
    for k, i in enumerate(exercises):
        end = exercises[k + 1] if k + 1 < len(exercises) else len(cells)
        assert cells[i]["cell_type"] == "code" and "..." in src[i], (
            f"{notebook.name}: exercise cell {i} is code with a `...` for the student"
        )
        after = range(i + 1, end)
        solutions = [j for j in after if "solution" in _tags(cells[j])]
        assert len(solutions) == 1, f"{notebook.name}: exercise cell {i} needs one solution cell"
        j = solutions[0]
        assert src[j].lstrip().startswith("if SOLUTIONS:"), (
            f"{notebook.name}: solution cell {j} runs only under `if SOLUTIONS:`"
        )
        assert cells[j]["metadata"].get("jupyter", {}).get("source_hidden") is True, (
            f"{notebook.name}: solution cell {j} is hidden (metadata jupyter.source_hidden)"
        )
        checks = [m for m in range(j + 1, end) if "check(" in src[m]]
        assert checks, f"{notebook.name}: exercise cell {i} needs a check cell after its solution"
    papers = [i for i, c in enumerate(cells) if "paper" in _tags(c)]
    assert papers, f"{notebook.name}: needs a cell tagged 'paper' (the paper beside us)"
    assert any("beside(" in src[i] for i in papers), (
        f"{notebook.name}: the paper cell calls nsmlib.course.beside"
    )
