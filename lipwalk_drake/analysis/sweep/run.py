"""The sweep itself: plan the cells, run the references and the cells on an executor, keep the
CSV (appended to as cells finish, rewritten in grid order at the end; cells already in it are
skipped) and the reference cache beside it (``<out>.refs.json``).

The phase is exact: for every (E_des, mu) a *reference* run without pushes is simulated first;
its first touchdown at or after ``after`` seconds starts the pushed step, and since the
simulation is deterministic every pushed run is identical to the reference up to the onset
``t_on = t_k + phase (t_k+1 - t_k)``. Cells are submitted in order of their onset, so that each
worker's saved states before the pushes (:mod:`.tasks`) are continued forward, never redone.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses as dc
import hashlib
import json
import math
import os
from pathlib import Path

from lipwalk_drake.analysis.executor import executor_for
from lipwalk_drake.analysis.sweep.grid import direction_angle, grid_cells
from lipwalk_drake.analysis.sweep.table import COLUMNS, KEY_COLUMNS, RESULT_COLUMNS
from lipwalk_drake.analysis.sweep.tasks import (
    EARLY_STOP_STEPS,
    cell_task,
    reference_task,
    warm_task,
)
from lipwalk_drake.analysis.table import append_csv, fmt, read_table, row_key, write_csv
from lipwalk_drake.progress import Progress

__all__ = ["SweepPlan", "SweepResult", "plan_sweep", "run_sweep"]

RefKey = tuple[str, str]  # (e_des, mu) as canonical text


@dc.dataclass
class SweepResult:
    """What :func:`run_sweep` returns: the rows in grid order, how many cells ran and were
    skipped, the reference runs, and the tasks that raised (not written, so a rerun retries
    them)."""

    rows: list[dict]
    path: Path
    ran: int
    skipped: int
    refs: dict
    errors: list[str]


@dc.dataclass
class SweepPlan:
    """Every cell of a sweep and the reference scenario of each (E_des, mu), validated."""

    base_id: str  # hash of the base scenario and the sweep's settings (the ``base`` column)
    cells: list[dict[str, str]]  # key columns, grid order
    ref_keys: list[RefKey]  # (e_des, mu) in grid order
    ref_scenarios: dict  # RefKey -> Scenario (no push, duration after + ref_span)
    after: float
    post: float
    tol: float
    early_stop: int = EARLY_STOP_STEPS  # stances inside the targets that decide a cell; 0: off
    share_prefix: bool = True

    def ref_id(self, key: RefKey) -> str:
        """The reference's key in ``<out>.refs.json``."""
        return f"{self.base_id}|e_des={key[0]}|mu={key[1]}"

    def reference_payload(self, key: RefKey) -> dict:
        from lipwalk_drake.scenario import dump_scenario

        return {"yaml": dump_scenario(self.ref_scenarios[key]), "after": self.after}

    def cell_payload(self, cell: dict, ref: dict) -> dict:
        """The task of one cell: its scenario (the reference's, with the cell's push, until
        ``post`` seconds after the onset) as YAML, the onset [s], the push's duration [s]."""
        from lipwalk_drake.scenario import apply_overrides, dump_scenario, validate

        s = self.ref_scenarios[(cell["e_des"], cell["mu"])]
        onset = ref["t0"] + float(cell["phase"]) * (ref["t1"] - ref["t0"])
        ang = direction_angle(cell["direction"])
        mag = float(cell["magnitude"])
        fx, fz = mag * math.cos(ang), mag * math.sin(ang)
        fx = 0.0 if abs(fx) < 1e-9 * max(mag, 1.0) else fx
        fz = 0.0 if abs(fz) < 1e-9 * max(mag, 1.0) else fz
        dur = float(cell["duration"])
        cs = apply_overrides(
            s,
            [
                f"pushes=[{{force_x: {fx!r}, force_z: {fz!r}, start: {onset!r}, "
                f"duration: {dur!r}}}]",
                f"duration={onset + self.post!r}",
            ],
        )
        validate(cs)
        return {
            "yaml": dump_scenario(cs),
            "onset": onset,
            "push_duration": dur,
            "tol": self.tol,
            "early_stop": self.early_stop,
            "share_prefix": self.share_prefix,
        }


