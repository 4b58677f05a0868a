"""Scenario schema: YAML files, --set overrides through the typed loader, clear errors."""

import pytest
from conftest import DIAGRAMS

from lipwalk_drake.scenario import (
    Scenario,
    ScenarioError,
    apply_overrides,
    dump_scenario,
    load_scenario,
    load_scenario_text,
)

ALL_YAML = sorted(DIAGRAMS.glob("*.yaml"))


def test_there_are_the_paper_scenarios():
    names = {p.stem for p in ALL_YAML}
    assert {"paper_edes0", "paper_edes05"} <= names


@pytest.mark.parametrize("path", ALL_YAML, ids=lambda p: p.stem)
def test_every_yaml_loads_and_round_trips(path):
    s = load_scenario(path)
    assert s.name == path.stem
    again = load_scenario_text(dump_scenario(s))
    assert again == s


@pytest.mark.parametrize("name, e_des", [("paper_edes0", 0.0), ("paper_edes05", 0.5)])
def test_paper_scenarios_match_section5(name, e_des):
    s = load_scenario(DIAGRAMS / f"{name}.yaml")
    assert s.planner.e_des == e_des
    assert s.planner.height == 0.75
    assert s.duration == 8.0
    assert len(s.pushes) == 1
    push = s.pushes[0]
    assert (push.force_x, push.force_z, push.start, push.duration) == (100.0, 0.0, 2.5, 0.1)


def test_bare_name_is_found_in_diagrams():
    assert load_scenario("paper_edes0").name == "paper_edes0"


def test_overrides_are_typed():
    s = apply_overrides(
        Scenario(),
        [
            "planner.e_des=0.3",
            "plant.contact_model=hydroelastic",
            "controller.kp=[1, 2, 3, 4]",
            "pushes=[{force_x: -50, start: 1.0}]",
            "output.meshcat=false",
        ],
    )
    assert s.planner.e_des == 0.3
    assert s.plant.contact_model == "hydroelastic"
    assert s.controller.kp == [1.0, 2.0, 3.0, 4.0]
    assert s.pushes[0].force_x == -50.0 and s.pushes[0].start == 1.0
    assert s.pushes[0].duration == 0.1  # the dataclass default
    assert s.output.meshcat is False
    # Untouched fields keep their values.
    assert s.contact.mu == Scenario().contact.mu


def test_override_keeps_the_file_values():
    s = load_scenario(DIAGRAMS / "paper_edes0.yaml", ["duration=1.5"])
    assert s.duration == 1.5 and s.planner.e_des == 0.0 and s.name == "paper_edes0"


@pytest.mark.parametrize(
    "override, words",
    [
        ("planner.no_such_field=1", ["no_such_field"]),
        ("duration=fast", ["duration"]),
        ("missing_equals_sign", ["dotted.key=value"]),
    ],
)
def test_bad_overrides_name_the_field(override, words):
    with pytest.raises(ScenarioError) as err:
        load_scenario(DIAGRAMS / "paper_edes05.yaml", [override])
    for w in words:
        assert w in str(err.value)


@pytest.mark.parametrize(
    "override, field",
    [
        ("contact.mu=0", "contact.mu"),
        ("contact.mu=-0.2", "contact.mu"),
        ("plant.time_step=0.01", "plant.time_step"),
        ("plant.time_step=0", "plant.time_step"),
        ("plant.discrete_contact_approximation=tamsi", "plant.discrete_contact_approximation"),
        ("planner.e_des=-0.1", "planner.e_des"),
        ("planner.e_des=5", "planner.e_des"),
        ("planner.height=0.9", "planner.height"),
        ("swing.clearance=0", "swing.clearance"),
        ("controller.torque_limit=0", "controller.torque_limit"),
        ("controller.kp=[1, 2, 0, 4]", "controller.kp"),
        ("pushes=[{duration: -1}]", "pushes[0].duration"),
        ("planner.mu_design=0", "planner.mu_design"),
        ("planner.lip_point=knee", "planner.lip_point"),
        ("planner.switch=early", "planner.switch"),
        ("controller.height_task=knee", "controller.height_task"),
        ("controller.feasibility=lp", "controller.feasibility"),
        ("planner.catch_energy=0", "planner.catch_energy"),
        ("planner.com_step_max_ratio=2.0", "planner.com_step_max_ratio"),
        ("swing.transfer_force_horizon=-0.001", "swing.transfer_force_horizon"),
        ("controller.normal_force_lookahead=-0.001", "controller.normal_force_lookahead"),
    ],
)
def test_out_of_range_values_name_field_value_and_limit(override, field):
    with pytest.raises(ScenarioError) as err:
        load_scenario(DIAGRAMS / "paper_edes05.yaml", [override])
    message = str(err.value)
    assert message.startswith(field)
    assert "out of range" in message


