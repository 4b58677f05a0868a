"""Run a scenario: build the diagram, simulate with progress and fall detection, collect logs.

``run(scenario) -> Run``. Every array of a Run lies on one time base ``t`` (the log period,
1 kHz by default). Units: m, s, rad, N, N*m, J/kg.
"""

from __future__ import annotations

import dataclasses as dc
import math
import sys
import time

import numpy as np
from pydrake.systems.framework import EventStatus

from lipwalk_drake import lip, model
from lipwalk_drake.diagram import BuiltDiagram, build_diagram, make_simulator
from lipwalk_drake.scenario import Scenario
from lipwalk_drake.systems.planner import NSTATE, S

__all__ = ["Run", "run", "FALL_CAUSES"]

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


class _Progress:
    """A one-line progress bar on stderr, drawn only on a terminal."""

    def __init__(self, total: float, enabled: bool) -> None:
        self.total = total
        self.enabled = enabled and sys.stderr.isatty()
        self.next_t = 0.0
        self.t0 = time.perf_counter()

    def update(self, t: float) -> None:
        if not self.enabled or t < self.next_t:
            return
        self.next_t = t + 0.05
        frac = min(1.0, t / self.total) if self.total > 0 else 1.0
        n = int(30 * frac)
        wall = time.perf_counter() - self.t0
        sys.stderr.write(
            f"\r[{'#' * n}{'.' * (30 - n)}] {t:5.2f}/{self.total:.2f} s sim, {wall:5.1f} s wall"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _fall_check(q: np.ndarray, v: np.ndarray, scenario: Scenario) -> str | None:
    # One scalar test: a NaN or inf anywhere makes the sum non-finite (inf - inf is NaN).
    # Python floats (sum of a list): fewer numpy calls in the 1 kHz monitor.
    ql = q.tolist()
    if not math.isfinite(sum(ql) + sum(v.tolist())):
        return "non_finite_state"
    feet = model.foot_points(ql)
    if ql[model.Q_Z] - min(feet[0, 1], feet[1, 1]) < scenario.fall.min_hip_height:
        return "hip_too_low"
    if abs(ql[model.Q_PITCH]) > scenario.fall.max_pitch:
        return "torso_pitch"
    return None


def run(
    scenario: Scenario,
    *,
    progress: bool = True,
    meshcat=None,
    duration: float | None = None,
) -> Run:
    """Simulate ``scenario`` for ``duration`` (default ``scenario.duration``) seconds.

    Stops at the first fall when ``scenario.fall.stop_on_fall``. When the scenario records
    Meshcat, the recording is published on the diagram's Meshcat (``run.built.meshcat``).
    """
    duration = scenario.duration if duration is None else duration
    built = build_diagram(scenario, meshcat=meshcat)
    simulator = make_simulator(built)
    plant = built.plant
    root = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(root)
    if built.visualizer is not None:
        built.visualizer.StartRecording(set_transforms_while_recording=False)

    bar = _Progress(duration, progress)
    fall: dict = {}

    def monitor(context) -> EventStatus:
        x = plant.GetPositionsAndVelocities(plant_context)
        cause = _fall_check(x[: model.NQ], x[model.NQ :], scenario)
        t = context.get_time()
        bar.update(t)
        if cause is not None and not fall:
            fall["time"] = t
            fall["cause"] = cause
            if scenario.fall.stop_on_fall:
                return EventStatus.ReachedTermination(None, f"fall: {cause}")
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    wall0 = time.perf_counter()
    try:
        simulator.AdvanceTo(duration)
    except RuntimeError as err:  # a solver failure is a numerical fault, reported as a fall
        fall.setdefault("time", root.get_time())
        fall.setdefault("cause", "non_finite_state")
        fall["error"] = str(err)
    wall = time.perf_counter() - wall0
    bar.close()
    if built.visualizer is not None:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()

    arrays = collect_arrays(built, root)
    other = arrays.pop("_other_contacts")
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
    )


def collect_arrays(built: BuiltDiagram, root_context) -> dict[str, np.ndarray]:
    """Read every logger into arrays on one time base (see :class:`Run`)."""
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
    feet = np.array([model.foot_points(qi) for qi in q]).reshape(n, 2, 2)
    com = np.array([model.com_position(qi) for qi in q]).reshape(n, 2)
    forces = data("foot_forces", 4)
    plan = data("planner_state", NSTATE)
    stance_raw = plan[:, S["stance"]]
    stance = np.where(np.isnan(stance_raw), model.RIGHT, stance_raw).astype(np.int8)
    stance_foot_x = feet[np.arange(n), stance, 0]
    height = built.scenario.planner.height
    planner = built.systems.get("lip_planner")
    if planner is None or "planner_state" not in logs or len(logs["planner_state"].data().T) < n:
        planner_energy = np.full(n, np.nan)
    else:  # the planner's orbit_energy output at each sample, from the logged states
        planner_energy = planner.energy_series(x, plan)
    energy = np.array(
        [
            lip.orbit_energy(q[i, model.Q_X] - stance_foot_x[i], v[i, model.Q_X], height)
            for i in range(n)
        ]
    )
    return {
        "t": t,
        "q": q,
        "v": v,
        "tau": data("tau", model.NU),
        "hip_xy": q[:, [model.Q_X, model.Q_Z]].copy(),
        "foot_right_xy": feet[:, model.RIGHT, :].copy(),
        "foot_left_xy": feet[:, model.LEFT, :].copy(),
        "com_xy": com,
        "force_right": forces[:, 0:2].copy(),
        "force_left": forces[:, 2:4].copy(),
        "push": data("push", 2),
        "stance": stance,
        "stance_foot_x": stance_foot_x,
        "step_lengths": plan[:, [S["L_prev"], S["L_des"]]],
        "orbit_energy": energy,
        "planner_energy": planner_energy,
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
