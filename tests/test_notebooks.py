"""The example notebooks run from top to bottom (their figures and scenes made by the run) and
are stored without outputs."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted(
    (Path(__file__).resolve().parent.parent / "examples" / "notebooks").glob("*.ipynb")
)


def test_there_are_the_three_notebooks():
    assert [p.name for p in NOTEBOOKS] == [
        "book_examples.ipynb",
        "elbow_computed_torque.ipynb",
        "elbow_motors.ipynb",
    ]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_a_notebook_is_stored_without_outputs_and_runs(path, tmp_path):
    notebook = nbformat.read(path, as_version=4)
    assert all(not cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code")
    NotebookClient(
        notebook,
        timeout=600,
        kernel_name="python3",
        resources={"metadata": {"path": str(tmp_path)}},
    ).execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    kinds = {key for o in outputs for key in o.get("data", {})}
    assert "image/png" in kinds  # the plots
    if path.stem == "elbow_computed_torque":
        html = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
        assert html and "MeshCat" in html[-1] and "<iframe" in html[-1]
