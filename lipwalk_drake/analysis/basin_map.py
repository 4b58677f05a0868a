"""``lipwalk basin SCENARIO...``: the physical push basin, magnitude x onset phase x direction.

For each scenario an unpushed reference is simulated (:func:`lipwalk_drake.simulate.run`,
``pushes = []``); as in ``lipwalk sweep`` the pushed step is the first one starting at or after
``after`` seconds and a phase p puts the onset at t_k + p (t_k+1 - t_k). The logged state at the
onset is the pre-push state, the state the real controller would be in; the push's effect is
simulated inside the optimization of :mod:`lipwalk_drake.analysis.basin`, which does not depend
on the walking controller. Per (direction, phase) the magnitudes are tried in increasing order,
each warm-started from the motion that recovered the previous one (and from the previous phase's,
a LIP plan and the unpushed motion), with SNOPT and then IPOPT; cells not recovered are tried
again from the motion of a larger push that was; then the largest recoverable magnitude is
maximized (``kind = max`` rows: a lower bound on the basin's edge). A rerun keeps the columns
already fully recovered and solves the others again.

Writes ``<out>/basin.csv`` (one row per cell; columns :data:`COLUMNS`; rigid-impact and
``--soft`` rows may share it) and ``<out>/basin_<scenario>.png`` (``_soft.png`` for soft
landings: recovered / not found per cell, the physical bound per phase, a bound at the search's
cap marked ">= 600 N", and the LIP bound of ``lipwalk sweep`` for comparison). ``not_found``
is not a proof of infeasibility: an NLP solver proves nothing.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from lipwalk_drake.analysis.basin import CAP_TOL, PUSH_MAX, max_push, solve_recovery
from lipwalk_drake.analysis.basin_guess import default_guesses, prepush_state, touchdowns
from lipwalk_drake.analysis.basin_model import BasinLimits, Discretization, swing_rel_stance
from lipwalk_drake.analysis.measures import ENERGY_TOL, energy_target, lip_geometry
from lipwalk_drake.analysis.table import append_csv, fmt, read_table, write_csv

__all__ = [
    "COLUMNS",
    "add_subparser",
    "limits_for",
    "lip_bound",
    "main",
    "plot_map",
    "read_rows",
    "reference_arrays",
    "run_map",
]

#: Columns of basin.csv, one row per cell (``kind`` grid) or per phase's largest push found
#: (``kind`` max). e_des, e_target (the planner's, max(E_des, e_floor)), e_end (terminal E_L)
#: [J/kg]; mu, friction_use (max |F_x| / (mu F_z)), torque_use (max |u| / limit), mu_needed
#: [-]; duration, onset, t_post, t_step2, t_step3, wall_time [s]; step2, step3, landing_gap
#: [m]; magnitude [N]; q_err, drift [rad]; cone_excess, knot_cone_excess [N]; impacts 1 rigid
#: impacts / 0 soft landings; at_cap 1 when a max row's magnitude is the search's cap
#: (:data:`.basin.PUSH_MAX`: the edge is at least that), else 0; guess, mesh: text; settings:
#: a hash of the scenario as run and the solve's settings (:func:`_settings`; resume key).
COLUMNS = (
    "scenario", "settings", "e_des", "e_target", "mu", "duration", "impacts", "direction",
    "phase", "onset",
    "kind", "magnitude", "at_cap", "status", "e_end", "t_post", "t_step2", "t_step3", "step2",
    "step3", "friction_use", "torque_use", "q_err", "landing_gap", "cone_excess", "mu_needed",
    "knot_cone_excess", "drift", "guess", "mesh", "wall_time",
)  # fmt: skip
DIRECTIONS = {"forward": 1.0, "backward": -1.0}


def limits_for(scenario, impacts: bool = True, margin: float = ENERGY_TOL) -> BasinLimits:
    """The scenario's friction, torque limit, fall criteria, LIP geometry and the terminal
    energy bound: the planner's energy target (max(E_des, e_floor),
    :func:`.measures.energy_target`) + ``margin`` [J/kg] (default the walking target's
    tolerance, :data:`.measures.ENERGY_TOL`).

    z0 [m] and the step trigger X [m] are the planner's (:func:`.measures.lip_geometry`). The
    terminal set is a LIP of the whole-body COM (its E_L from the COM and the angular momentum
    about the foot), so a planner whose LIP point is the hip (the paper's) lends it only X: its
    z0 is the hip height, and the COM's height is then ``planner.com_height`` (the COM over the
    stance foot at Table 2)."""
    geo = lip_geometry(scenario)
    return BasinLimits(
        mu=float(scenario.contact.mu),
        torque_limit=float(scenario.controller.torque_limit),
        max_pitch=float(scenario.fall.max_pitch),
        min_hip_height=float(scenario.fall.min_hip_height),
        z0=geo.z0 if geo.point == "com" else float(scenario.planner.com_height),
        x_trigger=geo.X,
        trigger_point=geo.point,
        e_max=energy_target(scenario) + margin,
        impacts=impacts,
    )


def reference_arrays(scenario, after: float, cache: Path | None = None) -> dict:
    """The unpushed reference's log (t, q, v, stance, tau, foot forces, COM, hip, stance foot
    x), simulated long enough
    for three touchdowns after the pushed step's end; cached in ``cache`` (.npz) when given."""
    keys = ("t", "q", "v", "stance", "tau", "force_right", "force_left", "com_xy")
    if cache is not None and cache.is_file():
        with np.load(cache) as z:
            return {k: z[k] for k in z.files}
    import copy

    from lipwalk_drake.simulate import run

    s = copy.deepcopy(scenario)
    s.pushes = []
    s.output.meshcat = False
    r = run(s, progress=False, duration=after + 2.5)
    if r.fell:
        raise RuntimeError(f"{s.name}: the unpushed reference fell ({r.fall_cause})")
    arrays = {k: np.asarray(r.arrays[k]) for k in keys}
    arrays["hip_xy"] = arrays["q"][:, :2].copy()
    arrays["stance_foot_x"] = np.asarray(r.arrays["stance_foot_x"])
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        np.savez(cache, **arrays)
    return arrays


