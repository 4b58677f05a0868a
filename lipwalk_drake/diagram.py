"""Build the whole systems diagram from a scenario: plant, contact, push, controller, logs.

``build_diagram(scenario)`` is the one place where systems are created and wired. Every system
has a name, so the Graphviz picture (``diagram.GetGraphvizString()``) reads well.
"""

from __future__ import annotations

import dataclasses as dc
import logging

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    Meshcat,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    ProximityProperties,
    RoleAssign,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, VectorLogSink

from lipwalk_drake import model
from lipwalk_drake.scenario import Scenario
from lipwalk_drake.systems.contact import FootContactForceReporter
from lipwalk_drake.systems.push import TorsoPushSource
from lipwalk_drake.systems.schedule import add_energy_schedule

__all__ = [
    "BuiltDiagram",
    "build_diagram",
    "initial_state",
    "make_meshcat",
    "make_simulator",
    "set_initial_state",
]


@dc.dataclass
class BuiltDiagram:
    """What ``build_diagram`` returns: the diagram and handles to its parts."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    systems: dict[str, LeafSystem]
    loggers: dict[str, VectorLogSink]
    meshcat: Meshcat | None
    visualizer: MeshcatVisualizer | None
    scenario: Scenario


def make_meshcat(port: int = 0) -> Meshcat:
    """A Meshcat server on loopback (``localhost``).

    Args:
        port: the TCP port to listen on; 0 takes the first free one of 7000-7099. When the
            requested port is busy, a warning is logged and the first free port is taken.

    Raises:
        RuntimeError: when no port at all can be opened (every one of 7000-7099 is busy).
    """
    params = MeshcatParams()
    params.host = "localhost"
    if port:
        params.port = port
        try:
            return Meshcat(params)
        except RuntimeError:
            logging.getLogger("lipwalk").warning(
                "Meshcat port %d is busy; using the first free port of 7000-7099 instead", port
            )
            params.port = None
    try:
        return Meshcat(params)
    except RuntimeError as err:
        raise RuntimeError(
            f"Meshcat could not open a port on localhost ({err}); free one of 7000-7099, or run "
            "with output.meshcat=false (--no-replay)"
        ) from None


def add_biped(plant: MultibodyPlant) -> None:
    """Parse ``models/biped.urdf`` through ``models/package.xml`` (``package://`` URI)."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(model.models_dir() / "package.xml"))
    parser.AddModels(url=model.MODEL_URL)


def _add_ground(plant: MultibodyPlant, scenario: Scenario) -> None:
    c = scenario.contact
    props = ProximityProperties()
    AddContactMaterial(
        dissipation=c.hunt_crossley_dissipation,
        point_stiffness=2.0 * c.point_stiffness,  # in series: k_eff = k
        friction=CoulombFriction(c.mu, c.mu),
        properties=props,
    )
    props.AddProperty("material", "relaxation_time", c.relaxation_time)
    AddRigidHydroelasticProperties(properties=props)
    # A large box rather than a HalfSpace: the same contact for point and hydroelastic, and
    # no warning from Drake's deformable-contact registration about rigid half spaces.
    plant.RegisterCollisionGeometry(
        plant.world_body(),
        RigidTransform([0.0, 0.0, -0.5]),
        Box(400.0, 4.0, 1.0),
        "ground_collision",
        props,
    )
    plant.RegisterVisualGeometry(
        plant.world_body(),
        RigidTransform([0.0, 0.0, -0.005]),
        Box(60.0, 1.0, 0.01),
        "ground_visual",
        np.array([0.55, 0.6, 0.55, 1.0]),
    )


def _plant_config(scenario: Scenario) -> MultibodyPlantConfig:
    return MultibodyPlantConfig(
        time_step=scenario.plant.time_step,
        contact_model=scenario.plant.contact_model,
        discrete_contact_approximation=scenario.plant.discrete_contact_approximation,
    )


def _set_foot_contact(plant: MultibodyPlant, scene_graph: SceneGraph, scenario: Scenario) -> None:
    """Give each foot sphere the scenario's contact material (replacing the URDF defaults):
    friction, point stiffness, dissipation, and a compliant hydroelastic modulus."""
    c = scenario.contact
    for name in model.SHANK_BODIES:
        for gid in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name)):
            props = ProximityProperties()
            AddContactMaterial(
                dissipation=c.hunt_crossley_dissipation,
                point_stiffness=2.0 * c.point_stiffness,  # in series: k_eff = k
                friction=CoulombFriction(c.mu, c.mu),
                properties=props,
            )
            props.AddProperty("material", "relaxation_time", c.relaxation_time)
            AddCompliantHydroelasticProperties(
                resolution_hint=c.resolution_hint,
                hydroelastic_modulus=c.hydroelastic_modulus,
                properties=props,
            )
            scene_graph.AssignRole(plant.get_source_id(), gid, props, RoleAssign.kReplace)


