"""What the walking systems run with (issue 12 item 7): the scenario's typed configs as they are,
the paper mode's values substituted in one place, and the LIP derived from them."""

import dataclasses as dc

import pytest
from conftest import DIAGRAMS

from lipwalk_drake.control_config import walking_config, with_paper_values
from lipwalk_drake.scenario import load_scenario, walking_config_of

# The paper's method as written (eqs 11, 15, 18, 27, 28, 36; section 2-4), field by field.
PAPER_PLANNER = {
    "lip_point": "hip",
    "e_floor": 0.0,
    "freeze_phase": None,  # L_des recomputed every tick
    "adaptive_trigger": False,
    "switch": "position",
    "measured_prev_step": False,  # L' is the L_des the last step was planned with
    "catch_step": False,
    "reachable_replan": False,  # nothing re-planned after a freeze (there is none)
    "drop_slope": None,  # the COM height never moves: the paper's LIP
}
PAPER_SWING = {
    "shape": "paper",
    "landing_depth": 0.0,
    "press_slope": 0.0,
    "press_speed": None,
    "weight_transfer": 0.0,
    "transfer_min_force": None,
    "guard_height": None,
    "retime": False,
}
PAPER_CONTROLLER = {
    "null_space": False,
    "phase_in_jacobian": False,
    "height_task": "hip",
    "friction_margin": None,
    "normal_force_lookahead": 0.0,
    "torque_scaling": False,
    "coast_swing": False,
    "feasibility": "beta",
    "transfer_qp": False,
}
# Completions set away from both their default and their paper value.
AWAY = [
    "swing.press_speed=0.12",
    "swing.landing_depth=0.002",
    "controller.coast_swing=true",
    "controller.feasibility=qp",
    "planner.e_floor=0.2",
]


def _load(*overrides: str):
    return load_scenario(DIAGRAMS / "paper_edes05.yaml", ["output.meshcat=false", *overrides])


def test_paper_mode_runs_every_completion_at_its_paper_value():
    s = _load("controller.mode=paper", *AWAY)
    cfg = walking_config_of(s)
    for got, paper, scenario_cfg in (
        (cfg.planner, PAPER_PLANNER, s.planner),
        (cfg.swing, PAPER_SWING, s.swing),
        (cfg.controller, PAPER_CONTROLLER, s.controller),
    ):
        assert {k: getattr(got, k) for k in paper} == paper
        # every other field as the scenario sets it
        assert dc.replace(got, **{k: getattr(scenario_cfg, k) for k in paper}) == scenario_cfg
    # the paper's LIP: the hip at y0 = H, X = 0.5 mu H (eq 11), clamps 0.6 X and 1.6 X (eq 18)
    assert (cfg.lip.point, cfg.lip.z0, cfg.lip.lo, cfg.lip.hi) == ("hip", 0.75, 0.6, 1.6)
    assert cfg.lip.X == pytest.approx(0.5 * 0.4 * 0.75, rel=1e-15)
    assert cfg.height_target == 0.75  # H of eq (20)


def test_the_completions_are_exactly_the_fields_with_a_paper_value():
    """Each config's completion fields (what with_paper_values changes) are the ones listed
    above: a new completion needs its paper value here and in its field."""
    s = _load()
    for config, paper in (
        (s.planner, PAPER_PLANNER),
        (s.swing, PAPER_SWING),
        (s.controller, PAPER_CONTROLLER),
    ):
        marked = {f.name for f in dc.fields(config) if "paper" in f.metadata}
        assert marked == set(paper)
        assert {k: getattr(with_paper_values(config), k) for k in paper} == paper


def test_completed_mode_takes_each_setting_as_set():
    # (on mu > mu_design, where the drop landing is not switched off: test_drop_landing.py)
    s = _load(
        *AWAY, "planner.freeze_phase=null", "controller.friction_margin=null", "contact.mu=0.8"
    )
    cfg = walking_config_of(s)
    assert (cfg.planner, cfg.swing, cfg.controller) == (s.planner, s.swing, s.controller)
    assert cfg.planner.freeze_phase is None and cfg.controller.friction_margin is None
    assert cfg.height_target == 0.61  # the COM height task


def test_no_catch_step_without_touchdown_switching():
    """The catch step's touchdown is the swing foot's normal force: with position switching
    the planner does not catch, whatever planner.catch_step says."""
    s = _load("planner.switch=position")
    assert s.planner.catch_step is True
    assert walking_config_of(s).planner.catch_step is False
    assert walking_config_of(_load()).planner.catch_step is True


