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
        ("contact.mu=0.6", "planner.step_max_ratio"),  # 1.6 X beyond the leg's reach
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
