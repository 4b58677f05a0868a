"""The named views of the walking systems' vectors (lipwalk_drake.systems.ports): their fields
match the ports' sizes, and each field reads the documented index, so reordering fields without
updating the readers fails here."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.containers import NamedViewBase

from lipwalk_drake.systems.ports import (
    PLAN_STATE_FIELDS,
    PLAN_STATE_SIZE,
    TASK_TARGET_FIELDS,
    TASK_TARGET_SLICES,
    TASK_TARGETS_SIZE,
    PlanState,
    TaskTargets,
)

#: The planner state's layout as documented (docs, logs, CSV columns): field -> index.
PLAN_STATE_INDEX = {
    "stance": 0,
    "foot_x_W": 1,
    "foot_z_W": 2,
    "x_start_S": 3,
    "L_prev": 4,
    "L_des": 5,
    "steps": 6,
    "t_touchdown": 7,
    "swing_x0_S": 8,
    "swing_y0_S": 9,
    "X_step": 10,
    "E_plan": 11,
    "swing_lag": 12,
    "transfer_hold": 13,
    "stance_fz": 14,
    "swing_rate": 15,
    "catch": 16,
    "t_catch": 17,
    "catch_x0_S": 18,
    "catch_y0_S": 19,
    "catch_vx0_S": 20,
    "catch_vy0_S": 21,
    "catch_foot_S": 22,
    "post_catch": 23,
    "rise": 24,
    "drop": 25,
    "drop_x_S": 26,
    "drop_slope": 27,
    "td_height": 28,
    "td_x_S": 29,
    "td_slope": 30,
}
#: The swing source's ``targets`` as documented: [P_des (4), Pdot_des (4), Pddot_des (4),
#: dP_des/dx (4), d2P_des/dx2 (4), landing guard (2)], task order [theta, y_height, x_swing,
#: y_swing]; a few elements the controller and the replay read by name.
TARGET_INDEX = {
    "P_des_theta": 0,
    "P_des_y_height": 1,
    "P_des_x_swing": 2,
    "P_des_y_swing": 3,
    "Pdot_des_x_swing": 6,
    "Pdot_des_y_swing": 7,
    "Pddot_des_x_swing": 10,
    "Pddot_des_y_swing": 11,
    "dP_dx_x_swing": 14,
    "dP_dx_y_swing": 15,
    "d2P_dx2_x_swing": 18,
    "d2P_dx2_y_swing": 19,
    "guard_dy_dx": 20,
    "guard_d2y_dx2": 21,
    "swing_dx_dt": 22,
    "swing_d2y_dt2": 25,
}
TARGET_BLOCKS = {
    "P_des": (0, 4),
    "Pdot_des": (4, 8),
    "Pddot_des": (8, 12),
    "dP_dx": (12, 16),
    "d2P_dx2": (16, 20),
    "landing_guard": (20, 22),
    "swing_dt": (22, 24),
    "swing_dt2": (24, 26),
    "task_targets": (0, 20),
}


@pytest.fixture(scope="module")
def systems(plant_and_context):
    from lipwalk_drake.scenario import load_scenario, walking_config_of
    from lipwalk_drake.systems.controller import TaskSpaceController
    from lipwalk_drake.systems.planner import LipFootPlacementPlanner
    from lipwalk_drake.systems.swing_source import SwingTrajectorySource

    plant = plant_and_context[0]
    c = walking_config_of(load_scenario("paper_edes05", ["output.meshcat=false"]))
    q0 = np.array([0.0, 0.78, 0.0, 0.2, 0.0, -0.2, 0.0])
    return (
        LipFootPlacementPlanner(plant, c.planner, c.swing, c.lip, q0, 0.001),
        SwingTrajectorySource(plant, c.swing, c.lip, c.height_target, c.planner.catch_time),
        TaskSpaceController(plant, c.controller, c.lip, c.swing.weight_transfer, 0.001),
    )


def test_views_are_pydrake_named_views_sized_as_the_ports(systems):
    planner, swing, ctrl = systems
    assert issubclass(PlanState, NamedViewBase) and issubclass(TaskTargets, NamedViewBase)
    assert PlanState.get_fields() == PLAN_STATE_FIELDS
    assert TaskTargets.get_fields() == TASK_TARGET_FIELDS
    assert len(PLAN_STATE_FIELDS) == PLAN_STATE_SIZE == 31
    assert len(TASK_TARGET_FIELDS) == TASK_TARGETS_SIZE == 26
    assert planner.GetOutputPort("planner_state").size() == PLAN_STATE_SIZE
    assert planner.num_discrete_state_groups() == 1
    assert planner.CreateDefaultContext().get_discrete_state(0).size() == PLAN_STATE_SIZE
    assert swing.GetInputPort("planner_state").size() == PLAN_STATE_SIZE
    assert ctrl.GetInputPort("planner_state").size() == PLAN_STATE_SIZE
    assert swing.GetOutputPort("targets").size() == TASK_TARGETS_SIZE
    assert ctrl.GetInputPort("targets").size() == TASK_TARGETS_SIZE
    for port, block in (("task_targets", "task_targets"), ("landing_guard", "landing_guard")):
        sl = TASK_TARGET_SLICES[block]
        assert swing.GetOutputPort(port).size() == sl.stop - sl.start


def test_plan_state_fields_read_and_write_the_documented_index():
    assert set(PLAN_STATE_INDEX) == set(PLAN_STATE_FIELDS)
    for container in (np.arange(31.0), np.arange(31.0).tolist()):
        view = PlanState(container)
        for name, i in PLAN_STATE_INDEX.items():
            assert getattr(view, name) == i
            setattr(view, name, 100.0 + i)
            assert container[i] == 100.0 + i
    # over a log transposed to (fields, samples): each field is its column
    log = np.arange(3 * 31.0).reshape(3, 31)
    np.testing.assert_array_equal(PlanState(log.T).L_des, log[:, 5])


def test_task_target_fields_and_blocks_read_the_documented_index():
    assert set(TARGET_INDEX) <= set(TASK_TARGET_FIELDS)
    tasks = ("theta", "y_height", "x_swing", "y_swing")
    for b, block in enumerate(("P_des", "Pdot_des", "Pddot_des", "dP_dx", "d2P_dx2")):
        for k, task in enumerate(tasks):
            assert TASK_TARGET_FIELDS.index(f"{block}_{task}") == 4 * b + k
    values = np.arange(26.0)
    view = TaskTargets(values)
    for name, i in TARGET_INDEX.items():
        assert getattr(view, name) == i
    for name, (a, b) in TARGET_BLOCKS.items():
        assert TASK_TARGET_SLICES[name] == slice(a, b)
        np.testing.assert_array_equal(getattr(view, name), values[a:b])
        assert getattr(TaskTargets(values.tolist()), name) == list(range(a, b))
    view.dP_dx = [-1.0, -2.0, -3.0, -4.0]  # a block is written in place
    np.testing.assert_array_equal(values[12:16], [-1.0, -2.0, -3.0, -4.0])
    view.guard_dy_dx = 7.0
    assert values[20] == 7.0


def test_views_reject_unknown_names_and_wrong_sizes():
    view = PlanState(np.zeros(31))
    with pytest.raises(AttributeError):
        view.L_dse = 0.2
    with pytest.raises(AttributeError):
        view.L_dse  # noqa: B018
    with pytest.raises(ValueError):
        PlanState(np.zeros(30))
    with pytest.raises(ValueError):
        TaskTargets(np.zeros(20))
    values = [0.0] * 26
    with pytest.raises(ValueError):  # a block keeps its length (a list would shrink)
        TaskTargets(values).P_des = [1.0, 2.0, 3.0]
    assert values == [0.0] * 26


def test_the_planner_writes_its_initial_state_at_the_documented_index():
    """initial_state through the view lands where readers of the raw vector expect it."""
    from lipwalk_drake.scenario import load_scenario, walking_config_of
    from lipwalk_drake.systems.planner import initial_state

    c = walking_config_of(load_scenario("paper_edes05", ["output.meshcat=false"]))
    s = initial_state(np.array([0.0, 0.78, 0.0, 0.2, 0.0, -0.2, 0.0]), c.planner, c.lip)
    assert s.shape == (PLAN_STATE_SIZE,)
    assert s[PLAN_STATE_INDEX["t_touchdown"]] == -1.0
    assert s[PLAN_STATE_INDEX["swing_rate"]] == 1.0
    assert s[PLAN_STATE_INDEX["L_prev"]] == c.lip.X
    assert s[PLAN_STATE_INDEX["steps"]] == 0.0
