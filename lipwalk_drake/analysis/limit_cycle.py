"""Limit-cycle analysis: the step-to-step (Poincare) map at mid-stance.

``lipwalk limit-cycle SCENARIO --hip-speed 0,0.2,0.4`` walks the scenario (pushes removed) from
several initial conditions: Table 2 (or ``initial.q``) with the whole robot rotating rigidly
about its stance foot point so that the hip moves forward at each given speed [m/s] (the stance
foot does not move, so no initial slip). The Poincare section is mid-stance: the planner's LIP
point (hip or whole-body COM) passing over the stance foot, x = 0. At each crossing k the map
records the orbit energy E_k [J/kg], the step length L_k (stance foot minus the previous one)
[m] and the step period T_k (time since the previous crossing) [s].

From all crossings: the fixed point (median of the last crossings of every walk that did not
fall), the number of steps each walk takes to converge to it, and the return map's eigenvalue
estimated numerically by least squares, (E_k+1 - E*) = lambda (E_k - E*) (and the 2x2 Jacobian
of (E, L)). The LIP's own prediction for the same target is
lambda_LIP = dE+/dE of :func:`lipwalk_drake.lip.step_to_step` at its fixed point (0 while the
foot placement of eq 18 is unclamped: the planner is deadbeat on its own model), with step
length X + L_des and period by eq (45).
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from lipwalk_drake import lip, model
from lipwalk_drake.analysis.executor import add_executor_arguments, executor_for, run_tasks
from lipwalk_drake.analysis.measures import energy_target, lip_geometry, lip_series
from lipwalk_drake.progress import Progress

__all__ = [
    "CycleAnalysis",
    "add_subparser",
    "analyse",
    "crossings",
    "cycle_task",
    "fit_return_map",
    "lip_prediction",
    "main",
    "plot_cycles",
    "rigid_rotation_velocity",
    "run_limit_cycle",
    "write_table",
]

#: Crossings at the end of each walk that define the fixed point.
TAIL = 4


def rigid_rotation_velocity(q: np.ndarray, hip_speed: float) -> np.ndarray:
    """Plant velocities v (7) of a rigid rotation about the lower foot point that moves the hip
    horizontally at ``hip_speed`` [m/s] (joint rates zero, the foot point at rest)."""
    feet = model.foot_points(q)
    stance = int(np.argmin(feet[:, 1]))
    dx = q[model.Q_X] - feet[stance, 0]
    dz = q[model.Q_Z] - feet[stance, 1]
    omega = hip_speed / dz  # about +y: a point at (dx, dz) from the foot moves at w (dz, -dx)
    v = np.zeros(model.NV)
    v[model.Q_X] = omega * dz
    v[model.Q_Z] = -omega * dx
    v[model.Q_PITCH] = omega
    return v


def crossings(arrays: dict[str, np.ndarray], lip_point: str) -> dict[str, np.ndarray]:
    """Mid-stance crossings of a run: the LIP point passing x = 0 over its stance foot.

    Returns arrays (one entry per crossing): ``t`` [s] (linear interpolation), ``energy``
    [J/kg] (the planner's orbit energy if logged, else the hip's, interpolated), ``foot_x``
    (stance foot point) [m], ``length`` (foot_x minus the previous crossing's) [m] and
    ``period`` (time since the previous crossing) [s]; the first crossing's length and period
    are NaN.
    """
    t = arrays["t"]
    x, _ = lip_series(arrays, lip_point)
    energy = np.asarray(arrays["planner_energy"], dtype=float)
    if not np.any(np.isfinite(energy)):
        energy = np.asarray(arrays["orbit_energy"], dtype=float)
    same = arrays["stance"][1:] == arrays["stance"][:-1]
    idx = np.flatnonzero(same & (x[:-1] < 0.0) & (x[1:] >= 0.0))
    # one crossing per stance: the first one
    keep, seen = [], set()
    seg_id = np.cumsum(np.concatenate(([0], (~same).astype(int))))
    for i in idx:
        if seg_id[i] not in seen:
            seen.add(seg_id[i])
            keep.append(i)
    idx = np.array(keep, dtype=int)
    if idx.size == 0:
        empty = np.zeros(0)
        return {"t": empty, "energy": empty, "foot_x": empty, "length": empty, "period": empty}
    w = -x[idx] / (x[idx + 1] - x[idx])
    tc = t[idx] + w * (t[idx + 1] - t[idx])
    ec = energy[idx] + w * (energy[idx + 1] - energy[idx])
    foot = arrays["stance_foot_x"][idx + 1]
    return {
        "t": tc,
        "energy": ec,
        "foot_x": foot,
        "length": np.concatenate(([math.nan], np.diff(foot))),
        "period": np.concatenate(([math.nan], np.diff(tc))),
    }


def cycle_task(task: dict) -> dict:
    """Worker: simulate one walk (``yaml``) and return its crossings as plain lists."""
    from lipwalk_drake.scenario import load_scenario_text
    from lipwalk_drake.simulate import run

    scenario = load_scenario_text(task["yaml"])
    r = run(scenario, progress=False)
    lip_point = lip_geometry(scenario).point
    c = crossings(r.arrays, lip_point)
    return {
        "hip_speed": task["hip_speed"],
        "fell": bool(r.fell),
        "fall_cause": r.fall_cause or "",
        "fall_time": math.nan if r.fall_time is None else float(r.fall_time),
        "wall_time": float(r.wall_time),
        **{k: v.astype(float).tolist() for k, v in c.items()},
    }


def fit_return_map(
    e_k: np.ndarray,
    e_next: np.ndarray,
    e_star: float,
    min_dev: float = 0.005,
    window: tuple[float, float] = (-math.inf, math.inf),
) -> tuple[float, int]:
    """Least-squares slope lambda of (E_k+1 - E*) = lambda (E_k - E*) [-] and the number of
    pairs used: those with |E_k - E*| >= ``min_dev`` [J/kg] (above the cycle's noise) and
    E_k - E* inside ``window`` [J/kg] (the linear region of the map); NaN when fewer than 2."""
    d0 = np.asarray(e_k, dtype=float) - e_star
    d1 = np.asarray(e_next, dtype=float) - e_star
    ok = np.isfinite(d0) & np.isfinite(d1) & (np.abs(d0) >= min_dev)
    ok &= (d0 >= window[0]) & (d0 <= window[1])
    if ok.sum() < 2:
        return math.nan, int(ok.sum())
    return float(np.dot(d0[ok], d1[ok]) / np.dot(d0[ok], d0[ok])), int(ok.sum())


def lip_prediction(scenario) -> dict[str, float]:
    """The LIP's own limit cycle for the scenario's planner: fixed point E* [J/kg] of
    :func:`lip.step_to_step`, its derivative lambda [-] there, step length X + L_des [m],
    period (eq 45) [s] and mid-stance speed sqrt(2 E*) [m/s]."""
    from lipwalk_drake.scenario import walking_config_of

    g = walking_config_of(scenario).lip
    target = energy_target(scenario)
    e = target
    for _ in range(200):  # iterate the map to its fixed point
        e = lip.step_to_step(e, g.X, target, g.z0, g.g, g.lo, g.hi)[1]
    h = 1e-4
    lam = (
        lip.step_to_step(e + h, g.X, target, g.z0, g.g, g.lo, g.hi)[1]
        - lip.step_to_step(e - h, g.X, target, g.z0, g.g, g.lo, g.hi)[1]
    ) / (2 * h)
    l_des = lip.step_to_step(e, g.X, target, g.z0, g.g, g.lo, g.hi)[0]
    v_x = math.sqrt(max(2.0 * e + g.g / g.z0 * g.X**2, 0.0))
    v_l = math.sqrt(max(2.0 * e + g.g / g.z0 * l_des**2, 0.0))
    try:
        period = lip.transit_time(-l_des, v_l, g.X, v_x, g.z0, g.g)
    except ValueError:
        period = math.nan
    return {
        "energy": e,
        "lambda": lam,
        "length": g.X + l_des,
        "period": period,
        "midstance_speed": math.sqrt(max(2.0 * e, 0.0)),
        "X": g.X,
        "z0": g.z0,
        "target": target,
        # E - target range where eq (18) does not clamp L_des (the map's linear region)
        "linear_lo": g.g * g.X**2 * (g.lo**2 - 1.0) / (2.0 * g.z0),
        "linear_hi": g.g * g.X**2 * (g.hi**2 - 1.0) / (2.0 * g.z0),
    }


@dc.dataclass
class CycleAnalysis:
    """What :func:`analyse` finds (energies J/kg, lengths m, times s)."""

    walks: list[dict]
    fixed_point: dict[str, float]
    spread: dict[str, float]
    convergence_steps: list[float]
    eigenvalue: float
    eigenvalue_pairs: int
    jacobian_eigenvalues: list[complex]
    lip: dict[str, float]


def analyse(walks: Sequence[dict], scenario, tol: float = 0.05) -> CycleAnalysis:
    """Fixed point, convergence and return-map eigenvalues from the crossings of ``walks``.

    The fixed point is the median over walks that did not fall of their last :data:`TAIL`
    crossings; ``spread`` is the largest distance of those tail values from it (how periodic
    the walks are). A walk has converged at the first crossing from which every later one has
    |E - E*| <= ``tol`` [J/kg], |L - L*| <= 0.02 m and |T - T*| <= 0.03 s (NaN: never).
    """
    ok = [w for w in walks if not w["fell"] and len(w["energy"]) >= TAIL + 1]
    fixed, spread = {}, {}
    for key in ("energy", "length", "period"):
        tail = (
            np.concatenate([np.asarray(w[key][-TAIL:], dtype=float) for w in ok])
            if ok
            else np.zeros(0)
        )
        tail = tail[np.isfinite(tail)]
        fixed[key] = float(np.median(tail)) if tail.size else math.nan
        spread[key] = float(np.max(np.abs(tail - fixed[key]))) if tail.size else math.nan
    tols = {"energy": tol, "length": 0.02, "period": 0.03}
    conv = []
    for w in walks:
        n = len(w["energy"])
        good = np.ones(n, dtype=bool)
        for key, tl in tols.items():
            d = np.abs(np.asarray(w[key], dtype=float) - fixed[key])
            good &= np.isnan(d) | (d <= tl) if key != "energy" else (d <= tl)
        k = n
        while k > 0 and good[k - 1]:
            k -= 1
        conv.append(math.nan if w["fell"] or n - k < 2 else float(k))
    e0 = (
        np.concatenate([np.asarray(w["energy"][:-1], dtype=float) for w in walks])
        if walks
        else np.zeros(0)
    )
    e1 = (
        np.concatenate([np.asarray(w["energy"][1:], dtype=float) for w in walks])
        if walks
        else np.zeros(0)
    )
    pred = lip_prediction(scenario)
    window = (pred["linear_lo"], pred["linear_hi"])
    lam, npairs = fit_return_map(e0, e1, fixed["energy"], window=window)
    eig = _jacobian_eigs(walks, fixed, window)
    return CycleAnalysis(list(walks), fixed, spread, conv, lam, npairs, eig, pred)


def _jacobian_eigs(
    walks: Sequence[dict], fixed: dict[str, float], window: tuple[float, float]
) -> list[complex]:
    """Eigenvalues of the least-squares 2x2 map of (E, L) deviations, pairs whose energy
    deviation is inside ``window`` [J/kg] (needs >= 4 pairs)."""
    rows0, rows1 = [], []
    for w in walks:
        z = np.column_stack(
            [
                np.asarray(w["energy"], float) - fixed["energy"],
                np.asarray(w["length"], float) - fixed["length"],
            ]
        )
        for k in range(len(z) - 1):
            if (
                np.all(np.isfinite(z[k]))
                and np.all(np.isfinite(z[k + 1]))
                and window[0] <= z[k, 0] <= window[1]
            ):
                rows0.append(z[k])
                rows1.append(z[k + 1])
    if len(rows0) < 4:
        return []
    z0, z1 = np.array(rows0), np.array(rows1)
    a, *_ = np.linalg.lstsq(z0, z1, rcond=None)  # z1 = z0 @ a  ->  z_k+1 = a.T z_k
    return [complex(e) for e in np.linalg.eigvals(a.T)]


def _f(x: float, fmt: str = "{:.3f}") -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else fmt.format(x)


def write_table(result: CycleAnalysis, out: Path) -> Path:
    """``limit_cycle.md``: per-walk convergence and the fixed point against the LIP."""
    fp, lp = result.fixed_point, result.lip
    lines = [
        "| walk (initial hip speed) | crossings | fell | steps to converge |",
        "|---|---|---|---|",
    ]
    for w, c in zip(result.walks, result.convergence_steps):
        fell = f"yes ({w['fall_cause']} at {w['fall_time']:.2f} s)" if w["fell"] else "no"
        n = len(w["energy"])
        lines.append(f"| {w['hip_speed']:g} m/s | {n} | {fell} | {_f(c, '{:.0f}')} |")
    eig = (
        ", ".join(
            f"{e.real:.3f}{e.imag:+.3f}j" if abs(e.imag) > 1e-9 else f"{e.real:.3f}"
            for e in result.jacobian_eigenvalues
        )
        or "n/a"
    )
    lines += [
        "",
        "| quantity | robot (fixed point, max tail deviation) | LIP prediction |",
        "|---|---|---|",
        f"| mid-stance energy E* [J/kg] | {_f(fp['energy'])} (±{_f(result.spread['energy'])}) "
        f"| {_f(lp['energy'])} (target {lp['target']:g}) |",
        f"| step length [m] | {_f(fp['length'])} (±{_f(result.spread['length'])}) | "
        f"{_f(lp['length'])} |",
        f"| step period [s] | {_f(fp['period'])} (±{_f(result.spread['period'])}) | "
        f"{_f(lp['period'])} |",
        f"| return-map eigenvalue dE_k+1/dE_k | {_f(result.eigenvalue)} "
        f"({result.eigenvalue_pairs} pairs) | {_f(lp['lambda'])} |",
        f"| eigenvalues of the (E, L) map | {eig} | {_f(lp['lambda'])}, — |",
    ]
    path = out / "limit_cycle.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _lip_map(e: float, lp: dict[str, float]) -> float:
    """E_k+1 of the LIP step-to-step map for E_k = ``e`` [J/kg] (NaN if x = X is unreachable)."""
    lo = 1.0 + 2.0 * lp["z0"] * lp["linear_lo"] / (lip.GRAVITY * lp["X"] ** 2)
    hi = 1.0 + 2.0 * lp["z0"] * lp["linear_hi"] / (lip.GRAVITY * lp["X"] ** 2)
    try:
        return lip.step_to_step(
            e, lp["X"], lp["target"], lp["z0"], lo=math.sqrt(lo), hi=math.sqrt(hi)
        )[1]
    except ValueError:
        return math.nan


def plot_cycles(result: CycleAnalysis, out: Path) -> Path:
    """``limit_cycle.png``: E_k, L_k, T_k per crossing for every walk, and the return map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 4, figsize=(17, 4))
    lp = result.lip
    for w in result.walks:
        k = np.arange(len(w["energy"]))
        lab = f"{w['hip_speed']:g} m/s" + (" (fell)" if w["fell"] else "")
        axs[0].plot(k, w["energy"], "o-", ms=3, label=lab)
        axs[1].plot(k, w["length"], "o-", ms=3)
        axs[2].plot(k, w["period"], "o-", ms=3)
        axs[3].plot(w["energy"][:-1], w["energy"][1:], "o", ms=4)
    for ax, key, unit in zip(axs[:3], ("energy", "length", "period"), ("J/kg", "m", "s")):
        ax.axhline(result.fixed_point[key], color="k", lw=1, label="robot fixed point")
        ax.axhline(lp[key], color="k", ls="--", lw=1, label="LIP prediction")
        ax.set_xlabel("mid-stance crossing k")
        ax.set_ylabel(f"{key} [{unit}]")
    axs[0].legend(fontsize=7)
    es = result.fixed_point["energy"]
    allk = np.concatenate([np.asarray(w["energy"], float) for w in result.walks] or [[es]])
    lo, hi = np.nanmin(allk), np.nanmax(allk)
    span = np.linspace(lo, hi, 10)
    axs[3].plot(span, span, color="0.6", lw=1, label="identity")
    if math.isfinite(result.eigenvalue):
        fit = np.linspace(max(lo, es + lp["linear_lo"]), min(hi, es + lp["linear_hi"]), 10)
        axs[3].plot(
            fit,
            es + result.eigenvalue * (fit - es),
            "k-",
            lw=1,
            label=f"fit, lambda = {result.eigenvalue:.3f}",
        )
    axs[3].plot(
        span,
        [_lip_map(e, lp) for e in span],
        "k--",
        lw=1,
        label=f"LIP map (lambda* = {lp['lambda']:.3f})",
    )
    axs[3].set_xlabel("E_k [J/kg]")
    axs[3].set_ylabel("E_k+1 [J/kg]")
    axs[3].legend(fontsize=7)
    fig.tight_layout()
    path = out / "limit_cycle.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run_limit_cycle(
    scenario,
    hip_speeds: Sequence[float],
    out: str | Path,
    *,
    duration: float | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    executor=None,
    progress: bool = True,
    tol: float = 0.05,
) -> CycleAnalysis:
    """Walk from each initial hip speed [m/s], analyse, write ``limit_cycle.{md,png,json}``."""
    import json

    from lipwalk_drake.diagram import initial_state
    from lipwalk_drake.scenario import apply_overrides, dump_scenario, validate

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = apply_overrides(scenario, ["output.meshcat=false", "pushes=[]"])
    if duration is not None:
        base.duration = float(duration)
    q0, _ = initial_state(base)
    tasks = []
    for speed in hip_speeds:
        s = apply_overrides(
            base,
            [
                f"initial.q={list(map(float, q0))}",
                f"initial.v={rigid_rotation_velocity(q0, speed).tolist()}",
            ],
        )
        validate(s)
        tasks.append({"yaml": dump_scenario(s), "hip_speed": float(speed)})
    bar = Progress(len(tasks), "walks", enabled=progress, label="limit-cycle")
    with executor_for(executor, workers, scheduler) as ex:
        walks = run_tasks(ex, cycle_task, tasks, bar)
    bar.close()
    result = analyse(walks, base, tol)
    write_table(result, out)
    plot_cycles(result, out)
    (out / "limit_cycle.json").write_text(
        json.dumps(
            {
                "walks": walks,
                "fixed_point": result.fixed_point,
                "spread": result.spread,
                "convergence_steps": result.convergence_steps,
                "eigenvalue": result.eigenvalue,
                "jacobian_eigenvalues": [[e.real, e.imag] for e in result.jacobian_eigenvalues],
                "lip": result.lip,
            },
            indent=1,
            allow_nan=True,
        )
    )
    return result


