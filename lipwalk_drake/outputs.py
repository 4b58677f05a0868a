"""Write a Run to disk: replay.html, log.npz, summary.json, figures/ — each atomically."""

from __future__ import annotations

import dataclasses as dc
import io
import json
import math
import tempfile
from pathlib import Path

import numpy as np

from lipwalk_drake.files import write_atomic
from lipwalk_drake.simulate import Run

__all__ = ["check_writable", "write_diagram", "write_run", "write_atomic"]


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


def write_run(run: Run, out: Path, *, figures: bool = True) -> dict[str, Path]:
    """Write ``replay.html`` (if recorded), ``log.npz``, ``summary.json`` and, with ``figures``,
    the paper's figures as PNG and SVG into ``out/figures/`` (see :mod:`lipwalk_drake.plots`)."""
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
    if figures:
        from lipwalk_drake.plots import write_figures

        write_figures(run, out / "figures")
        written["figures"] = out / "figures"
    return written


def write_diagram(
    scenario, out: Path, *, max_depth: int | None = None, dot: str | None = None
) -> tuple[dict[str, Path], str | None]:
    """Write the scenario's system diagram: ``diagram.dot`` always, ``diagram.svg`` with ``dot``.

    Args:
        scenario: a validated :class:`lipwalk_drake.scenario.Scenario` (built without Meshcat
            when ``scenario.output.meshcat`` is false).
        out: the folder.
        max_depth: subdiagram levels to expand (None: all).
        dot: the Graphviz ``dot`` program; None looks it up on PATH.

    Returns:
        (written files by kind, a message for the user or None): the message says why there
        is no SVG (``dot`` missing or failed) and how to make one from the .dot file.
    """
    import shutil
    import subprocess

    from lipwalk_drake.diagram import build_diagram

    out.mkdir(parents=True, exist_ok=True)
    built = build_diagram(scenario)
    kwargs = {} if max_depth is None else {"max_depth": max_depth}
    text = built.diagram.GetGraphvizString(**kwargs)
    dot_path = out / "diagram.dot"
    write_atomic(dot_path, text.encode())
    written = {"graphviz": dot_path}
    exe = dot if dot is not None else shutil.which("dot")
    hint = f"dot -Tsvg {dot_path} -o {out / 'diagram.svg'}"
    if exe is None or shutil.which(exe) is None:
        return written, (
            "Graphviz `dot` is not installed, so only the Graphviz text was written "
            f"({dot_path}); install Graphviz (e.g. `apt-get install graphviz`) and run: {hint}"
        )
    try:
        proc = subprocess.run(
            [exe, "-Tsvg"], input=text.encode(), capture_output=True, timeout=120, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        return written, f"`{exe}` failed ({err}); only {dot_path} was written"
    if proc.returncode != 0:
        err = proc.stderr.decode(errors="replace").strip()
        return written, f"`{exe} -Tsvg` failed ({err}); only {dot_path} was written"
    svg_path = out / "diagram.svg"
    write_atomic(svg_path, proc.stdout)
    written["svg"] = svg_path
    return written, None
