"""The example notebooks run from top to bottom (their figures and scenes made by the run) and
are stored without outputs."""

from __future__ import annotations

import re
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted(
    (Path(__file__).resolve().parent.parent / "examples" / "notebooks").glob("*.ipynb")
)


def test_there_are_the_four_notebooks():
    assert [p.name for p in NOTEBOOKS] == [
        "book_examples.ipynb",
        "elbow_adaptive.ipynb",
        "elbow_computed_torque.ipynb",
        "elbow_motors.ipynb",
    ]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
@pytest.mark.slow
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
    if path.stem in ("elbow_computed_torque", "elbow_adaptive"):  # the Meshcat view inline
        html = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
        assert html and "MeshCat" in html[-1] and "<iframe" in html[-1]


#: The robodyn extra that brings each optional module a notebook may use.
EXTRAS = {"sympy": "symbolic", "matplotlib": "viz", "meshcat": "viz"}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_a_notebook_opens_by_naming_the_extras_it_needs(path):
    """Under `pip install ".[docs,viz]"` the symbolic notebook failed on `import sympy`: its
    first cell says what to install, for every optional module its code uses."""
    cells = nbformat.read(path, as_version=4).cells
    assert cells[0].cell_type == "markdown"
    named = re.search(r'pip install "robodyn\[([\w,]+)\]"', cells[0].source)
    assert named, f'{path.name}\'s first cell names no `pip install "robodyn[...]"`'
    code = "\n".join(c.source for c in cells if c.cell_type == "code")
    used = {m for m in EXTRAS if re.search(rf"\bimport {m}\b", code)}
    if "rd.Viewer" in code:
        used.add("meshcat")
    if "symbolic" in code:
        used.add("sympy")
    assert {EXTRAS[m] for m in used} <= set(named.group(1).split(","))
