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
``tol`` of the planner's target max(E_des, e_floor) and stays there. The theoretical bound: a
horizontal impulse J = F_x d changes the whole-body COM velocity by dv = J / m, so the LIP's
orbit energy becomes E_push = E_pre + xdot dv + dv^2 / 2 (eq 3, instantaneous push). A forward
push is within the bound while E_push <= E_max of eq (12); a backward one while the divergent
component x + Tc (xdot + dv) stays positive (otherwise the LIP point can never reach the step
trigger and falls back).

Execution goes through any :class:`concurrent.futures.Executor`: a local process pool (``spawn``)
by default, in-process for ``workers=0``, or a Dask ``distributed`` cluster (``--scheduler``).
Workers receive the scenario as YAML text and return plain dicts of floats and strings; no Drake
object crosses a process boundary. Results go to a CSV that is appended to as cells finish and
rewritten in grid order at the end; cells already in it are skipped on the next run. Reference
runs are cached next to it (``<out>.refs.json``).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import contextlib
import csv
import hashlib
import io
import itertools
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np

from lipwalk_drake import lip, metrics, model

__all__ = [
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
    "energy_target",
    "lip_series",
    "main",
    "make_executor",
    "measure",
    "parse_grid",
    "plot_sweep",
    "read_table",
    "recovery_steps",
    "reference_task",
    "row_key",
    "run_sweep",
    "run_tasks",
    "step_energies",
    "write_csv",
]

#: Stance normal force [N] above which a foot counts as loaded (as in metrics.friction_ratio).
FZ_LOADED = 20.0
#: Touchdown transient [s] left out of per-step energies and friction ratios.
TOUCHDOWN_WINDOW = 0.03
#: Grid dimensions: name -> (scenario meaning, unit).
GRID_KEYS: dict[str, str] = {
    "magnitude": "push force magnitude [N]",
    "phase": "onset as a phase of the pushed step [0, 1)",
    "direction": "forward | backward | up | down | angle from +x towards +z [deg]",
    "duration": "push duration [s]",
    "mu": "contact.mu [-]",
    "e_des": "planner.e_des [J/kg]",
}
_DIRECTIONS = {"forward": 0.0, "backward": 180.0, "up": 90.0, "down": -90.0}
#: Columns that identify a cell (the resume key), in order.
KEY_COLUMNS = ("scenario", "base", "e_des", "mu", "duration", "direction", "magnitude", "phase")
#: Result columns, in order (units in :func:`cell_task`).
RESULT_COLUMNS = (
    "onset",
    "impulse_x",
    "survived",
    "fall_cause",
    "fall_time",
    "peak_friction_ratio",
    "max_slip",
    "recovery_steps",
    "steps_after",
    "e_target",
    "e_pre",
    "e_push",
    "e_max",
    "within_bound",
    "note",
)
COLUMNS = KEY_COLUMNS + RESULT_COLUMNS


# --- execution -----------------------------------------------------------------------------------


class SerialExecutor(cf.Executor):
    """Runs each task at submit time in this process (``workers=0``; debugging and tests)."""

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:  # noqa: D102
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 - delivered through the future
            fut.set_exception(err)
        return fut


@contextlib.contextmanager
def make_executor(
    workers: int | None = None, scheduler: str | None = None
) -> Iterator[cf.Executor]:
    """The executor a command runs on.

    Args:
        workers: local worker processes (``spawn`` context, so no Drake state is forked);
            0 runs in this process; None uses ``os.cpu_count()``.
        scheduler: a Dask scheduler address (``tcp://host:port``); the tasks then run on that
            cluster's workers, which must have ``lipwalk_drake`` installed.
    """
    if scheduler:
        from distributed import Client

        client = Client(scheduler)
        try:
            yield client.get_executor(pure=False)
        finally:
            client.close()
        return
    n = (os.cpu_count() or 1) if workers is None else workers
    if n <= 0:
        yield SerialExecutor()
        return
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        yield pool


