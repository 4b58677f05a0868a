"""The diagram around the plant: named systems, contact forces, pushes, every scenario runs."""

import numpy as np
import pytest
from conftest import DIAGRAMS

from lipwalk_drake import model
from lipwalk_drake.diagram import build_bare_plant, build_diagram, make_simulator
from lipwalk_drake.scenario import Push, Scenario, load_scenario
from lipwalk_drake.simulate import run

ALL_YAML = sorted(DIAGRAMS.glob("*.yaml"))
WEIGHT = model.TOTAL_MASS * 9.81


def _standing_straight(contact_model: str) -> Scenario:
    """Straight legs, both feet on the ground under the hip, COM exactly over the feet."""
    s = Scenario(name="stand")
    s.controller.mode = "hold"
    s.output.meshcat = False
    s.plant.contact_model = contact_model
    q = np.zeros(model.NQ)
    q[model.Q_Z] = model.LEG_LENGTH + model.FOOT_RADIUS
    s.initial.q = q.tolist()
    return s


@pytest.mark.parametrize("path", ALL_YAML, ids=lambda p: p.stem)
def test_every_scenario_builds_and_runs_briefly(path):
    s = load_scenario(path, ["duration=0.1", "output.meshcat=false"])
    result = run(s, progress=False)
    t = result.arrays["t"]
    assert t[-1] == pytest.approx(0.1)
    assert len(t) == 101
    for key in ("q", "v", "tau", "force_left", "force_right", "hip_xy", "orbit_energy"):
        assert len(result.arrays[key]) == len(t)
        assert np.all(np.isfinite(result.arrays[key])), key


def test_systems_are_named():
    s = load_scenario(DIAGRAMS / "bare_plant_hold.yaml", ["output.meshcat=false"])
    built = build_diagram(s)
    names = {sys.get_name() for sys in built.diagram.GetSystems()}
    assert {"plant", "scene_graph", "foot_contact", "torso_push", "log_state"} <= names
    dot = built.diagram.GetGraphvizString()
    assert "foot_forces_W" in dot and "torso_push" in dot


@pytest.mark.parametrize("contact_model", ["point", "hydroelastic"])
def test_contact_reporter_carries_the_weight(contact_model):
    s = _standing_straight(contact_model)
    s.duration = 1.0
    result = run(s, progress=False)
    assert not result.fell
    fr, fl = result.arrays["force_right"][-1], result.arrays["force_left"][-1]
    # Both feet on the ground share the weight; nothing pushes sideways.
    assert fr[1] + fl[1] == pytest.approx(WEIGHT, rel=0.01)
    assert fr[1] == pytest.approx(fl[1], rel=0.01)
    assert abs(fr[0]) < 1.0 and abs(fl[0]) < 1.0
    # Penetration: the feet sink by weight / stiffness (point) or a little (hydroelastic).
    sink = model.FOOT_RADIUS - result.arrays["foot_right_xy"][-1, 1]
    assert 0 < sink < 0.005
    if contact_model == "point":
        assert sink == pytest.approx(WEIGHT / 2 / s.contact.point_stiffness, rel=0.2)


def test_push_timing_and_impulse_in_free_flight():
    """A 100 N push for 0.1 s changes the airborne robot's momentum by exactly 10 N s."""
    s = _standing_straight("point")
    q = np.array(s.initial.q)
    q[model.Q_Z] = 5.0  # far above the ground: no contact
    s.initial.q = q.tolist()
    s.fall.stop_on_fall = False
    s.duration = 0.2
    s.pushes = [Push(force_x=100.0, force_z=0.0, start=0.05, duration=0.1)]
    result = run(s, progress=False)
    push = result.arrays["push"][:, 0]
    t = result.arrays["t"]
    on = t[push > 0]
    assert len(on) == 100
    assert on[0] == pytest.approx(0.05) and on[-1] == pytest.approx(0.149)
    built = result.built
    plant = built.plant
    context = plant.CreateDefaultContext()
    vx = []
    for k in (0, len(t) - 1):
        plant.SetPositions(context, result.arrays["q"][k])
        plant.SetVelocities(context, result.arrays["v"][k])
        vx.append(plant.CalcCenterOfMassTranslationalVelocityInWorld(context)[0])
    # SAP solves each step to a relative tolerance; 1e-4 still tells 99 or 101 push steps apart.
    assert model.TOTAL_MASS * (vx[1] - vx[0]) == pytest.approx(10.0, rel=1e-4)


