"""docs/tutorial.ipynb runs from start to end (nbclient) and shows what it says it shows."""
import time
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).parents[1] / "docs" / "tutorial.ipynb"


@pytest.mark.slow
def test_tutorial_notebook_executes_and_shows_its_pictures(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")   # stored clean
    t0 = time.perf_counter()
    nbclient.NotebookClient(nb, timeout=240, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    assert time.perf_counter() - t0 < 120
    shown = {}
    for cell in nb.cells:
        if cell.cell_type == "code":
            for out in cell.outputs:
                assert out.output_type != "error"
                shown.setdefault(cell.source.splitlines()[-1], []).append(out.get("data", {}))
    packing, = shown["packing"]
    assert packing["text/plain"].startswith("Packing(jammed, triangle n=10")
    assert len(packing["text/plain"]) < 200 and "image/png" in packing
    assert "image/png" in shown["packing.draw(region=(2, 6, 2, 6))"][0]
    assert "image/png" in shown["plt.show()"][0]
    table = shown['aggregate[["model", "mu", "jammed", "z_J_mean", "z_J_sem", "n_m_mean"]]'][0]
    assert table["text/plain"].count("coulomb") == 3 and table["text/plain"].count("triangle") == 3
