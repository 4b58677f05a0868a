"""Generalization suite: seeded random scenarios over wide ranges, judged from their logs.

``lipwalk suite --seed S --n N`` samples N scenarios from the base scenario (default
``paper_edes05``) with every parameter below drawn independently, runs them on the analysis
executor (:mod:`lipwalk_drake.analysis.executor`: local processes or Dask) and judges each run
with
:func:`lipwalk_drake.metrics.judge_walk` against the walking targets:

* no fall in 8 s;
* per-step hip orbit energy over the last 3 s within +-0.15 J/kg of E_des
  (:data:`.measures.ENERGY_TOL`);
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

Results go to ``out/suite_seed<S>.csv`` (``--out``; one row per case, resumed like a sweep:
cases already there are not run again), with ``.json`` and ``.md`` beside it.
"""

from __future__ import annotations

import dataclasses as dc
import math
import sys
from pathlib import Path

import numpy as np

from lipwalk_drake import lip, metrics, model
from lipwalk_drake.analysis.measures import ENERGY_TOL, ROUNDING, SLIP_MAX
from lipwalk_drake.progress import Progress

__all__ = [
    "COLUMNS",
    "ENERGY_TOL",
    "KEY_COLUMNS",
    "SLIP_MAX",
    "SuiteCase",
    "SuiteResult",
    "add_subparser",
    "default_out",
    "judge_case",
    "main",
    "run_suite",
    "sample_case",
    "sample_cases",
    "suite_task",
    "summarize",
]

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
    ok_fric = out["friction_use"] <= 1.0 + ROUNDING or math.isnan(out["friction_use"])
    ok_slip = not (out["max_slip"] >= SLIP_MAX)
    ok_tau = out["torque_use"] <= 1.0 + ROUNDING
    out["ok_walk"] = not r.fell
    out["ok_energy"] = (not r.fell) and ok_energy
    out["ok_friction"] = ok_fric
    out["ok_slip"] = ok_slip
    out["ok_torque"] = ok_tau
    out["passed"] = bool(out["ok_walk"] and ok_energy and ok_fric and ok_slip and ok_tau)
    return out


def _bound(scenario, a: dict) -> dict:
    from lipwalk_drake.analysis.measures import e_max_of, lip_geometry, lip_series

    if not scenario.pushes:
        return {"e_push": math.nan, "e_max": math.nan, "recoverable": True}
    p = scenario.pushes[0]
    geo = lip_geometry(scenario)
    z0 = geo.z0
    e_max = e_max_of(scenario)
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


#: Columns of the suite's CSV that identify a case (the resume key).
KEY_COLUMNS = ("seed", "index", "base", "overrides")
#: Every column of the suite's CSV, with the type it is read back as.
_TYPES: dict[str, type] = {
    "seed": int,
    "index": int,
    "base": str,
    "overrides": str,
    "label": str,
    "e_des": float,  # J/kg
    "mu": float,
    "push_force": float,  # N, + forward
    "push_start": float,  # s
    "contact_model": str,
    "approximation": str,
    "time_step": float,  # s
    "torque_limit": float,  # N m
    "valid": bool,
    "error": str,
    "passed": bool,
    "recoverable": bool,
    "fell": bool,
    "fall_time": float,  # s
    "fall_cause": str,
    "steps": int,
    "energy_error": float,  # J/kg
    "friction_use": float,  # peak |Fx| / (mu Fz) outside the touchdown windows
    "max_slip": float,  # m
    "torque_use": float,  # peak |tau| / limit
    "landing_vx": float,  # m/s
    "landing_vz": float,  # m/s
    "e_push": float,  # J/kg
    "e_max": float,  # J/kg
    "ok_walk": bool,
    "ok_energy": bool,
    "ok_friction": bool,
    "ok_slip": bool,
    "ok_torque": bool,
    "wall_time": float,  # s
}
COLUMNS = tuple(_TYPES)


def _plain(value: object) -> object:
    return value.item() if isinstance(value, np.generic) else value