def plan_sweep(
    scenario,
    grid: dict[str, list[str]],
    *,
    after: float,
    post: float,
    tol: float,
    ref_span: float,
    early_stop: int = EARLY_STOP_STEPS,
    share_prefix: bool = True,
) -> SweepPlan:
    """The cells of ``grid`` on ``scenario`` and their references (see :func:`run_sweep`).

    The ``base`` column hashes the base scenario and the settings that change a cell's
    results: ``after``, ``post``, ``tol``, ``ref_span`` and, when on, the early verdict (whose
    measures cover a shorter window); the shared prefix changes nothing and is not in it.

    Raises:
        ScenarioError: a reference scenario is invalid.
    """
    from lipwalk_drake.scenario import apply_overrides, dump_scenario, validate

    base = apply_overrides(scenario, ["output.meshcat=false", "pushes=[]"])
    base_text = dump_scenario(base)
    settings = f"{base_text}|{after!r}|{post!r}|{tol!r}|{ref_span!r}"
    if early_stop:
        settings += f"|early_stop={int(early_stop)}"
    base_id = hashlib.sha1(settings.encode()).hexdigest()[:10]
    default_duration = scenario.pushes[0].duration if scenario.pushes else 0.1
    axes, cells = grid_cells(
        grid,
        e_des=base.planner.e_des,
        mu=base.contact.mu,
        duration=default_duration,
        scenario=base.name,
        base=base_id,
    )
    ref_keys = sorted(
        {(c["e_des"], c["mu"]) for c in cells},
        key=lambda k: (axes["e_des"].index(k[0]), axes["mu"].index(k[1])),
    )
    ref_scenarios = {}
    for e, m in ref_keys:
        s = apply_overrides(base, [f"planner.e_des={e}", f"contact.mu={m}"])
        s.duration = after + ref_span
        validate(s)
        ref_scenarios[(e, m)] = s
    return SweepPlan(
        base_id, cells, ref_keys, ref_scenarios, after, post, tol, int(early_stop), share_prefix
    )