def test_simulator_starts_at_table2():
    s = load_scenario(DIAGRAMS / "bare_plant_hold.yaml", ["output.meshcat=false"])
    built = build_diagram(s)
    simulator = make_simulator(built)
    q = built.plant.GetPositions(built.plant.GetMyContextFromRoot(simulator.get_context()))
    assert np.array_equal(q, model.table2_positions())


def test_bare_plant_reference_is_the_same_physics_without_python():
    """make bench's speed reference: only compiled Drake systems, and the plant moves exactly as
    it does inside the project's diagram under the same compiled PD (mode "hold", no push)."""
    s = load_scenario("paper_edes05", ["controller.mode=hold", "pushes=[]", "output.meshcat=false"])
    simulator, plant = build_bare_plant(s)
    systems = simulator.get_system().GetSystems()
    assert all(type(x).__module__.startswith("pydrake") for x in systems), [
        type(x).__module__ for x in systems
    ]
    simulator.AdvanceTo(0.3)
    x_bare = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(simulator.get_context()))
    built = build_diagram(s)
    sim2 = make_simulator(built)
    sim2.AdvanceTo(0.3)
    x_full = built.plant.GetPositionsAndVelocities(
        built.plant.GetMyContextFromRoot(sim2.get_context())
    )
    np.testing.assert_allclose(x_bare, x_full, rtol=0.0, atol=1e-12)


def test_set_initial_state_puts_a_used_context_back_at_the_start():
    """After a walk, set_initial_state (a live reset; make_simulator's start) gives t = 0, the
    Table 2 state at rest and every other system's discrete state at its default."""
    from lipwalk_drake.diagram import set_initial_state

    built = build_diagram(load_scenario("paper_edes05", ["output.meshcat=false"]))
    sim = make_simulator(built)
    sim.AdvanceTo(0.3)
    root = sim.get_mutable_context()
    plant = built.plant
    assert np.any(plant.GetVelocities(plant.GetMyContextFromRoot(root)) != 0.0)  # it moved
    set_initial_state(built, root)
    assert root.get_time() == 0.0
    x = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(root))
    np.testing.assert_array_equal(x, np.concatenate([model.table2_positions(), np.zeros(7)]))
    default = built.diagram.CreateDefaultContext()
    for system in built.diagram.GetSystems():
        if system is plant:
            continue
        mine, fresh = system.GetMyContextFromRoot(root), system.GetMyContextFromRoot(default)
        for i in range(mine.num_discrete_state_groups()):
            got, want = mine.get_discrete_state(i).value(), fresh.get_discrete_state(i).value()
            np.testing.assert_array_equal(got, want, err_msg=system.get_name())


def test_planner_outputs_the_hips_orbit_energy():
    """``hip_orbit_energy`` is eq (3) of the hip (y0 = H) about the planner's stance foot, also
    when the planner's own LIP point is the COM (its ``orbit_energy`` then differs)."""
    from lipwalk_drake.lip import GRAVITY
    from lipwalk_drake.systems.ports import PlanState

    s = load_scenario("paper_edes05", ["output.meshcat=false", "duration=1.2"])
    built = build_diagram(s)
    sim = make_simulator(built)
    sim.AdvanceTo(1.2)
    planner = built.systems["lip_planner"]
    ctx = planner.GetMyContextFromRoot(sim.get_context())
    x = built.plant.GetPositionsAndVelocities(built.plant.GetMyContextFromRoot(sim.get_context()))
    foot_x = PlanState(planner.GetOutputPort("planner_state").Eval(ctx)).foot_x_W
    dx, v = x[model.Q_X] - foot_x, x[model.NQ + model.Q_X]
    assert abs(v) > 0.3  # walking, so the kinetic term matters
    expected = 0.5 * v * v - 0.5 * GRAVITY / s.planner.height * dx * dx
    hip = planner.GetOutputPort("hip_orbit_energy").Eval(ctx)[0]
    assert hip == pytest.approx(expected, abs=1e-12)
    assert abs(planner.GetOutputPort("orbit_energy").Eval(ctx)[0] - hip) > 1e-3


