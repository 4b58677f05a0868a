"""Run a scenario: build the diagram, simulate with progress and fall detection, collect logs.

``run(scenario) -> Run``. Every array of a Run lies on one time base ``t`` (the log period,
1 kHz by default). Units: m, s, rad, N, N*m, J/kg.

Runs that share everything before their pushes share that part too: :func:`pause` simulates a
scenario up to just before a time and returns a :class:`Snapshot` (a clone of the whole diagram
context: the plant's state, every system's discrete and abstract state, the parameters and the
loggers' logs), and ``run(scenario, built=..., start=snapshot)`` continues it in the same diagram
with the scenario's own pushes (``TorsoPushSource.set_pushes``). The log
of a continued run is bit-identical to the same scenario run from t = 0. ``run(..., stop=f)``
ends a run early once ``f(arrays)`` says its outcome is decided.
"""

from __future__ import annotations

import dataclasses as dc
import math
import time
from collections.abc import Callable

import numpy as np
from pydrake.systems.analysis import InitializeParams, Simulator
from pydrake.systems.framework import Context, EventStatus

from lipwalk_drake import lip, model
from lipwalk_drake.diagram import BuiltDiagram, build_diagram, set_initial_state
from lipwalk_drake.progress import Progress
from lipwalk_drake.scenario import Scenario
from lipwalk_drake.systems.ports import PLAN_STATE_SIZE, PlanState
from lipwalk_drake.systems.push import TIME_TOL as PUSH_TIME_TOL

__all__ = [
    "FALL_CAUSES",
    "PAUSE_LEAD",
    "LogCollector",
    "Run",
    "Snapshot",
    "collect_arrays",
    "pause",
    "pause_time",
    "run",
]

FALL_CAUSES = ("hip_too_low", "torso_pitch", "non_finite_state", "non_foot_contact")


@dc.dataclass
class Run:
    """The result of one simulation.

    ``arrays`` holds the log, all on the time base ``arrays["t"]`` [s]:
        q (N, 7), v (N, 7): plant positions and velocities, order in ``lipwalk_drake.model``;
        tau (N, 4): joint torques [N*m] (right_hip, right_knee, left_hip, left_knee);
        hip_xy, foot_left_xy, foot_right_xy, com_xy (N, 2): world x, z of the hip, the foot
            points (shank tips) and the whole-body COM [m];
        force_left, force_right (N, 2): ground force on each foot, world x and z [N];
        push (N, 2): applied push force [N]; stance (N,): 0 right, 1 left;
        stance_foot_x (N,): world x of the stance foot point [m];
        step_lengths (N, 2): planner's [L'_des, L_des] [m] (NaN without a planner);
        orbit_energy (N,): hip orbit energy about the stance foot, eq (3) with y0 = H [J/kg];
        planner_energy (N,): the planner's own orbit energy output [J/kg] (NaN if none).
    """

    scenario: Scenario
    arrays: dict[str, np.ndarray]
    steps: list[dict]
    fell: bool
    fall_time: float | None
    fall_cause: str | None
    wall_time: float
    built: BuiltDiagram | None = None
    #: Simulated time [s] at which ``run(..., stop=...)`` ended the run early (None: it did not).
    stopped_at: float | None = None

    def summary(self) -> dict:
        """Plain-data summary (the scenario is added by outputs.write_summary)."""
        return {
            "fell": self.fell,
            "fall_time": self.fall_time,
            "fall_cause": self.fall_cause,
            "steps": self.steps,
            "num_steps": len(self.steps),
            "simulated_time": float(self.arrays["t"][-1]) if len(self.arrays["t"]) else 0.0,
            "wall_time": self.wall_time,
        }


def _fall_cause(x: list[float], min_hip_height: float, max_pitch: float) -> str | None:
    """The fall cause (one of :data:`FALL_CAUSES`), or None, of the plant state ``x`` = [q, v]
    (14 Python floats) against the fall thresholds [m, rad]: the monitor's test, run once per
    plant step."""
    # One scalar test: a NaN or inf anywhere makes the sums non-finite (inf - inf is NaN).
    # Python floats: fewer numpy calls in the per-step monitor.
    ql = x[: model.NQ]
    if not math.isfinite(sum(ql) + sum(x[model.NQ :])):
        return "non_finite_state"
    z_right, z_left = model.foot_heights(ql)
    if ql[model.Q_Z] - min(z_right, z_left) < min_hip_height:
        return "hip_too_low"
    if abs(ql[model.Q_PITCH]) > max_pitch:
        return "torso_pitch"
    return None