class Progress:
    """A one-line progress bar on stderr: done/total, elapsed and remaining wall time."""

    def __init__(self, total: int, label: str = "runs", enabled: bool = True) -> None:
        self.total = total
        self.done = 0
        self.label = label
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self._tty = sys.stderr.isatty()
        self._last_pct = -1

    def add_total(self, n: int) -> None:
        """Announce ``n`` more tasks."""
        self.total += n
        self.draw()

    def advance(self, n: int = 1) -> None:
        """Mark ``n`` tasks finished."""
        self.done += n
        self.draw()

    def draw(self) -> None:
        if not self.enabled:
            return
        frac = self.done / self.total if self.total else 1.0
        wall = time.perf_counter() - self.t0
        eta = wall * (1.0 - frac) / frac if frac > 0 else math.nan
        n = int(30 * frac)
        line = (
            f"[{'#' * n}{'.' * (30 - n)}] {self.done}/{self.total} {self.label}, "
            f"{wall:6.1f} s wall, ~{eta:6.1f} s left"
        )
        if self._tty:
            sys.stderr.write("\r" + line)
        else:  # a log file: one line per 10 %
            pct = int(10 * frac)
            if pct == self._last_pct:
                return
            self._last_pct = pct
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self._tty:
            sys.stderr.write("\n")
            sys.stderr.flush()


def run_tasks(
    executor: cf.Executor,
    fn: Callable[[dict], dict],
    tasks: Sequence[dict],
    progress: Progress | None = None,
    on_result: Callable[[int, dict], None] | None = None,
) -> list[dict]:
    """Run ``fn(task)`` for every task on ``executor``; results in task order.

    ``on_result(index, result)`` is called in this process as each one finishes.
    """
    futures = {executor.submit(fn, task): i for i, task in enumerate(tasks)}
    results: list[dict | None] = [None] * len(tasks)
    for fut in cf.as_completed(futures):
        i = futures[fut]
        results[i] = fut.result()
        if on_result is not None:
            on_result(i, results[i])
        if progress is not None:
            progress.advance()
    return results  # type: ignore[return-value]


# --- measures of one run (plain arrays in, plain values out) -------------------------------------


def energy_target(scenario) -> float:
    """The energy the planner tracks [J/kg]: max(planner.e_des, the gait's e_floor)."""
    try:
        from lipwalk_drake.gait import resolve

        floor = float(getattr(resolve(scenario), "e_floor", 0.0))
    except Exception:  # noqa: BLE001 - the controller's modules are optional here
        floor = 0.0
    return max(float(scenario.planner.e_des), floor)


def lip_geometry(scenario) -> tuple[str, float, float]:
    """(LIP point "hip" | "com", step trigger X [m], LIP height z0 [m]) of the planner."""
    pl = scenario.planner
    try:
        from lipwalk_drake.gait import resolve

        g = resolve(scenario)
        return str(g.lip_point), float(g.X), float(g.z0)
    except Exception:  # noqa: BLE001
        return "hip", lip.step_trigger(scenario.contact.mu, pl.height, pl.trigger_ratio), pl.height


def lip_series(arrays: dict[str, np.ndarray], lip_point: str) -> tuple[np.ndarray, np.ndarray]:
    """LIP point position relative to the stance foot [m] and its velocity [m/s] per sample.

    ``lip_point`` "hip": the hip (velocity v_x of the base); "com": the whole-body COM (velocity
    by central differences of its logged x).
    """
    t = arrays["t"]
    if lip_point == "com":
        px = arrays["com_xy"][:, 0]
        vx = metrics.finite_difference(t, px) if len(t) >= 3 else np.zeros_like(px)
    else:
        px = arrays["hip_xy"][:, 0]
        vx = arrays["v"][:, model.Q_X]
    return px - arrays["stance_foot_x"], vx


