"""Where the robot model files and the scenario files are (no Drake import).

A checkout (the editable install the Makefile makes) reads the repository's own ``models/`` and
``diagrams/`` folders, so edits there take effect at once. A non-editable install (a wheel)
carries copies of both folders as package data, ``lipwalk_drake/_data/models`` and
``lipwalk_drake/_data/diagrams`` (see ``pyproject.toml``), and reads those.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = _PACKAGE.parent


def data_dir(name: str) -> Path:
    """The folder ``name`` (``"models"`` or ``"diagrams"``): the checkout's, else the wheel's."""
    if name not in ("models", "diagrams"):
        raise ValueError(f"data folder {name!r}: one of 'models', 'diagrams'")
    repo = _CHECKOUT / name
    if (_CHECKOUT / "pyproject.toml").is_file() and repo.is_dir():
        return repo
    return _PACKAGE / "_data" / name
