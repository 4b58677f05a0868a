"""Write a Run to disk: replay.html, log.npz, summary.json, figures/ — each atomically.

A folder written again holds only the new outputs: each writer removes, after writing, the
files of its own kind that it did not write this time (:func:`remove_stale`; e.g. the
``replay.html`` of an earlier run when this one ran with ``--no-replay``). Files lipwalk does
not write are never touched, so ``--out`` may point at a folder that holds other things.
Nothing is created before the input is known to be valid: :func:`check_writable` only probes.
"""

from __future__ import annotations

import dataclasses as dc
import io
import json
import math
import shutil
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from lipwalk_drake.files import write_atomic
from lipwalk_drake.simulate import Run

__all__ = [
    "DIAGRAM_OUTPUTS",
    "RUN_OUTPUTS",
    "OutputError",
    "check_writable",
    "figure_files",
    "remove_stale",
    "remove_stale_runs",
    "write_atomic",
    "write_diagram",
    "write_run",
]


class OutputError(OSError):
    """An output folder that cannot be written; the message names it and says why."""


def figure_files() -> dict[str, None]:
    """The file names of :data:`lipwalk_drake.plots.FIGURES` in both formats (PNG, SVG)."""
    from lipwalk_drake.plots import FIGURES

    return {f"{name}.{ext}": None for name in FIGURES for ext in ("png", "svg")}


#: What ``lipwalk run`` writes into its folder: name -> None for a file, or the names a
#: folder holds (see :func:`remove_stale`).
RUN_OUTPUTS: dict[str, object] = {
    "replay.html": None,
    "log.npz": None,
    "summary.json": None,
    "figures": figure_files,
}
#: What ``lipwalk diagram`` writes.
DIAGRAM_OUTPUTS: dict[str, object] = {"diagram.dot": None, "diagram.svg": None}


def check_writable(out: Path) -> None:
    """Prove that folder ``out`` can be made and written, without creating anything.

    Probes ``out`` itself when it exists, else its nearest existing ancestor (a temporary file
    made and removed at once), so a command that then fails on its input leaves no folder.

    Raises:
        OutputError: naming the folder and why (a file in the way, no permission, ...).
    """
    probe = Path(out)
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"output folder {out} is not writable: {probe} is not a folder")
    try:
        with tempfile.NamedTemporaryFile(dir=probe, prefix=".lipwalk-probe-"):
            pass
    except OSError as err:
        raise OutputError(f"output folder {out} is not writable: {err.strerror or err}") from None


def remove_stale(folder: Path, known: Mapping[str, object], written: Iterable[Path]) -> list[Path]:
    """Remove from ``folder`` the outputs of ``known`` that this writer did not write now.

    Args:
        folder: the output folder.
        known: name -> None (a file) or the known names inside a sub-folder (a mapping, or a
            callable returning one); a sub-folder is emptied of those and removed when empty.
        written: every path written this time (files, or folders written whole).

    Returns:
        The paths removed. Entries not named in ``known`` are left alone.
    """
    keep = {Path(p).resolve() for p in written}
    removed: list[Path] = []
    for name, inner in known.items():
        path = folder / name
        if path.resolve() in keep or not (path.exists() or path.is_symlink()):
            continue
        if path.is_dir() and not path.is_symlink():
            if inner is None:
                continue  # a folder where a file of ours belongs: not ours
            names = inner() if callable(inner) else inner
            inside = path.resolve()
            keep_inside = [p for p in keep if inside in p.parents]
            removed += remove_stale(path, names, keep_inside)
            if not any(path.iterdir()):
                path.rmdir()
                removed.append(path)
        elif inner is None:
            path.unlink()
            removed.append(path)
    return removed


def remove_stale_runs(runs_dir: Path, written: Iterable[Path], keep: Iterable[Path] = ()) -> None:
    """Remove the run folders (holding ``summary.json``) in ``runs_dir`` that were not written
    now, except those in ``keep`` (e.g. run folders a comparison read as its input); then
    ``runs_dir`` itself when empty."""
    if not runs_dir.is_dir():
        return
    fresh = {Path(p).resolve() for p in written} | {Path(p).resolve() for p in keep}
    for folder in runs_dir.iterdir():
        if folder.is_dir() and (folder / "summary.json").is_file():
            if folder.resolve() not in fresh:
                remove_stale(folder, RUN_OUTPUTS, ())
                if folder.exists() and not any(folder.iterdir()):
                    folder.rmdir()
    if not any(runs_dir.iterdir()):
        runs_dir.rmdir()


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
    the paper's figures as PNG and SVG into ``out/figures/`` (see :mod:`lipwalk_drake.plots`).

    Then removes what an earlier run left in ``out`` and this one did not write
    (:data:`RUN_OUTPUTS`: an old ``replay.html`` after ``--no-replay``, old ``figures/`` after
    ``--no-figures``); other files stay. Returns the paths written, by kind.
    """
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
    files = list(written.values())
    if figures:
        from lipwalk_drake.plots import write_figures

        files += write_figures(run, out / "figures")
        written["figures"] = out / "figures"
    remove_stale(out, RUN_OUTPUTS, files)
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
        return _diagram_done(
            out,
            written,
            "Graphviz `dot` is not installed, so only the Graphviz text was written "
            f"({dot_path}); install Graphviz (e.g. `apt-get install graphviz`) and run: {hint}",
        )
    try:
        proc = subprocess.run(
            [exe, "-Tsvg"], input=text.encode(), capture_output=True, timeout=120, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        return _diagram_done(out, written, f"`{exe}` failed ({err}); only {dot_path} was written")
    if proc.returncode != 0:
        err = proc.stderr.decode(errors="replace").strip()
        message = f"`{exe} -Tsvg` failed ({err}); only {dot_path} was written"
        return _diagram_done(out, written, message)
    svg_path = out / "diagram.svg"
    write_atomic(svg_path, proc.stdout)
    written["svg"] = svg_path
    return _diagram_done(out, written, None)


def _diagram_done(
    out: Path, written: dict[str, Path], message: str | None
) -> tuple[dict[str, Path], str | None]:
    """Remove a ``diagram.svg`` an earlier call left beside a new ``diagram.dot`` it no
    longer matches; pass the results through."""
    remove_stale(out, DIAGRAM_OUTPUTS, written.values())
    return written, message