def pushed_step(arrays: dict, after: float) -> tuple[float, float]:
    """The touchdowns [s] that bound the first step starting at or after ``after``."""
    td = touchdowns(arrays)
    td = td[td >= after - 1e-9]
    if len(td) < 5:
        raise RuntimeError(f"the reference has too few steps after {after} s")
    return float(td[0]), float(td[1])


def lip_bound(
    arrays: dict, after: float, direction: str, duration: float, scenario
) -> tuple[np.ndarray, np.ndarray]:
    """The LIP bound per phase that ``lipwalk sweep`` draws, from the same LIP reference
    (:func:`.measures.lip_reference`: the planner's LIP point, trigger and E_max): phases (100,)
    [-] and magnitudes [N] of a push lasting ``duration`` [s] (NaN without a bound)."""
    from lipwalk_drake.analysis.measures import lip_reference
    from lipwalk_drake.analysis.sweep import bound_magnitude

    t0, t1 = pushed_step(arrays, after)
    ref = lip_reference(arrays, t0, t1, scenario)
    return bound_magnitude(ref, direction, duration, ref["e_max"], ref["z0"])


def _row(sc, lim, duration, direction, phase, onset, kind, rec) -> dict:
    c = rec.check
    d = list(rec.durations) + [math.nan] * 4
    steps = [math.nan, math.nan]
    if rec.motion is not None:  # new foot minus old foot at the two touchdowns [m]
        segs = rec.motion.segments
        steps = [float(swing_rel_stance(segs[i].qe[-1], segs[i].stance)[0]) for i in (1, 2)]
    return {
        "scenario": sc.name,
        "e_des": float(sc.planner.e_des),
        "e_target": energy_target(sc),
        "mu": lim.mu,
        "duration": duration,
        "impacts": int(lim.impacts),
        "direction": direction,
        "phase": phase,
        "onset": onset,
        "kind": kind,
        "magnitude": rec.push,
        "at_cap": bool(kind == "max" and rec.at_cap),
        "status": rec.status,
        "e_end": rec.e_end,
        "t_post": d[1],
        "t_step2": d[2],
        "t_step3": d[3],
        "step2": steps[0],
        "step3": steps[1],
        "friction_use": rec.friction_use,
        "torque_use": rec.torque_use,
        "q_err": c.get("q_err", math.nan),
        "landing_gap": c.get("landing_gap", math.nan),
        "cone_excess": c.get("cone_excess", math.nan),
        "mu_needed": c.get("mu_needed", math.nan),
        "knot_cone_excess": c.get("knot_cone_excess", math.nan),
        "drift": c.get("drift", math.nan),
        "guess": rec.guess,
        "mesh": "x".join(str(n) for n in rec.mesh),
        "wall_time": rec.wall_time,
    }


