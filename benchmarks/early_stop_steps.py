"""How many stances inside the targets decide a sweep cell (``EARLY_STOP_STEPS`` of
``lipwalk_drake/analysis/sweep/tasks.py``), measured.

Every cell of a push map is simulated the full ``--post`` seconds. For each N in 1..6 the row the
early verdict would have written (the log cut where N complete stances after the push are each
inside every target) is compared with the full run's: the verdict is (survived, recovery steps,
inside the contact targets: peak |Fx|/Fz <= mu and sliding < 2 mm). Prints per N how many cells
it decides early, how many of those get another verdict than the full run, and the mean
simulated time it saves; and per cell the step after the push from which the verdict no
longer changes.

    python benchmarks/early_stop_steps.py [--grid ...] [--workers 2]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from lipwalk_drake.analysis.executor import make_executor, run_tasks  # noqa: E402
from lipwalk_drake.analysis.measures import SLIP_MAX  # noqa: E402
from lipwalk_drake.analysis.sweep import cell_task, parse_grid, reference_task  # noqa: E402
from lipwalk_drake.analysis.sweep.run import plan_sweep  # noqa: E402
from lipwalk_drake.progress import Progress  # noqa: E402
from lipwalk_drake.scenario import load_scenario  # noqa: E402

GRID = ["magnitude=0:200:11", "phase=0:0.9:10", "direction=forward,backward"]


def verdict(row: dict, mu: float) -> tuple:
    rec = row["recovery_steps"]
    inside = row["peak_friction_ratio"] <= mu and row["max_slip"] < SLIP_MAX
    return (row["survived"], None if math.isnan(rec) else rec, bool(inside))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", default="paper_edes05")
    p.add_argument("--grid", action="append", default=None)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--post", type=float, default=3.0)
    p.add_argument("--tol", type=float, default=0.05)
    args = p.parse_args()
    scenario = load_scenario(args.scenario, ["output.meshcat=false"])
    plan = plan_sweep(
        scenario,
        parse_grid(args.grid or GRID),
        after=2.0,
        post=args.post,
        tol=args.tol,
        ref_span=3.0,
        early_stop=0,
    )
    t0 = time.perf_counter()
    with make_executor(args.workers) as ex:
        refs = {k: reference_task(plan.reference_payload(k)) for k in plan.ref_keys}
        tasks = []
        for c in plan.cells:
            ref = refs[(c["e_des"], c["mu"])]
            if ref["ok"]:
                label = f"{c['direction']} {c['magnitude']} N at phase {c['phase']}"
                tasks.append({**plan.cell_payload(c, ref), "trace": True, "cell": label})
        tasks.sort(key=lambda t: t["onset"])
        bar = Progress(len(tasks), "cells", label="early-stop data")
        rows = run_tasks(ex, cell_task, tasks, bar)
        bar.close()
    mu = scenario.contact.mu
    print(f"{len(rows)} cells of {args.scenario}, {time.perf_counter() - t0:.0f} s wall")
    print("| N | decided early | verdict differs from the full run | mean simulated time saved |")
    print("|---|---|---|---|")
    for n in range(1, 7):
        early = [(r, task) for r, task in zip(rows, tasks) if n in r["trace"]]
        diff = [r for r, _ in early if verdict(r["trace"][n], mu) != verdict(r, mu)]
        saved = [task["onset"] + args.post - r["trace"][n]["t"] for r, task in early]
        mean = sum(saved) / len(saved) if saved else 0.0
        print(f"| {n} | {len(early)} | {len(diff)} | {mean:.2f} s |")
    # per cell: the first N from which the early verdict (where one is reached) never differs
    settled: dict[int, int] = {}
    for r in rows:
        k = 1
        for n in range(1, 7):
            if n in r["trace"] and verdict(r["trace"][n], mu) != verdict(r, mu):
                k = n + 1
        settled[k] = settled.get(k, 0) + 1
    print(
        "cells by the stance after which their verdict no longer changes:",
        dict(sorted(settled.items())),
    )
    for r, task in zip(rows, tasks):  # N = 1 cannot hold (recovery_steps needs 2 stances)
        tr = r["trace"]
        bad = [n for n in range(2, 7) if n in tr and verdict(tr[n], mu) != verdict(r, mu)]
        if bad:
            print(
                f"  {task['cell']}: full run {verdict(r, mu)}, stances after the push "
                f"{['ok' if f else 'out' for f in tr['flags']]}; differs for N = {bad}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
