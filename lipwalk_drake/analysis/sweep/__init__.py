"""Push-recovery maps: ``lipwalk sweep SCENARIO --grid ...``, magnitude x onset x direction.

A *cell* is one push: magnitude [N], onset as a phase of a step (0 at a touchdown, 1 at the next
touchdown), direction (``forward`` = +x, ``backward`` = -x, ``up``, ``down``, or an angle in
degrees from +x towards +z), and optionally its duration [s], the friction coefficient mu and
E_des [J/kg]. The phase is exact: for every (E_des, mu) a *reference* run without pushes is
simulated first; its first touchdown at or after ``after`` seconds starts the pushed step, and
since the simulation is deterministic every pushed run is identical to the reference up to the
onset ``t_on = t_k + phase (t_k+1 - t_k)``.

Each cell records whether the robot survived (and the fall cause), the peak stance friction ratio
|Fx|/Fz after the onset (touchdown transients excluded), the largest stance-foot slip after the
onset [m], and the number of steps after the push until the per-step energy is back within
``tol`` of the planner's target max(E_des, e_floor) and stays there. The theoretical bound
(:mod:`.plots`): the LIP's orbit energy just after the push against E_max of eq (12).

No work is repeated (:mod:`.tasks`): cells that differ only in their push continue one saved
state paused just before it (bit-identical logs), and a cell ends once decided: it fell, or
``EARLY_STOP_STEPS`` stances after the push are each inside every target (``--no-early-stop``
simulates every cell ``--post`` seconds; its measures then cover that whole window).

The package, by job:

============  ===================================================================
``grid``      ``--grid`` parsing and the cells it spans
``tasks``     the worker tasks: a reference run, one cell
``run``       the sweep: plan, references, cells on an executor, the resumable CSV
``table``     the CSV's columns
``plots``     the heat maps and the LIP bound
``physical``  the physical bound of a ``lipwalk basin`` CSV: drawn, and the cells inside it
``cli``       ``lipwalk sweep``
============  ===================================================================

Execution goes through :mod:`lipwalk_drake.analysis.executor` (local processes, this process,
or a Dask cluster); the per-run measures are :mod:`lipwalk_drake.analysis.measures`'.
"""

from lipwalk_drake.analysis.executor import SerialExecutor, make_executor, run_tasks
from lipwalk_drake.analysis.measures import (
    energy_target,
    lip_series,
    measure,
    recovery_steps,
    step_energies,
)
from lipwalk_drake.analysis.sweep.cli import add_subparser, main
from lipwalk_drake.analysis.sweep.grid import GRID_KEYS, direction_angle, parse_grid
from lipwalk_drake.analysis.sweep.physical import physical_bound, physical_summary, read_basin
from lipwalk_drake.analysis.sweep.plots import bound_magnitude, plot_sweep
from lipwalk_drake.analysis.sweep.run import SweepResult, run_sweep
from lipwalk_drake.analysis.sweep.table import COLUMNS, KEY_COLUMNS, RESULT_COLUMNS
from lipwalk_drake.analysis.sweep.tasks import cell_task, reference_task
from lipwalk_drake.analysis.table import append_csv, read_table, row_key, write_csv
from lipwalk_drake.progress import Progress

__all__ = [
    "COLUMNS",
    "GRID_KEYS",
    "KEY_COLUMNS",
    "RESULT_COLUMNS",
    "Progress",
    "SerialExecutor",
    "SweepResult",
    "add_subparser",
    "append_csv",
    "bound_magnitude",
    "cell_task",
    "direction_angle",
    "energy_target",
    "lip_series",
    "main",
    "make_executor",
    "measure",
    "parse_grid",
    "physical_bound",
    "physical_summary",
    "plot_sweep",
    "read_basin",
    "read_table",
    "recovery_steps",
    "reference_task",
    "row_key",
    "run_sweep",
    "run_tasks",
    "step_energies",
    "write_csv",
]