def _json_ready(obj: object) -> object:
    """Strict JSON: NaN and infinities as null."""
    if isinstance(obj, dict):
        return {k: _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_json_ready(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _typed(row: dict[str, str]) -> dict:
    """A CSV row back as the values :func:`suite_task` returned (missing ones left out)."""
    out: dict = {}
    for k, text in row.items():
        kind = _TYPES.get(k, str)
        if kind is str:
            out[k] = text
        elif text == "":
            continue
        elif kind is bool:
            out[k] = text in ("1", "True", "true")
        elif kind is int:
            out[k] = int(text)
        else:
            out[k] = float(text)
    return out


@dc.dataclass
class SuiteResult:
    """What :func:`run_suite` returns: every case's result in case order, how many ran now
    and were already in the CSV, the files written, and the tasks that raised (rerun to retry)."""

    results: list[dict]
    ran: int
    skipped: int
    files: dict[str, Path]
    errors: list[str]


def default_out(seed: int) -> Path:
    """``out/suite_seed<S>.csv``."""
    return Path("out") / f"suite_seed{int(seed)}.csv"


def run_suite(
    seed: int,
    n: int,
    base: str = "paper_edes05",
    overrides: list[str] | None = None,
    *,
    start: int = 0,
    out: str | Path | None = None,
    executor=None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | Progress = True,
) -> SuiteResult:
    """Run cases ``start`` .. ``start + n - 1`` of suite ``seed`` that are not yet in the CSV
    ``out`` (default :func:`default_out`), on ``executor`` or one from ``make_executor``.

    Writes ``out`` (one row per case, appended to as cases finish, rewritten in case order),
    ``<out>.json`` (the cases and the summary numbers) and ``<out>.md`` (:func:`summarize`).
    """
    import json

    from lipwalk_drake.analysis.executor import executor_for, run_tasks
    from lipwalk_drake.analysis.table import append_csv, read_table, row_key, write_csv

    out = Path(out) if out is not None else default_out(seed)
    out.parent.mkdir(parents=True, exist_ok=True)
    ov = list(overrides or [])
    ov_text = ";".join(ov)
    keys = [
        {"seed": str(seed), "index": str(i), "base": base, "overrides": ov_text}
        for i in range(start, start + n)
    ]
    order = {row_key(k, KEY_COLUMNS): i for i, k in enumerate(keys)}
    existing = [r for r in read_table(out) if row_key(r, KEY_COLUMNS) in order]
    others = [r for r in read_table(out) if row_key(r, KEY_COLUMNS) not in order]
    done = {row_key(r, KEY_COLUMNS) for r in existing}
    todo = [k for k in keys if row_key(k, KEY_COLUMNS) not in done]
    tasks = [{"seed": seed, "index": int(k["index"]), "base": base, "overrides": ov} for k in todo]
    if isinstance(progress, Progress):
        bar = progress
        bar.add_total(len(tasks))
    else:
        bar = Progress(len(tasks), "cases", enabled=bool(progress), label="suite")
    new: list[dict] = []
    errors: list[str] = []

    def on_result(i: int, result: dict) -> None:
        row = {**todo[i], **{k: _plain(v) for k, v in result.items()}}
        new.append(row)
        append_csv(out, row, COLUMNS)

    with executor_for(executor, workers, scheduler) as ex:
        try:
            run_tasks(ex, suite_task, tasks, bar, on_result)
        except Exception as err:  # noqa: BLE001 - reported; the finished cases are written
            errors.append(f"{type(err).__name__}: {err}")
    bar.close()
    rows = others + existing + [{c: r.get(c, "") for c in COLUMNS} for r in new]
    rows.sort(key=lambda r: order.get(row_key(r, KEY_COLUMNS), -1))
    write_csv(out, rows, COLUMNS)
    mine = [r for r in read_table(out) if row_key(r, KEY_COLUMNS) in order]
    results = [_typed(r) for r in mine]
    files = {"csv": out, "json": out.with_suffix(".json"), "markdown": out.with_suffix(".md")}
    summary = summarize(results)
    files["markdown"].write_text(summary + "\n")
    counted = [r for r in results if r.get("valid") and r.get("recoverable", True)]
    doc = {
        "seed": seed,
        "start": start,
        "n": n,
        "base": base,
        "overrides": ov,
        "counted": len(counted),
        "passed": sum(1 for r in counted if r.get("passed")),
        "cases": results,
    }
    files["json"].write_text(json.dumps(_json_ready(doc), indent=1, allow_nan=False) + "\n")
    return SuiteResult(results, len(new), n - len(todo), files, errors)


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
            vx = np.array([r["landing_vx"] for r in counted if not r["fell"]])
            vz = np.array([r["landing_vz"] for r in counted if not r["fell"]])
            lines.append(
                f"landing speed [m/s]: horizontal median {np.median(vx):.2f}, max "
                f"{np.max(vx):.2f}; vertical median {np.median(vz):.2f}, max {np.max(vz):.2f}"
            )
    return "\n".join(lines)


def add_subparser(subparsers):
    """Add ``lipwalk suite``; the command calls :func:`main`."""
    from lipwalk_drake.analysis.executor import add_executor_arguments

    p = subparsers.add_parser(
        "suite",
        help="seeded random scenarios over wide ranges, judged by the walking targets",
        description="Generalization suite: samples N scenarios of seed S (case i depends on "
        "S and i only), runs them and judges each by metrics.judge_walk; prints a Markdown "
        "table, the pass rate and the margins. Cases already in --out are not run again.",
    )
    p.add_argument(
        "--seed", type=int, required=True, help="the suite's seed (required: no default)"
    )
    p.add_argument("--n", type=int, default=100, help="number of cases")
    p.add_argument("--start", type=int, default=0, help="first case index")
    p.add_argument("--base", default="paper_edes05", help="base scenario")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="result CSV (.json and .md beside it), resumed (default: out/suite_seed<S>.csv)",
    )
    add_executor_arguments(p)
    p.set_defaults(func=main)
    return p


def main(args) -> int:
    """``lipwalk suite``: 0 done, 1 a task raised (rerun to retry), 2 bad input."""
    from lipwalk_drake.scenario import ScenarioError, load_scenario

    if args.n < 0 or args.start < 0:
        print("lipwalk suite: --n and --start must be >= 0", file=sys.stderr)
        return 2
    try:
        load_scenario(args.base, [*args.overrides, "output.meshcat=false"])
    except ScenarioError as err:
        print(f"lipwalk suite: {err}", file=sys.stderr)
        return 2
    res = run_suite(
        args.seed,
        args.n,
        args.base,
        args.overrides,
        start=args.start,
        out=args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
    )
    print(res.files["markdown"].read_text(), end="")
    print(
        f"{res.files['csv']}: {len(res.results)} cases ({res.ran} run, {res.skipped} already "
        "there: not run again; a new --out or deleting the file reruns them)"
    )
    for kind, path in res.files.items():
        print(f"  {kind}: {path}")
    for e in res.errors:
        print(f"lipwalk suite: a task failed (rerun to retry): {e}", file=sys.stderr)
    return 1 if res.errors else 0


if __name__ == "__main__":  # python -m lipwalk_drake.analysis.suite: the same as lipwalk suite
    import argparse

    _parser = argparse.ArgumentParser(prog="python -m lipwalk_drake.analysis.suite")
    add_subparser(_parser.add_subparsers())
    _args = _parser.parse_args(["suite", *sys.argv[1:]])
    sys.exit(_args.func(_args))