@pytest.mark.parametrize(
    "e_des, ratio",
    [(0.0, 0.75), (0.15, 0.75), (0.3, 0.75 + 0.05 * (0.3 - 0.15) / (0.5 - 0.15)), (0.5, 0.8)],
)
def test_the_com_lip_trigger_is_scheduled_on_the_energy_target(e_des, ratio):
    """X = ratio mu_plan z0, the ratio linear in max(E_des, e_floor) from 0.75 at e_floor (0.15)
    to 0.8 at trigger_schedule_energy (0.5); z0 = com_height, clamps 0.6 X and 1.1 X."""
    lip = walking_config_of(_load(f"planner.e_des={e_des}")).lip
    assert (lip.point, lip.z0, lip.lo, lip.hi, lip.mu) == ("com", 0.61, 0.6, 1.1, 0.4)
    assert lip.X == pytest.approx(ratio * 0.4 * 0.61, rel=1e-12)


def test_a_hold_scenario_has_no_walking_settings():
    s = load_scenario(DIAGRAMS / "bare_plant_hold.yaml")
    with pytest.raises(ValueError, match="hold"):
        walking_config(s.planner, s.swing, s.controller, s.contact.mu)


def _e_max_by_hand(X: float, z0: float, transfer: float, torque: float) -> float:
    """Eq (12) with T_min = transfer + sqrt(6 * 4 X / a), a = torque * 0.8 m / I_leg (the
    stretched Table 1 leg about its hip: 2 * 0.06766 + 5.024 * (0.2^2 + 0.6^2) kg m^2)."""
    import math

    a = torque * 0.8 / (2 * 0.06766 + 5.024 * (0.2**2 + 0.6**2))
    t_min = transfer + math.sqrt(24 * X / a)
    r = math.exp(-t_min / math.sqrt(z0 / 9.81))
    return 2 * 9.81 * X * X * r / (z0 * (1 - r) ** 2)


@pytest.mark.parametrize(
    "overrides, X, z0, transfer, torque",
    [
        ([], 0.8 * 0.4 * 0.61, 0.61, 0.03, 150.0),  # the COM LIP at E_des 0.5
        (["controller.mode=paper"], 0.5 * 0.4 * 0.75, 0.75, 0.0, 150.0),  # the hip LIP
        (["controller.torque_limit=120"], 0.8 * 0.4 * 0.61, 0.61, 0.03, 120.0),
        (["controller.torque_limit=200", "contact.mu=0.8"], 0.8 * 0.4 * 0.61, 0.61, 0.03, 200.0),
    ],
)
def test_one_e_max_in_validation_plots_sweep_and_live(overrides, X, z0, transfer, torque):
    """Issue 14 item 4: one E_max per scenario, for the LIP point in use with T_min from the
    swing leg, computed here by hand; validation accepts E_des just under it and rejects just
    over it naming the field and that limit; the plots' / sweep's / suite's e_max_of and live
    mode's slider give the same number."""
    from lipwalk_drake.analysis.measures import e_max_of
    from lipwalk_drake.live import e_des_range
    from lipwalk_drake.scenario import ScenarioError

    e_max = _e_max_by_hand(X, z0, transfer, torque)
    s = _load(*overrides)
    assert e_max_of(s) == pytest.approx(e_max, rel=1e-9)
    assert e_des_range(s) == (0.0, pytest.approx(e_max, rel=1e-9))
    _load(*overrides, f"planner.e_des={e_max - 1e-4}")
    with pytest.raises(ScenarioError, match=rf"planner.e_des .*E_max = {e_max:.4f}"):
        _load(*overrides, f"planner.e_des={e_max + 1e-4}")


def test_an_explicit_t_min_sets_e_max():
    """planner.t_min given: eq (12) with it, not the swing's."""
    import math

    from lipwalk_drake.analysis.measures import e_max_of

    X, z0 = 0.8 * 0.4 * 0.61, 0.61
    r = math.exp(-0.25 / math.sqrt(z0 / 9.81))
    assert e_max_of(_load("planner.t_min=0.25")) == pytest.approx(
        2 * 9.81 * X * X * r / (z0 * (1 - r) ** 2), rel=1e-9
    )
