"""Write a Run to disk: replay.html, log.npz, summary.json — each atomically (temp + rename)."""

from __future__ import annotations

import dataclasses as dc
import io
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from lipwalk_drake.simulate import Run

__all__ = ["check_writable", "write_run", "write_atomic"]


def check_writable(out: Path) -> None:
    """Create ``out`` and prove it is writable, before any simulation.

    Raises:
        PermissionError / OSError: naming the folder.
    """
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".probe-"):
            pass
    except OSError as err:
        raise OSError(f"output folder {out} is not writable: {err.strerror or err}") from None


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _plain(obj):
    """JSON-ready copy: numpy to Python, non-finite floats to None (strict JSON has no NaN)."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_run(run: Run, out: Path) -> dict[str, Path]:
    """Write ``replay.html`` (if recorded), ``log.npz`` and ``summary.json`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    buf = io.BytesIO()
    np.savez_compressed(buf, **run.arrays)
    write_atomic(out / "log.npz", buf.getvalue())
    written["log"] = out / "log.npz"
    summary = {"scenario": dc.asdict(run.scenario), **run.summary()}
    text = json.dumps(_plain(summary), indent=2, allow_nan=False)
    write_atomic(out / "summary.json", text.encode())
    written["summary"] = out / "summary.json"
    meshcat = run.built.meshcat if run.built is not None else None
    if meshcat is not None and run.built.visualizer is not None:
        write_atomic(out / "replay.html", meshcat.StaticHtml().encode())
        written["replay"] = out / "replay.html"
    return written
