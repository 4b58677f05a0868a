"""Every notebook in notebooks/ runs headless, shortened, without an error or a deprecation.

Each notebook is executed by a fresh ipykernel (nbclient) with LIPWALK_NOTEBOOK_DURATION=0.5
and MPLBACKEND=Agg. A first, injected cell turns every DeprecationWarning into an error, so a
deprecated call anywhere fails the cell; stderr outputs are checked for warnings too. The
executor itself is shown to fail on an injected error and an injected deprecation.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from conftest import REPO

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
from nbclient.exceptions import CellExecutionError  # noqa: E402

NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))
STRICT = (
    "import warnings\n"
    "warnings.simplefilter('error', DeprecationWarning)\n"
    "warnings.simplefilter('error', PendingDeprecationWarning)"
)


def execute(path: Path, tmp: Path, timeout: int = 600):
    """Execute the notebook at ``path`` in its folder; returns the executed notebook.

    Raises:
        CellExecutionError: on the first failing cell.
        AssertionError: if a cell printed a DeprecationWarning to stderr.
    """
    nb = nbformat.read(path, as_version=4)
    nb.cells.insert(0, nbformat.v4.new_code_cell(STRICT))
    env = {
        "LIPWALK_NOTEBOOK_DURATION": "0.5",
        "LIPWALK_NOTEBOOK_OUT": str(tmp),
        "MPLBACKEND": "Agg",
        "PYTHONWARNINGS": "error::DeprecationWarning",
    }
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        client = nbclient.NotebookClient(
            nb,
            timeout=timeout,
            kernel_name="python3",
            resources={"metadata": {"path": path.parent}},
        )
        client.execute()
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream" and out.get("name") == "stderr":
                assert "DeprecationWarning" not in out["text"], out["text"]
    return nb


def test_there_are_three_committed_notebooks_without_outputs():
    names = [p.stem for p in NOTEBOOKS]
    assert len(names) >= 3, names
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        nbformat.validate(nb)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [], f"{path.name} is committed with outputs"
                assert cell.execution_count is None, f"{path.name} has execution counts"


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path):
    nb = execute(path, tmp_path)
    images = sum(
        1
        for cell in nb.cells
        for out in cell.get("outputs", [])
        if "image/png" in out.get("data", {})
    )
    assert images >= 2, f"{path.name} displayed {images} figures"


def _tiny(tmp_path: Path, source: str) -> Path:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nb.cells = [nbformat.v4.new_code_cell("x = 1"), nbformat.v4.new_code_cell(source)]
    path = tmp_path / "tiny.ipynb"
    nbformat.write(nb, path)
    return path


def test_executor_fails_on_an_injected_error(tmp_path):
    with pytest.raises(CellExecutionError, match="injected failure"):
        execute(_tiny(tmp_path, "raise RuntimeError('injected failure')"), tmp_path, timeout=120)


def test_executor_fails_on_a_deprecation_warning(tmp_path):
    src = "import warnings\nwarnings.warn('old API', DeprecationWarning)"
    with pytest.raises(CellExecutionError, match="old API"):
        execute(_tiny(tmp_path, src), tmp_path, timeout=120)


def test_executor_passes_a_clean_notebook(tmp_path):
    nb = execute(_tiny(tmp_path, "print(x + 1)"), tmp_path, timeout=120)
    assert "2" in nb.cells[-1].outputs[0]["text"]
