"""The sweep's worker tasks (plain dict in, plain dict out; they run in any worker process).

:func:`reference_task` simulates the unpushed scenario of an (E_des, mu) and finds the pushed
step; :func:`cell_task` simulates one pushed cell and measures it.

Two ways a cell does not repeat work, neither of which changes its log:

* **A shared prefix.** Cells that share everything before their push (the same scenario but for
  the push) start from one saved state: each worker process (each thread of one) keeps, per
  such scenario, one diagram and the snapshots it paused at each onset it has seen
  (:class:`_Prefix`), and continues a copy with the cell's push. The continued log is
  bit-identical to the cell run from t = 0 (tests/test_sweep.py).
* **An early verdict.** A cell stops once its outcome is decided: it fell, or it has walked
  :data:`EARLY_STOP_STEPS` complete stances after the push, each inside every target (energy
  within ``tol`` of the target, sliding < 2 mm, |Fx|/Fz <= mu). The cell's measures then cover
  the simulated window, from the onset to that decision (``note`` says where it was decided).
"""

from __future__ import annotations

import collections
import hashlib
import math
import threading

import numpy as np

from lipwalk_drake import lip, model
from lipwalk_drake.analysis.measures import (
    e_max_of,
    energy_target,
    lip_geometry,
    lip_reference,
    lip_series,
    measure,
    recovery_steps,
    stance_flags,
    step_energies,
)

__all__ = [
    "EARLY_STOP_STEPS",
    "EarlyStop",
    "cell_task",
    "clear_prefixes",
    "reference_task",
    "warm_task",
]

#: Complete stances after the push, each inside every target, after which a cell's verdict is
#: taken as decided. Measured with ``python benchmarks/early_stop_steps.py`` (220 cells of
#: paper_edes05: 0-200 N x phase 0-0.9 x forward/backward, each run the full 3 s, the early
#: verdict taken from its log cut where the rule decides): N = 1 differs in 148 of the 149
#: cells it decides (recovery_steps needs two stances back inside the tolerance); N = 2 to 6
#: equal the full run in every cell (148, 144, 140, 120, 90 decided early, saving 1.50, 1.17,
#: 0.84, 0.60, 0.38 s of the 3 s). 3 = the measured 2 plus one stance of margin for scenarios
#: and controllers the sample does not hold.
EARLY_STOP_STEPS = 3

#: Saved-state caches kept per worker process (scenarios, and snapshots per scenario).
MAX_PREFIXES = 4
MAX_SNAPSHOTS = 64


# --- the shared prefix -----------------------------------------------------------------------


class _Prefix:
    """One diagram for every cell of a scenario (each cell gives its push source its own push
    schedule, ``TorsoPushSource.set_pushes``), and the states paused just before the pushes it
    has been asked for."""

    def __init__(self, scenario) -> None:
        from lipwalk_drake.diagram import build_diagram
        from lipwalk_drake.scenario import apply_overrides

        self.scenario = apply_overrides(scenario, [_neutral_pushes(len(scenario.pushes))])
        self.built = build_diagram(self.scenario)
        self.snapshots: collections.OrderedDict = collections.OrderedDict()  # time -> Snapshot

    def state_before(self, t_push: float):
        """The snapshot paused just before ``t_push`` [s] (:func:`simulate.pause_time`),
        continued from the latest earlier one this worker holds (or from t = 0); None for a
        push at the very start."""
        from lipwalk_drake.simulate import pause, pause_time

        t = pause_time(t_push)
        if t <= 0.0:  # a push at the start: nothing to share
            return None
        if t in self.snapshots:
            self.snapshots.move_to_end(t)
            return self.snapshots[t]
        earlier = [k for k in self.snapshots if k < t]
        start = self.snapshots[max(earlier)] if earlier else None
        snap = pause(self.scenario, t, built=self.built, start=start)
        self.snapshots[t] = snap
        while len(self.snapshots) > MAX_SNAPSHOTS:
            self.snapshots.popitem(last=False)
        return snap


#: Per thread: a Dask worker may run several tasks at once in threads, and the walking systems
#: keep per-tick scratch in Python, so one diagram never serves two threads.
_LOCAL = threading.local()


def _prefixes() -> collections.OrderedDict[str, _Prefix]:
    """This thread's saved states, by scenario."""
    if not hasattr(_LOCAL, "prefixes"):
        _LOCAL.prefixes = collections.OrderedDict()
    return _LOCAL.prefixes


def _neutral_pushes(n: int) -> str:
    """``n`` pushes that never act (zero force, zero duration at t = 0)."""
    one = "{force_x: 0.0, force_z: 0.0, start: 0.0, duration: 0.0}"
    return f"pushes=[{', '.join([one] * n)}]"