def _digest(sc, *parts: object) -> str:
    """A short hash of the scenario as run (its overrides included) and ``parts``."""
    from lipwalk_drake.scenario import dump_scenario

    text = "|".join([dump_scenario(sc), *(repr(p) for p in parts)])
    return hashlib.sha1(text.encode()).hexdigest()[:10]


def _ref_path(out: Path, sc, after: float) -> Path:
    """The reference walk's cache: named by the scenario as run and the time after which the
    pushed step is taken, so a changed scenario is walked again."""
    return out / f"ref_{sc.name}_{_digest(sc, after)}.npz"


def _settings(sc, after: float, disc, bound: bool, solvers) -> str:
    """A hash of everything else a column's rows depend on: the whole scenario as run (its
    overrides included: torque limit, fall criteria, mu_design, ...), the time after which the
    pushed step is taken, the mesh, whether the largest push is searched, the solvers, the
    energy tolerance and the push cap (a changed setting solves the column again)."""
    return _digest(sc, after, disc, bound, tuple(solvers), ENERGY_TOL, PUSH_MAX)


def _key(r: dict) -> tuple:
    """A phase column: scenario, landing model, direction, phase, and the settings its rows
    depend on (E_des, mu, push duration and the hash of :func:`_settings`), numbers as
    canonical text whether ``r`` holds them as numbers or as read from the CSV (rows of older
    CSVs without the settings match nothing and are solved again)."""

    def setting(c: str) -> str | None:
        v = r.get(c)
        return None if v in (None, "") or math.isnan(float(v)) else fmt(float(v))

    return (
        str(r["scenario"]), int(float(r["impacts"])), str(r["direction"]),
        fmt(round(float(r["phase"]), 9)), setting("e_des"), setting("mu"), setting("duration"),
        str(r.get("settings") or "") or None,
    )  # fmt: skip


def run_map(
    scenarios: Sequence,
    magnitudes: Sequence[float],
    phases: Sequence[float],
    directions: Sequence[str],
    out: Path,
    duration: float = 0.1,
    after: float = 2.0,
    impacts: bool = True,
    disc: Discretization | None = None,
    bound: bool = True,
    progress: bool = True,
    solvers: tuple[str, ...] = ("snopt", "ipopt"),
) -> list[dict]:
    """The map (module docstring), resumed: a column (scenario, landing model, direction,
    phase) already in ``out/basin.csv`` with every magnitude recovered (and its max row when
    ``bound``) is kept, the others are solved again. Rows are appended to the CSV as they
    finish; at the end it is rewritten without the superseded rows (:mod:`.table`: rewrites are
    atomic, a row cut short by a kill is left out when read, so a kill loses at most the column
    being solved). Returns this call's rows, numbers as floats (:func:`read_rows`)."""
    disc = disc or Discretization()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "basin.csv"
    old = read_table(path)  # rows as written (a row cut short by a kill is left out)
    kept: dict[tuple, list[dict]] = {}
    for r in old:
        kept.setdefault(_key(r), []).append(r)
    need = {float(m) for m in magnitudes}

    def complete(rs: list[dict]) -> bool:
        ok = {
            float(r["magnitude"]) for r in rs if r["kind"] == "grid" and r["status"] == "recovered"
        }
        return need <= ok and (not bound or any(r["kind"] == "max" for r in rs))

    rows: list[dict] = []  # this call's rows: kept as read, new ones as solved
    new: list[dict] = []  # the rows solved by this call
    write_csv(path, old, COLUMNS)  # the header of this version (an older CSV may lack columns)
    for sc in scenarios:
        lim = limits_for(sc, impacts)
        arrays = reference_arrays(sc, after, _ref_path(out, sc, after))
        t0, t1 = pushed_step(arrays, after)
        settings = {"e_des": float(sc.planner.e_des), "mu": lim.mu, "duration": duration,
                    "settings": _settings(sc, after, disc, bound, solvers)}  # fmt: skip
        for direction in directions:
            sign = DIRECTIONS[direction]
            before: dict[float, object] = {}  # the previous phase's motions, by magnitude
            for phase in phases:
                k = _key({"scenario": sc.name, "impacts": int(impacts), "direction": direction,
                          "phase": phase, **settings})  # fmt: skip
                if complete(kept.get(k, [])):
                    rows += kept[k]
                    before = {}
                    continue
                if kept.pop(k, None) is not None:
                    # Solved again: its old rows leave the file first, so a kill during the new
                    # solve cannot leave old and new rows of one column side by side.
                    write_csv(path, [r for rs in kept.values() for r in rs] + new, COLUMNS)
                onset = t0 + float(phase) * (t1 - t0)
                pre = prepush_state(arrays, onset)
                recs = _column(pre, arrays, sorted(need), sign, duration, lim, disc, before,
                               solvers, energy_target(sc))  # fmt: skip
                best = None
                for mag, rec in recs.items():
                    row = _row(sc, lim, duration, direction, phase, pre.t, "grid", rec)
                    row["settings"] = settings["settings"]
                    rows.append(row)
                    new.append(row)
                    append_csv(path, row, COLUMNS)
                    best = rec if rec.recovered else best
                    if progress:
                        print(
                            f"{sc.name} {direction} phase {phase:g} {mag:g} N: {rec.status}"
                            f" ({rec.wall_time:.1f} s)",
                            file=sys.stderr,
                        )
                before = {m: r.motion for m, r in recs.items() if r.recovered}
                if bound and best is not None:
                    rec = _bound(pre, sign, duration, lim, disc, best, arrays, solvers)
                    row = _row(sc, lim, duration, direction, phase, pre.t, "max", rec)
                    row["settings"] = settings["settings"]
                    rows.append(row)
                    new.append(row)
                    append_csv(path, row, COLUMNS)
                    if progress:
                        print(f"  max {rec.push:.0f} N ({rec.wall_time:.1f} s)", file=sys.stderr)
    done = {_key(r) for r in rows}
    write_csv(path, [r for rs in kept.values() for r in rs if _key(r) not in done] + rows, COLUMNS)
    return [_numbers(r) for r in read_table(path) if _key(r) in done]


