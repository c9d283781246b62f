"""docs/python-analysis.ipynb runs top to bottom (nbclient) and prints the
shipped drop's figures."""

import pathlib

import nbformat
from nbclient import NotebookClient

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_the_analysis_notebook_runs_and_plots():
    nb = nbformat.read(ROOT / "docs" / "python-analysis.ipynb", as_version=4)
    client = NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(ROOT / "docs")}}
    )
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "Vval 157.006 1/s, sliding max 157.077 1/s" in text
    assert any("image/png" in o.get("data", {}) for o in outputs)
