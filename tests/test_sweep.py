"""Push-recovery sweep: grid parsing, per-cell measures, the LIP bound, resumable table, and the
same table from a local process pool and a Dask LocalCluster."""

from __future__ import annotations

import concurrent.futures as cf
import math

import numpy as np
import pytest

from lipwalk_drake import lip, model
from lipwalk_drake.analysis import sweep

# --- grid ----------------------------------------------------------------------------------------


def test_parse_grid_lists_ranges_and_directions():
    g = sweep.parse_grid(
        ["magnitude=0:100:5", "phase=0.25, 0.5", "direction=Forward,backward,45", "e_des=0.3"]
    )
    assert g["magnitude"] == ["0", "25", "50", "75", "100"]
    assert g["phase"] == ["0.25", "0.5"]
    assert g["direction"] == ["forward", "backward", "45"]
    assert g["e_des"] == ["0.3"]
    assert math.isclose(sweep.direction_angle("backward"), math.pi)
    assert math.isclose(sweep.direction_angle("45"), math.pi / 4)


@pytest.mark.parametrize(
    "spec",
    [
        "speed=1,2",
        "phase=1.0",
        "phase=-0.1",
        "magnitude=a,b",
        "direction=sideways",
        "magnitude",
        "magnitude=-5",
        "phase=",
    ],
)
def test_parse_grid_rejects(spec):
    with pytest.raises(ValueError):
        sweep.parse_grid([spec])


# --- measures on hand-made logs ------------------------------------------------------------------


def test_recovery_steps_counts_stances_until_the_energy_stays_back():
    starts = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    e = np.array([0.5, 0.5, 0.9, 0.7, 0.52, 0.49, 0.51])
    # push ends at 1.5: stances from t = 2 count; 0.9 and 0.7 are off, then three within 0.05
    assert sweep.recovery_steps(starts, e, 1.5, 0.5, 0.05) == 2.0
    assert sweep.recovery_steps(starts, e, 3.5, 0.5, 0.05) == 0.0
    # a late excursion resets the count; too few good stances at the end: not recovered
    e2 = np.array([0.5, 0.5, 0.9, 0.5, 0.5, 0.7, 0.5])
    assert math.isnan(sweep.recovery_steps(starts, e2, 1.5, 0.5, 0.05))
    assert sweep.recovery_steps(starts, e2, 1.5, 0.5, 0.05, hold=1) == 4.0


def _fake_arrays():
    """Two stances of 0.5 s at 1 kHz: the right foot slides 3 mm in the first, the left foot
    is still in the second; |Fx|/Fz is 0.1 then 0.3 (0.35 inside the touchdown window)."""
    t = np.arange(0.0, 1.0, 0.001)
    n = len(t)
    stance = np.where(t < 0.5, 0, 1).astype(np.int8)
    right = np.column_stack([np.full(n, 30.0), np.full(n, 300.0)])
    left = np.column_stack([np.full(n, 90.0), np.full(n, 300.0)])
    left[(t >= 0.5) & (t < 0.52), 0] = 105.0
    foot_x = np.where(t < 0.5, 0.003 * t / 0.5, 0.4)
    xy = np.column_stack([foot_x, np.full(n, 0.01)])
    return {
        "t": t,
        "q": np.zeros((n, 7)),  # shanks upright: no rolling, so all foot travel is sliding
        "stance": stance,
        "force_right": right,
        "force_left": left,
        "foot_right_xy": xy,
        "foot_left_xy": xy,
        "stance_foot_x": foot_x,
        "planner_energy": np.where(t < 0.5, 0.2, 0.4),
        "orbit_energy": np.full(n, np.nan),
    }


def test_measure_friction_ratio_and_slip():
    a = _fake_arrays()
    m = sweep.measure(a, 0.0)
    assert m["peak_friction_ratio"] == pytest.approx(0.3)  # the 0.35 transient is excluded
    assert m["max_slip"] == pytest.approx(0.003, abs=1e-5)
    later = sweep.measure(a, 0.6)
    assert later["peak_friction_ratio"] == pytest.approx(0.3)
    assert later["max_slip"] == pytest.approx(0.0)


def test_step_energies_leave_out_the_cut_last_stance():
    starts, ends, e = sweep.step_energies(_fake_arrays())
    assert starts.tolist() == [0.0] and ends.tolist() == [0.5]
    assert e.tolist() == pytest.approx([0.2])