def _column(pre, arrays, mags, sign, duration, lim, disc, before: dict, solvers,
            e_target: float) -> dict:  # fmt: skip
    """One phase: the magnitudes in increasing order, each tried from the motion that recovered
    the previous one, the same magnitude's motion at the previous phase (``before``), the LIP
    plan and the unpushed motion, with each of ``solvers`` in turn; then each cell not recovered
    once more from the motion of the nearest larger magnitude recovered (an NLP solver misses
    feasible points: another start and another solver lower the false "not found"). The LIP
    plans aim at the planner's energy ``e_target`` [J/kg]."""
    recs: dict = {}
    warm: list = []
    for mag in mags:
        extra = [("previous phase", before[mag])] if mag in before else []
        g = default_guesses(pre, arrays, mag, sign, duration, lim, e_target, warm + extra)
        recs[mag] = solve_recovery(pre, mag, sign, duration, lim, disc, g, solvers)
        if recs[mag].recovered:
            warm = [("smaller push", recs[mag].motion)]
    for i, mag in enumerate(mags):
        above = [recs[m] for m in mags[i + 1 :] if recs[m].recovered]
        if recs[mag].recovered or not above:
            continue
        rec = solve_recovery(
            pre, mag, sign, duration, lim, disc, [("larger push", above[0].motion)], solvers
        )
        first = recs[mag]
        keep = rec if rec.recovered else first
        keep.attempts = first.attempts + rec.attempts
        keep.wall_time = first.wall_time + rec.wall_time
        recs[mag] = keep
    return recs


