"""Speed commands: E_des changed in time through the planner's ``desired_orbit_energy`` input.

A scenario lists ``speed_commands``, each ``{t: [s], e_des: [J/kg]}``: from time ``t`` on the
planner tracks ``e_des`` (before the first command, ``planner.e_des``). The schedule is realised
by :class:`EnergySchedule`, a LeafSystem whose one output is piecewise constant in time, wired
to the planner by :func:`add_energy_schedule`.
``diagram.build_diagram`` calls :func:`add_energy_schedule`. The commands' schema and validation
(:class:`~lipwalk_drake.scenario.SpeedCommand`, ``validate_speed_commands``) are the scenario's
(floor 1), re-exported here.
"""

from collections.abc import Sequence

from pydrake.systems.framework import BasicVector, Context, DiagramBuilder, LeafSystem

from lipwalk_drake.scenario import SpeedCommand, validate_speed_commands

__all__ = [
    "EnergySchedule",
    "SpeedCommand",
    "add_energy_schedule",
    "validate_speed_commands",
]

#: Commands closer than this in time [s] to a sample count as already active (t = k * dt).
_TIME_TOL = 1e-9


class EnergySchedule(LeafSystem):
    """Piecewise-constant E_des(t) [J/kg].

    Output port:
        desired_orbit_energy (1): ``e_initial`` before the first command, then the ``e_des`` of
            the latest command with ``t <= time`` [J/kg].
    """

    def __init__(self, e_initial: float, commands: Sequence) -> None:
        super().__init__()
        self.set_name("e_des_schedule")
        self._e0 = float(e_initial)
        self._commands = sorted(
            ((float(c.t), float(c.e_des)) for c in commands), key=lambda tc: tc[0]
        )
        self.DeclareVectorOutputPort(
            "desired_orbit_energy", 1, self._calc, prerequisites_of_calc={self.time_ticket()}
        )

    def value_at(self, t: float) -> float:
        """E_des [J/kg] at time ``t`` [s]."""
        e = self._e0
        for tc, ec in self._commands:
            if tc - _TIME_TOL <= t:
                e = ec
            else:
                break
        return e

    def _calc(self, context: Context, out: BasicVector) -> None:
        out.SetAtIndex(0, self.value_at(context.get_time()))


def add_energy_schedule(builder: DiagramBuilder, systems: dict, scenario) -> LeafSystem | None:
    """Add an :class:`EnergySchedule` for the scenario's speed commands and connect it to the
    planner's ``desired_orbit_energy`` input.

    Returns the new system, or None when there are no commands, no ``lip_planner`` in
    ``systems``, or that input is already connected.
    """
    commands = scenario.speed_commands
    planner = systems.get("lip_planner")
    if not commands or planner is None:
        return None
    port = planner.GetInputPort("desired_orbit_energy")
    if builder.IsConnectedOrExported(port):
        return None
    source = builder.AddSystem(EnergySchedule(scenario.planner.e_des, commands))
    builder.Connect(source.get_output_port(0), port)
    return source
