"""Speed commands: the E_des schedule system, its validation and wiring, and a walk that
follows a schedule up and down through the planner's ``desired_orbit_energy`` input."""

from __future__ import annotations

import numpy as np
import pytest

from lipwalk_drake.systems import schedule

#: Steps the robot may take to follow a command, the energy tolerance [J/kg] and the largest
#: sliding of the stance foot's material point [m] (rolling excluded) that is not a slip.
FOLLOW_STEPS = 3
TOL = 0.05
MAX_SLIP = 0.002


def test_schedule_is_piecewise_constant_in_time():
    cmds = [schedule.SpeedCommand(t=1.0, e_des=0.5), schedule.SpeedCommand(t=2.0, e_des=0.2)]
    src = schedule.EnergySchedule(0.1, cmds)
    ctx = src.CreateDefaultContext()
    port = src.get_output_port(0)
    for t, expected in [(0.0, 0.1), (0.999, 0.1), (1.0, 0.5), (1.5, 0.5), (2.0, 0.2), (9.0, 0.2)]:
        ctx.SetTime(t)
        assert port.Eval(ctx)[0] == expected


@pytest.fixture(scope="module")
def base():
    from lipwalk_drake.scenario import load_scenario

    return load_scenario(
        "paper_edes05", ["output.meshcat=false", "pushes=[]", "planner.e_des=0.2", "duration=8.0"]
    )


@pytest.mark.parametrize(
    "cmds, field",
    [
        ([{"t": -1.0, "e_des": 0.3}], "speed_commands[0].t"),
        ([{"t": 2.0, "e_des": 0.3}, {"t": 1.0, "e_des": 0.3}], "speed_commands[1].t"),
        ([{"t": 1.0, "e_des": 5.0}], "speed_commands[0].e_des"),
        ([{"t": 1.0, "e_des": -0.1}], "speed_commands[0].e_des"),
    ],
)
def test_bad_commands_are_rejected_naming_the_field(base, cmds, field):
    from lipwalk_drake.scenario import ScenarioError, dump_scenario, load_scenario_text

    with pytest.raises(ScenarioError, match=field.replace("[", r"\[").replace("]", r"\]")):
        load_scenario_text(dump_scenario(base), [f"speed_commands={cmds}"])


def test_schedule_connects_once_and_only_with_commands(base):
    from lipwalk_drake.diagram import build_diagram

    plain = build_diagram(base)
    scheduled = build_diagram(_with_commands(base, [{"t": 1, "e_des": 0.3}]))
    assert "e_des_schedule" not in plain.systems
    src = scheduled.systems["e_des_schedule"]
    planner = scheduled.systems["lip_planner"]
    ctx = scheduled.diagram.CreateDefaultContext()
    ctx.SetTime(1.5)
    e_in = planner.GetInputPort("desired_orbit_energy").Eval(planner.GetMyContextFromRoot(ctx))
    assert e_in[0] == 0.3 and src.value_at(0.5) == 0.2


def _with_commands(base, cmds):
    from lipwalk_drake.scenario import dump_scenario, load_scenario_text

    return load_scenario_text(dump_scenario(base), [f"speed_commands={cmds}"])


COMMANDS = [{"t": 2.5, "e_des": 0.5}, {"t": 5.0, "e_des": 0.3}]


@pytest.fixture(scope="module")
def walk(base):
    from lipwalk_drake.analysis import sweep
    from lipwalk_drake.simulate import run

    r = run(_with_commands(base, COMMANDS), progress=False)
    starts, _, energies = sweep.step_energies(r.arrays)
    return r, starts, energies


def _follows(walk, k: int) -> tuple[bool, str]:
    """Whether, from the FOLLOW_STEPS-th stance after command k to the next command, every
    per-stance energy is within TOL of the command's e_des."""
    _, starts, energies = walk
    t0 = COMMANDS[k]["t"]
    t1 = COMMANDS[k + 1]["t"] if k + 1 < len(COMMANDS) else np.inf
    after = energies[(starts >= t0) & (starts < t1)]
    judged = after[FOLLOW_STEPS - 1 :]
    ok = judged.size >= 2 and bool(np.all(np.abs(judged - COMMANDS[k]["e_des"]) <= TOL))
    return ok, f"per-stance energies after the command to {COMMANDS[k]['e_des']}: {after}"


@pytest.mark.slow
def test_walk_with_commands_does_not_fall_or_slip(walk):
    from lipwalk_drake.analysis import sweep

    r, _, _ = walk
    assert not r.fell, f"fell at {r.fall_time} s ({r.fall_cause})"
    assert r.built.systems.get("e_des_schedule") is not None
    assert sweep.measure(r.arrays)["max_slip"] < MAX_SLIP
    # The schedule is part of the scenario: it round-trips through YAML.
    assert [(c.t, c.e_des) for c in r.scenario.speed_commands] == [
        (c["t"], c["e_des"]) for c in COMMANDS
    ]


@pytest.mark.slow
def test_walk_follows_the_first_command_before_the_second(walk):
    _, starts, energies = walk
    before = energies[(starts >= 1.0) & (starts < COMMANDS[0]["t"])]
    assert before.size >= 2 and np.all(np.abs(before - 0.2) <= TOL)
    ok, why = _follows(walk, 0)
    assert ok, why


@pytest.mark.slow
def test_walk_follows_a_command_down(walk):
    ok, why = _follows(walk, 1)
    assert ok, why
