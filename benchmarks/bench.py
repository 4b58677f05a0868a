"""Speed and memory benchmark: ``make bench`` (prints a table; its last line is the ratio).

Measured in one process, interleaved and repeated:
  * the default scenario's closed loop (planner, swing source, controller), 8 s;
  * the same plant from the same state driven by Drake's compiled joint PD, 8 s: the plant and
    the PD alone (``diagram.build_bare_plant``: no Python system, no logger) -- the reference of
    the ratio -- and, for information, the same inside this project's diagram (mode "hold": with
    its Python contact reporter and push source, its 1 kHz loggers and the fall monitor);
  * the floor (``benchmarks/floor.py``): the closed loop's diagram with the three walking
    systems' bodies doing nothing, replaying the closed loop's torques (same plant work);
  * the cost per call of each LeafSystem of the closed loop [us];
  * peak memory (resident set) of this process;
  * sweep throughput in episodes per minute for 1 and 2 worker processes;
  * the push map of issue 13: ``lipwalk sweep paper_edes05 --grid magnitude=0:190:20 --grid
    phase=0:0.95:20 --workers 2`` (400 cells, into a fresh CSV) as wall time over the median
    bare-plant 8 s run of this same bench run (``push_map_400_vs_bare_plant_8s: K``), and a
    40-cell map with 1 and with 2 workers, twice each in the order 1, 2, 2, 1 (the speed-up
    of the second worker: the ratio of the sums).
The last line is exactly ``closed_loop_vs_bare_plant: R``, R the median wall-time ratio.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from benchmarks.floor import floor_run  # noqa: E402
from benchmarks.system_costs import system_costs  # noqa: E402
from lipwalk_drake.analysis.executor import make_executor  # noqa: E402
from lipwalk_drake.diagram import build_bare_plant  # noqa: E402
from lipwalk_drake.scenario import load_scenario  # noqa: E402
from lipwalk_drake.simulate import run  # noqa: E402


def _wall(scenario_name: str, overrides: list[str]) -> float:
    scenario = load_scenario(scenario_name, overrides)
    result = run(scenario, progress=False)
    return result.wall_time, result


def _bare(scenario_name: str, overrides: list[str], duration: float) -> float:
    simulator, _ = build_bare_plant(load_scenario(scenario_name, overrides))
    t0 = time.perf_counter()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - t0


def _episode(args: tuple[str, list[str]]) -> bool:
    name, overrides = args
    return run(load_scenario(name, overrides), progress=False).fell


def _warm(_: int) -> int:
    """Import and build once in a worker, then stay busy a moment so that every worker of the
    pool (started on demand) gets one of these and none is cold when the timing starts."""
    run(load_scenario("paper_edes05", ["duration=0.01", "output.meshcat=false"]), progress=False)
    time.sleep(1.0)
    return os.getpid()


def throughput(workers: int, episodes: int, duration: float) -> float:
    """Episodes per minute of ``duration``-second default-scenario runs on the executor of
    ``lipwalk sweep`` (``analysis.executor.make_executor``: spawned worker processes), timed after
    every worker has imported Drake and built a diagram once."""
    jobs = [("paper_edes05", [f"duration={duration}", "output.meshcat=false"])] * episodes
    with make_executor(workers) as pool:
        pids = set(pool.map(_warm, range(workers)))
        if len(pids) != workers:
            raise RuntimeError(f"warm-up reached {len(pids)} of {workers} workers")
        t0 = time.perf_counter()
        list(pool.map(_episode, jobs))
        wall = time.perf_counter() - t0
    return 60.0 * episodes / wall


PUSH_MAP = ["--grid", "magnitude=0:190:20", "--grid", "phase=0:0.95:20"]
SMALL_MAP = ["--grid", "magnitude=0:190:4", "--grid", "phase=0:0.95:10"]


def sweep_wall(grid: list[str], workers: int) -> float:
    """Wall time [s] of ``lipwalk sweep paper_edes05 GRID --workers N`` into a fresh CSV (the
    command as a user runs it: its own process, worker start-up included)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "lipwalk_drake", "sweep", "paper_edes05", *grid]
        cmd += ["--workers", str(workers), "--out", str(Path(tmp) / "map.csv"), "--quiet"]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=tmp, stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--duration", type=float, default=8.0)
    p.add_argument("--episodes", type=int, default=12, help="sweep episodes per pool size")
    p.add_argument("--episode-duration", type=float, default=2.0)
    p.add_argument("--no-push-map", action="store_true", help="skip the push-map timings")
    args = p.parse_args()

    common = [f"duration={args.duration}", "output.meshcat=false", "fall.stop_on_fall=false"]
    closed, bare, hold, floor = [], [], [], []
    sim_closed = None
    floor_same = True
    for _ in range(args.repeats):
        w, sim_closed = _wall("paper_edes05", common)
        closed.append(w)
        w, same = floor_run(sim_closed.scenario, sim_closed.arrays)
        floor.append(w)
        floor_same = floor_same and same
        bare.append(_bare("paper_edes05", [*common, "controller.mode=hold"], args.duration))
        w, _ = _wall("paper_edes05", [*common, "controller.mode=hold", "pushes=[]"])
        hold.append(w)
    ratios = [c / b for c, b in zip(closed, bare)]

    def row(name, values, unit):
        print(
            f"{name:<44} {statistics.median(values):>9.3f} {min(values):>9.3f} "
            f"{max(values):>9.3f}  {unit}"
        )

    print(f"{'measure':<44} {'median':>9} {'min':>9} {'max':>9}")
    row(f"closed loop, {args.duration:g} s simulated", closed, "s wall")
    row(f"bare plant + compiled PD, {args.duration:g} s", bare, "s wall")
    row(f"same in this diagram (loggers, reporter), {args.duration:g} s", hold, "s wall")
    row(f"floor: closed loop, systems doing nothing, {args.duration:g} s", floor, "s wall")
    row("closed loop per simulated second", [c / args.duration for c in closed], "s/s")
    row("bare plant per simulated second", [b / args.duration for b in bare], "s/s")
    row("same in this diagram per simulated second", [h / args.duration for h in hold], "s/s")
    row("floor per simulated second", [f / args.duration for f in floor], "s/s")
    row("ratio floor / bare", [f / b for f, b in zip(floor, bare)], "")
    row("ratio closed / same in this diagram", [c / h for c, h in zip(closed, hold)], "")
    row("ratio closed / bare", ratios, "")
    fell = sim_closed.fell if sim_closed is not None else None
    print(f"closed loop walked without falling: {not fell}")
    print(f"floor's plant trajectory identical to the closed loop's: {floor_same}")

    for name, us in system_costs().items():
        print(f"{'cost per call: ' + name:<44} {us:>9.1f} us")

    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"{'peak memory (RSS, this process)':<44} {peak_mb:>9.0f} MB")
    for workers in (1, 2):
        epm = throughput(workers, args.episodes, args.episode_duration)
        print(
            f"{f'sweep throughput, {workers} worker(s)':<44} {epm:>9.1f} episodes/min "
            f"({args.episode_duration:g} s episodes)"
        )
    if not args.no_push_map:
        # 1, 2, 2, 1 workers: a drift of the machine's speed over the four runs (measured
        # here at up to 40 % between runs of the same map) cancels in the sums.
        walls: dict[int, list[float]] = {1: [], 2: []}
        for workers in (1, 2, 2, 1):
            walls[workers].append(sweep_wall(SMALL_MAP, workers))
        for workers, label in ((1, "1 worker"), (2, "2 workers")):
            a, b = walls[workers]
            print(f"{f'push map, 40 cells, {label}':<44} {a:>9.1f} {b:>9.1f}  s wall (2 runs)")
        one, two = sum(walls[1]), sum(walls[2])
        print(f"push_map_40_speedup_2_vs_1_workers: {one / two:.2f}")
        big = sweep_wall(PUSH_MAP, 2)
        print(f"{'push map, 400 cells, 2 workers':<44} {big:>9.1f} s wall")
        print(f"push_map_400_vs_bare_plant_8s: {big / statistics.median(bare):.1f}")
    children_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    print(f"{'peak memory (RSS, largest worker)':<44} {children_mb:>9.0f} MB")
    print(f"closed_loop_vs_bare_plant: {statistics.median(ratios):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