def test_push_source_has_both_the_compiled_schedule_and_the_runtime_input():
    """The scenario's pushes, a compiled schedule (TrajectorySource -> Propeller), can be
    replaced (set_pushes: a sweep's saved state given another push) and, with
    runtime_input=True, the force on the runtime input is added (live mode)."""
    from lipwalk_drake.systems.push import TorsoPushSource

    s = load_scenario("paper_edes05", ["output.meshcat=false"])
    plant = build_diagram(s).plant
    pushes = [Push(force_x=100.0, force_z=0.0, start=1.0, duration=0.1)]
    plain = TorsoPushSource(plant, pushes)
    assert plain.num_input_ports() == 0
    live = TorsoPushSource(plant, pushes, runtime_input=True)  # alone: it needs the torso only
    context = live.CreateDefaultContext()
    port = live.GetOutputPort("push_force_W")
    context.SetTime(1.05)
    live.GetInputPort("runtime_push_W").FixValue(context, [0.0, 0.0])
    assert list(port.Eval(context)) == [100.0, 0.0]  # a zero runtime push adds nothing
    live.GetInputPort("runtime_push_W").FixValue(context, [-30.0, 5.0])
    assert list(port.Eval(context)) == [70.0, 5.0]
    live.set_pushes(context, [Push(force_x=-40.0, force_z=0.0, start=1.0, duration=0.1)])
    assert list(port.Eval(context)) == [-70.0, 5.0]  # the new schedule's push, plus the input
    context.SetTime(2.0)
    assert list(port.Eval(context)) == [-30.0, 5.0]
    forces = live.GetOutputPort("spatial_forces").Eval(context)  # along world x, along z
    assert [list(f.F_Bq_W.translational()) for f in forces] == [[-30.0, 0, 0], [0, 0, 5.0]]
    assert all(list(f.p_BoBq_B) == [0.0, 0.0, model.TORSO_COM] for f in forces)
    with pytest.raises(ValueError):
        live.set_pushes(context, [])


def test_set_pushes_refreshes_the_values_cached_downstream_of_the_push():
    """set_pushes on the root context: a value computed from the push in another system (here a
    Gain; in the walk the plant) is computed again, not served stale from its cache; the push
    source's own subcontext is refused (its invalidation would not reach that value)."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Gain

    from lipwalk_drake.systems.push import TorsoPushSource

    plant = build_diagram(load_scenario("paper_edes05", ["output.meshcat=false"])).plant
    builder = DiagramBuilder()
    push = builder.AddSystem(
        TorsoPushSource(plant, [Push(force_x=100.0, force_z=0.0, start=1.0, duration=0.1)])
    )
    gain = builder.AddSystem(Gain(2.0, 2))
    builder.Connect(push.GetOutputPort("push_force_W"), gain.get_input_port())
    builder.ExportOutput(gain.get_output_port(), "doubled_push")
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    root.SetTime(1.05)
    doubled = diagram.GetOutputPort("doubled_push")
    assert list(doubled.Eval(root)) == [200.0, 0.0]  # now cached in the gain's subcontext
    with pytest.raises(ValueError, match="root context"):
        push.set_pushes(push.GetMyMutableContextFromRoot(root), [Push(force_x=-40.0)])
    assert list(doubled.Eval(root)) == [200.0, 0.0]  # refused: the pushes did not change
    push.set_pushes(root, [Push(force_x=-40.0, force_z=0.0, start=1.0, duration=0.1)])
    assert list(doubled.Eval(root)) == [-80.0, 0.0]


def test_push_schedule_equals_the_pushes_on_every_step_also_back_to_back():
    """Pushes meeting end to start (0.7 + 0.1 is a rounding short of 0.8) and overlapping: the
    compiled schedule equals the sum of the pushes active at every 1 ms step."""
    from lipwalk_drake.systems.push import force_at, push_profile

    pushes = [(0.7, 0.7 + 0.1, 50.0, 0.0), (0.8, 0.9, -30.0, 5.0), (0.85, 0.95, 10.0, 0.0)]
    profile = push_profile(pushes)
    for k in range(600, 1000):
        t = k * 1e-3
        assert list(profile.value(t)[:, 0]) == list(force_at(t, pushes)), t
    # by hand: one push, then the second alone, then the second and third together
    assert list(profile.value(0.75)[:, 0]) == [50.0, 0.0]
    assert list(profile.value(0.8)[:, 0]) == [-30.0, 5.0]
    assert list(profile.value(0.87)[:, 0]) == [-20.0, 5.0]
    assert list(profile.value(0.96)[:, 0]) == [0.0, 0.0]
