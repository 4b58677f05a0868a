"""Cost per call [us] of each LeafSystem of the default closed loop (used by bench.py).

Each system gets a context of its own whose inputs are fixed to the values they had at t = 3 s
of a real walk. One call = re-fixing one input (which invalidates the system's caches) and
evaluating every output port the diagram connects (to another system or a logger) and, for
systems with a periodic discrete update, that update.
The cost of re-fixing alone is measured the same way and subtracted; each figure is the median
over 9 interleaved blocks (:func:`_median_cost`).
"""

from __future__ import annotations

import statistics
import time

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import PortDataType

from lipwalk_drake.diagram import build_diagram, make_simulator
from lipwalk_drake.scenario import load_scenario

#: Blocks of the median (each n // BLOCKS calls).
BLOCKS = 9
SYSTEMS = ("lip_planner", "swing_trajectory", "task_space_controller", "foot_contact")


def _fixed_context(system, root_context):
    sub = system.GetMyContextFromRoot(root_context)
    ctx = system.CreateDefaultContext()
    ctx.SetTimeStateAndParametersFrom(sub)
    values = []
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        if not port.HasValue(sub):
            values.append(None)
            continue
        if port.get_data_type() == PortDataType.kVectorValued:
            value = port.Eval(sub).copy()
        else:
            value = AbstractValue.Make(port.EvalAbstract(sub).get_value())
        port.FixValue(ctx, value)
        values.append(value)
    return ctx, values


def _time(fn, n: int) -> float:
    # CPU time of this thread: on a shared machine, time the process spends preempted is not
    # counted (on an idle machine it equals the wall time).
    t0 = time.thread_time()
    for _ in range(n):
        fn()
    return (time.thread_time() - t0) / n * 1e6


def _median_cost(call, refix, n: int, blocks: int = BLOCKS) -> float:
    """Median over ``blocks`` blocks of n // blocks calls of ``call`` minus the median of
    ``refix`` the same way, the two interleaved block by block (so a slow spell of the machine
    hits both; the median of blocks is what a tick costs, not what the spell costs)."""
    call()
    refix()
    per = max(n // blocks, 1)
    calls, refixes = [], []
    for _ in range(blocks):
        refixes.append(_time(refix, per))
        calls.append(_time(call, per))
    return statistics.median(calls) - statistics.median(refixes)


def _connected_outputs(diagram, system) -> set[int]:
    """Indices of ``system``'s output ports that the diagram connects (to a system or a log)."""
    return {
        out_index
        for src, out_index in diagram.connection_map().values()
        if src.get_name() == system.get_name()
    }


def _cost(system, root_context, n: int, connected: set[int]) -> float:
    """Microseconds per call of ``system`` with inputs fixed as in ``root_context``."""
    ctx, values = _fixed_context(system, root_context)
    k = next(i for i, v in enumerate(values) if v is not None)
    port, value = system.get_input_port(k), values[k]
    # Every output the loop or the logs read (the connected ones); e.g. the controller's
    # diagnostics port is for plots and replays only.
    outputs = [system.get_output_port(i) for i in sorted(connected)]
    has_update = system.num_discrete_state_groups() > 0

    def refix():
        port.FixValue(ctx, value)

    def call():
        port.FixValue(ctx, value)
        for o in outputs:
            if o.get_data_type() == PortDataType.kVectorValued:
                o.Eval(ctx)
            else:
                o.EvalAbstract(ctx)
        if has_update:
            system.EvalUniquePeriodicDiscreteUpdate(ctx)

    return _median_cost(call, refix, n)


def system_costs(n: int = 2700) -> dict[str, float]:
    """Microseconds per call of each system in SYSTEMS (n calls each, after one warm-up)."""
    scenario = load_scenario("paper_edes05", ["output.meshcat=false"])
    built = build_diagram(scenario)
    simulator = make_simulator(built)
    simulator.AdvanceTo(3.0)
    root = simulator.get_context()
    return {
        name: _cost(
            built.systems[name], root, n, _connected_outputs(built.diagram, built.systems[name])
        )
        for name in SYSTEMS
    }


if __name__ == "__main__":
    for name, us in system_costs().items():
        print(f"{name:<28} {us:8.1f} us/call")