def test_e_des_above_e_max_names_e_max():
    with pytest.raises(ScenarioError, match=r"E_max = 0\.\d+\] J/kg"):
        load_scenario(DIAGRAMS / "paper_edes05.yaml", ["planner.e_des=2.0"])


def test_unknown_key_in_a_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nplanner:\n  edes: 0.5\n")
    with pytest.raises(ScenarioError, match="edes"):
        load_scenario(bad)


def test_missing_file():
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario("no/such/scenario.yaml")


@pytest.mark.parametrize(
    "override, field",
    [
        ("controller.kp=[400, .inf, 400, 400]", "controller.kp[1]"),
        ("contact.mu=.nan", "contact.mu"),
        ("pushes=[{force_x: .inf}]", "pushes[0].force_x"),
    ],
)
def test_non_finite_values_are_rejected(override, field):
    with pytest.raises(ScenarioError) as err:
        load_scenario(DIAGRAMS / "paper_edes05.yaml", [override])
    assert str(err.value).startswith(f"{field} = ")
    assert "finite" in str(err.value)


# --- unknown keys and wrong shapes, named by their dotted path (issue 14) --------------------


def test_a_typo_in_a_file_names_the_dotted_path_and_the_nearest_field(tmp_path):
    bad = tmp_path / "typo.yaml"
    bad.write_text("name: typo\nplanner: {e_dez: 0.3}\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(bad)
    message = str(err.value)
    assert "planner.e_dez" in message and "did you mean planner.e_des?" in message
    assert "unknown to the schema" not in message


@pytest.mark.parametrize(
    "override, where, nearest",
    [
        ("planner.e_dez=0.3", "planner.e_dez", "planner.e_des"),
        ("plannr.e_des=0.3", "plannr", "planner"),
        ("controller.torque_limt=100", "controller.torque_limt", "controller.torque_limit"),
        ("pushes=[{force_x: 50, strat: 1.0}]", "pushes[0].strat", "pushes[0].start"),
    ],
)
def test_a_typo_in_an_override_names_the_dotted_path_and_the_nearest_field(
    override, where, nearest
):
    with pytest.raises(ScenarioError) as err:
        load_scenario(DIAGRAMS / "paper_edes05.yaml", [override])
    message = str(err.value)
    assert f"{where} is not a scenario field" in message
    assert f"did you mean {nearest}?" in message


def test_an_unknown_key_with_no_near_field_lists_the_fields():
    with pytest.raises(ScenarioError) as err:
        load_scenario(DIAGRAMS / "paper_edes05.yaml", ["swing.xyzzy=1"])
    assert "swing.xyzzy" in str(err.value) and "clearance" in str(err.value)


@pytest.mark.parametrize(
    "override, words",
    [
        ("planner=3", ["planner = 3", "mapping"]),
        ("pushes=5", ["pushes = 5", "list"]),
        ("controller.kp=abc", ["controller.kp = 'abc'", "list"]),
        ("output.meshcat_port=fast", ["output.meshcat_port = 'fast'", "int"]),
    ],
)
def test_a_value_of_the_wrong_shape_names_its_field(override, words):
    with pytest.raises(ScenarioError) as err:
        load_scenario(DIAGRAMS / "paper_edes05.yaml", [override])
    for w in words:
        assert w in str(err.value)


def test_the_schema_walk_follows_new_nested_fields():
    """Generic over the dataclasses: a schema the walk has never seen is checked the same way."""
    import dataclasses as dc

    from lipwalk_drake.scenario import check_schema

    @dc.dataclass
    class Inner:
        gain: float = 1.0

    @dc.dataclass
    class Outer:
        inner: Inner = dc.field(default_factory=Inner)
        many: list[Inner] = dc.field(default_factory=list)

    check_schema({"inner": {"gain": 2.0}, "many": [{"gain": 3}]}, Outer)
    with pytest.raises(ScenarioError, match=r"many\[1\]\.gian .*did you mean many\[1\]\.gain\?"):
        check_schema({"many": [{"gain": 1.0}, {"gian": 2.0}]}, Outer)


@pytest.mark.parametrize("mu", [0.3, 0.4, 0.6, 0.8, 1.0])
def test_any_floor_friction_is_a_valid_scenario(mu):
    """Issue 14 item 5: every mu a real floor has loads (E_des 0.3 is below E_max at 0.3)."""
    load_scenario(DIAGRAMS / "paper_edes05.yaml", [f"contact.mu={mu}", "planner.e_des=0.3"])


def test_more_friction_leaves_the_plan_as_it_is():
    """The plan counts on min(mu, mu_design): above it the walking settings are the ones at
    mu_design (same trigger, clamps and friction the controller's limit scales with) but for
    the drop landing, which spends the friction the plan does not count on (on above
    mu_design, off at or below it); below it, the trigger shrinks in proportion (eq 11)."""
    import dataclasses as dc

    from lipwalk_drake.scenario import walking_config_of

    def settings(mu):
        return walking_config_of(
            load_scenario(DIAGRAMS / "paper_edes05.yaml", [f"contact.mu={mu}"])
        )

    base = settings(0.4)
    assert base.lip.mu == 0.4
    assert base.planner.drop_slope is None
    for mu in (0.41, 0.6, 1.0):
        cfg = settings(mu)
        assert cfg.planner.drop_slope == 0.2
        assert dc.replace(cfg, planner=dc.replace(cfg.planner, drop_slope=None)) == base
    low = settings(0.36)
    assert low.lip.X == pytest.approx(base.lip.X * 0.36 / 0.4, rel=1e-12)
    assert low.lip.mu == pytest.approx(0.36, rel=1e-12)


def test_a_plan_counting_on_more_friction_than_the_reach_allows_names_the_ratio():
    """mu_plan 0.6: the longest step 1.6 X = 0.8 * 0.6 * 0.75 = 0.36 m > 0.278 m reach."""
    with pytest.raises(ScenarioError) as err:
        load_scenario(DIAGRAMS / "paper_edes05.yaml", ["contact.mu=0.6", "planner.mu_design=0.6"])
    message = str(err.value)
    assert message.startswith("planner.step_max_ratio")
    assert "0.360 m" in message and "0.278 m" in message and "mu_design" in message


@pytest.mark.parametrize(
    "override, off",
    [
        ("planner.trigger_min_time=0", "no bound"),
        ("swing.press_speed=0", "the fixed press_slope"),
        ("swing.transfer_min_force=0", "a fixed weight_transfer"),
        ("swing.guard_height=0", "no landing guard"),
        ("controller.friction_margin=0", "no friction limit"),
        ("controller.friction_margin=-0.5", "no friction limit"),
    ],
)
def test_zero_is_not_off_the_message_says_null_is(override, off):
    """Issue 12 item 7: a setting that can be off is off as null, not as a magic 0; the old
    spelling is rejected (it would otherwise mean a zero force, height or margin) and the
    message names the real "off"."""
    with pytest.raises(ScenarioError) as err:
        load_scenario(DIAGRAMS / "paper_edes05.yaml", [override])
    field = override.split("=")[0]
    assert str(err.value).startswith(f"{field} = ")
    assert "out of range" in str(err.value) and f"or null for {off}" in str(err.value)


@pytest.mark.parametrize(
    "override",
    [
        "planner.freeze_phase=null",
        "planner.trigger_min_time=0.2",
        "swing.press_speed=0.12",
        "swing.transfer_min_force=null",
        "swing.guard_height=~",
        "controller.friction_margin=null",
    ],
)
def test_off_is_null_in_overrides_files_and_dumps(override, tmp_path):
    """An optional setting set to null (or ~) or to a number, by --set or in a file, is None or
    that number in the scenario, and the scenario's dump (show-config, the sweep workers'
    transport) loads back to the same scenario, None included."""
    import yaml

    field, value = override.split("=")
    section, name = field.split(".")
    expect = yaml.safe_load(value)
    s = load_scenario(DIAGRAMS / "paper_edes05.yaml", [override])
    assert getattr(getattr(s, section), name) == expect
    assert load_scenario_text(dump_scenario(s)) == s
    f = tmp_path / "s.yaml"
    f.write_text(f"name: s\n{section}:\n  {name}: {value}\n")
    assert getattr(getattr(load_scenario(f), section), name) == expect
