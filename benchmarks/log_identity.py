"""Save or compare the logs of five reference runs, to show a refactor left behaviour unchanged.

    python benchmarks/log_identity.py save DIR      # before the change
    python benchmarks/log_identity.py compare DIR   # after it: bit-identity of every array

The runs: paper_edes05 (with its push), paper_edes0, paper_edes05 with hydroelastic contact,
with a backward push and with mu = 0.8. ``compare`` prints, for each run, whether every array
of ``simulate.run(...).arrays`` is bit-identical (``np.array_equal``, NaN equal to NaN), and
otherwise the largest absolute difference per array and the step / fall outcome of both.
The controller's ``diagnostics`` output is not logged, so three more runs (``diag_*``: the
default, ``controller.mode=paper`` and ``controller.feasibility=qp``, 4 s) step the simulator
tick by tick and record the controller's ``actuation`` and ``diagnostics`` at every tick.
Exit status 0 only if every run is bit-identical.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from lipwalk_drake.scenario import load_scenario  # noqa: E402
from lipwalk_drake.simulate import run  # noqa: E402

RUNS: dict[str, tuple[str, list[str]]] = {
    "edes05": ("paper_edes05", []),
    "edes0": ("paper_edes0", []),
    "edes05_hydro": ("paper_edes05", ["plant.contact_model=hydroelastic"]),
    "edes05_push_back": (
        "paper_edes05",
        ["pushes=[{force_x: -100.0, start: 2.5, duration: 0.1}]"],
    ),
    "edes05_mu08": ("paper_edes05", ["contact.mu=0.8"]),
}
DIAG_RUNS: dict[str, tuple[str, list[str]]] = {
    "diag_edes05": ("paper_edes05", ["duration=4.0"]),
    "diag_paper": ("paper_edes05", ["duration=4.0", "controller.mode=paper"]),
    "diag_qp": ("paper_edes05", ["duration=4.0", "controller.feasibility=qp"]),
}


def simulate_diagnostics(key: str) -> dict[str, np.ndarray]:
    """The controller's actuation and diagnostics outputs at every tick of run ``key``."""
    from lipwalk_drake.diagram import build_diagram, make_simulator

    name, overrides = DIAG_RUNS[key]
    s = load_scenario(name, [*overrides, "output.meshcat=false"])
    built = build_diagram(s)
    sim = make_simulator(built)
    ctrl = built.systems["task_space_controller"]
    act, diag = ctrl.GetOutputPort("actuation"), ctrl.GetOutputPort("diagnostics")
    dt = s.plant.time_step
    n = round(s.duration / dt)
    tau, dg = np.empty((n, 4)), np.empty((n, 4))
    for k in range(n):
        sim.AdvanceTo(k * dt)
        c = ctrl.GetMyContextFromRoot(sim.get_context())
        # diagnostics first: its value must not depend on whether actuation was evaluated
        dg[k] = diag.Eval(c)
        tau[k] = act.Eval(c)
    q = built.plant.GetPositions(built.plant.GetMyContextFromRoot(sim.get_context()))
    return {"actuation": tau, "diagnostics": dg, "q_end": q.copy()}


def simulate(key: str) -> dict[str, np.ndarray]:
    """Arrays of run ``key`` plus its outcome (``_fell``, ``_steps``: step count)."""
    if key in DIAG_RUNS:
        arrays = simulate_diagnostics(key)
        arrays["_fell"], arrays["_steps"] = np.array(False), np.array(0)
        return arrays
    name, overrides = RUNS[key]
    r = run(load_scenario(name, [*overrides, "output.meshcat=false"]), progress=False)
    arrays = {k: np.asarray(v) for k, v in r.arrays.items()}
    arrays["_fell"] = np.array(bool(r.fell))
    arrays["_steps"] = np.array(len(r.steps))
    return arrays


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("action", choices=("save", "compare"))
    p.add_argument("dir", type=Path)
    p.add_argument("--only", nargs="*", default=None, help="a subset of the runs")
    args = p.parse_args()
    keys = args.only or [*RUNS, *DIAG_RUNS]
    args.dir.mkdir(parents=True, exist_ok=True)
    ok = True
    for key in keys:
        arrays = simulate(key)
        path = args.dir / f"{key}.npz"
        if args.action == "save":
            np.savez(path, **arrays)
            print(f"{key}: saved {len(arrays)} arrays, steps {arrays['_steps']}")
            continue
        ref = dict(np.load(path))
        diffs = {}
        same = set(ref) == set(arrays)
        for k in sorted(set(ref) & set(arrays)):
            a, b = ref[k], arrays[k]
            if a.shape != b.shape or not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
                same = False
                if a.shape == b.shape and a.dtype.kind == "f":
                    diffs[k] = float(np.nanmax(np.abs(a - b)))
                else:
                    diffs[k] = f"shape {a.shape} vs {b.shape}"
        ok = ok and same
        status = "bit-identical" if same else f"DIFFERENT {diffs}"
        outcome = (
            f"steps {ref['_steps']} -> {arrays['_steps']}, fell {ref['_fell']} -> {arrays['_fell']}"
        )
        print(f"{key}: {status} ({outcome})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