def _bound(pre, sign, duration, lim, disc, best, arrays, solvers):
    """The largest magnitude found: maximized on the coarse mesh from the best recovered motion,
    then confirmed on the refined mesh (:func:`solve_recovery`); when the confirmation fails,
    bisected between the best recovered magnitude and that maximum (3 solves, each from the
    last recovered motion and the maximizing one). ``at_cap`` when the magnitude returned is at
    the search's cap (:data:`.basin.PUSH_MAX`, within :data:`.basin.CAP_TOL`): the edge is at
    least that."""
    t = time.perf_counter()
    m = max_push(pre, sign, duration, lim, disc, [("best", best.motion)], best.push,
                 iterations=400, refine=0)  # fmt: skip
    hi = m.push if m.motion is not None else best.push
    lo = best
    if hi > best.push + CAP_TOL:
        g = [("max", m.motion), ("best", best.motion)]
        rec = solve_recovery(pre, hi, sign, duration, lim, disc, g, solvers, refine=1)
        if rec.recovered:
            lo = rec
        else:
            for _ in range(3):
                mid = 0.5 * (lo.push + hi)
                g = [("bisection", lo.motion), ("max", m.motion)]
                rec = solve_recovery(pre, mid, sign, duration, lim, disc, g, solvers)
                lo, hi = (rec, hi) if rec.recovered else (lo, mid)
    lo.wall_time = time.perf_counter() - t
    lo.at_cap = bool(lo.push >= PUSH_MAX - CAP_TOL)
    return lo


