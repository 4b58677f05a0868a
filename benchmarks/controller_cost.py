"""The task-space controller's cost per tick [us] and the default closed loop's wall time [s].

    python benchmarks/controller_cost.py [--blocks 9] [--calls 500] [--repeats 3]

Per tick: the controller alone in a context of its own, its inputs fixed to their values at
t = 3 s of paper_edes05 (as :mod:`benchmarks.system_costs`; a tick in a weight transfer, where
the controller checks the transfer's feasibility too), and the mean over ``--spread`` ticks
evenly spread over the next 0.36 s (one step); one call = re-fixing one input
(which invalidates its caches) and evaluating ``actuation`` (what the loop reads), and, in the
second figure, ``diagnostics`` as well; the re-fix alone is subtracted. Thread CPU time, median
over ``blocks`` blocks of ``calls`` calls. Closed loop: ``simulate.run`` of paper_edes05 for 8 s
(no Meshcat), median wall time over ``repeats`` runs.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from benchmarks.system_costs import _fixed_context  # noqa: E402
from lipwalk_drake.diagram import build_diagram, make_simulator  # noqa: E402
from lipwalk_drake.scenario import load_scenario  # noqa: E402
from lipwalk_drake.simulate import run  # noqa: E402


def _block(fn, n: int) -> float:
    t0 = time.thread_time()
    for _ in range(n):
        fn()
    return (time.thread_time() - t0) / n * 1e6


def controller_costs(blocks: int, calls: int, times: list[float]) -> list[dict[str, float]]:
    """For each time of ``times`` [s] (increasing) of paper_edes05: median us per call of
    re-fix + actuation and of re-fix + actuation + diagnostics, minus re-fix."""
    built = build_diagram(load_scenario("paper_edes05", ["output.meshcat=false"]))
    sim = make_simulator(built)
    ctrl = built.systems["task_space_controller"]
    out = []
    for t in times:
        sim.AdvanceTo(t)
        out.append(_costs(ctrl, sim.get_context(), blocks, calls))
    return out


def _costs(ctrl, root, blocks: int, calls: int) -> dict[str, float]:
    ctx, values = _fixed_context(ctrl, root)
    port = ctrl.GetInputPort("plant_state")
    value = values[port.get_index()]
    act, diag = ctrl.GetOutputPort("actuation"), ctrl.GetOutputPort("diagnostics")

    def refix():
        port.FixValue(ctx, value)

    def one():
        port.FixValue(ctx, value)
        act.Eval(ctx)

    def both():
        port.FixValue(ctx, value)
        act.Eval(ctx)
        diag.Eval(ctx)

    out: dict[str, list[float]] = {"refix": [], "actuation": [], "actuation+diagnostics": []}
    for fn in (refix, one, both):
        fn()
    for _ in range(blocks):  # interleaved, so a slow spell of the machine hits all three
        out["refix"].append(_block(refix, calls))
        out["actuation"].append(_block(one, calls))
        out["actuation+diagnostics"].append(_block(both, calls))
    base = statistics.median(out["refix"])
    return {k: statistics.median(v) - base for k, v in out.items() if k != "refix"}


def closed_loop_wall(repeats: int) -> list[float]:
    """Wall times [s] of paper_edes05, 8 s, no Meshcat."""
    s = load_scenario("paper_edes05", ["output.meshcat=false", "duration=8.0"])
    return [run(s, progress=False).wall_time for _ in range(repeats)]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--blocks", type=int, default=9)
    p.add_argument("--calls", type=int, default=500)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--spread", type=int, default=12, help="ticks over one step (0: none)")
    p.add_argument("--no-closed-loop", action="store_true")
    args = p.parse_args()
    times = [3.0] + [3.0 + 0.36 * (k + 0.5) / args.spread for k in range(args.spread)]
    costs = controller_costs(args.blocks, args.calls, times)
    for name, us in costs[0].items():
        print(f"controller per call at 3 s, {name:<24} {us:8.1f} us (median of {args.blocks})")
    if args.spread:
        for name in costs[0]:
            mean = statistics.fmean(c[name] for c in costs[1:])
            print(f"controller per call, mean of {args.spread} ticks, {name:<24} {mean:8.1f} us")
    if not args.no_closed_loop:
        walls = closed_loop_wall(args.repeats)
        print(
            f"closed loop paper_edes05 8 s: median {statistics.median(walls):.3f} s wall "
            f"({', '.join(f'{w:.3f}' for w in walls)})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
