"""Generalization suite: seeded random scenarios over wide ranges, judged from their logs.

``lipwalk suite --seed S --n N`` samples N scenarios from the base scenario (default
``paper_edes05``) with every parameter below drawn independently, runs them on the sweep's
executor (local processes or Dask) and judges each run with
:func:`lipwalk_drake.metrics.judge_walk` against the walking targets:

* no fall in 8 s;
* per-step hip orbit energy over the last 3 s within +-0.15 J/kg of E_des;
* |Fx| <= mu Fz on the loaded stance foot outside 30 ms after each touchdown;
* sliding of the stance foot's material contact point < 2 mm in every stance;
* joint torques within the scenario's limit.

Ranges (scenario i of seed S is drawn from ``numpy.random.default_rng([S, i])``, so it does not
depend on N):

=====================  =============================================================
planner.e_des          uniform [0, 0.6] J/kg
contact.mu             uniform [0.35, 0.9]
push                   none with probability 0.2; else one push of uniform [0, 120] N
                       x 0.1 s, forward or backward (1/2 each), onset uniform [1.5, 5.5] s
plant.contact_model    point or hydroelastic (1/2 each)
discrete approximation sap or similar (1/2 each)
plant.time_step        uniform on {0.5, 0.6, ..., 2.0} ms
torque_limit           uniform [120, 200] N m
=====================  =============================================================

A scenario whose push takes the LIP state beyond the bound the planner can recover from by
the LIP model (post-push orbit energy above E_max, or a backward push that reverses the
divergent component x + Tc xdot) is run and reported apart, not counted in the pass rate. A
scenario the validation rejects (E_des above E_max for its mu) is reported apart too.
"""

from __future__ import annotations

import dataclasses as dc
import math
import sys
from pathlib import Path

import numpy as np

from lipwalk_drake import lip, metrics, model

__all__ = [
    "ENERGY_TOL",
    "SLIP_MAX",
    "SuiteCase",
    "judge_case",
    "sample_case",
    "sample_cases",
    "suite_task",
]

#: Energy target: |per-step hip energy - E_des| over the last 3 s [J/kg].
ENERGY_TOL = 0.15
#: Sliding target: per stance [m].
SLIP_MAX = 0.002
#: Probability that a case has no push.
P_NO_PUSH = 0.2


@dc.dataclass(frozen=True)
class SuiteCase:
    """One sampled scenario of the suite (the overrides applied to the base scenario)."""

    index: int
    e_des: float  # J/kg
    mu: float  # -
    push_force: float  # N, signed (+ forward); 0: no push
    push_start: float  # s
    contact_model: str
    approximation: str
    time_step: float  # s
    torque_limit: float  # N m

    def overrides(self) -> list[str]:
        """``--set`` overrides that turn the base scenario into this case."""
        pushes = (
            f"pushes=[{{force_x: {self.push_force!r}, force_z: 0.0, start: {self.push_start!r}, "
            "duration: 0.1}]"
            if self.push_force != 0.0
            else "pushes=[]"
        )
        return [
            f"planner.e_des={self.e_des!r}",
            f"contact.mu={self.mu!r}",
            pushes,
            f"plant.contact_model={self.contact_model}",
            f"plant.discrete_contact_approximation={self.approximation}",
            f"plant.time_step={self.time_step!r}",
            f"controller.torque_limit={self.torque_limit!r}",
            "output.meshcat=false",
        ]

    def label(self) -> str:
        push = (
            "none"
            if self.push_force == 0.0
            else f"{self.push_force:+.0f} N @ {self.push_start:.2f} s"
        )
        return (
            f"E {self.e_des:.2f} mu {self.mu:.2f} push {push} {self.contact_model[:5]} "
            f"{self.approximation} dt {1000 * self.time_step:.1f} ms tau {self.torque_limit:.0f}"
        )