def plot_map(
    rows: Sequence[dict],
    out: Path,
    scenarios: Sequence,
    after: float,
    duration: float,
    impacts: bool = True,
) -> list[Path]:
    """One PNG per scenario for one landing model (``impacts``: the rows solved with rigid
    impacts, ``basin_<scenario>.png``; else the soft-landing rows, ``basin_<scenario>_soft.png``;
    the title names it): a panel per direction with the scenario's rows of this push
    ``duration`` [s], mu and E_des (:func:`.sweep.physical.panel_rows`), cells marked recovered
    (green circle), inaccurate (orange square) or not found (red cross), the physical bound
    (:func:`.sweep.physical.physical_bound`: largest recovered magnitude per phase, black; a
    magnitude at the search's cap marked as a lower bound, ">= 600 N") and the sweep's LIP
    bound (dashed; from the reference walk of ``after`` [s])."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lipwalk_drake.analysis.sweep.physical import (
        LANDINGS,
        capped_points,
        panel_rows,
        physical_bound,
    )
    from lipwalk_drake.analysis.sweep.plots import mark_capped

    style = {"recovered": ("o", "#1a9850"), "inaccurate": ("s", "#fdae61"),
             "not_found": ("x", "#d62728")}  # fmt: skip
    landing = LANDINGS[bool(impacts)]
    written = []
    for sc in scenarios:
        panel = (duration, float(sc.contact.mu), float(sc.planner.e_des), impacts)
        dirs = [d for d in dict.fromkeys(r["direction"] for r in rows if r["scenario"] == sc.name)
                if panel_rows(rows, sc.name, d, *panel)]  # fmt: skip
        if not dirs:
            continue
        fig, axs = plt.subplots(1, len(dirs), figsize=(5.2 * len(dirs), 4.6), squeeze=False)
        try:
            arrays = reference_arrays(sc, after, _ref_path(out, sc, after))
        except Exception as err:  # noqa: BLE001 - the sweep's bound is only for comparison
            arrays = None
            print(f"lipwalk basin: no LIP bound drawn ({err})", file=sys.stderr)
        for ax, direction in zip(axs[0], dirs):
            dr = panel_rows(rows, sc.name, direction, *panel)
            for status, (mk, col) in style.items():
                pts = [(float(r["phase"]), float(r["magnitude"])) for r in dr
                       if r["kind"] == "grid" and r["status"] == status]  # fmt: skip
                if pts:
                    ax.scatter(*zip(*pts), marker=mk, c=col, label=status, zorder=3)
            ph, fb = physical_bound(rows, sc.name, direction, *panel)
            if not np.isnan(fb).all():
                ax.plot(ph, fb, "k*-", lw=1.5, label="physical bound (found)")
                mark_capped(ax, capped_points(rows, sc.name, direction, *panel), "k")
            if arrays is not None:
                try:
                    ph, fb = lip_bound(arrays, after, direction, duration, sc)
                    ax.plot(ph, np.maximum(fb, 0.0), "k--", lw=1.0, label="LIP bound (sweep)")
                except Exception as err:  # noqa: BLE001 - only for comparison
                    print(f"lipwalk basin: no LIP bound drawn ({err})", file=sys.stderr)
            ax.set_xlabel("push onset, phase of the step [-]")
            ax.set_ylabel(f"push magnitude [N] ({duration:g} s)")
            ax.set_title(f"{sc.name}, {direction} ({landing})", fontsize=10)
        legend = {}
        for ax in axs[0]:
            legend.update(zip(*reversed(ax.get_legend_handles_labels())))
        fig.legend(legend.values(), legend.keys(), loc="lower center", ncol=5, fontsize=8)
        fig.suptitle(
            f"physical push basin ({landing}): a recovery within torque and friction limits "
            "found\n(the bound: largest magnitude found, a lower bound)",
            fontsize=10,
        )
        fig.tight_layout(rect=(0, 0.07, 1, 1))
        p = out / (f"basin_{sc.name}.png" if impacts else f"basin_{sc.name}_soft.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    return written


#: Text columns of a basin CSV (the others are numbers).
TEXT_COLUMNS = ("scenario", "settings", "direction", "kind", "status", "guess", "mesh")


def _numbers(r: dict) -> dict:
    """A row read from the CSV with its number columns as floats (empty: NaN)."""
    return {
        k: v if k in TEXT_COLUMNS else (float(v) if v not in ("", "None") else math.nan)
        for k, v in r.items()
    }


def read_rows(path: Path) -> list[dict]:
    """The rows of a ``basin.csv`` (:func:`.table.read_table`: a row cut short by a kill is
    left out), numbers as floats."""
    return [_numbers(r) for r in read_table(Path(path))]


def _floats(text: str) -> list[float]:
    return [float(v) for v in str(text).split(",") if v.strip()]


def add_subparser(subparsers) -> argparse.ArgumentParser:
    """Add ``lipwalk basin``; the command calls :func:`main`."""
    p = subparsers.add_parser(
        "basin",
        help="physical push basin by trajectory optimization (any motion within the limits)",
        description="The physical push basin, magnitude x onset phase x direction: per cell, "
        "whether any motion within the torque limit and the friction cone recovers (Drake "
        "MathematicalProgram over the pushed stance and two more steps). Writes OUT/basin.csv "
        "and OUT/basin_<scenario>.png; a rerun resumes. docs/basin.md.",
    )
    p.add_argument("scenarios", nargs="+", help="scenario YAML files or names in diagrams/")
    p.add_argument("--magnitudes", default="0,50,100,150,200", help="push magnitudes [N]")
    p.add_argument("--phases", default="0,0.12,0.24,0.36,0.48,0.6,0.72,0.84,0.95",
                   help="onset phases of the pushed step [-]")  # fmt: skip
    p.add_argument("--directions", default="forward,backward", help="forward and/or backward")
    p.add_argument("--duration", type=float, default=0.1, help="push duration [s]")
    p.add_argument("--after", type=float, default=2.0, help="first step at or after [s]")
    p.add_argument("--soft", action="store_true", help="soft landings (no impacts)")
    p.add_argument("--mesh", default="4,5,8", help="intervals: push, rest of stance, step")
    p.add_argument("--no-bound", action="store_true", help="skip the largest-push search")
    p.add_argument("--out", type=Path, default=Path("out") / "basin", help="output folder")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    from lipwalk_drake.scenario import add_override_argument

    add_override_argument(p, help="override every scenario, e.g. --set contact.mu=0.36")
    p.set_defaults(func=main)
    return p


def main(args: argparse.Namespace) -> int:
    """``lipwalk basin``: 0 done, 2 bad input."""
    from lipwalk_drake.scenario import ScenarioError, load_scenario

    try:
        scenarios = [load_scenario(s, list(args.overrides)) for s in args.scenarios]
        dirs = [d.strip() for d in args.directions.split(",") if d.strip()]
        if any(d not in DIRECTIONS for d in dirs):
            raise ValueError(f"--directions: one of {', '.join(DIRECTIONS)}")
        disc = Discretization(*(int(v) for v in args.mesh.split(",")))
        mags, phases = _floats(args.magnitudes), _floats(args.phases)
    except (ValueError, TypeError, ScenarioError) as err:
        print(f"lipwalk basin: {err}", file=sys.stderr)
        return 2
    rows = run_map(scenarios, mags, phases, dirs, args.out, args.duration, args.after,
                   not args.soft, disc, not args.no_bound, not args.quiet)  # fmt: skip
    n = sum(1 for r in rows if r["kind"] == "grid" and r["status"] == "recovered")
    print(f"{args.out / 'basin.csv'}: {len(rows)} rows, {n} grid cells recovered")
    rows = read_rows(args.out / "basin.csv")
    for p in plot_map(rows, args.out, scenarios, args.after, args.duration, not args.soft):
        print(f"  map: {p}")
    return 0
