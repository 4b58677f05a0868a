"""add_walking_controller: the paper's three systems (Fig. 1) closed around the plant.

plant_state, foot_forces_W -> lip_planner -> planner_state
plant_state, planner_state -> swing_trajectory -> targets (task targets, landing guard)
plant_state, planner_state, targets, foot_forces_W (and the same one step earlier, through a
    compiled delay) -> task_space_controller -> actuation -> plant
"""

from __future__ import annotations

import sys

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import DiscreteTimeDelay

from lipwalk_drake import model
from lipwalk_drake.control import law, planner_law, swing_law
from lipwalk_drake.dynamics import check_closed_form
from lipwalk_drake.scenario import walking_config_of
from lipwalk_drake.systems.controller import TaskSpaceController
from lipwalk_drake.systems.planner import LipFootPlacementPlanner
from lipwalk_drake.systems.swing_source import SwingTrajectorySource


def initial_positions(scenario) -> np.ndarray:
    """Plant positions q (7) the scenario starts from (Table 2 unless ``initial.q`` is set)."""
    if scenario.initial.q:
        return np.asarray(scenario.initial.q, dtype=float)
    return model.table2_positions()


def add_walking_controller(
    builder: DiagramBuilder, plant: MultibodyPlant, scenario, foot_forces_port: OutputPort
) -> dict[str, LeafSystem]:
    """Add and connect ``lip_planner``, ``swing_trajectory`` and ``task_space_controller``.

    Connects plant.get_state_output_port() to all three, ``foot_forces_port`` (4: right Fx,
    right Fz, left Fx, left Fz [N], world) to the planner, and the controller's ``actuation``
    to plant.get_actuation_input_port(). The planner's ``desired_orbit_energy`` input is left
    unconnected (it then uses ``scenario.planner.e_des``); connect or fix it to change E_des
    while walking. Each system takes the settings it needs, as
    :func:`~lipwalk_drake.control_config.walking_config` gives them (paper values substituted
    with controller.mode = "paper"). Returns the systems by name.
    """
    check_closed_form(plant)  # the systems compute with lipwalk_drake.planar's closed form
    # compiled now, not inside the first step
    secs = law.warm_up() + planner_law.warm_up() + swing_law.warm_up()
    if secs > 2.0:  # a compile (~12 s), not a load from numba's cache (~1 s)
        print(
            f"lipwalk: compiled the control law, planner and swing targets in {secs:.1f} s "
            "(first run of this checkout; numba caches them for the next runs)",
            file=sys.stderr,
        )
    cfg = walking_config_of(scenario)
    dt = plant.time_step() if plant.time_step() > 0 else scenario.plant.time_step
    q0 = initial_positions(scenario)
    planner = builder.AddSystem(
        LipFootPlacementPlanner(plant, cfg.planner, cfg.swing, cfg.lip, q0, dt, cfg.swing_accel)
    )
    swing = builder.AddSystem(
        SwingTrajectorySource(
            plant,
            cfg.swing,
            cfg.lip,
            cfg.height_target,
            cfg.planner.catch_time,
            cfg.planner.drop_slope,
        )
    )
    ctrl = builder.AddSystem(
        TaskSpaceController(plant, cfg.controller, cfg.lip, cfg.swing.weight_transfer, dt)
    )
    return connect_walking_systems(builder, plant, planner, swing, ctrl, foot_forces_port)


def connect_walking_systems(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    planner: LeafSystem,
    swing: LeafSystem,
    ctrl: LeafSystem,
    foot_forces_port: OutputPort,
) -> dict[str, LeafSystem]:
    """Wire a planner, swing source and controller (already added to ``builder``, with the
    ports of :class:`LipFootPlacementPlanner`, :class:`SwingTrajectorySource` and
    :class:`TaskSpaceController`) around ``plant`` as in Fig. 1. Returns them by name."""
    state = plant.get_state_output_port()
    builder.Connect(state, planner.GetInputPort("plant_state"))
    builder.Connect(foot_forces_port, planner.GetInputPort("foot_forces_W"))
    builder.Connect(state, swing.GetInputPort("plant_state"))
    builder.Connect(planner.GetOutputPort("planner_state"), swing.GetInputPort("planner_state"))
    builder.Connect(state, ctrl.GetInputPort("plant_state"))
    builder.Connect(foot_forces_port, ctrl.GetInputPort("foot_forces_W"))
    if plant.time_step() > 0.0:
        # The forces one plant step earlier, for the normal-force lookahead: a compiled delay
        # (its output at t is its input at t - dt; zeros before the first step).
        delay = builder.AddNamedSystem(
            "foot_forces_delay", DiscreteTimeDelay(plant.time_step(), 1, 4)
        )
        builder.Connect(foot_forces_port, delay.get_input_port())
        builder.Connect(delay.get_output_port(), ctrl.GetInputPort("foot_forces_prev_W"))
    builder.Connect(planner.GetOutputPort("planner_state"), ctrl.GetInputPort("planner_state"))
    builder.Connect(swing.GetOutputPort("targets"), ctrl.GetInputPort("targets"))
    builder.Connect(ctrl.GetOutputPort("actuation"), plant.get_actuation_input_port())
    return {planner.get_name(): planner, swing.get_name(): swing, ctrl.get_name(): ctrl}
