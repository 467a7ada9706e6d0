"""The teaching notebooks in notebooks/ are stored clean and run top to bottom (nbclient,
kernel python3, cwd notebooks/), so a change that breaks one fails the suite. Each has two or
three exercises: an exercise cell (tag "exercise", its variable set to `...`, the reference
solution in the cell's metadata, encoded by modes.exercises.encode_solution so that reading
the .ipynb does not show it) followed by a hidden answer-check cell (metadata
jupyter.source_hidden). The suite runs every notebook with the decoded reference solutions put
into the exercise cells, so each hidden check must print "correct"."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import pytest

from modes.exercises import SOLUTION_KEY, check, decode_solution

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
PATHS = sorted(NOTEBOOKS.glob("*.ipynb"))
SECTIONS = ("## Parameters", "## Setup", "## Run", "## Analysis", "## Exercises")
BUDGET_S = 120.0  # whole notebook; each measured at 6-21 s on the 2-core machine (docs/sweeps.md)


def test_there_are_notebooks():
    assert [p.name[:2] for p in PATHS] == ["01", "02", "03", "04", "05", "06"]


def _exercises(nb) -> list[tuple[int, dict]]:  # noqa: ANN001
    return [(i, c) for i, c in enumerate(nb.cells) if "exercise" in c.metadata.get("tags", [])]


@pytest.mark.parametrize("path", PATHS, ids=lambda p: p.stem)
def test_notebook_is_clean_and_has_the_sections(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, "store without outputs"
    headers = [
        line.strip()
        for c in nb.cells
        if c.cell_type == "markdown"
        for line in c.source.splitlines()
        if line.startswith("## ")
    ]
    for s in SECTIONS:
        assert s in headers, f"{path.name} lacks the section {s!r}"
    assert nb.metadata["kernelspec"]["name"] == "python3"


@pytest.mark.parametrize("path", PATHS, ids=lambda p: p.stem)
def test_exercises_have_hidden_answer_checks(path):
    """2 or 3 exercises; each is unanswered (`...`) as stored, carries a solution, and is
    followed by a hidden cell that calls check() with its id."""
    nb = nbformat.read(path, as_version=4)
    ex = _exercises(nb)
    assert 2 <= len(ex) <= 3, len(ex)
    for i, cell in ex:
        meta = cell.metadata["exercise"]
        assert "= ..." in cell.source and decode_solution(meta[SOLUTION_KEY]).strip()
        nxt = nb.cells[i + 1]
        assert nxt.cell_type == "code" and nxt.metadata["jupyter"]["source_hidden"] is True
        assert f'check("{meta["id"]}"' in nxt.source


@pytest.mark.parametrize("path", PATHS, ids=lambda p: p.stem)
def test_notebook_runs_and_the_solutions_pass_the_checks(path):
    nb = nbformat.read(path, as_version=4)
    ids = []
    for _, cell in _exercises(nb):
        cell.source = decode_solution(cell.metadata["exercise"][SOLUTION_KEY])
        ids.append(cell.metadata["exercise"]["id"])
    client = nbclient.NotebookClient(
        nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOKS)}}
    )
    t0 = time.perf_counter()
    client.execute()
    wall = time.perf_counter() - t0
    outs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outs if o.output_type == "error"]
    text = "".join(o.get("text", "") for o in outs if o.output_type == "stream")
    for i in ids:
        assert f"exercise {i}: correct" in text, i
    assert wall < BUDGET_S, f"{path.name} took {wall:.0f} s"
    if path.name.startswith("01"):  # the slider cell: a widget with ipywidgets, else a figure
        cell = next(c for c in nb.cells if "slider" in c.metadata.get("tags", []))
        kinds = {k for o in cell.outputs for k in o.get("data", {})}
        if importlib.util.find_spec("ipywidgets") is None:
            assert "image/png" in kinds and "static figure" in "".join(
                o.get("text", "") for o in cell.outputs)  # fmt: skip
        else:
            assert "application/vnd.jupyter.widget-view+json" in kinds


def test_check_helper(capsys):
    """modes.exercises.check: `...` is 'not attempted' (False), a match within rtol is True,
    anything else raises."""
    assert check("x", ..., 1.0) is False
    assert "not attempted" in capsys.readouterr().out
    assert check("x", 1.004, 1.0, rtol=0.005) is True
    assert check("x", [1.0, 2.0], [1.0, 2.0 + 1e-12], rtol=1e-9) is True
    with pytest.raises(AssertionError, match="not the expected"):
        check("x", 1.02, 1.0, rtol=0.005)
    with pytest.raises(AssertionError, match="shape"):
        check("x", [1.0], [1.0, 2.0])


@pytest.mark.parametrize("path", PATHS, ids=lambda p: p.stem)
def test_solutions_are_not_readable_in_the_notebook_file(path):
    """No solution appears as text anywhere in the .ipynb: not in the metadata (as on main,
    `"exercise": {"solution": "sigma_50 = (1 + lam) * 50.0 / ..."}`: readable by the students
    the exercise tests, issue 21), not in a cell; the hidden checks show no literal answer
    (on main 6.2's check compared with `2.785293563405282 / 2`)."""
    raw = path.read_text()
    nb = nbformat.read(path, as_version=4)
    for _, cell in _exercises(nb):
        meta = cell.metadata["exercise"]
        assert "solution" not in meta, "a plain-text solution in the metadata"
        sol = decode_solution(meta[SOLUTION_KEY])
        rhs = sol.split("=", 1)[1].strip()
        assert sol not in raw and rhs not in raw, sol
    assert "2.785293563405282" not in raw and "2.7852" not in raw
