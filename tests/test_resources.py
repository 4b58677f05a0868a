"""Where the model and scenario files come from: the checkout, or the copies a wheel carries."""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path

import pytest

from lipwalk_drake import resources

REPO = Path(__file__).resolve().parent.parent


def test_a_checkout_reads_its_own_folders():
    assert resources.data_dir("models") == REPO / "models"
    assert resources.data_dir("diagrams") == REPO / "diagrams"


def test_an_installed_package_reads_its_package_data(monkeypatch, tmp_path):
    monkeypatch.setattr(resources, "_CHECKOUT", tmp_path)  # no pyproject.toml there
    pkg = Path(resources.__file__).resolve().parent
    assert resources.data_dir("models") == pkg / "_data" / "models"
    assert resources.data_dir("diagrams") == pkg / "_data" / "diagrams"


def test_unknown_folder_is_refused():
    with pytest.raises(ValueError, match="'models', 'diagrams'"):
        resources.data_dir("notebooks")


@pytest.mark.parametrize("folder", ["models", "diagrams"])
def test_the_wheel_carries_every_file_of_the_folder(folder):
    """pyproject.toml maps the folder into the package and its package-data globs match every
    file in it (a new kind of model file must be added there, or a wheel would lack it)."""
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    package = f"lipwalk_drake._data.{folder}"
    assert package in cfg["packages"]
    assert cfg["package-dir"][package] == folder
    globs = cfg["package-data"][package]
    files = [p.name for p in (REPO / folder).iterdir() if p.is_file()]
    assert files
    missing = [f for f in files if not any(fnmatch.fnmatch(f, g) for g in globs)]
    assert not missing, f"{folder}/ files no package-data glob matches: {missing}"


def test_every_subpackage_is_listed():
    """The package list in pyproject.toml is explicit (for the data mapping): it must name every
    folder of lipwalk_drake/ with an __init__.py."""
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {
        ".".join(p.parent.relative_to(REPO).parts)
        for p in (REPO / "lipwalk_drake").rglob("__init__.py")
    }
    assert found <= set(cfg["packages"]), sorted(found - set(cfg["packages"]))
