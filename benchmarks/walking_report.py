"""The walking targets of issue 3 on the eight test cases, as a Markdown table.

``python benchmarks/walking_report.py`` runs both paper scenarios, forward and backward push,
point and hydroelastic contact (8 s each), plus the paper's controller as written, and judges
each run from its log alone with ``lipwalk_drake.metrics.judge_walk`` (the same judge as
tests/test_walking.py). Energy: per-step mean hip orbit energy over the last 3 s; friction
ratio: |Fx|/Fz on the loaded stance foot outside 30 ms touchdown windows; slip: sliding of the
stance foot's material point (rolling excluded).
"""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from lipwalk_drake import metrics, model  # noqa: E402
from lipwalk_drake.analysis.compare import METRIC_NAMES  # noqa: E402
from lipwalk_drake.scenario import load_scenario  # noqa: E402
from lipwalk_drake.simulate import run  # noqa: E402

BACKWARD = "pushes=[{force_x: -100.0, force_z: 0.0, start: 2.5, duration: 0.1}]"
HYDRO = "plant.contact_model=hydroelastic"
CASES = [
    ("E_des 0, push +100 N, point", "paper_edes0", []),
    ("E_des 0.5, push +100 N, point", "paper_edes05", []),
    ("E_des 0, push -100 N, point", "paper_edes0", [BACKWARD]),
    ("E_des 0.5, push -100 N, point", "paper_edes05", [BACKWARD]),
    ("E_des 0, push +100 N, hydroelastic", "paper_edes0", [HYDRO]),
    ("E_des 0.5, push +100 N, hydroelastic", "paper_edes05", [HYDRO]),
    ("E_des 0, push -100 N, hydroelastic", "paper_edes0", [HYDRO, BACKWARD]),
    ("E_des 0.5, push -100 N, hydroelastic", "paper_edes05", [HYDRO, BACKWARD]),
    ("E_des 0, paper mode (eq 36 as written)", "paper_edes0", ["controller.mode=paper"]),
    ("E_des 0.5, paper mode (eq 36 as written)", "paper_edes05", ["controller.mode=paper"]),
]


def header() -> str:
    """The table's header row, in the metric names every table uses (METRIC_NAMES)."""

    def name(key: str, unit: str | None = None) -> str:
        text, own = METRIC_NAMES[key]
        unit = own if unit is None else unit
        return (f"{text} [{unit}]" if unit else text).replace("|", "\\|")

    cells = [
        "case",
        "fell",
        name("steps"),
        name("speed"),
        name("energy_mean"),
        name("energy_error"),
        name("peak_ratio"),
        name("max_slip", "mm"),
        name("peak_torque"),
        "wall [s]",
    ]
    return "| " + " | ".join(cells) + " |"


def main() -> int:
    print(header())
    print("|" + "---|" * header().count(" | ") + "---|")
    for label, name, overrides in CASES:
        s = load_scenario(name, [*overrides, "output.meshcat=false"])
        r = run(s, progress=False)
        j = metrics.judge_walk(r.arrays, s.contact.mu, s.planner.e_des, model.FOOT_RADIUS)
        fell = f"at {r.fall_time:.3f} s ({r.fall_cause})" if r.fell else "no"
        print(
            f"| {label} | {fell} | {j['steps']} | {j['speed']:.2f} | {j['energy_mean']:.3f} "
            f"| {j['energy_error']:+.3f} | {j['peak_ratio']:.3f} | {1000 * j['max_slip']:.1f} "
            f"| {j['peak_torque']:.0f} | {r.wall_time:.1f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