def initial_state(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Initial plant positions and velocities (Table 2 unless the scenario gives them)."""
    q0 = np.array(scenario.initial.q) if scenario.initial.q else model.table2_positions()
    v0 = np.array(scenario.initial.v) if scenario.initial.v else np.zeros(model.NV)
    return q0, v0


def _set_plant_state(plant: MultibodyPlant, root: Context, scenario: Scenario) -> None:
    """Set the plant's positions and velocities in ``root`` to :func:`initial_state`."""
    plant_context = plant.GetMyMutableContextFromRoot(root)
    q0, v0 = initial_state(scenario)
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)


def set_initial_state(built: BuiltDiagram, root: Context, scenario: Scenario | None = None) -> None:
    """Put the root context ``root`` of ``built.diagram`` at the scenario's start: t = 0 s, every
    state and parameter at its default, the plant at :func:`initial_state` (Table 2 unless the
    scenario gives q and v). The one initial-state code of a new simulator and a live reset.

    Args:
        scenario: whose initial state (default ``built.scenario``; a scenario the diagram was
            built from up to its pushes and duration).
    """
    root.SetTime(0.0)
    built.diagram.SetDefaultContext(root)
    _set_plant_state(built.plant, root, built.scenario if scenario is None else scenario)


def _add_hold_controller(builder: DiagramBuilder, plant: MultibodyPlant, scenario: Scenario):
    """Stand-in: Drake's compiled PidController holding the initial joint angles (mode "hold").

    Not a walking controller; it is the "bare plant driven by a compiled PD" reference.
    """
    q0, _ = initial_state(scenario)
    joints = [model.Q_RHIP, model.Q_RKNEE, model.Q_LHIP, model.Q_LKNEE]
    projection = np.zeros((8, 2 * model.NQ))
    for i, j in enumerate(joints):
        projection[i, j] = 1.0
        projection[4 + i, model.NQ + j] = 1.0
    kp = np.full(4, 2000.0)
    kd = np.full(4, 60.0)
    pid = builder.AddNamedSystem(
        "joint_pd_standin",
        PidController(state_projection=projection, kp=kp, ki=np.zeros(4), kd=kd),
    )
    target = builder.AddNamedSystem(
        "joint_targets", ConstantVectorSource(np.concatenate([q0[joints], np.zeros(4)]))
    )
    builder.Connect(plant.get_state_output_port(), pid.get_input_port_estimated_state())
    builder.Connect(target.get_output_port(), pid.get_input_port_desired_state())
    builder.Connect(pid.get_output_port_control(), plant.get_actuation_input_port())
    return {"joint_pd_standin": pid}, pid.get_output_port_control()


