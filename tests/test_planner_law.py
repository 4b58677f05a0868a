"""lipwalk_drake.control.planner_law: the planner's compiled update computes what the paper's
closed forms (lipwalk_drake.lip) and the model's kinematics (lipwalk_drake.model) compute, to
the last bit, and the planner system runs it (its layout is the ports' layout)."""

from __future__ import annotations

import math
import random

import numpy as np

from lipwalk_drake import lip, model
from lipwalk_drake.control import planner_law as pl
from lipwalk_drake.lip import LipModel
from lipwalk_drake.systems.ports import PLAN_STATE_FIELDS

N = 3000
M = LipModel(point="com", z0=0.61, X=0.195, lo=0.6, hi=1.1, mu=0.4)


def _rng() -> random.Random:
    return random.Random(20261225)


def _lip_args(m: LipModel) -> tuple[float, ...]:
    return m.z0, m.g, m.X, m.lo, m.hi


def test_the_state_layout_is_the_ports_layout() -> None:
    assert pl.STATE_FIELDS == PLAN_STATE_FIELDS
    assert pl.PLAN_STATE_SIZE == len(PLAN_STATE_FIELDS)


def test_the_compiled_foot_placement_is_its_python_source_bit_for_bit() -> None:
    """lip's orbit energy and foot placement law (eqs 3, 15, 18 and the adaptive trigger) are
    compiled (the planner's kernel calls them): their values are those of the same source run
    by the Python interpreter, and lip.plan_step with trigger_min = None is the paper's fixed
    trigger X."""
    r = _rng()
    moved = 0
    for _ in range(N):
        x, xd = r.uniform(-0.4, 0.4), r.uniform(-2.0, 2.0)
        E, e_t, X_step = r.uniform(-0.5, 2.0), r.uniform(0.0, 0.8), r.uniform(0.05, 0.25)
        assert lip.orbit_energy(x, xd, M.z0, M.g) == lip.orbit_energy.py_func(x, xd, M.z0, M.g)
        args = (E, X_step, e_t, *_lip_args(M))
        assert lip.step_length_core(*args) == lip.step_length_core.py_func(*args)
        E, x, e_t = r.uniform(0.0, 1.5), r.uniform(-0.25, 0.15), r.uniform(0.15, 0.6)
        t_left = r.choice([0.0, r.uniform(0.0, 0.3)])
        for tm in (math.nan, 0.6):
            args = (E, x, e_t, *_lip_args(M), tm, xd, t_left, 2.0)
            got = lip.plan_step_core(*args)
            assert got == lip.plan_step_core.py_func(*args), args
            moved += got[0] < M.X
        assert lip.plan_step(E, x, e_t, M)[0] == M.X  # no adaptive trigger: X
    assert moved > N // 4  # the closer trigger was exercised


def test_the_compiled_reach_and_catch_functions_are_their_python_source_bit_for_bit() -> None:
    """lip.time_to_reach, lip.reach_distance and lip.catch_foothold are compiled (the kernel
    calls them): their values are those of the same source run by the Python interpreter."""
    r = _rng()
    for _ in range(N):
        x0, xd0, x1 = r.uniform(-0.3, 0.2), r.uniform(-1.5, 2.0), r.uniform(0.0, 0.3)
        args = (x0, xd0, x1, M.z0, M.g)
        assert lip.time_to_reach(*args) == lip.time_to_reach.py_func(*args)
        t, v0, a = r.uniform(0.0, 0.5), r.uniform(-3.0, 5.0), r.uniform(20.0, 80.0)
        assert lip.reach_distance(t, v0, a) == lip.reach_distance.py_func(t, v0, a)
        tau, e_c = r.uniform(-0.05, 0.3), r.uniform(-0.2, -0.01)
        args = (x0, xd0, tau, e_c, M.hi * M.X, M.z0, M.g)
        assert lip.catch_foothold(*args) == lip.catch_foothold.py_func(*args)


def test_foot_points_are_the_models() -> None:
    r = _rng()
    for _ in range(500):
        q = model.table2_positions() + np.array([r.uniform(-0.5, 0.5) for _ in range(7)])
        f = model.foot_points(q)
        assert pl.foot_points4(q) == (f[0, 0], f[0, 1], f[1, 0], f[1, 1])
        for stance in (model.RIGHT, model.LEFT):
            assert pl.swing_foot_x(q, stance) == model.swing_foot_x(q, stance)


def test_every_setting_is_set_and_off_settings_are_nan() -> None:
    """The planner system fills the kernel's whole settings vector (a missing index would be
    NaN and silently read as "off"); the optional settings that are off are NaN."""
    from pydrake.multibody.plant import MultibodyPlant

    from lipwalk_drake.control_config import walking_config
    from lipwalk_drake.diagram import add_biped
    from lipwalk_drake.scenario import load_scenario
    from lipwalk_drake.systems.planner import LipFootPlacementPlanner

    plant = MultibodyPlant(0.001)
    add_biped(plant)
    plant.Finalize()
    sc = load_scenario("paper_edes05", ["planner.freeze_phase=null"])
    cfg = walking_config(sc.planner, sc.swing, sc.controller, sc.contact.mu)
    sys = LipFootPlacementPlanner(
        plant, cfg.planner, cfg.swing, cfg.lip, model.table2_positions(), 0.001, cfg.swing_accel
    )
    prm = sys._prm
    off = {pl.P_FREEZE, pl.P_TRIGGER_MIN_TIME, pl.P_DROP}  # null in this scenario
    assert all(math.isnan(prm[i]) == (i in off) for i in range(pl.PRM_SIZE))
    assert prm[pl.P_TWO] == 2.0 and prm[pl.P_Z0] == cfg.lip.z0


def test_the_compiled_swing_curves_are_their_python_source_bit_for_bit() -> None:
    """lipwalk_drake.swing's curves are compiled (the swing source's kernel,
    control.swing_law, calls them): their values are those of the same source run by the
    Python interpreter, over the stance and past both ends."""
    from lipwalk_drake import swing

    r = _rng()
    for _ in range(N):
        lp, ld, X, h = r.uniform(0.1, 0.25), r.uniform(0.1, 0.25), r.uniform(0.12, 0.22), 0.03
        x = r.uniform(-lp - 0.02, X + 0.02)
        assert swing.swing_paper(x, lp, ld, X, h) == swing.swing_paper.py_func(x, lp, ld, X, h)
        args = (x, -lp, X, ld, h, r.uniform(-0.45, -0.2), r.uniform(0.0, 0.03), 0.0, 0.15)
        assert swing.swing_smooth_from(*args) == swing.swing_smooth_from.py_func(*args)
        g = (r.uniform(-0.3, 0.4), -0.3, 0.4, 0.01, 0.8)
        assert swing.landing_guard(*g) == swing.landing_guard.py_func(*g)
        c = (r.uniform(-0.05, 0.3), 0.25, -0.3, r.uniform(-1, 1), 0.01, r.uniform(-0.5, 0.5))
        c = (*c, r.uniform(-0.4, 0.1), h, 0.0, 0.1)
        assert swing.catch_swing(*c) == swing.catch_swing.py_func(*c)