def test_bound_magnitude_inverts_the_lip_energy_of_a_push():
    z0, e_max, dur = 0.61, 1.1, 0.1
    x = np.array([-0.15, 0.0, 0.12])
    xd = np.array([1.1, 0.9, 1.0])
    ref = {
        "phases": [0.1, 0.5, 0.9],
        "x": x.tolist(),
        "xdot": xd.tolist(),
        "e": [lip.orbit_energy(a, b, z0) for a, b in zip(x, xd)],
    }
    _, f_fwd = sweep.bound_magnitude(ref, "forward", dur, e_max, z0)
    for xi, vi, f in zip(x, xd, f_fwd):
        dv = f * dur / model.TOTAL_MASS
        assert lip.orbit_energy(xi, vi + dv, z0) == pytest.approx(e_max)
    _, f_back = sweep.bound_magnitude(ref, "backward", dur, e_max, z0)
    for xi, vi, f in zip(x, xd, f_back):
        dv = -f * dur / model.TOTAL_MASS
        assert xi + lip.time_constant(z0) * (vi + dv) == pytest.approx(0.0, abs=1e-12)
    _, f_45 = sweep.bound_magnitude(ref, "45", dur, e_max, z0)
    assert f_45 == pytest.approx(f_fwd * math.sqrt(2.0))
    _, f_up = sweep.bound_magnitude(ref, "up", dur, e_max, z0)
    assert np.all(np.isnan(f_up))


# --- whole sweeps --------------------------------------------------------------------------------

GRID = ["magnitude=0,2000", "phase=0.3", "direction=forward,backward"]
KW = dict(after=0.5, post=0.8, ref_span=2.0, progress=False)


@pytest.fixture(scope="module")
def base_scenario():
    from lipwalk_drake.scenario import load_scenario

    return load_scenario("paper_edes05", ["output.meshcat=false"])


class CountingExecutor(sweep.SerialExecutor):
    def __init__(self):
        self.calls = []

    def submit(self, fn, /, *args, **kwargs):
        self.calls.append(fn.__name__)
        return super().submit(fn, *args, **kwargs)