def sample_case(seed: int, index: int) -> SuiteCase:
    """Scenario ``index`` of suite ``seed`` (independent of how many are drawn)."""
    rng = np.random.default_rng([int(seed), int(index)])
    e_des = round(float(rng.uniform(0.0, 0.6)), 3)
    mu = round(float(rng.uniform(0.35, 0.9)), 3)
    has_push = rng.uniform() >= P_NO_PUSH
    mag = round(float(rng.uniform(0.0, 120.0)), 1)
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    start = round(float(rng.uniform(1.5, 5.5)), 3)
    contact = "point" if rng.uniform() < 0.5 else "hydroelastic"
    approx = "sap" if rng.uniform() < 0.5 else "similar"
    dt = round(float(rng.integers(5, 21)) * 1e-4, 6)
    tau = round(float(rng.uniform(120.0, 200.0)), 1)
    return SuiteCase(
        index=index,
        e_des=e_des,
        mu=mu,
        push_force=sign * mag if has_push else 0.0,
        push_start=start if has_push else 0.0,
        contact_model=contact,
        approximation=approx,
        time_step=dt,
        torque_limit=tau,
    )


def sample_cases(seed: int, n: int, start: int = 0) -> list[SuiteCase]:
    """Cases ``start`` .. ``start + n - 1`` of suite ``seed``."""
    return [sample_case(seed, i) for i in range(start, start + n)]


def _landing_speeds(a: dict) -> tuple[float, float]:
    """Largest horizontal and vertical foot speed [m/s] at a touchdown (a foot's normal force
    rising through 1 N), from the logged foot positions."""
    t = a["t"]
    vx_max = vz_max = 0.0
    for side in ("right", "left"):
        fz = a[f"force_{side}"][:, 1]
        xy = a[f"foot_{side}_xy"]
        on = np.flatnonzero((fz[1:] > 1.0) & (fz[:-1] <= 1.0)) + 1
        for k in on:
            if k < 2 or t[k] < 0.05:
                continue
            dt = t[k - 1] - t[k - 2]
            if dt <= 0:
                continue
            vx = (xy[k - 1, 0] - xy[k - 2, 0]) / dt
            vz = (xy[k - 1, 1] - xy[k - 2, 1]) / dt
            vx_max = max(vx_max, abs(vx))
            vz_max = max(vz_max, abs(vz))
    return vx_max, vz_max


def judge_case(scenario, r) -> dict:
    """The targets and margins of one suite run ``r`` (a :class:`~lipwalk_drake.simulate.Run`)."""
    a = r.arrays
    mu = scenario.contact.mu
    lim = scenario.controller.torque_limit
    j = metrics.judge_walk(a, mu, scenario.planner.e_des, model.FOOT_RADIUS)
    out: dict = {
        "fell": bool(r.fell),
        "fall_time": math.nan if r.fall_time is None else float(r.fall_time),
        "fall_cause": r.fall_cause or "",
        "steps": int(j["steps"]),
        "energy_error": float(j["energy_error"]),
        "friction_use": float(j["peak_ratio"] / mu),
        "max_slip": float(j["max_slip"]),
        "torque_use": float(j["peak_torque"] / lim),
    }
    vx, vz = _landing_speeds(a)
    out["landing_vx"], out["landing_vz"] = vx, vz
    # Recoverable by the LIP bound? The state just before the push, the push's velocity change.
    out.update(_bound(scenario, a))
    ok_energy = math.isfinite(out["energy_error"]) and abs(out["energy_error"]) <= ENERGY_TOL
    ok_fric = not (out["friction_use"] > 1.0)
    ok_slip = not (out["max_slip"] >= SLIP_MAX)
    ok_tau = out["torque_use"] <= 1.0 + 1e-9
    out["ok_walk"] = not r.fell
    out["ok_energy"] = (not r.fell) and ok_energy
    out["ok_friction"] = ok_fric
    out["ok_slip"] = ok_slip
    out["ok_torque"] = ok_tau
    out["passed"] = bool(out["ok_walk"] and ok_energy and ok_fric and ok_slip and ok_tau)
    return out


def _bound(scenario, a: dict) -> dict:
    from lipwalk_drake.analysis.measures import lip_geometry, lip_series

    if not scenario.pushes:
        return {"e_push": math.nan, "e_max": math.nan, "recoverable": True}
    p = scenario.pushes[0]
    geo = lip_geometry(scenario)
    z0 = geo.z0
    e_max = lip.e_max(geo.X, scenario.planner.t_min, z0)
    x, xd = lip_series(a, geo.point)
    k = min(int(np.searchsorted(a["t"], p.start - 1e-9)), len(a["t"]) - 1)
    dv = p.force_x * p.duration / model.TOTAL_MASS
    e_push = lip.orbit_energy(float(x[k]), float(xd[k] + dv), z0)
    xi = float(x[k]) + lip.time_constant(z0) * float(xd[k] + dv)
    return {"e_push": e_push, "e_max": e_max, "recoverable": bool(e_push <= e_max and xi > 0.0)}


