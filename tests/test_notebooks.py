"""The notebooks run top to bottom (slow: each compiles real rollouts), and are stored clean."""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
NAMES = [p.stem for p in NOTEBOOKS]


def test_notebooks__the_three_exist():
    """quickstart, tuning and tournament notebooks are shipped."""
    assert {"quickstart", "tuning", "tournament"} <= set(NAMES)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=NAMES)
def test_notebook__valid_clean_and_imports_urwpg_first(path):
    """Each notebook is valid nbformat 4, stores no outputs, and imports urwpg_jax before jax."""
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    cells = [c for c in nb.cells if c.cell_type == "code"]
    assert cells, "no code cells"
    for c in cells:
        assert not c.get("outputs") and c.get("execution_count") is None, "commit notebooks without outputs"
    first = cells[0].source
    assert "import urwpg_jax" in first and first.index("import urwpg_jax") < first.index("import jax\n")
    assert "URWPG_NOTEBOOK_QUICK" in first, "the first cell must read the quick-budget switch"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=NAMES)
def test_notebook__runs_top_to_bottom_on_a_small_budget(path, tmp_path):
    """Execute the notebook with nbclient (URWPG_NOTEBOOK_QUICK=1): no cell raises."""
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    env = {
        "URWPG_NOTEBOOK_QUICK": "1",
        "URWPG_NOTEBOOK_OUT": str(tmp_path / "out"),
        "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
        "MPLBACKEND": "Agg",
    }
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # the kernel inherits this process's environment
    try:
        client = NotebookClient(
            nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
        )
        client.execute()
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    produced = sorted(p.name for p in (tmp_path / "out").rglob("*") if p.is_file())
    assert produced, "the notebook wrote nothing under URWPG_NOTEBOOK_OUT"
    if path.stem == "quickstart":
        assert {"quickstart.npz", "quickstart.gif", "quickstart.png"} <= set(produced)
