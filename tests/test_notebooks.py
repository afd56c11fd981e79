"""The notebooks run top to bottom (small sizes: ``JAXDEM_NOTEBOOK_SIZE=small``) and are
stored with their outputs, without errors."""

import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

pytestmark = pytest.mark.slow  # the slow tier (docs/development.md, "Tests")


FOLDER = Path(__file__).parent.parent / "notebooks"
NOTEBOOKS = ("hexagon_element", "calibration", "monte_carlo", "main_job")


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_and_is_stored_with_outputs(name, monkeypatch):
    stored = nbformat.read(FOLDER / f"{name}.ipynb", as_version=4)
    code = [c for c in stored.cells if c.cell_type == "code"]
    assert all(c.outputs or not c.source for c in code[2:]) and not any(
        o.output_type == "error" for c in code for o in c.outputs)
    assert sum("image/png" in o.get("data", {}) for c in code for o in c.outputs) >= 2
    monkeypatch.setenv("JAXDEM_NOTEBOOK_SIZE", "small")
    fresh = nbformat.read(FOLDER / f"{name}.ipynb", as_version=4)
    NotebookClient(fresh, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(FOLDER)}}).execute()
    assert not any(o.output_type == "error" for c in fresh.cells if c.cell_type == "code" for o in c.outputs)
    assert os.environ["JAXDEM_NOTEBOOK_SIZE"] == "small"