#: How long before the first moment a push can act [s] :func:`pause_time` pauses: far below
#: any period of the diagram (plant step, control and log periods >= 0.1 ms, multiples of 1 us),
#: so no event lies between the pause and that moment, and off every event time, so the
#: continued run's Simulator.Initialize publishes nothing twice.
PAUSE_LEAD = 1e-7


@dc.dataclass
class Snapshot:
    """A paused simulation of a diagram (see :func:`pause`).

    ``context`` is a clone of the whole root context at ``time`` [s]: plant state, every
    system's discrete and abstract state, the parameters, and the loggers' logs up to then.
    ``fall`` holds a fall already detected (``time``, ``cause``), empty otherwise.
    ``collected``: the per-sample quantities of its logs, kept by the first run continuing it
    so that the runs after it do not compute them again.
    """

    time: float
    context: Context
    fall: dict
    collected: LogCollector | None = None


def pause_time(t_push: float) -> float:
    """Where to pause a run that shares everything before a push starting at ``t_push`` [s]:
    after every plant step and log sample the push cannot touch, before the first it can."""
    return float(t_push) - PUSH_TIME_TOL - PAUSE_LEAD


class _Session:
    """One simulator on a built diagram, from t = 0 or from a snapshot, with the fall monitor."""

    def __init__(
        self,
        built: BuiltDiagram,
        scenario: Scenario,
        start: Snapshot | None,
        bar: Progress | None = None,
    ) -> None:
        self.built = built
        self.scenario = scenario
        plant = built.plant
        push = built.systems["torso_push"]
        if start is None:
            self.simulator = Simulator(built.diagram)
            root = self.simulator.get_mutable_context()
            set_initial_state(built, root, scenario)
            push.set_pushes(root, scenario.pushes)
            self.simulator.Initialize()
            self.fall: dict = {}
        else:
            self.simulator = Simulator(built.diagram, start.context.Clone())
            root = self.simulator.get_mutable_context()
            push.set_pushes(root, scenario.pushes)
            self.simulator.Initialize(InitializeParams(suppress_initialization_events=True))
            self.fall = dict(start.fall)
        self.root = root
        plant_context = plant.GetMyContextFromRoot(root)
        fall = self.fall
        next_draw = [0.0]

        limits = (scenario.fall.min_hip_height, scenario.fall.max_pitch)

        def monitor(context) -> EventStatus:
            t = context.get_time()
            if bar is not None and t >= next_draw[0]:
                next_draw[0] = t + 0.05
                bar.update(t)
            if fall:  # only the first fall is recorded: nothing more to check
                return EventStatus.Succeeded()
            cause = _fall_cause(plant.GetPositionsAndVelocities(plant_context).tolist(), *limits)
            if cause is not None:
                fall["time"] = t
                fall["cause"] = cause
                if scenario.fall.stop_on_fall:
                    return EventStatus.ReachedTermination(None, f"fall: {cause}")
            return EventStatus.Succeeded()

        self.simulator.set_monitor(monitor)

    @property
    def time(self) -> float:
        return self.root.get_time()

    def fallen(self) -> bool:
        """A fall that ends the run (``fall.stop_on_fall``)."""
        return bool(self.fall) and self.scenario.fall.stop_on_fall

    def advance_to(self, t: float) -> None:
        """Simulate to ``t`` [s] (or to the fall); a solver failure is a numerical fault,
        reported as a fall."""
        if self.fallen() or t <= self.time:
            return
        try:
            self.simulator.AdvanceTo(t)
        except RuntimeError as err:
            self.fall.setdefault("time", self.root.get_time())
            self.fall.setdefault("cause", "non_finite_state")
            self.fall["error"] = str(err)