def _prefix_for(scenario) -> _Prefix:
    """This worker's :class:`_Prefix` of the scenario (everything but its pushes' values and
    its duration)."""
    from lipwalk_drake.scenario import apply_overrides, dump_scenario

    key_scenario = apply_overrides(scenario, [_neutral_pushes(len(scenario.pushes)), "duration=1"])
    key = hashlib.sha1(dump_scenario(key_scenario).encode()).hexdigest()
    cache = _prefixes()
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    prefix = cache[key] = _Prefix(scenario)
    while len(cache) > MAX_PREFIXES:
        cache.popitem(last=False)
    return prefix


def clear_prefixes() -> None:
    """Forget this thread's saved states."""
    _prefixes().clear()


# --- the early verdict -----------------------------------------------------------------------


class EarlyStop:
    """``run(..., stop=EarlyStop(...))``: True once the last ``steps`` complete stances after
    ``t_end_push`` [s] are each inside every target (:func:`measures.stance_flags`)."""

    def __init__(self, t_end_push: float, target: float, tol: float, mu: float, steps: int) -> None:
        self.t_end_push = t_end_push
        self.target = target
        self.tol = tol
        self.mu = mu
        self.steps = steps
        self._changes = -1

    def __call__(self, arrays: dict[str, np.ndarray]) -> bool:
        t, stance = arrays["t"], arrays["stance"]
        after = stance[t >= self.t_end_push]
        changes = int(np.count_nonzero(after[1:] != after[:-1]))
        if changes < self.steps or changes == self._changes:
            return False  # not enough stances yet, or none completed since the last check
        self._changes = changes
        flags = stance_flags(arrays, self.t_end_push, self.target, self.tol, self.mu)
        return len(flags) >= self.steps and all(flags[-self.steps :])


# --- tasks -------------------------------------------------------------------------------------


def reference_task(task: dict) -> dict:
    """Simulate an unpushed reference and find the pushed step.

    task: ``yaml`` (scenario text, pushes removed), ``after`` [s]. Returns ``ok``, ``cause``,
    ``t0``/``t1`` (the touchdowns that bound the pushed step) [s], and on 100 phases in [0, 1)
    of that step the LIP state ``x`` [m], ``xdot`` [m/s] and its orbit energy ``e`` [J/kg].

    The reference runs on this worker's diagram of the cells (one push that never acts: the
    same log as no push), paused once just before ``after`` so that the cells this worker runs
    next continue from there, and it ends 0.1 s after the second touchdown past ``after``: all
    it reports lies before (the COM velocity's central differences too).
    """
    from lipwalk_drake.scenario import apply_overrides, load_scenario_text
    from lipwalk_drake.simulate import run

    after = float(task["after"])
    scenario = apply_overrides(load_scenario_text(task["yaml"]), [_neutral_pushes(1)])
    prefix = _prefix_for(scenario)
    start = prefix.state_before(after)

    def two_touchdowns(a: dict) -> bool:
        t, stance = a["t"], a["stance"]
        k = np.flatnonzero(stance[1:] != stance[:-1]) + 1
        k = k[t[k] >= after - 1e-9]
        return len(k) >= 2 and t[-1] >= t[k[1]] + 0.1

    r = run(scenario, progress=False, built=prefix.built, start=start, stop=two_touchdowns)
    a = r.arrays
    touchdowns = [s["t"] for s in r.steps if s["t"] >= task["after"] - 1e-9]
    out: dict = {"ok": False, "cause": r.fall_cause or "", "t0": math.nan, "t1": math.nan}
    if len(touchdowns) < 2 or (r.fell and r.fall_time is not None and r.fall_time < touchdowns[1]):
        out["cause"] = f"no step after {task['after']} s" + (
            f" (reference fell: {r.fall_cause})" if r.fell else ""
        )
        return out
    t0, t1 = touchdowns[0], touchdowns[1]
    out.update(ok=True, cause="", t0=float(t0), t1=float(t1))
    out.update(lip_reference(a, t0, t1, scenario))
    return out


def warm_task(task: dict) -> dict:
    """Pause this worker's diagram of the cells (``yaml``: the reference's scenario) just before
    ``after`` [s], so that its first cells do not start from t = 0 (sent to a worker that would
    otherwise wait for the reference). Returns the time paused at [s]."""
    from lipwalk_drake.scenario import apply_overrides, load_scenario_text

    scenario = apply_overrides(load_scenario_text(task["yaml"]), [_neutral_pushes(1)])
    return {"t": _prefix_for(scenario).state_before(float(task["after"])).time}