def build_bare_plant(scenario: Scenario) -> tuple[Simulator, MultibodyPlant]:
    """The speed reference of ``make bench``: the scenario's plant alone, driven by Drake's
    compiled joint PD (as mode "hold"), with no Python system, no logger and no visualizer.

    Returns a Simulator initialised at the scenario's initial state, and the plant.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(_plant_config(scenario), builder)
    add_biped(plant)
    _set_foot_contact(plant, scene_graph, scenario)
    _add_ground(plant, scenario)
    plant.Finalize()
    _add_hold_controller(builder, plant, scenario)
    diagram = builder.Build()
    diagram.set_name(f"bare_plant_{scenario.name}")
    simulator = Simulator(diagram)
    _set_plant_state(plant, simulator.get_mutable_context(), scenario)
    simulator.Initialize()
    return simulator, plant


def build_diagram(
    scenario: Scenario, meshcat: Meshcat | None = None, *, commands: LeafSystem | None = None
) -> BuiltDiagram:
    """Build the diagram of ``scenario``.

    Args:
        scenario: a validated scenario.
        meshcat: where to draw; ``None`` creates a loopback Meshcat when
            ``scenario.output.meshcat`` is true, and draws nothing otherwise.
        commands: an optional LeafSystem that commands the walk at run time (e.g.
            :class:`lipwalk_drake.live.LiveControls`, Meshcat's slider and buttons). Its output
            ``desired_orbit_energy`` (1, J/kg), if it has one, drives the planner's input of
            that name (in place of the scenario's speed_commands); its output ``push_force_W``
            (2, world [fx, fz], N), if it has one, is added to the scenario's pushes by
            ``torso_push`` (and so shows in the logged push). None: the scenario alone.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(_plant_config(scenario), builder)
    add_biped(plant)
    _set_foot_contact(plant, scene_graph, scenario)
    _add_ground(plant, scenario)
    plant.Finalize()

    systems: dict[str, LeafSystem] = {}
    contact = builder.AddNamedSystem("foot_contact", FootContactForceReporter(plant))
    builder.Connect(plant.get_contact_results_output_port(), contact.get_input_port(0))
    systems["foot_contact"] = contact

    runtime_push = commands is not None and commands.HasOutputPort("push_force_W")
    push = builder.AddNamedSystem(
        "torso_push", TorsoPushSource(plant, scenario.pushes, runtime_input=runtime_push)
    )
    builder.Connect(
        push.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port()
    )
    systems["torso_push"] = push

    if scenario.controller.mode == "hold":
        ctrl_systems, actuation_port = _add_hold_controller(builder, plant, scenario)
    else:
        from lipwalk_drake.systems.walking import add_walking_controller

        ctrl_systems = add_walking_controller(
            builder, plant, scenario, contact.GetOutputPort("foot_forces_W")
        )
        actuation_port = ctrl_systems["task_space_controller"].GetOutputPort("actuation")
    systems.update(ctrl_systems)
    if commands is not None:
        _add_commands(builder, systems, commands)
    schedule = add_energy_schedule(builder, systems, scenario)
    if schedule is not None:
        systems[schedule.get_name()] = schedule

    period = scenario.output.log_period
    loggers: dict[str, VectorLogSink] = {}

    def log(name: str, port) -> None:
        sink = LogVectorOutput(port, builder, period)
        sink.set_name(f"log_{name}")
        loggers[name] = sink

    log("state", plant.get_state_output_port())
    log("tau", actuation_port)
    log("foot_forces", contact.GetOutputPort("foot_forces_W"))
    log("other_contacts", contact.GetOutputPort("other_contacts"))
    log("push", push.GetOutputPort("push_force_W"))
    planner = systems.get("lip_planner")
    if planner is not None:
        # The whole planner state (a C++ state port: no Python call per sample) gives the stance
        # leg and the step lengths; the planner's orbit energy is computed from the logs
        # afterwards (LipFootPlacementPlanner.energy_series: the orbit_energy port's own
        # computation, so the same values without a Python output call per tick).
        log("planner_state", planner.GetOutputPort("planner_state"))

    visualizer = None
    if meshcat is None and scenario.output.meshcat:
        meshcat = make_meshcat(scenario.output.meshcat_port)
    if meshcat is not None:
        params = MeshcatVisualizerParams(publish_period=1.0 / scenario.output.replay_fps)
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
        from lipwalk_drake.replay import add_replay_annotations

        systems["replay_annotations"] = add_replay_annotations(builder, meshcat, scenario)

    diagram = builder.Build()
    diagram.set_name(f"lipwalk_{scenario.name}")
    return BuiltDiagram(
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        systems=systems,
        loggers=loggers,
        meshcat=meshcat,
        visualizer=visualizer,
        scenario=scenario,
    )


def _add_commands(builder: DiagramBuilder, systems: dict, commands: LeafSystem) -> None:
    """Add ``commands`` and connect its outputs (see :func:`build_diagram`)."""
    builder.AddSystem(commands)
    systems[commands.get_name()] = commands
    if commands.HasOutputPort("push_force_W"):
        builder.Connect(
            commands.GetOutputPort("push_force_W"),
            systems["torso_push"].GetInputPort("runtime_push_W"),
        )
    planner = systems.get("lip_planner")
    if planner is not None and commands.HasOutputPort("desired_orbit_energy"):
        builder.Connect(
            commands.GetOutputPort("desired_orbit_energy"),
            planner.GetInputPort("desired_orbit_energy"),
        )


def make_simulator(built: BuiltDiagram) -> Simulator:
    """A Simulator at the scenario's initial state (discrete plant: no integrator settings)."""
    simulator = Simulator(built.diagram)
    set_initial_state(built, simulator.get_mutable_context())
    simulator.Initialize()
    return simulator