def pause(
    scenario: Scenario, t: float, *, built: BuiltDiagram, start: Snapshot | None = None
) -> Snapshot:
    """Simulate ``scenario`` (its pushes, on ``built``: a diagram of the same scenario up to its
    pushes) from t = 0, or from ``start``, up to ``t`` [s] (or its fall), and return the
    paused state.

    Raises:
        ValueError: ``t`` is not after the start (a run paused where it starts would publish
            its first log sample twice when continued).
    """
    t0 = 0.0 if start is None else start.time
    if not t > t0:
        raise ValueError(f"pause at t = {t!r} s: must be after the start, {t0!r} s")
    session = _Session(built, scenario, start)
    session.advance_to(t)
    return Snapshot(time=session.time, context=session.root.Clone(), fall=dict(session.fall))


def run(
    scenario: Scenario,
    *,
    progress: bool | Progress = True,
    meshcat=None,
    duration: float | None = None,
    built: BuiltDiagram | None = None,
    start: Snapshot | None = None,
    stop: Callable[[dict[str, np.ndarray]], bool] | None = None,
    check_period: float = 0.05,
) -> Run:
    """Simulate ``scenario`` for ``duration`` (default ``scenario.duration``) seconds.

    Stops at the first fall when ``scenario.fall.stop_on_fall``. When the scenario records
    Meshcat, the recording is published on the diagram's Meshcat (``run.built.meshcat``).

    Args:
        progress: show progress (simulated seconds), or the Progress to update.
        built: simulate on this diagram (built from a scenario that differs from ``scenario``
            at most in its pushes' values and its duration) instead of a new one.
        start: continue this snapshot of ``built`` (:func:`pause`) instead of starting at t = 0.
        stop: called with the log so far (:class:`Run`'s arrays) every ``check_period`` [s] of
            simulated time (at multiples of it); True ends the run there (``Run.stopped_at``).
    """
    duration = scenario.duration if duration is None else duration
    if built is None:
        built = build_diagram(scenario, meshcat=meshcat)
    bar = (
        progress
        if isinstance(progress, Progress)
        else Progress(duration, "s simulated", enabled=bool(progress), label=scenario.name)
    )
    session = _Session(built, scenario, start, bar)
    if built.visualizer is not None:
        built.visualizer.StartRecording(set_transforms_while_recording=False)
    if start is None:
        collector = LogCollector(built)
    else:
        if start.collected is None:
            start.collected = LogCollector(built)
            start.collected.update(start.context)
        collector = start.collected.copy()
    stopped_at = None
    wall0 = time.perf_counter()
    if stop is None:
        session.advance_to(duration)
    else:
        k = math.floor(session.time / check_period) + 1
        while not session.fallen():
            t_next = min(k * check_period, duration)
            session.advance_to(t_next)
            if session.fallen() or t_next >= duration:
                break
            if stop(collector.update(session.root)):
                stopped_at = session.time
                break
            k += 1
    wall = time.perf_counter() - wall0
    bar.update(session.time)
    bar.close()
    if built.visualizer is not None:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()

    arrays = collector.update(session.root)
    other = arrays.pop("_other_contacts")
    fall = session.fall
    if not fall and np.any(other > 0):
        k = int(np.argmax(other > 0))
        fall.update(time=float(arrays["t"][k]), cause="non_foot_contact")
    return Run(
        scenario=scenario,
        arrays=arrays,
        steps=extract_steps(arrays),
        fell=bool(fall),
        fall_time=fall.get("time"),
        fall_cause=fall.get("cause"),
        wall_time=wall,
        built=built,
        stopped_at=stopped_at,
    )


def collect_arrays(built: BuiltDiagram, root_context) -> dict[str, np.ndarray]:
    """Read every logger into arrays on one time base (see :class:`Run`)."""
    return LogCollector(built).update(root_context)