@pytest.fixture(scope="module")
def local_table(base_scenario, tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "sweep.csv"
    result = sweep.run_sweep(base_scenario, sweep.parse_grid(GRID), out, workers=2, **KW)
    return out, result


def test_cells_measure_what_happened(local_table):
    out, result = local_table
    rows = {(r["direction"], r["magnitude"]): r for r in result.rows}
    assert len(rows) == 4 and result.ran == 4 and result.skipped == 0
    ref = next(iter(result.refs.values()))
    assert ref["ok"] and ref["t0"] >= 0.5 and ref["t1"] > ref["t0"]
    for r in result.rows:
        # the onset is the requested phase of the reference's pushed step
        assert float(r["onset"]) == pytest.approx(ref["t0"] + 0.3 * (ref["t1"] - ref["t0"]))
    # no push: nothing added; the unpushed runs are the same whatever the direction
    calm_f, calm_b = rows[("forward", "0")], rows[("backward", "0")]
    assert float(calm_f["e_push"]) == float(calm_f["e_pre"])
    assert {k: v for k, v in calm_f.items() if k != "direction"} == {
        k: v for k, v in calm_b.items() if k != "direction"
    }
    # 2000 N for 0.1 s is 200 N s on a 39 kg robot: 5 m/s, far past any bound; it falls
    for d in ("forward", "backward"):
        hard = rows[(d, "2000")]
        assert hard["survived"] == "0" and hard["fall_cause"] in (
            "hip_too_low",
            "torso_pitch",
            "non_finite_state",
            "non_foot_contact",
        )
        assert hard["within_bound"] == "0"
        assert float(hard["impulse_x"]) == pytest.approx(200.0 if d == "forward" else -200.0)
    assert float(rows[("forward", "2000")]["e_push"]) > float(calm_f["e_max"])


def test_resume_skips_done_cells_and_reruns_missing_ones(local_table, base_scenario, tmp_path):
    out, _ = local_table
    text = out.read_text()
    copy = tmp_path / "sweep.csv"
    copy.write_text(text)
    (tmp_path / "sweep.csv.refs.json").write_text(
        out.with_name(out.name + ".refs.json").read_text()
    )
    ex = CountingExecutor()
    again = sweep.run_sweep(base_scenario, sweep.parse_grid(GRID), copy, executor=ex, **KW)
    assert ex.calls == [] and again.ran == 0 and again.skipped == 4
    assert copy.read_text() == text
    # drop one cell (and the cached reference): only it (and the reference) run again
    lines = text.splitlines(keepends=True)
    copy.write_text("".join(lines[:2] + lines[3:]))
    (tmp_path / "sweep.csv.refs.json").unlink()
    ex = CountingExecutor()
    again = sweep.run_sweep(base_scenario, sweep.parse_grid(GRID), copy, executor=ex, **KW)
    assert ex.calls == ["reference_task", "warm_task", "cell_task"] and again.ran == 1
    assert copy.read_text() == text


class FailingExecutor(sweep.SerialExecutor):
    def submit(self, fn, /, *args, **kwargs):
        if fn is sweep.cell_task:
            fut = cf.Future()
            fut.set_exception(RuntimeError("worker lost"))
            return fut
        return super().submit(fn, *args, **kwargs)


def test_a_failing_task_is_reported_and_not_written(local_table, base_scenario, tmp_path):
    out, _ = local_table
    path = tmp_path / "s.csv"
    (tmp_path / "s.csv.refs.json").write_text(out.with_name(out.name + ".refs.json").read_text())
    grid = sweep.parse_grid(["magnitude=0", "phase=0.3", "direction=forward"])
    res = sweep.run_sweep(base_scenario, grid, path, executor=FailingExecutor(), **KW)
    assert res.rows == [] and res.ran == 0
    assert len(res.errors) == 1 and "worker lost" in res.errors[0]


def test_dask_local_cluster_gives_the_same_table(local_table, base_scenario, tmp_path):
    distributed = pytest.importorskip("distributed")
    out, _ = local_table
    # processes=False: scheduler and worker in this process, over the in-process transport
    with (
        distributed.LocalCluster(
            n_workers=1,
            threads_per_worker=1,
            processes=False,
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        assert cluster.scheduler_address.startswith("inproc://")
        path = tmp_path / "dask.csv"
        sweep.run_sweep(
            base_scenario,
            sweep.parse_grid(GRID),
            path,
            executor=client.get_executor(pure=False),
            **KW,
        )
    assert path.read_text() == out.read_text()


def test_heat_map_is_written(local_table, tmp_path):
    _, result = local_table
    files = sweep.plot_sweep(result.rows, result.refs, tmp_path / "map")
    assert [f.name for f in files] == ["map_edes0.5.png"]
    assert files[0].stat().st_size > 10_000


def test_cli_rejects_a_bad_grid(capsys):
    import argparse

    p = argparse.ArgumentParser()
    sub = p.add_subparsers()
    sweep.add_subparser(sub)
    args = p.parse_args(["sweep", "paper_edes05", "--grid", "phase=2"])
    assert args.func(args) == 2
    assert "phase" in capsys.readouterr().err


# --- saved states and early verdicts -------------------------------------------------------------


def _same_logs(a: dict, b: dict) -> list[str]:
    """The names of the arrays that differ (shape or any bit; NaN equal to NaN)."""
    return [
        k
        for k in sorted(set(a) | set(b))
        if k not in a
        or k not in b
        or a[k].shape != b[k].shape
        or not np.array_equal(a[k], b[k], equal_nan=True)
    ]


@pytest.mark.slow
def test_a_cell_started_from_the_saved_state_logs_what_a_run_from_zero_logs():
    from lipwalk_drake.analysis.sweep import tasks
    from lipwalk_drake.scenario import load_scenario
    from lipwalk_drake.simulate import run

    tasks.clear_prefixes()
    # onsets on the 1 ms grid and off it; the later one first, so the earlier one is paused
    # from t = 0 again and the last continues the earlier snapshot
    for onset, force in ((1.2, -80.0), (0.9005, 120.0), (1.05, 60.0)):
        push = f"pushes=[{{force_x: {force}, force_z: 0.0, start: {onset}, duration: 0.1}}]"
        cell = load_scenario("paper_edes05", ["output.meshcat=false", push, "duration=1.6"])
        direct = run(cell, progress=False)
        prefix = tasks._prefix_for(cell)
        start = prefix.state_before(onset)
        assert start.time < onset - 1e-9 and not start.fall
        resumed = run(cell, progress=False, built=prefix.built, start=start)
        assert _same_logs(resumed.arrays, direct.arrays) == [], onset
        assert (resumed.fell, resumed.fall_time, resumed.steps) == (
            direct.fell,
            direct.fall_time,
            direct.steps,
        )
        chunked = run(cell, progress=False, built=prefix.built, start=start, stop=lambda a: False)
        assert _same_logs(chunked.arrays, direct.arrays) == [] and chunked.stopped_at is None
        assert float(np.max(np.abs(direct.arrays["push"][:, 0]))) == abs(force)
    assert len(tasks._prefixes()) == 1 and len(prefix.snapshots) == 3
    tasks.clear_prefixes()


@pytest.mark.slow
def test_the_early_verdict_is_the_full_runs(base_scenario, tmp_path):
    from lipwalk_drake.analysis.measures import SLIP_MAX
    from lipwalk_drake.analysis.sweep.tasks import EARLY_STOP_STEPS

    grid = sweep.parse_grid(["magnitude=0,60,150", "phase=0.3", "direction=forward"])
    kw = dict(after=2.0, post=2.6, ref_span=1.5, progress=False, workers=2)
    early = sweep.run_sweep(base_scenario, grid, tmp_path / "early.csv", **kw).rows
    full = sweep.run_sweep(base_scenario, grid, tmp_path / "full.csv", early_stop=0, **kw).rows

    def verdict(r):
        inside = float(r["peak_friction_ratio"]) <= 0.4 and float(r["max_slip"]) < SLIP_MAX
        return r["survived"], r["recovery_steps"], inside, r["fall_cause"], r["fall_time"]

    decided = [r for r in early if r["note"].startswith("decided")]
    assert decided, "no cell was decided early: the test would prove nothing"
    assert all(f"{EARLY_STOP_STEPS} stances" in r["note"] for r in decided)
    for e, f in zip(early, full, strict=True):
        assert verdict(e) == verdict(f), (e, f)
        assert e["onset"] == f["onset"] and e["e_push"] == f["e_push"]
    assert {r["base"] for r in early}.isdisjoint({r["base"] for r in full})


class FakeExecutor(sweep.SerialExecutor):
    """Answers the sweep's tasks without simulating."""

    def submit(self, fn, /, *args, **kwargs):
        fut = cf.Future()
        if fn is sweep.reference_task:
            fut.set_result({"ok": True, "cause": "", "t0": 2.0, "t1": 2.4, "phases": [0.0]})
        else:
            fut.set_result({k: 0.0 for k in sweep.RESULT_COLUMNS if k != "note"})
        return fut


def test_progress_counts_the_cells_asked_for_not_the_reference(base_scenario, tmp_path):
    import io

    from lipwalk_drake.progress import Progress

    grid = sweep.parse_grid(["magnitude=0,50", "phase=0.1,0.2"])
    out = tmp_path / "s.csv"
    for expected in (4, 1):  # all four cells; then, one row removed, only that one
        text = io.StringIO()
        bar = Progress(0, "cells", stream=text, interval=0.0, label="sweep")
        res = sweep.run_sweep(base_scenario, grid, out, executor=FakeExecutor(), progress=bar)
        assert res.ran == expected and bar.total == expected and bar.done == expected
        lines = text.getvalue().splitlines()
        assert lines[-1].startswith(f"sweep: {expected}/{expected} cells")
        assert all("nan" not in ln and f"/{expected} cells" in ln for ln in lines)
        rows = out.read_text().splitlines()
        out.write_text("\n".join(rows[:-1]) + "\n")


def test_the_heat_map_title_fits_in_the_figure():
    from lipwalk_drake.analysis.sweep.plots import sweep_figures

    rows = [
        {
            "e_des": "0.5",
            "direction": "forward",
            "duration": "0.1",
            "mu": "0.4",
            "phase": ph,
            "magnitude": mag,
            "survived": "1",
            "recovery_steps": "1.0",
            "base": "b",
        }
        for ph in ("0.1", "0.5")
        for mag in ("50", "100")
    ]
    for rs in (rows, rows + [{**r, "direction": "backward"} for r in rows]):
        fig = sweep_figures(rs, {})["0.5"]
        fig.canvas.draw()
        box = fig.get_suptitle() and fig._suptitle.get_window_extent()
        assert box.x0 >= 0 and box.x1 <= fig.bbox.width and box.y1 <= fig.bbox.height


def test_a_pause_must_be_after_the_start(base_scenario):
    from lipwalk_drake.diagram import build_diagram
    from lipwalk_drake.simulate import pause

    built = build_diagram(base_scenario)
    with pytest.raises(ValueError, match="after the start"):
        pause(base_scenario, 0.0, built=built)