class _Runner:
    """One sweep's bookkeeping while its tasks run: the references, the pending tasks, the
    rows written."""

    def __init__(self, plan: SweepPlan, out: Path, todo: list[dict], bar: Progress) -> None:
        self.plan = plan
        self.out = out
        self.todo = todo
        self.bar = bar
        self.refs_path = out.with_name(out.name + ".refs.json")
        self.refs: dict = json.loads(self.refs_path.read_text()) if self.refs_path.is_file() else {}
        self.pending: dict[cf.Future, tuple] = {}
        self.new_rows: list[dict] = []
        self.errors: list[str] = []

    def run(self, ex: cf.Executor) -> None:
        needed = {(c["e_des"], c["mu"]) for c in self.todo}
        for k in self.plan.ref_keys:
            if k in needed and self.plan.ref_id(k) not in self.refs:
                payload = self.plan.reference_payload(k)
                self.pending[ex.submit(reference_task, payload)] = ("ref", k)
                if self.plan.share_prefix:  # another worker meanwhile pauses before `after`
                    self.pending[ex.submit(warm_task, payload)] = ("warm", k)
        for k in self.plan.ref_keys:
            if k in needed and self.plan.ref_id(k) in self.refs:
                self.submit_cells(ex, k)
        while self.pending:
            finished, _ = cf.wait(list(self.pending), return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                self.finished(ex, fut, self.pending.pop(fut))

    def submit_cells(self, ex: cf.Executor, k: RefKey) -> None:
        ref = self.refs[self.plan.ref_id(k)]
        payloads = []
        for c in self.todo:
            if (c["e_des"], c["mu"]) != k:
                continue
            if not ref["ok"]:
                self.write_failed(c, ref)
                self.bar.advance()
                continue
            payloads.append((c, self.plan.cell_payload(c, ref)))
        for c, p in sorted(payloads, key=lambda cp: cp[1]["onset"]):  # stable: grid order
            self.pending[ex.submit(cell_task, p)] = ("cell", c, p["onset"])

    def finished(self, ex: cf.Executor, fut: cf.Future, info: tuple) -> None:
        kind, what = info[0], info[1]
        if kind == "warm":  # only saves time; a fault there shows again in the cells
            return
        try:
            result = fut.result()
        except Exception as err:  # noqa: BLE001 - reported, not written: retried
            self.errors.append(f"{what}: {type(err).__name__}: {err}")
            if kind == "ref":
                self.bar.advance(sum(1 for c in self.todo if (c["e_des"], c["mu"]) == what))
            else:
                self.bar.advance()
            return
        if kind == "ref":
            self.refs[self.plan.ref_id(what)] = result
            tmp = self.refs_path.with_name(f".{self.refs_path.name}.tmp")
            tmp.write_text(json.dumps(self.refs, indent=1, sort_keys=True))
            os.replace(tmp, self.refs_path)
            self.submit_cells(ex, what)
        else:
            self.write_row(what, info[2], result)
            self.bar.advance()

    def write_row(self, c: dict, onset: float, result: dict) -> None:
        row = {**c, **result, "onset": onset}
        row.setdefault("note", "")
        self.new_rows.append(row)
        append_csv(self.out, row, COLUMNS)

    def write_failed(self, c: dict, ref: dict) -> None:
        self.write_row(
            c,
            math.nan,
            {k: math.nan for k in RESULT_COLUMNS if k not in ("note",)}
            | {"survived": "", "fall_cause": "", "note": f"reference: {ref['cause']}"},
        )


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
    early_stop: int = EARLY_STOP_STEPS,
    share_prefix: bool = True,
    progress: bool | Progress = True,
) -> SweepResult:
    """Run every cell of ``grid`` on ``scenario`` not yet in the CSV ``out``; return all rows.

    Args:
        scenario: the base :class:`~lipwalk_drake.scenario.Scenario` (its pushes are replaced).
        grid: from :func:`~lipwalk_drake.analysis.sweep.grid.parse_grid`; missing keys take the
            scenario's value (magnitude 100 N, phase 0.5, forward, the scenario's first push
            duration or 0.1 s).
        out: the CSV file (created, appended to, then rewritten in grid order).
        executor: run on this executor; otherwise one from
            :func:`~lipwalk_drake.analysis.executor.make_executor` (``workers``, ``scheduler``).
        after: the pushed step is the first one that starts at or after this time [s].
        post: simulated time after the onset [s].
        tol: energy tolerance of ``recovery_steps`` [J/kg].
        ref_span: simulated time of the reference runs after ``after`` [s] (must hold the
            pushed step and the next touchdown).
        early_stop: a cell ends once this many complete stances after the push are each
            inside every target (:data:`~.tasks.EARLY_STOP_STEPS`); 0 simulates every cell
            ``post`` seconds.
        share_prefix: start cells from the saved state before their push (same logs).
        progress: show progress (counting the cells to run), or the
            :class:`~lipwalk_drake.progress.Progress` to add them to and advance.

    Raises:
        ScenarioError: a cell's scenario is invalid (checked before anything runs).
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    plan = plan_sweep(
        scenario,
        grid,
        after=after,
        post=post,
        tol=tol,
        ref_span=ref_span,
        early_stop=early_stop,
        share_prefix=share_prefix,
    )
    order = {row_key(c, KEY_COLUMNS): i for i, c in enumerate(plan.cells)}
    existing = read_table(out)
    done = {row_key(r, KEY_COLUMNS) for r in existing}
    todo = [c for c in plan.cells if row_key(c, KEY_COLUMNS) not in done]
    if isinstance(progress, Progress):
        bar = progress
        bar.add_total(len(todo))
    else:
        bar = Progress(len(todo), "cells", enabled=bool(progress), label="sweep")
    runner = _Runner(plan, out, todo, bar)
    with executor_for(executor, workers, scheduler) as ex:
        runner.run(ex)
    bar.close()

    rows = existing + [{c: fmt(r.get(c, "")) for c in COLUMNS} for r in runner.new_rows]
    rows.sort(key=lambda r: order.get(row_key(r, KEY_COLUMNS), len(order)))
    write_csv(out, rows, COLUMNS)
    skipped = len(plan.cells) - len(todo)
    return SweepResult(
        read_table(out), out, len(runner.new_rows), skipped, runner.refs, runner.errors
    )