class LogCollector:
    """Reads a diagram's loggers into a :class:`Run`'s arrays, again and again as the run goes
    on: the quantities computed per sample (foot points, COM, the orbit energies) are computed
    once for each new sample, so the arrays of every call equal those of one call at the end."""

    _PER_SAMPLE = ("feet", "com", "planner_energy", "energy")

    def __init__(self, built: BuiltDiagram) -> None:
        self.built = built
        self._n = 0
        self._rows: dict[str, list[np.ndarray]] = {k: [] for k in self._PER_SAMPLE}
        self._planner_ok: bool | None = None

    def copy(self) -> LogCollector:
        """A collector that goes on from the samples this one has read (their arrays shared:
        never written to)."""
        other = LogCollector(self.built)
        other._n = self._n
        other._rows = {k: list(v) for k, v in self._rows.items()}
        other._planner_ok = self._planner_ok
        return other

    def update(self, root_context) -> dict[str, np.ndarray]:
        """The arrays of every sample logged so far in ``root_context``."""
        built = self.built
        logs = {name: sink.FindLog(root_context) for name, sink in built.loggers.items()}
        state = logs["state"]
        t = state.sample_times().copy()
        n = len(t)

        def data(name: str, width: int) -> np.ndarray:
            if name not in logs:
                return np.full((n, width), np.nan)
            d = logs[name].data().T
            return d[:n].reshape(n, width) if len(d) >= n else np.full((n, width), np.nan)

        x = state.data().T
        q = x[:, : model.NQ].copy()
        v = x[:, model.NQ :].copy()
        forces = data("foot_forces", 4)
        plan = data("planner_state", PLAN_STATE_SIZE)
        fields = PlanState(plan.T)  # each field: its column of the log (n,)
        stance_raw = fields.stance
        stance = np.where(np.isnan(stance_raw), model.RIGHT, stance_raw).astype(np.int8)
        planner = built.systems.get("lip_planner")
        planner_ok = not (
            planner is None
            or "planner_state" not in logs
            or len(logs["planner_state"].data().T) < n
        )
        if planner_ok != self._planner_ok or n < self._n:  # start over (does not happen in a run)
            self._n = 0
            self._rows = {k: [] for k in self._PER_SAMPLE}
            self._planner_ok = planner_ok
        a, rows = self._n, self._rows
        m = n - a
        feet_new = np.array([model.foot_points(qi) for qi in q[a:]]).reshape(m, 2, 2)
        rows["feet"].append(feet_new)
        rows["com"].append(np.array([model.com_position(qi) for qi in q[a:]]).reshape(m, 2))
        if planner_ok:  # the planner's orbit_energy output at each sample, from the logged states
            rows["planner_energy"].append(planner.energy_series(x[a:], plan[a:]))
        else:
            rows["planner_energy"].append(np.full(m, np.nan))
        sfx_new = feet_new[np.arange(m), stance[a:], 0]
        height = built.scenario.planner.height
        rows["energy"].append(
            np.array(
                [
                    lip.orbit_energy(q[i, model.Q_X] - sfx_new[i - a], v[i, model.Q_X], height)
                    for i in range(a, n)
                ]
            )
        )
        self._n = n
        feet = np.concatenate(rows["feet"]).reshape(n, 2, 2)
        stance_foot_x = feet[np.arange(n), stance, 0]
        return {
            "t": t,
            "q": q,
            "v": v,
            "tau": data("tau", model.NU),
            "hip_xy": q[:, [model.Q_X, model.Q_Z]].copy(),
            "foot_right_xy": feet[:, model.RIGHT, :].copy(),
            "foot_left_xy": feet[:, model.LEFT, :].copy(),
            "com_xy": np.concatenate(rows["com"]).reshape(n, 2),
            "force_right": forces[:, 0:2].copy(),
            "force_left": forces[:, 2:4].copy(),
            "push": data("push", 2),
            "stance": stance,
            "stance_foot_x": stance_foot_x,
            "step_lengths": np.array((fields.L_prev, fields.L_des)).T,  # (n, 2), as plan[:, [i, j]]
            "orbit_energy": np.concatenate(rows["energy"]).reshape(n),
            "planner_energy": np.concatenate(rows["planner_energy"]).reshape(n),
            "_other_contacts": data("other_contacts", 1)[:, 0],
        }


def extract_steps(arrays: dict[str, np.ndarray]) -> list[dict]:
    """One entry per stance change: time [s], new stance foot x [m], the L_des planned for it
    [m] and the hip orbit energy just after [J/kg]."""
    stance = arrays["stance"]
    changes = np.nonzero(np.diff(stance.astype(int)))[0] + 1
    steps = []
    for k in changes:
        l_des = arrays["step_lengths"][k - 1, 1]
        steps.append(
            {
                "t": float(arrays["t"][k]),
                "stance_foot_x": float(arrays["stance_foot_x"][k]),
                "L_des": None if math.isnan(l_des) else float(l_des),
                "E": float(arrays["orbit_energy"][k]),
            }
        )
    return steps