def suite_task(task: dict) -> dict:
    """Worker: run one case (``seed``, ``index``, ``base``, ``overrides``) and judge it."""
    from lipwalk_drake.scenario import ScenarioError, load_scenario
    from lipwalk_drake.simulate import run

    case = sample_case(task["seed"], task["index"])
    out: dict = {"index": case.index, "label": case.label(), **dc.asdict(case)}
    try:
        scenario = load_scenario(task["base"], [*case.overrides(), *task.get("overrides", [])])
    except ScenarioError as err:
        out.update(valid=False, error=str(err), passed=False)
        return out
    r = run(scenario, progress=False)
    out.update(valid=True, error="", wall_time=r.wall_time, **judge_case(scenario, r))
    return out


def run_suite(
    seed: int,
    n: int,
    base: str = "paper_edes05",
    overrides: list[str] | None = None,
    *,
    start: int = 0,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> list[dict]:
    """Run cases ``start`` .. ``start + n - 1`` of suite ``seed``; results in case order."""
    from lipwalk_drake.analysis.executor import make_executor, run_tasks
    from lipwalk_drake.progress import Progress

    tasks = [
        {"seed": seed, "index": i, "base": base, "overrides": list(overrides or [])}
        for i in range(start, start + n)
    ]
    bar = Progress(len(tasks), "cases", enabled=progress, label="suite")
    with make_executor(workers, scheduler) as ex:
        results = run_tasks(ex, suite_task, tasks, bar)
    bar.close()
    return results


def summarize(results: list[dict]) -> str:
    """A Markdown table of the results, then the pass rate and the margins."""
    lines = [
        "| # | case | result | E err | Fx/(mu Fz) | slip mm | tau/lim | land vx, vz |",
        "|---|---|---|---|---|---|---|---|",
    ]
    counted = [r for r in results if r.get("valid") and r.get("recoverable", True)]
    apart = [r for r in results if r not in counted]
    for r in results:
        if not r.get("valid"):
            lines.append(f"| {r['index']} | {r['label']} | invalid: {r['error']} | | | | | |")
            continue
        if r["fell"]:
            res = f"FELL {r['fall_time']:.2f} s {r['fall_cause']}"
        else:
            bad = [k[3:] for k in ("ok_energy", "ok_friction", "ok_slip", "ok_torque") if not r[k]]
            res = "pass" if r["passed"] else "fail: " + ",".join(bad)
        if not r.get("recoverable", True):
            res += " (beyond LIP bound)"
        lines.append(
            f"| {r['index']} | {r['label']} | {res} | {r['energy_error']:+.3f} | "
            f"{r['friction_use']:.2f} | {1000 * r['max_slip']:.1f} | {r['torque_use']:.2f} | "
            f"{r['landing_vx']:.2f}, {r['landing_vz']:.2f} |"
        )
    n_pass = sum(1 for r in counted if r["passed"])
    lines.append("")
    lines.append(
        f"passed {n_pass} / {len(counted)} counted cases "
        f"({len(apart)} apart: invalid or beyond the LIP bound)"
    )
    if counted:
        fu = np.array([r["friction_use"] for r in counted if not r["fell"]])
        tu = np.array([r["torque_use"] for r in counted if not r["fell"]])
        falls = sum(1 for r in counted if r["fell"])
        lines.append(f"falls: {falls}")
        if fu.size:
            lines.append(
                f"friction use Fx/(mu Fz): median {np.nanmedian(fu):.2f}, max {np.nanmax(fu):.2f}"
            )
            lines.append(f"torque use: median {np.median(tu):.2f}, max {np.max(tu):.2f}")
    return "\n".join(lines)


def main_cli(argv: list[str] | None = None) -> int:
    import argparse
    import json

    p = argparse.ArgumentParser(prog="suite")
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--n", type=int, default=100)
    p.add_argument("--start", type=int, default=0)
    p.add_argument("--base", default="paper_edes05")
    p.add_argument("--set", dest="overrides", action="append", default=[])
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    res = run_suite(
        args.seed, args.n, args.base, args.overrides, start=args.start, workers=args.workers
    )
    print(summarize(res))
    if args.json:
        args.json.write_text(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main_cli())
