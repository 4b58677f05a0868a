"""Regenerate the README's images and the generated docs: ``python docs/make_docs.py``.

Runs ``diagrams/paper_edes05.yaml`` (the paper's E_des = 0.5 J/kg experiment, 8 s, no Meshcat)
and writes into ``docs/``:

* ``orbit_energy.png`` -- the hip's orbit energy against E_des (paper Fig. 6);
* ``replay_still.png`` -- a still of the annotated replay during the push: a screenshot of
  replay.html in headless Chromium where ``chromium`` is installed (``apt-get install
  chromium``), else drawn from the log by :func:`lipwalk_drake.plots.snapshot_figure` (links,
  ground forces, friction cone, planned foothold, push arrow);
* ``diagram.dot`` -- the system diagram as Graphviz text (and ``diagram.svg`` where ``dot``
  is installed);
* ``scenario_fields.md`` -- every scenario field with its type, default and the reason given
  in the source (the comment above the field).

Headless (Agg); takes about as long as one 8 s simulation.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent


def scenario_fields_table() -> str:
    """A Markdown table of every scenario field: dotted name, type, default, source comment."""
    import dataclasses as dc
    import inspect
    import re
    import typing

    from lipwalk_drake.scenario import Scenario

    def comments(cls: type) -> dict[str, str]:
        out: dict[str, str] = {}
        pending: list[str] = []
        for line in inspect.getsource(cls).splitlines():
            s = line.strip()
            if s.startswith("#"):
                if not s.lstrip("# ").startswith("---"):  # section rulers
                    pending.append(s.lstrip("# ").strip())
                continue
            m = re.match(r"(\w+)\s*:", s)
            if m and pending:
                out[m.group(1)] = " ".join(pending)
            elif m and "#" in s:
                out[m.group(1)] = s.split("#", 1)[1].strip()
            pending = [] if not s.startswith("#") else pending
        return out

    extra = {
        "name": "Scenario name; the default output folder is out/<name>.",
        "description": "One line for people.",
        "pushes": "List of pushes {force_x [N], force_z [N], start [s], duration [s]} at the "
        "torso COM.",
        "planner.step_max_ratio": "Upper clamp of eq (18), see step_min_ratio.",
        "planner.com_step_max_ratio": "Upper clamp for the COM LIP, see com_step_min_ratio.",
        "controller.kd": "Derivative gains [1/s], see kp.",
    }
    rows = ["| field | type | default | meaning |", "|---|---|---|---|"]

    def walk(cls: type, prefix: str) -> None:
        notes = comments(cls)
        for f in dc.fields(cls):
            name = f"{prefix}{f.name}"
            if dc.is_dataclass(f.type):
                walk(f.type, f"{name}.")
                continue
            if f.default is not dc.MISSING:
                default = f.default
            elif f.default_factory is not dc.MISSING:
                default = f.default_factory()
            else:
                default = ""
            arms = [a for a in typing.get_args(f.type) if a is not type(None)]
            if len(arms) == 1 and len(typing.get_args(f.type)) == 2:  # T | None
                kind = f"{arms[0].__name__} or null"
            else:
                kind = getattr(f.type, "__name__", str(f.type))
            note = (notes.get(f.name) or extra.get(name, "")).replace("|", "\\|")
            shown = "null" if default is None else repr(default)
            rows.append(f"| `{name}` | {kind} | `{shown}` | {note} |")

    walk(Scenario, "")
    return "\n".join(rows) + "\n"


def meshcat_still(path: Path, t_still: float) -> bool:
    """Screenshot the annotated Meshcat replay of ``paper_edes05`` at ``t_still`` [s] with
    headless Chromium (software WebGL), the camera beside the robot. False without Chromium."""
    import shutil
    import subprocess
    import tempfile

    import numpy as np

    from lipwalk_drake.scenario import load_scenario
    from lipwalk_drake.simulate import run

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        return False
    result = run(load_scenario("paper_edes05", [f"duration={t_still + 0.05}"]), progress=False)
    x = float(result.arrays["hip_xy"][-1, 0])
    meshcat = result.built.meshcat
    meshcat.SetCameraPose(np.array([x, -1.9, 0.6]), np.array([x, 0.0, 0.45]))
    with tempfile.TemporaryDirectory() as tmp:
        html = Path(tmp) / "replay.html"
        html.write_text(meshcat.StaticHtml())
        shot = Path(tmp) / "still.png"
        # The recording autoplays from t = 0; Chromium's virtual time stops it at t_still.
        cmd = [
            chromium,
            "--headless",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp}/profile",
            "--window-size=800,520",
            f"--virtual-time-budget={int(1000 * t_still)}",
            f"--screenshot={shot}",
            html.as_uri(),
        ]
        subprocess.run(cmd, capture_output=True, timeout=300, check=False)
        if not shot.is_file():
            return False
        path.write_bytes(shot.read_bytes())
    return True


FIELDS_HEAD = """# Scenario fields

Every field of a scenario, its type, default and the reason for the value, generated from the
comments in `lipwalk_drake/scenario.py` and `lipwalk_drake/control_config.py` by
`python docs/make_docs.py` (`tests/test_docs.py` fails when this file is stale). A value in
brackets in a reason is the paper's. `lipwalk show-config [SCENARIO] [--set ...]` prints a
scenario with every field resolved.

"""


def scenario_fields_doc() -> str:
    """The text of ``docs/scenario_fields.md``: a heading, then :func:`scenario_fields_table`."""
    return FIELDS_HEAD + scenario_fields_table()


def main(argv: list[str] | None = None) -> int:
    """Write the README's images and the generated docs into ``--out`` (default docs/)."""
    import matplotlib

    matplotlib.use("Agg")
    from lipwalk_drake import plots
    from lipwalk_drake.outputs import write_atomic, write_diagram
    from lipwalk_drake.scenario import load_scenario
    from lipwalk_drake.simulate import run

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=DOCS)
    p.add_argument("--duration", type=float, default=None, help="shorter run [s] (tests)")
    p.add_argument("--still-time", type=float, default=2.55, help="time of the still [s]")
    args = p.parse_args(argv)

    overrides = ["output.meshcat=false"]
    if args.duration is not None:
        overrides.append(f"duration={args.duration}")
    scenario = load_scenario("paper_edes05", overrides)
    result = run(scenario, progress=False)
    args.out.mkdir(parents=True, exist_ok=True)
    write_atomic(
        args.out / "orbit_energy.png", plots.to_png(plots.orbit_energy_figure([result]), dpi=80)
    )
    t_still = min(args.still_time, float(result.arrays["t"][-1]))
    if not meshcat_still(args.out / "replay_still.png", t_still):
        print(
            "make_docs: no chromium on PATH (apt-get install chromium), so replay_still.png is "
            "drawn from the log instead of screenshotted from replay.html",
            file=sys.stderr,
        )
        write_atomic(
            args.out / "replay_still.png",
            plots.to_png(plots.snapshot_figure(result, t_still), dpi=80),
        )
    written, message = write_diagram(scenario, args.out)
    write_atomic(args.out / "scenario_fields.md", scenario_fields_doc().encode())
    files = ["orbit_energy.png", "replay_still.png", "scenario_fields.md"]
    for path in [*(args.out / f for f in files), *written.values()]:
        print(f"  {path}")
    if message:
        print(f"make_docs: {message}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
