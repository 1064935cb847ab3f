"""Execute every research notebook on a small size, so they never rot.

The notebooks read ``TASKING_OPT_NB_SMALL=1`` and shrink their problems.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

NOTEBOOK_DIR = Path(__file__).parents[1] / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
#: notebooks that take 20-40 s even small: run with ``-m slow``
SLOW = {"03_solver_comparison", "04_fleet"}


@pytest.mark.parametrize("path", [
    pytest.param(p, id=p.stem,
                 marks=[pytest.mark.slow] if p.stem in SLOW else [])
    for p in NOTEBOOKS])
def test_notebook_runs(path: Path, tmp_path: Path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("TASKING_OPT_NB_SMALL", "1")
    monkeypatch.setenv("TASKING_OPT_NB_OUT", str(tmp_path))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
    )
    client.execute()
    errors = [
        o for c in nb.cells if c.cell_type == "code"
        for o in c.get("outputs", []) if o.get("output_type") == "error"
    ]
    assert not errors
    assert os.listdir(tmp_path), "the notebook wrote no figure or file"


#: notebook -> its cell list in notebooks/build_notebooks.py
BUILT = {"01_quickstart": "QUICKSTART",
         "02_orbit_uncertainty": "UNCERTAINTY",
         "03_solver_comparison": "COMPARISON",
         "04_fleet": "FLEET"}


def test_notebooks_are_the_built_ones():
    """Each committed notebook holds the cells build_notebooks.py writes
    (so the reviewed source is what runs), and its setup reads the
    small-run switch that test_notebook_runs sets."""
    nbformat = pytest.importorskip("nbformat")
    spec = importlib.util.spec_from_file_location(
        "build_notebooks", NOTEBOOK_DIR / "build_notebooks.py")
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    assert sorted(p.stem for p in NOTEBOOKS) == sorted(BUILT)
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        cells = getattr(build, BUILT[path.stem])
        assert [(c.cell_type, c.source) for c in nb.cells] == [
            (c.cell_type, c.source) for c in cells], path.name
        assert 'os.environ.get("TASKING_OPT_NB_SMALL")' in nb.cells[1].source