def add_subparser(subparsers) -> argparse.ArgumentParser:
    """Add ``lipwalk limit-cycle``; the command calls :func:`main`."""
    p = subparsers.add_parser(
        "limit-cycle",
        help="Poincare map at mid-stance from several initial conditions",
        description="Limit-cycle analysis: walk SCENARIO (its pushes removed) from several "
        "initial hip speeds and record the step-to-step (Poincare) map at mid-stance, the LIP "
        "point over the stance foot: the fixed point (energy, step length, period), the steps "
        "each walk takes to converge, and the return map's eigenvalue against the LIP's "
        "prediction. Writes limit_cycle.md, .json and .png into --out.",
    )
    p.add_argument("scenario", help="scenario YAML file, or a bare name looked up in diagrams/")
    p.add_argument(
        "--hip-speed",
        default="0,0.2,0.4,0.6",
        help="initial hip speeds [m/s], comma separated",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated time per walk [s] (default: the scenario's)",
    )
    p.add_argument(
        "--tol",
        type=float,
        default=0.05,
        help="a walk has converged once its mid-stance energy stays within this of the fixed "
        "point's (and the step length within 0.02 m, the period within 0.03 s) [J/kg]",
    )
    p.add_argument(
        "--out", type=Path, default=None, help="output folder (default: out/limit_cycle_<scenario>)"
    )
    add_executor_arguments(p)
    p.set_defaults(func=main)
    return p


def main(args: argparse.Namespace) -> int:
    """``lipwalk limit-cycle``: 0 done (every walk converged), 1 a walk fell, 2 bad input."""
    from lipwalk_drake.scenario import ScenarioError, load_scenario

    try:
        speeds = [float(v) for v in str(args.hip_speed).split(",") if v.strip()]
        if not speeds:
            raise ValueError("--hip-speed: no values")
        scenario = load_scenario(args.scenario, list(args.overrides))
    except (ValueError, ScenarioError) as err:
        print(f"lipwalk limit-cycle: {err}", file=sys.stderr)
        return 2
    out = args.out if args.out is not None else Path("out") / f"limit_cycle_{scenario.name}"
    try:
        result = run_limit_cycle(
            scenario,
            speeds,
            out,
            duration=args.duration,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.quiet,
            tol=args.tol,
        )
    except (ValueError, ScenarioError) as err:
        print(f"lipwalk limit-cycle: {err}", file=sys.stderr)
        return 2
    print((out / "limit_cycle.md").read_text())
    print(f"  written: {out / 'limit_cycle.md'}, {out / 'limit_cycle.png'}")
    return 1 if any(w["fell"] for w in result.walks) else 0