def step_energies(arrays: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per complete stance: (start time [s], end time [s], mean energy [J/kg]).

    The energy is the planner's own orbit energy (``planner_energy``) when logged, else the hip
    orbit energy, averaged over the stance without its first 30 ms. The last stance (cut by the
    end of the run or a fall) is not complete and is left out.
    """
    t = arrays["t"]
    stance = arrays["stance"]
    segs = metrics.step_segments(stance)[:-1]
    energy = np.asarray(arrays["planner_energy"], dtype=float)
    if not np.any(np.isfinite(energy)):
        energy = np.asarray(arrays["orbit_energy"], dtype=float)
    energy = energy.copy()
    energy[metrics.touchdown_mask(t, stance, TOUCHDOWN_WINDOW)] = np.nan
    means = metrics.per_step_mean(energy, segs)
    starts = np.array([t[a] for a, _ in segs], dtype=float)
    ends = np.array([t[b] for _, b in segs], dtype=float)
    return starts, ends, means


def recovery_steps(
    starts: np.ndarray,
    energies: np.ndarray,
    t_end_push: float,
    target: float,
    tol: float,
    hold: int = 2,
) -> float:
    """Steps after a push until the per-step energy is back within ``tol`` of ``target``.

    Counts the complete stances that begin after ``t_end_push`` [s]; returns the number of them
    before the first one from which every later one is within ``tol`` [J/kg] (0: the first stance
    after the push already is). NaN when fewer than ``hold`` stances at the end are within tol
    (not recovered within the run).
    """
    e = np.asarray(energies, dtype=float)[np.asarray(starts) >= t_end_push]
    ok = np.isfinite(e) & (np.abs(e - target) <= tol)
    k = len(ok)
    while k > 0 and ok[k - 1]:
        k -= 1
    if len(ok) - k < hold:
        return math.nan
    return float(k)


def measure(arrays: dict[str, np.ndarray], t_from: float = 0.0) -> dict[str, float]:
    """Contact measures from ``t_from`` [s] on.

    peak_friction_ratio: largest stance |Fx|/Fz while loaded (Fz > 20 N), the first 30 ms after
    each touchdown excluded (eq 7); max_slip: largest sliding [m] of the loaded stance foot's
    material point within one stance (rolling excluded), over the stances that end after
    ``t_from`` (lipwalk_drake.metrics).
    """
    t = arrays["t"]
    if len(t) == 0:
        return {"peak_friction_ratio": math.nan, "max_slip": math.nan}
    ratio = metrics.consistency_ratio(arrays, TOUCHDOWN_WINDOW, FZ_LOADED)
    ratio[t < t_from] = np.nan
    slip = metrics.stance_slips(arrays, model.FOOT_RADIUS, FZ_LOADED, t_from)
    return {"peak_friction_ratio": _nanmax(ratio), "max_slip": _nanmax(slip)}


def _nanmax(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.max()) if x.size else math.nan


# --- worker tasks (plain dict in, plain dict out) ------------------------------------------------


def reference_task(task: dict) -> dict:
    """Simulate an unpushed reference and find the pushed step.

    task: ``yaml`` (scenario text, pushes removed), ``after`` [s]. Returns ``ok``, ``cause``,
    ``t0``/``t1`` (the touchdowns that bound the pushed step) [s], and on 100 phases in [0, 1)
    of that step the LIP state ``x`` [m], ``xdot`` [m/s] and its orbit energy ``e`` [J/kg].
    """
    from lipwalk_drake.scenario import load_scenario_text
    from lipwalk_drake.simulate import run

    scenario = load_scenario_text(task["yaml"])
    r = run(scenario, progress=False)
    a = r.arrays
    touchdowns = [s["t"] for s in r.steps if s["t"] >= task["after"] - 1e-9]
    out: dict = {"ok": False, "cause": r.fall_cause or "", "t0": math.nan, "t1": math.nan}
    if len(touchdowns) < 2 or (r.fell and r.fall_time is not None and r.fall_time < touchdowns[1]):
        out["cause"] = f"no step after {task['after']} s" + (
            f" (reference fell: {r.fall_cause})" if r.fell else ""
        )
        return out
    t0, t1 = touchdowns[0], touchdowns[1]
    lip_point, X, z0 = lip_geometry(scenario)
    x, xd = lip_series(a, lip_point)
    phases = np.linspace(0.0, 1.0, 101)[:-1]
    idx = np.clip(np.searchsorted(a["t"], t0 + phases * (t1 - t0) - 1e-9), 0, len(a["t"]) - 1)
    out.update(
        ok=True,
        cause="",
        t0=float(t0),
        t1=float(t1),
        z0=z0,
        X=X,
        e_max=lip.e_max(X, scenario.planner.t_min, z0),
        phases=phases.tolist(),
        x=x[idx].astype(float).tolist(),
        xdot=xd[idx].astype(float).tolist(),
        e=[lip.orbit_energy(float(xi), float(vi), z0) for xi, vi in zip(x[idx], xd[idx])],
    )
    return out


def cell_task(task: dict) -> dict:
    """Simulate one pushed cell and measure it.

    task: ``yaml`` (the scenario with its single push), ``onset`` and ``push_duration`` [s],
    ``tol`` [J/kg]. Returns the :data:`RESULT_COLUMNS` (except the bookkeeping ones): survived
    (1/0), fall_cause, fall_time [s], peak_friction_ratio [-], max_slip [m], recovery_steps,
    steps_after (touchdowns after the onset), e_target, e_pre, e_push, e_max [J/kg],
    within_bound (1/0), impulse_x [N s].
    """
    from lipwalk_drake.scenario import load_scenario_text
    from lipwalk_drake.simulate import run

    scenario = load_scenario_text(task["yaml"])
    r = run(scenario, progress=False)
    a = r.arrays
    onset = float(task["onset"])
    t_end = onset + float(task["push_duration"])
    push = scenario.pushes[0]
    impulse = push.force_x * push.duration
    lip_point, X, z0 = lip_geometry(scenario)
    target = energy_target(scenario)
    e_max = lip.e_max(X, scenario.planner.t_min, z0)
    x, xd = lip_series(a, lip_point)
    k = min(int(np.searchsorted(a["t"], onset - 1e-9)), len(a["t"]) - 1)
    dv = impulse / model.TOTAL_MASS
    e_pre = lip.orbit_energy(float(x[k]), float(xd[k]), z0)
    e_push = lip.orbit_energy(float(x[k]), float(xd[k] + dv), z0)
    xi = float(x[k]) + lip.time_constant(z0) * float(xd[k] + dv)
    within = e_push <= e_max and xi > 0.0
    starts, _, energies = step_energies(a)
    rec = math.nan if r.fell else recovery_steps(starts, energies, t_end, target, task["tol"])
    m = measure(a, onset)
    return {
        "impulse_x": float(impulse),
        "survived": 0 if r.fell else 1,
        "fall_cause": r.fall_cause or "",
        "fall_time": math.nan if r.fall_time is None else float(r.fall_time),
        "peak_friction_ratio": m["peak_friction_ratio"],
        "max_slip": m["max_slip"],
        "recovery_steps": rec,
        "steps_after": int(sum(1 for s in r.steps if s["t"] >= onset)),
        "e_target": float(target),
        "e_pre": float(e_pre),
        "e_push": float(e_push),
        "e_max": float(e_max),
        "within_bound": int(within),
    }


# --- grid ----------------------------------------------------------------------------------------


def _canon_number(value: float) -> str:
    return f"{float(value):.10g}"


def _canon_direction(text: str) -> str:
    t = str(text).strip().lower()
    if t in _DIRECTIONS:
        return t
    try:
        return _canon_number(float(t))
    except ValueError:
        raise ValueError(
            f"--grid direction: {text!r} is not forward/backward/up/down or an angle [deg]"
        ) from None


def direction_angle(direction: str) -> float:
    """The push direction's angle from +x towards +z [rad]."""
    if direction in _DIRECTIONS:
        return math.radians(_DIRECTIONS[direction])
    return math.radians(float(direction))


def parse_grid(specs: Iterable[str]) -> dict[str, list[str]]:
    """Parse ``name=v1,v2,...`` or ``name=start:stop:n`` (n values, ends included) specs.

    Returns canonical value strings per grid key (numbers as ``%.10g``), in the order given.

    Raises:
        ValueError: unknown name, empty list, non-numeric value, phase outside [0, 1).
    """
    grid: dict[str, list[str]] = {}
    for spec in specs:
        if "=" not in spec:
            raise ValueError(f"--grid {spec!r}: expected name=v1,v2,... or name=start:stop:n")
        name, _, text = spec.partition("=")
        name = name.strip().replace("-", "_")
        if name not in GRID_KEYS:
            raise ValueError(f"--grid {name!r}: unknown; one of {', '.join(GRID_KEYS)}")
        text = text.strip()
        if name == "direction":
            values = [_canon_direction(v) for v in text.split(",") if v.strip()]
        elif text.count(":") == 2 and "," not in text:
            a, b, n = text.split(":")
            try:
                nums = np.linspace(float(a), float(b), int(n))
            except ValueError:
                raise ValueError(f"--grid {spec!r}: start:stop:n needs numbers") from None
            values = [_canon_number(v) for v in nums]
        else:
            try:
                values = [_canon_number(float(v)) for v in text.split(",") if v.strip()]
            except ValueError:
                raise ValueError(f"--grid {spec!r}: values must be numbers") from None
        if not values:
            raise ValueError(f"--grid {spec!r}: no values")
        if name == "phase" and any(not 0.0 <= float(v) < 1.0 for v in values):
            raise ValueError(f"--grid {spec!r}: a phase must be in [0, 1)")
        if name in ("magnitude", "duration") and any(float(v) < 0 for v in values):
            raise ValueError(f"--grid {spec!r}: values must be >= 0")
        grid[name] = list(dict.fromkeys(values))
    return grid


# --- the table -----------------------------------------------------------------------------------


def _fmt(value: object) -> str:
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    return str(value)


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a sweep CSV as dicts of strings ([] when the file does not exist)."""
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def write_csv(path: Path, rows: Sequence[dict], columns: Sequence[str] = COLUMNS) -> None:
    """Write ``rows`` (missing columns empty, floats as repr, NaN as ``nan``) atomically."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({c: _fmt(row.get(c, "")) for c in columns})
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(buf.getvalue())
    os.replace(tmp, path)


def append_csv(path: Path, row: dict, columns: Sequence[str] = COLUMNS) -> None:
    """Append one row (writing the header first into a new or empty file) and flush."""
    new = not path.is_file() or path.stat().st_size == 0
    with path.open("a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), lineterminator="\n")
        if new:
            w.writeheader()
        w.writerow({c: _fmt(row.get(c, "")) for c in columns})
        f.flush()


def row_key(row: dict, columns: Sequence[str] = KEY_COLUMNS) -> tuple[str, ...]:
    """The resume key of a row: its key columns as canonical strings."""
    return tuple(_fmt(row[c]) for c in columns)


# --- the sweep -----------------------------------------------------------------------------------


class SweepResult:
    """What :func:`run_sweep` returns: the rows in grid order, how many cells ran and were
    skipped, the reference runs, and the tasks that raised (not written, so a rerun retries
    them)."""

    def __init__(
        self, rows: list[dict], path: Path, ran: int, skipped: int, refs: dict, errors: list[str]
    ) -> None:
        self.rows = rows
        self.path = path
        self.ran = ran
        self.skipped = skipped
        self.refs = refs
        self.errors = errors


def run_sweep(
    scenario,
    grid: dict[str, list[str]],
    out: str | Path,
    *,
    executor: cf.Executor | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    after: float = 2.0,
    post: float = 3.0,
    tol: float = 0.05,
    ref_span: float = 3.0,
    progress: bool = True,
) -> SweepResult:
    """Run every cell of ``grid`` on ``scenario`` not yet in the CSV ``out``; return all rows.

    Args:
        scenario: the base :class:`~lipwalk_drake.scenario.Scenario` (its pushes are replaced).
        grid: from :func:`parse_grid`; missing keys take the scenario's value (magnitude 100 N,
            phase 0.5, forward, the scenario's first push duration or 0.1 s).
        out: the CSV file (created, appended to, then rewritten in grid order).
        executor: run on this executor; otherwise one from :func:`make_executor`.
        after: the pushed step is the first one that starts at or after this time [s].
        post: simulated time after the onset [s].
        tol: energy tolerance of ``recovery_steps`` [J/kg].
        ref_span: simulated time of the reference runs after ``after`` [s] (must hold the
            pushed step and the next touchdown).

    Raises:
        ScenarioError: a cell's scenario is invalid (checked before anything runs).
    """
    from lipwalk_drake.scenario import apply_overrides, dump_scenario, validate

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    base = apply_overrides(scenario, ["output.meshcat=false", "pushes=[]"])
    base_text = dump_scenario(base)
    base_id = hashlib.sha1(
        f"{base_text}|{after!r}|{post!r}|{tol!r}|{ref_span!r}".encode()
    ).hexdigest()[:10]
    default_duration = scenario.pushes[0].duration if scenario.pushes else 0.1
    axes = {
        "e_des": grid.get("e_des", [_canon_number(base.planner.e_des)]),
        "mu": grid.get("mu", [_canon_number(base.contact.mu)]),
        "duration": grid.get("duration", [_canon_number(default_duration)]),
        "direction": grid.get("direction", ["forward"]),
        "magnitude": grid.get("magnitude", ["100"]),
        "phase": grid.get("phase", ["0.5"]),
    }
    cells = [
        dict(zip(axes, combo), scenario=base.name, base=base_id)
        for combo in itertools.product(*axes.values())
    ]
    order = {row_key(c): i for i, c in enumerate(cells)}
    existing = read_table(out)
    done = {row_key(r) for r in existing}
    todo = [c for c in cells if row_key(c) not in done]

    # Reference scenarios, one per (e_des, mu); validated here, before anything runs.
    ref_keys = sorted(
        {(c["e_des"], c["mu"]) for c in cells},
        key=lambda k: (axes["e_des"].index(k[0]), axes["mu"].index(k[1])),
    )
    ref_scen = {}
    for e, m in ref_keys:
        s = apply_overrides(base, [f"planner.e_des={e}", f"contact.mu={m}"])
        s.duration = after + ref_span
        validate(s)
        ref_scen[(e, m)] = s
    refs_path = out.with_name(out.name + ".refs.json")
    refs: dict = json.loads(refs_path.read_text()) if refs_path.is_file() else {}

    def ref_id(k: tuple[str, str]) -> str:
        return f"{base_id}|e_des={k[0]}|mu={k[1]}"

    needed = {(c["e_des"], c["mu"]) for c in todo}
    ref_todo = [k for k in ref_keys if k in needed and ref_id(k) not in refs]
    bar = Progress(len(ref_todo) + len(todo), "runs", progress)
    bar.draw()
    new_rows: list[dict] = []
    errors: list[str] = []

    def cell_payload(c: dict, ref: dict) -> dict:
        s = ref_scen[(c["e_des"], c["mu"])]
        onset = ref["t0"] + float(c["phase"]) * (ref["t1"] - ref["t0"])
        ang = direction_angle(c["direction"])
        mag = float(c["magnitude"])
        fx, fz = mag * math.cos(ang), mag * math.sin(ang)
        fx = 0.0 if abs(fx) < 1e-9 * max(mag, 1.0) else fx
        fz = 0.0 if abs(fz) < 1e-9 * max(mag, 1.0) else fz
        dur = float(c["duration"])
        cs = apply_overrides(
            s,
            [
                f"pushes=[{{force_x: {fx!r}, force_z: {fz!r}, start: {onset!r}, "
                f"duration: {dur!r}}}]",
                f"duration={onset + post!r}",
            ],
        )
        validate(cs)
        return {"yaml": dump_scenario(cs), "onset": onset, "push_duration": dur, "tol": tol}

    def finish_cell(c: dict, onset: float, result: dict) -> None:
        row = {**c, **result, "onset": onset}
        row.setdefault("note", "")
        new_rows.append(row)
        append_csv(out, row)

    def failed_cell(c: dict, ref: dict) -> None:
        finish_cell(
            c,
            math.nan,
            {k: math.nan for k in RESULT_COLUMNS if k not in ("note",)}
            | {"survived": "", "fall_cause": "", "note": f"reference: {ref['cause']}"},
        )

    ex_ctx = (
        contextlib.nullcontext(executor)
        if executor is not None
        else make_executor(workers, scheduler)
    )
    with ex_ctx as ex:
        pending: dict[cf.Future, tuple] = {}
        for k in ref_todo:
            payload = {"yaml": dump_scenario(ref_scen[k]), "after": after}
            pending[ex.submit(reference_task, payload)] = ("ref", k)

        def submit_cells(k: tuple[str, str]) -> None:
            ref = refs[ref_id(k)]
            for c in todo:
                if (c["e_des"], c["mu"]) != k:
                    continue
                if not ref["ok"]:
                    failed_cell(c, ref)
                    bar.advance()
                    continue
                p = cell_payload(c, ref)
                pending[ex.submit(cell_task, p)] = ("cell", c, p["onset"])

        for k in ref_keys:
            if k in needed and ref_id(k) in refs:
                submit_cells(k)
        while pending:
            finished, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                info = pending.pop(fut)
                bar.advance()
                try:
                    result = fut.result()
                except Exception as err:  # noqa: BLE001 - reported, not written: retried
                    errors.append(f"{info[1]}: {type(err).__name__}: {err}")
                    if info[0] == "ref":
                        for c in todo:
                            if (c["e_des"], c["mu"]) == info[1]:
                                bar.advance()
                    continue
                if info[0] == "ref":
                    refs[ref_id(info[1])] = result
                    tmp = refs_path.with_name(f".{refs_path.name}.tmp")
                    tmp.write_text(json.dumps(refs, indent=1, sort_keys=True))
                    os.replace(tmp, refs_path)
                    submit_cells(info[1])
                else:
                    finish_cell(info[1], info[2], result)
    bar.close()

    rows = existing + [{c: _fmt(r.get(c, "")) for c in COLUMNS} for r in new_rows]
    rows.sort(key=lambda r: order.get(row_key(r), len(order)))
    write_csv(out, rows)
    return SweepResult(read_table(out), out, len(new_rows), len(cells) - len(todo), refs, errors)


# --- the theoretical bound and the heat maps -----------------------------------------------------


def bound_magnitude(
    ref: dict, direction: str, duration: float, e_max: float, z0: float
) -> tuple[np.ndarray, np.ndarray]:
    """The push magnitude [N] at the theoretical bound per phase of the pushed step.

    Forward component: the magnitude whose impulse raises the LIP orbit energy from the
    reference's to ``e_max``; backward component: the magnitude that brings the divergent
    component x + Tc xdot to zero. Returns (phases, magnitudes); NaN where the direction has no
    horizontal component or no bound.
    """
    ph = np.asarray(ref["phases"], dtype=float)
    x = np.asarray(ref["x"], dtype=float)
    xd = np.asarray(ref["xdot"], dtype=float)
    e = np.asarray(ref["e"], dtype=float)
    c = math.cos(direction_angle(direction))
    if abs(c) < 1e-9 or duration <= 0:
        return ph, np.full_like(ph, np.nan)
    if c > 0:
        disc = xd * xd + 2.0 * (e_max - e)
        dv = np.where(disc >= 0, -xd + np.sqrt(np.maximum(disc, 0.0)), np.nan)
    else:
        dv = x / lip.time_constant(z0) + xd
        dv = np.where(dv > 0, dv, np.nan)
    return ph, dv * model.TOTAL_MASS / (duration * abs(c))


def _edges(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5 * max(abs(v[0]), 1e-3), v[0] + 0.5 * max(abs(v[0]), 1e-3)])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate(([v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]))


def plot_sweep(rows: Sequence[dict], refs: dict, out_prefix: str | Path) -> list[Path]:
    """One PNG heat map per E_des: magnitude x phase per (direction, duration, mu), the bound
    drawn over it. Colour: steps until the energy is back (fell: red, no recovery: grey).

    Returns the written files ``<out_prefix>_edes<E>.png``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    written: list[Path] = []
    out_prefix = Path(out_prefix)
    by_e: dict[str, list[dict]] = {}
    for r in rows:
        by_e.setdefault(r["e_des"], []).append(r)
    for e_des, er in by_e.items():
        panels = list(dict.fromkeys((r["direction"], r["duration"], r["mu"]) for r in er))
        fig, axs = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 4.2), squeeze=False)
        for ax, (direction, duration, mu) in zip(axs[0], panels):
            pr = [
                r
                for r in er
                if (r["direction"], r["duration"], r["mu"]) == (direction, duration, mu)
            ]
            phases = np.array(sorted({float(r["phase"]) for r in pr}))
            mags = np.array(sorted({float(r["magnitude"]) for r in pr}))
            z = np.full((len(mags), len(phases)), np.nan)
            for r in pr:
                i = int(np.searchsorted(mags, float(r["magnitude"])))
                j = int(np.searchsorted(phases, float(r["phase"])))
                if r["survived"] == "0":
                    z[i, j] = -2.0
                elif r["survived"] == "1":
                    rec = float(r["recovery_steps"])
                    z[i, j] = -1.0 if math.isnan(rec) else min(rec, 5.0)
            cmap = ListedColormap(
                [
                    "#d62728",
                    "#9e9e9e",
                    "#1a9850",
                    "#66bd63",
                    "#a6d96a",
                    "#d9ef8b",
                    "#fee08b",
                    "#fdae61",
                ]
            )
            ax.pcolormesh(_edges(phases), _edges(mags), z, cmap=cmap, vmin=-2.5, vmax=5.5)
            for r in pr:
                label = (
                    "F"
                    if r["survived"] == "0"
                    else "?"
                    if r["survived"] == ""
                    else (
                        "-"
                        if r["recovery_steps"] == "nan"
                        else str(int(float(r["recovery_steps"])))
                    )
                )
                ax.text(
                    float(r["phase"]),
                    float(r["magnitude"]),
                    label,
                    ha="center",
                    va="center",
                    fontsize=8,
                )
            base = pr[0]["base"]
            ref = refs.get(f"{base}|e_des={e_des}|mu={mu}")
            if ref and ref.get("ok"):
                ph, fb = bound_magnitude(ref, direction, float(duration), ref["e_max"], ref["z0"])
                ax.plot(ph, fb, "k--", lw=1.5, label="LIP bound")
                ax.set_ylim(_edges(mags)[0], _edges(mags)[-1])
                ax.legend(loc="upper right", fontsize=8)
            ax.set_xlabel("push onset, phase of the step [-]")
            ax.set_ylabel("push magnitude [N]")
            ax.set_title(f"{direction}, {float(duration):g} s, mu {float(mu):g}", fontsize=10)
        fig.suptitle(
            f"push recovery, E_des = {float(e_des):g} J/kg "
            "(digits: steps until |E - E_target| <= tol; F fell; - not recovered)",
            fontsize=10,
        )
        fig.tight_layout()
        path = out_prefix.with_name(f"{out_prefix.name}_edes{float(e_des):g}.png")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


# --- command line --------------------------------------------------------------------------------


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """``--workers`` and ``--scheduler`` (shared by sweep, limit-cycle and study)."""
    from lipwalk_drake.scenario import add_override_argument

    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: CPU count; 0: in this process)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed scheduler instead of local processes",
    )
    add_override_argument(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_subparser(subparsers) -> argparse.ArgumentParser:
    """Add ``lipwalk sweep`` to a ``subparsers`` object; the command calls :func:`main`."""
    p = subparsers.add_parser(
        "sweep",
        help="push-recovery map over push magnitude x onset phase x direction",
        description=__doc__.splitlines()[0],
    )
    p.add_argument("scenario", help="scenario YAML or a name in diagrams/")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=V1,V2|A:B:N",
        help=f"a grid axis, one of {', '.join(GRID_KEYS)} (repeatable)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="result CSV (default out/sweep_<scenario>.csv); resumed if present",
    )
    p.add_argument(
        "--after",
        type=float,
        default=2.0,
        help="push the first step starting at or after this time [s] (default 2)",
    )
    p.add_argument(
        "--post",
        type=float,
        default=3.0,
        help="simulated time after the push onset [s] (default 3)",
    )
    p.add_argument("--tol", type=float, default=0.05, help="energy tolerance [J/kg]")
    p.add_argument(
        "--ref-span",
        type=float,
        default=3.0,
        help="simulated time of each unpushed reference after --after [s] (default 3)",
    )
    p.add_argument("--no-plot", action="store_true", help="skip the heat maps")
    add_executor_arguments(p)
    p.set_defaults(func=main)
    return p


def main(args: argparse.Namespace) -> int:
    """``lipwalk sweep``: 0 done, 1 a task raised (rerun to retry it), 2 bad input."""
    from lipwalk_drake.scenario import ScenarioError, load_scenario

    try:
        grid = parse_grid(args.grid)
        scenario = load_scenario(args.scenario, list(args.overrides))
    except (ValueError, ScenarioError) as err:
        print(f"lipwalk sweep: {err}", file=sys.stderr)
        return 2
    out = args.out if args.out is not None else Path("out") / f"sweep_{scenario.name}.csv"
    try:
        result = run_sweep(
            scenario,
            grid,
            out,
            workers=args.workers,
            scheduler=args.scheduler,
            after=args.after,
            post=args.post,
            tol=args.tol,
            ref_span=args.ref_span,
            progress=not args.quiet,
        )
    except (ValueError, ScenarioError) as err:
        print(f"lipwalk sweep: {err}", file=sys.stderr)
        return 2
    for e in result.errors:
        print(f"lipwalk sweep: a task failed (rerun to retry): {e}", file=sys.stderr)
    n_ok = sum(1 for r in result.rows if r["survived"] == "1")
    print(
        f"{out}: {len(result.rows)} cells ({result.ran} run, {result.skipped} already there), "
        f"{n_ok} survived"
    )
    if not args.no_plot:
        for path in plot_sweep(result.rows, result.refs, out.with_suffix("")):
            print(f"  heat map: {path}")
    return 1 if result.errors else 0
