"""The example notebook (examples/research.ipynb) runs from top to bottom (nbclient + ipykernel)."""

import os

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
pytest.importorskip("matplotlib")
pytest.importorskip("dask.distributed")

NB = os.path.join(os.path.dirname(__file__), "..", "..", "..", "examples", "research.ipynb")


@pytest.mark.skipif(not os.path.exists(NB), reason="the repository's examples/ is not here")
def test_example_notebook_executes(tmp_path):
    nb = nbformat.read(NB, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    texts = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "certified at every waypoint: True" in texts