def measure_cell(
    scenario,
    arrays: dict,
    fell: bool,
    fall_cause: str | None,
    fall_time: float | None,
    onset: float,
    push_duration: float,
    tol: float,
) -> dict:
    """The result columns of one cell from its log (see :func:`cell_task`)."""
    a = arrays
    t_end = onset + push_duration
    push = scenario.pushes[0]
    impulse = push.force_x * push.duration
    geo = lip_geometry(scenario)
    z0 = geo.z0
    target = energy_target(scenario)
    e_max = e_max_of(scenario)
    x, xd = lip_series(a, geo.point)
    k = min(int(np.searchsorted(a["t"], onset - 1e-9)), len(a["t"]) - 1)
    dv = impulse / model.TOTAL_MASS
    e_pre = lip.orbit_energy(float(x[k]), float(xd[k]), z0)
    e_push = lip.orbit_energy(float(x[k]), float(xd[k] + dv), z0)
    xi = float(x[k]) + lip.time_constant(z0) * float(xd[k] + dv)
    within = e_push <= e_max and xi > 0.0
    starts, _, energies = step_energies(a)
    rec = math.nan if fell else recovery_steps(starts, energies, t_end, target, tol)
    m = measure(a, onset)
    stance = a["stance"]
    changes = np.flatnonzero(np.diff(stance.astype(int))) + 1
    return {
        "impulse_x": float(impulse),
        "survived": 0 if fell else 1,
        "fall_cause": fall_cause or "",
        "fall_time": math.nan if fall_time is None else float(fall_time),
        "peak_friction_ratio": m["peak_friction_ratio"],
        "max_slip": m["max_slip"],
        "recovery_steps": rec,
        "steps_after": int(np.count_nonzero(a["t"][changes] >= onset)),
        "e_target": float(target),
        "e_pre": float(e_pre),
        "e_push": float(e_push),
        "e_max": float(e_max),
        "within_bound": int(within),
    }


def cell_task(task: dict) -> dict:
    """Simulate one pushed cell and measure it.

    task: ``yaml`` (the scenario with its single push), ``onset`` and ``push_duration`` [s],
    ``tol`` [J/kg]; ``early_stop``: stances inside the targets after which the cell is decided
    (0: simulate it to the end); ``share_prefix`` (default True): start from this worker's
    saved state before the push. Returns the :data:`RESULT_COLUMNS` (except the bookkeeping
    ones): survived (1/0), fall_cause, fall_time [s], peak_friction_ratio [-], max_slip [m],
    recovery_steps, steps_after (touchdowns after the onset), e_target, e_pre, e_push, e_max
    [J/kg], within_bound (1/0), impulse_x [N s], note.
    """
    from lipwalk_drake.scenario import load_scenario_text
    from lipwalk_drake.simulate import run

    scenario = load_scenario_text(task["yaml"])
    onset = float(task["onset"])
    dur = float(task["push_duration"])
    built = start = None
    if task.get("share_prefix", True):
        prefix = _prefix_for(scenario)
        built = prefix.built
        start = prefix.state_before(min(p.start for p in scenario.pushes))
    n_stop = int(task.get("early_stop", 0))
    stop = None
    if n_stop > 0:
        target = energy_target(scenario)
        stop = EarlyStop(onset + dur, target, float(task["tol"]), scenario.contact.mu, n_stop)
    r = run(scenario, progress=False, built=built, start=start, stop=stop)
    out = measure_cell(
        scenario, r.arrays, r.fell, r.fall_cause, r.fall_time, onset, dur, float(task["tol"])
    )
    out["note"] = (
        ""
        if r.stopped_at is None
        else f"decided at {r.stopped_at:.3f} s: {n_stop} stances inside the targets"
    )
    if task.get("trace"):
        out["trace"] = _trace(scenario, r, onset, dur, float(task["tol"]))
    return out


def _trace(scenario, r, onset: float, dur: float, tol: float, period: float = 0.05) -> dict:
    """For choosing :data:`EARLY_STOP_STEPS` (benchmarks/early_stop_steps.py): for each N in
    1..6, the row the early verdict with N would have written (the log cut at the first check
    time where it decides), next to the full run's."""
    a = r.arrays
    target = energy_target(scenario)
    out: dict = {"flags": stance_flags(a, onset + dur, target, tol, scenario.contact.mu)}
    t = a["t"]
    checks = np.arange(math.floor(onset / period) + 1, math.floor(t[-1] / period) + 1) * period
    for n in range(1, 7):
        rule = EarlyStop(onset + dur, target, tol, scenario.contact.mu, n)
        for tc in checks:
            cut = {k: v[t <= tc + 1e-9] for k, v in a.items()}
            if rule(cut):
                out[n] = measure_cell(scenario, cut, False, None, None, onset, dur, tol)
                out[n]["t"] = float(tc)
                break
    return out
