"""The floor of the closed loop's cost: its diagram with the walking systems' work removed.

The three walking systems are replaced by stand-ins with the same ports, the same Drake events
and the same input reads, whose bodies do nothing (the planner's periodic update copies its
state, the swing source outputs zeros) except that the controller replays the torques recorded
from a real closed-loop run. The plant therefore does exactly the same work as in the closed
loop (the state trajectories are compared bit for bit), and the contact reporter, push source,
loggers and fall monitor all run: what is left is the cost of the diagram and of one Python
dispatch per system and tick. Used by ``bench.py``; ``python benchmarks/floor.py`` prints it.
"""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402
from pydrake.systems.framework import BasicVector, LeafSystem  # noqa: E402

import lipwalk_drake.systems.walking as walking  # noqa: E402
from lipwalk_drake import model  # noqa: E402
from lipwalk_drake.scenario import load_scenario, walking_config_of  # noqa: E402
from lipwalk_drake.simulate import run  # noqa: E402
from lipwalk_drake.systems.planner import initial_state  # noqa: E402
from lipwalk_drake.systems.ports import PLAN_STATE_SIZE, TASK_TARGETS_SIZE  # noqa: E402


class _PlannerStandIn(LeafSystem):
    def __init__(self, x0: np.ndarray, dt: float) -> None:
        super().__init__()
        self.set_name("lip_planner")
        self._state = self.DeclareVectorInputPort("plant_state", 2 * model.NQ)
        self._forces = self.DeclareVectorInputPort("foot_forces_W", 4)
        self.DeclareVectorInputPort("desired_orbit_energy", 1)
        xd = self.DeclareDiscreteState(BasicVector(x0))
        self.DeclarePeriodicDiscreteUpdateEvent(dt, 0.0, self._update)
        self.DeclareStateOutputPort("planner_state", xd)

    def energy_series(self, x: np.ndarray, s: np.ndarray) -> np.ndarray:
        return np.zeros(len(x))  # after the run (simulate.collect_arrays); not timed

    def _update(self, context, discrete) -> None:
        self._state.Eval(context)
        self._forces.Eval(context)
        discrete.set_value(0, context.get_discrete_state(0).value())


class _SwingStandIn(LeafSystem):
    def __init__(self) -> None:
        super().__init__()
        self.set_name("swing_trajectory")
        self._state = self.DeclareVectorInputPort("plant_state", 2 * model.NQ)
        self._plan = self.DeclareVectorInputPort("planner_state", PLAN_STATE_SIZE)
        self._zeros = np.zeros(TASK_TARGETS_SIZE)
        self.DeclareVectorOutputPort("targets", TASK_TARGETS_SIZE, self._calc)

    def _calc(self, context, out) -> None:
        self._state.Eval(context)
        self._plan.Eval(context)
        out.SetFromVector(self._zeros)


class _ControllerStandIn(LeafSystem):
    def __init__(self, taus: np.ndarray, dt: float) -> None:
        super().__init__()
        self.set_name("task_space_controller")
        self._taus, self._rate = taus, 1.0 / dt
        self._ins = [
            self.DeclareVectorInputPort("plant_state", 2 * model.NQ),
            self.DeclareVectorInputPort("planner_state", PLAN_STATE_SIZE),
            self.DeclareVectorInputPort("targets", TASK_TARGETS_SIZE),
            self.DeclareVectorInputPort("foot_forces_W", 4),
            self.DeclareVectorInputPort("foot_forces_prev_W", 4),
        ]
        self.DeclareVectorOutputPort("actuation", model.NU, self._calc)

    def _calc(self, context, out) -> None:
        for port in self._ins:
            port.Eval(context)
        k = min(int(round(context.get_time() * self._rate)), len(self._taus) - 1)
        out.SetFromVector(self._taus[k])


def floor_run(scenario, ref: dict[str, np.ndarray]) -> tuple[float, bool]:
    """Wall time [s] of ``scenario`` with the stand-ins replaying the torques of ``ref`` (the
    closed loop's log of the same scenario), and whether q, v and tau equal ``ref`` bit for bit."""
    taus = ref["tau"]
    dt = scenario.plant.time_step

    def stand_ins(builder, plant, scenario, foot_forces_port):
        cfg = walking_config_of(scenario)
        x0 = initial_state(walking.initial_positions(scenario), cfg.planner, cfg.lip)
        planner = builder.AddSystem(_PlannerStandIn(x0, dt))
        swing = builder.AddSystem(_SwingStandIn())
        ctrl = builder.AddSystem(_ControllerStandIn(taus, dt))
        return walking.connect_walking_systems(
            builder, plant, planner, swing, ctrl, foot_forces_port
        )

    real = walking.add_walking_controller
    walking.add_walking_controller = stand_ins
    try:
        floor = run(scenario, progress=False)
    finally:
        walking.add_walking_controller = real
    same = all(np.array_equal(floor.arrays[k], ref[k]) for k in ("q", "v", "tau"))
    return floor.wall_time, same


def main() -> int:
    overrides = ["output.meshcat=false", "fall.stop_on_fall=false"]
    scenario = load_scenario("paper_edes05", overrides)
    closed = run(scenario, progress=False)
    wall, same = floor_run(scenario, closed.arrays)
    d = scenario.duration
    print(f"closed loop: {closed.wall_time / d:.3f} s/s; floor: {wall / d:.3f} s/s")
    print(f"plant trajectory of the floor identical to the closed loop's: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
