"""The sweep's worker tasks (plain dict in, plain dict out; they run in any worker process).

:func:`reference_task` simulates the unpushed scenario of an (E_des, mu) and finds the pushed
step; :func:`cell_task` simulates one pushed cell and measures it.
"""

from __future__ import annotations

import math

import numpy as np

from lipwalk_drake import lip, model
from lipwalk_drake.analysis.measures import (
    energy_target,
    lip_geometry,
    lip_series,
    measure,
    recovery_steps,
    step_energies,
)

__all__ = ["cell_task", "reference_task"]


def reference_task(task: dict) -> dict:
    """Simulate an unpushed reference and find the pushed step.

    task: ``yaml`` (scenario text, pushes removed), ``after`` [s]. Returns ``ok``, ``cause``,
    ``t0``/``t1`` (the touchdowns that bound the pushed step) [s], and on 100 phases in [0, 1)
    of that step the LIP state ``x`` [m], ``xdot`` [m/s] and its orbit energy ``e`` [J/kg].
    """
    from lipwalk_drake.scenario import load_scenario_text
    from lipwalk_drake.simulate import run

    scenario = load_scenario_text(task["yaml"])
    r = run(scenario, progress=False)
    a = r.arrays
    touchdowns = [s["t"] for s in r.steps if s["t"] >= task["after"] - 1e-9]
    out: dict = {"ok": False, "cause": r.fall_cause or "", "t0": math.nan, "t1": math.nan}
    if len(touchdowns) < 2 or (r.fell and r.fall_time is not None and r.fall_time < touchdowns[1]):
        out["cause"] = f"no step after {task['after']} s" + (
            f" (reference fell: {r.fall_cause})" if r.fell else ""
        )
        return out
    t0, t1 = touchdowns[0], touchdowns[1]
    geo = lip_geometry(scenario)
    X, z0 = geo.X, geo.z0
    x, xd = lip_series(a, geo.point)
    phases = np.linspace(0.0, 1.0, 101)[:-1]
    idx = np.clip(np.searchsorted(a["t"], t0 + phases * (t1 - t0) - 1e-9), 0, len(a["t"]) - 1)
    out.update(
        ok=True,
        cause="",
        t0=float(t0),
        t1=float(t1),
        z0=z0,
        X=X,
        e_max=lip.e_max(X, scenario.planner.t_min, z0),
        phases=phases.tolist(),
        x=x[idx].astype(float).tolist(),
        xdot=xd[idx].astype(float).tolist(),
        e=[lip.orbit_energy(float(xi), float(vi), z0) for xi, vi in zip(x[idx], xd[idx])],
    )
    return out


def cell_task(task: dict) -> dict:
    """Simulate one pushed cell and measure it.

    task: ``yaml`` (the scenario with its single push), ``onset`` and ``push_duration`` [s],
    ``tol`` [J/kg]. Returns the :data:`RESULT_COLUMNS` (except the bookkeeping ones): survived
    (1/0), fall_cause, fall_time [s], peak_friction_ratio [-], max_slip [m], recovery_steps,
    steps_after (touchdowns after the onset), e_target, e_pre, e_push, e_max [J/kg],
    within_bound (1/0), impulse_x [N s].
    """
    from lipwalk_drake.scenario import load_scenario_text
    from lipwalk_drake.simulate import run

    scenario = load_scenario_text(task["yaml"])
    r = run(scenario, progress=False)
    a = r.arrays
    onset = float(task["onset"])
    t_end = onset + float(task["push_duration"])
    push = scenario.pushes[0]
    impulse = push.force_x * push.duration
    geo = lip_geometry(scenario)
    z0 = geo.z0
    target = energy_target(scenario)
    e_max = lip.e_max(geo.X, scenario.planner.t_min, z0)
    x, xd = lip_series(a, geo.point)
    k = min(int(np.searchsorted(a["t"], onset - 1e-9)), len(a["t"]) - 1)
    dv = impulse / model.TOTAL_MASS
    e_pre = lip.orbit_energy(float(x[k]), float(xd[k]), z0)
    e_push = lip.orbit_energy(float(x[k]), float(xd[k] + dv), z0)
    xi = float(x[k]) + lip.time_constant(z0) * float(xd[k] + dv)
    within = e_push <= e_max and xi > 0.0
    starts, _, energies = step_energies(a)
    rec = math.nan if r.fell else recovery_steps(starts, energies, t_end, target, task["tol"])
    m = measure(a, onset)
    return {
        "impulse_x": float(impulse),
        "survived": 0 if r.fell else 1,
        "fall_cause": r.fall_cause or "",
        "fall_time": math.nan if r.fall_time is None else float(r.fall_time),
        "peak_friction_ratio": m["peak_friction_ratio"],
        "max_slip": m["max_slip"],
        "recovery_steps": rec,
        "steps_after": int(sum(1 for s in r.steps if s["t"] >= onset)),
        "e_target": float(target),
        "e_pre": float(e_pre),
        "e_push": float(e_push),
        "e_max": float(e_max),
        "within_bound": int(within),
    }
