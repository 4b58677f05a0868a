"""The physical push basin (lipwalk_drake.analysis.basin): the model against Drake, and the
optimizer's three sanity checks on a coarse mesh -- no push and a small push recover, a push far
beyond the robot's means is not found."""

import argparse
from dataclasses import replace as dc_replace

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff
from pydrake.multibody.tree import JacobianWrtVariable

from lipwalk_drake import model
from lipwalk_drake.analysis import basin_model as bm
from lipwalk_drake.analysis.basin import Discretization, solve_recovery
from lipwalk_drake.analysis.basin_guess import default_guesses, prepush_state, touchdowns
from lipwalk_drake.analysis.basin_map import add_subparser, limits_for
from lipwalk_drake.analysis.measures import ENERGY_TOL, energy_target

QE = np.array([0.71, -0.36, -0.48, 0.96, 0.03])  # Table 2 with a slight torso pitch [rad]
QD = np.array([0.4, -0.9, 1.5, -2.0, 0.1])  # [rad/s]
PITCH = bm.PITCH_E


@pytest.mark.parametrize("stance", [model.RIGHT, model.LEFT])
def test_pinned_kinematics_pin_the_stance_foot(stance):
    q, v, _ = bm.plant_state(QE, QD, np.zeros(5), stance)
    np.testing.assert_allclose(model.foot_points(q)[stance], [0.0, 0.0], atol=1e-12)
    # the foot point's velocity, by central differences of foot_points along v (= q' here)
    eps = 1e-7
    vel = (model.foot_points(q + eps * v) - model.foot_points(q - eps * v)) / (2 * eps)
    np.testing.assert_allclose(vel[stance], [0.0, 0.0], atol=1e-6)


@pytest.mark.parametrize("stance", [model.RIGHT, model.LEFT])
def test_knot_dynamics_match_drake_forward_dynamics(stance):
    """The residual (closed-form kinematics, gravity folded into the inverse dynamics, the push
    at the torso COM) vanishes at the accelerations and ground force that Drake's pinned
    dynamics (PinnedStanceDynamics, Drake's Jacobians) give."""
    u, push = np.array([40.0, -70.0, 25.0, 10.0]), 80.0
    qdd, lam = bm.forward_dynamics(QE, QD, u, stance, push)
    x = np.r_[QE, QD, qdd / bm.A_S, u / 150.0, lam / bm.LAM_S, push / bm.F_S]
    assert np.max(np.abs(bm.dynamics_residual(x, stance, 1.0, 150.0))) < 1e-10
    # its AutoDiff gradient is the finite-difference one
    g = ExtractGradient(bm.dynamics_residual(InitializeAutoDiff(x).ravel(), stance, 1.0, 150.0))
    eye = np.eye(len(x))
    fd = (
        np.array(
            [
                bm.dynamics_residual(x + 1e-6 * e, stance, 1.0, 150.0)
                - bm.dynamics_residual(x - 1e-6 * e, stance, 1.0, 150.0)
                for e in eye
            ]
        ).T
        / 2e-6
    )
    np.testing.assert_allclose(g, fd, atol=1e-5)


def test_push_generalized_force_is_drakes():
    plant, ctx, _ = bm._plants()[float]
    q, _, _ = bm.plant_state(QE, QD, np.zeros(5), model.RIGHT)
    plant.SetPositions(ctx, q)
    frame = plant.GetBodyByName(model.TORSO_BODY).body_frame()
    J = plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, frame, [0, 0, model.TORSO_COM], plant.world_frame(),
        plant.world_frame(),
    )  # fmt: skip
    gen = J.T @ np.array([100.0, 0.0, 0.0])
    np.testing.assert_allclose(gen[:3], [100.0, 0.0, 100.0 * model.TORSO_COM * np.cos(QE[4])])
    np.testing.assert_allclose(gen[3:], 0.0, atol=1e-12)


def test_terminal_energy_uses_the_angular_momentum_about_the_foot():
    """At rest the energy is -g x_c^2 / (2 z0) and L = 0."""
    xi, vl, e, xc, lcm, zc, vz, _ = bm.terminal_values(np.r_[QE, np.zeros(5)], 0, 0.61)
    assert vl == pytest.approx(0.0, abs=1e-12) and lcm == pytest.approx(0.0, abs=1e-12)
    assert e == pytest.approx(-0.5 * 9.81 / 0.61 * xc * xc)
    assert 0.55 < zc < 0.7 and vz == pytest.approx(0.0, abs=1e-12)


def test_the_terminal_energy_bound_is_the_planners_target_plus_the_walking_tolerance():
    """paper_edes05 tracks max(E_des, e_floor) = max(0.5, 0.15) = 0.5 J/kg; the walking target
    (issue 3) allows 0.15 J/kg above it, the basin's terminal bound."""
    from lipwalk_drake.scenario import load_scenario

    assert ENERGY_TOL == 0.15
    lim = limits_for(load_scenario("paper_edes05"))
    assert lim.e_max == pytest.approx(0.65)
    assert limits_for(load_scenario("paper_edes05"), margin=0.0).e_max == pytest.approx(0.5)


def test_the_lip_geometry_is_the_planners():
    """z0 and the step trigger X come from measures.lip_geometry: paper_edes05 plans on the COM
    LIP, z0 = com_height = 0.61 m and X = 0.8 mu z0 (its energy target 0.5 J/kg schedules the
    trigger ratio to com_trigger_ratio = 0.8); the paper's planner steps the hip at
    X = 0.5 mu H = 0.15 m, and the terminal set keeps the COM height. BasinLimits' defaults are
    paper_edes05's."""
    from lipwalk_drake.analysis.basin_guess import hip_trigger
    from lipwalk_drake.scenario import load_scenario

    com = limits_for(load_scenario("paper_edes05"))
    assert (com.z0, com.trigger_point) == (0.61, "com")
    assert com.x_trigger == pytest.approx(0.8 * 0.4 * 0.61)
    d = bm.BasinLimits()
    assert (d.z0, d.trigger_point) == (0.61, "com") and d.x_trigger == pytest.approx(com.x_trigger)
    hip = limits_for(load_scenario("paper_edes05", ["controller.mode=paper"]))
    assert (hip.z0, hip.trigger_point) == (0.61, "hip")
    assert hip.x_trigger == pytest.approx(0.5 * 0.4 * 0.75)
    # the guess steps its hip where the planner steps: X less the COM's lead over the hip (at
    # Table 2 the COM is 4.2 cm ahead of it, docs of planner.lip_point); the hip's X as it is
    pre = bm.PrePush(model.table2_positions(), np.zeros(7), model.RIGHT, 0.1, (0.0, 0.0))
    plant, ctx, _ = bm._plants()[float]
    plant.SetPositions(ctx, pre.q)
    lead = plant.CalcCenterOfMassPositionInWorld(ctx)[0] - pre.q[model.Q_X]
    assert lead == pytest.approx(0.042, abs=5e-4)
    assert hip_trigger(pre, com) == pytest.approx(0.8 * 0.4 * 0.61 - lead)
    assert hip_trigger(pre, hip) == pytest.approx(0.15)


def test_cli_parses_the_map_arguments():
    p = argparse.ArgumentParser()
    add_subparser(p.add_subparsers(dest="command"))
    a = p.parse_args(["basin", "paper_edes05", "--magnitudes", "0,100", "--soft"])
    assert a.scenarios == ["paper_edes05"] and a.magnitudes == "0,100" and a.soft


# --- the optimizer (slow: each solve takes seconds) ---------------------------------------------


@pytest.fixture(scope="module")
def steady():
    """A 2.2 s unpushed walk of paper_edes05 and the mid-stance state of its last full step."""
    from lipwalk_drake.scenario import load_scenario
    from lipwalk_drake.simulate import run

    scenario = load_scenario("paper_edes05", ["output.meshcat=false"])
    scenario.pushes = []
    r = run(scenario, progress=False, duration=2.2)
    assert not r.fell
    a = r.arrays
    td = touchdowns(a)
    pre = prepush_state(a, 0.5 * (td[-3] + td[-2]))
    return scenario, a, pre


COARSE = Discretization(3, 3, 6)


def _solve(steady, push: float, **kw):
    scenario, arrays, pre = steady
    lim = limits_for(scenario)
    guesses = default_guesses(pre, arrays, push, 1.0, 0.1, lim, energy_target(scenario))
    return solve_recovery(pre, push, 1.0, 0.1, lim, COARSE, guesses, **kw), lim


@pytest.mark.slow
def test_no_push_from_steady_walking_recovers(steady):
    rec, lim = _solve(steady, 0.0)
    assert rec.recovered, rec.attempts
    assert rec.e_end <= lim.e_max + 1e-3 and rec.check["accurate"]
    assert rec.torque_use <= 1.0 + 1e-6 and rec.friction_use <= 1.0 + 1e-6
    # the friction cone holds at the program's points and, integrated, between them
    assert rec.check["knot_cone_excess"] <= lim.acc_knot
    assert rec.check["mu_needed"] <= lim.mu + lim.acc_mu
    assert all(lim.t_stance_min - 1e-6 <= d <= lim.t_stance_max + 1e-6 for d in rec.durations[2:])


@pytest.mark.slow
def test_small_push_recovers(steady):
    rec, _ = _solve(steady, 20.0)
    assert rec.recovered, rec.attempts
    assert rec.push == pytest.approx(20.0)


@pytest.mark.slow
def test_push_far_beyond_the_robot_is_not_found(steady):
    """1000 N x 0.1 s (a 2.6 m/s kick on a 39 kg robot): reported not found (never "proven
    infeasible"). 400 N is not beyond this model: with rigid impacts the map finds recoveries
    from 400 N forward pushes at mid-stance."""
    rec, _ = _solve(steady, 1000.0, iterations=100)
    assert not rec.recovered and rec.status in ("not_found", "inaccurate")
    assert rec.motion is None or rec.status == "inaccurate"


def _true_motion(T: float = 0.02) -> bm.Segment:
    """One collocation interval (knot, midpoint, knot) over ``T`` [s] that satisfies the pinned
    dynamics: from QE at rest under the constant torques that least cancel its accelerations
    (the robot tips slowly about the foot), integrated by RK4 at 0.05 ms -- not the check's
    1 ms -- with q_e'' and the ground force of the dynamics at each point."""
    st, z = model.RIGHT, np.zeros(5)
    a0 = bm.forward_dynamics(QE, z, np.zeros(4), st, 0.0)[0]
    B = np.array([bm.forward_dynamics(QE, z, e, st, 0.0)[0] - a0 for e in np.eye(4)]).T
    u = np.linalg.lstsq(B, -a0, rcond=None)[0]

    def f(x):
        return np.r_[x[5:], bm.forward_dynamics(x[:5], x[5:], u, st, 0.0)[0]]

    x, h, pts = np.r_[QE, z], 5e-5, [np.r_[QE, z]]
    for k in range(int(round(T / h))):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + f(x + h * k3))
        if (k + 1) % int(round(T / 2 / h)) == 0:
            pts.append(x)
    qe, qd = np.array(pts)[:, :5], np.array(pts)[:, 5:]
    dyn = [bm.forward_dynamics(a, b, u, st, 0.0) for a, b in zip(qe, qd)]
    return bm.Segment(
        np.array([0.0, T / 2, T]), qe, qd, np.array([d[0] for d in dyn]), np.tile(u, (3, 1)),
        np.array([d[1] for d in dyn]), st,
    )  # fmt: skip


def test_the_acceptance_tolerances_mean_what_their_comments_say():
    """The physical equivalents written beside BasinLimits' acc_* and basin.TOL, at Table 2
    (right leg in stance): 0.01 rad moves the COM at most 7 mm and the swing foot 8 mm, the
    solver's 1e-4 on the cone rows is 0.038 N (within acc_knot = 0.05 N), acc_energy is 13 % of
    the 0.15 J/kg terminal margin."""
    from lipwalk_drake.analysis.basin import TOL
    from lipwalk_drake.dynamics import PAPER_TO_PLANT

    lim = bm.BasinLimits()
    qe = model.table2_positions()[PAPER_TO_PLANT]

    def com(x):
        q, _, _ = bm.plant_state(x, np.zeros(5), np.zeros(5), model.RIGHT)
        return np.array(model.com_position(q))

    def swing(x):
        return np.array(bm.swing_rel_stance(x, model.RIGHT))

    moves = [
        (np.linalg.norm(com(qe + d) - com(qe)), np.linalg.norm(swing(qe + d) - swing(qe)))
        for d in lim.acc_q * np.eye(5)
    ]
    assert 0.006 < max(c for c, _ in moves) <= 0.007
    assert 0.007 < max(f for _, f in moves) <= 0.008
    assert TOL * bm.LAM_S == pytest.approx(0.038, abs=5e-4) and TOL * bm.LAM_S < lim.acc_knot
    assert lim.acc_energy / ENERGY_TOL == pytest.approx(0.13, abs=0.005)


def test_a_motion_outside_the_friction_cone_is_not_accurate():
    """check_motion's friction verdict at the program's own points: a motion that satisfies the
    dynamics (its integration error checked) passes with its own ground force, and fails when
    its knot forces leave the cone by 5 N although its integration is unchanged."""
    lim = bm.BasinLimits()
    seg = _true_motion()
    assert seg.qe[-1, PITCH] > QE[PITCH] + 1e-5  # it moves: tipping forward about the foot
    ok = bm.check_motion(bm.Motion([seg], [], 0.0), lim, 1.0)
    # the check's 1 ms RK4 ends where the 0.05 ms one did: far inside the solver's 1e-4
    assert ok["q_err"] < 1e-9 and ok["qd_err"] < 1e-7
    ratio = np.abs(seg.lam[:, 0]) / seg.lam[:, 1]
    assert ratio.max() < 0.1 and ok["mu_needed"] == pytest.approx(ratio.max(), rel=0.02)
    assert ok["knot_cone_excess"] == pytest.approx(
        np.max(np.abs(seg.lam[:, 0]) - 0.4 * seg.lam[:, 1])
    )
    assert ok["accurate"]
    over = np.tile([lim.mu * seg.lam[0, 1] + 5.0, seg.lam[0, 1]], (3, 1))
    bad = bm.check_motion(bm.Motion([dc_replace(seg, lam=over)], [], 0.0), lim, 1.0)
    assert bad["knot_cone_excess"] == pytest.approx(5.0) and not bad["accurate"]
    for k in ("q_err", "qd_err", "mu_needed", "cone_excess"):  # the integration: unchanged
        assert bad[k] == ok[k]


# --- the map's bookkeeping (no solver) ---------------------------------------------------------


def _walk_log(n: int = 4001) -> dict:
    """A hand-made 1 ms log: stance changes every 0.4 s (touchdowns at 0.4, 0.8, ... s), a
    stance foot at x = 1 m and the COM 0.2 + 0.5 (t - 2) [m] ahead of it (0.5 m/s)."""
    k = np.arange(n)
    t = k * 1e-3
    com = np.stack([1.0 + 0.2 + 0.5 * (t - 2.0), np.full(n, 0.6)], axis=1)
    return {"t": t, "stance": (k // 400) % 2, "com_xy": com, "stance_foot_x": np.full(n, 1.0)}


def test_the_lip_bound_is_the_sweeps_from_one_lip_reference():
    """basin_map.lip_bound and the sweep's reference task share measures.lip_reference: the
    planner's COM LIP of paper_edes05 (z0 = com_height = 0.61 m, X = 0.8 mu z0), by hand."""
    from lipwalk_drake.analysis.basin_map import lip_bound
    from lipwalk_drake.analysis.measures import lip_reference
    from lipwalk_drake.scenario import load_scenario

    sc = load_scenario("paper_edes05")
    a = _walk_log()
    ref = lip_reference(a, 2.0, 2.4, sc)
    z0, X, g = 0.61, 0.8 * 0.4 * 0.61, 9.81
    assert ref["z0"] == pytest.approx(z0) and ref["X"] == pytest.approx(X)
    # T_min: the 30 ms weight transfer + sqrt(6 * 4 X / a), a = 150 N m * 0.8 m / I_leg at the hip
    i_leg = 2 * 0.06766 + 5.024 * (0.2**2 + 0.6**2)
    t_min = 0.03 + np.sqrt(24 * X / (150 * 0.8 / i_leg))
    r = np.exp(-t_min / np.sqrt(z0 / g))
    e_max = 2 * g * X * X * r / (z0 * (1 - r) ** 2)
    assert ref["e_max"] == pytest.approx(e_max)
    # phase 0.25 of the step from 2.0 to 2.4 s: t = 2.1 s, x = 0.25 m
    assert len(ref["phases"]) == 100 and ref["phases"][25] == pytest.approx(0.25)
    assert ref["x"][25] == pytest.approx(0.25) and ref["xdot"][25] == pytest.approx(0.5)
    e0 = 0.5 * 0.5**2 - 0.5 * g / z0 * 0.2**2  # phase 0: x = 0.2 m, 0.5 m/s
    assert ref["e"][0] == pytest.approx(e0)
    ph, fwd = lip_bound(a, 2.0, "forward", 0.1, sc)
    dv = -0.5 + np.sqrt(0.25 + 2 * (e_max - e0))  # the impulse that raises E to E_max
    assert ph[0] == 0.0 and fwd[0] == pytest.approx(dv * model.TOTAL_MASS / 0.1)
    _, back = lip_bound(a, 2.0, "backward", 0.1, sc)
    dv = 0.2 / np.sqrt(z0 / g) + 0.5  # the impulse that brings x + Tc xdot to zero
    assert back[0] == pytest.approx(dv * model.TOTAL_MASS / 0.1)


@pytest.fixture
def fake_map(monkeypatch):
    """basin_map.run_map without the simulator or the solver: every column is "solved" at once
    (each magnitude recovered, a 350 N max row); returns the onsets [s] of the columns solved."""
    from types import SimpleNamespace

    from lipwalk_drake.analysis import basin_map as bmap
    from lipwalk_drake.analysis.basin import Recovery

    solved: list[float] = []

    def column(pre, arrays, mags, *rest):
        solved.append(round(pre.t, 9))
        done = (0.1, 0.2, 0.4, 0.4)
        return {m: Recovery("recovered", None, push=m, durations=done, mesh=(4, 5, 8, 8))
                for m in mags}  # fmt: skip

    monkeypatch.setattr(bmap, "reference_arrays", lambda sc, after, cache=None: {})
    monkeypatch.setattr(bmap, "pushed_step", lambda arrays, after: (2.0, 2.4))
    monkeypatch.setattr(bmap, "prepush_state", lambda arrays, t: SimpleNamespace(t=t))
    monkeypatch.setattr(bmap, "_column", column)
    monkeypatch.setattr(bmap, "_bound", lambda *a: Recovery("recovered", None, push=350.0))
    return solved


def _run(tmp_path, phases, overrides=(), magnitudes=(0.0, 100.0), **kw):
    from lipwalk_drake.analysis.basin_map import run_map
    from lipwalk_drake.scenario import load_scenario

    sc = load_scenario("paper_edes05", list(overrides))
    return run_map([sc], list(magnitudes), phases, ["forward"], tmp_path, progress=False, **kw)


def _data_lines(path) -> list[str]:
    return path.read_text().splitlines()[1:]


def test_a_rerun_keeps_the_columns_already_solved(tmp_path, fake_map):
    rows = _run(tmp_path, [0.0, 0.5])
    assert fake_map == [2.0, 2.2]  # onsets t0 + phase (t1 - t0)
    assert len(rows) == 6 and len(_data_lines(tmp_path / "basin.csv")) == 6  # 2 x (2 grid + max)
    fake_map.clear()
    again = _run(tmp_path, [0.0, 0.5])
    assert fake_map == []  # nothing solved again
    assert sorted(float(r["magnitude"]) for r in again) == [0, 0, 100, 100, 350, 350]
    _run(tmp_path, [0.0, 0.25, 0.5])
    assert fake_map == [2.1]  # only the new phase
    assert len(_data_lines(tmp_path / "basin.csv")) == 9
    fake_map.clear()
    _run(tmp_path, [0.0], impacts=False)  # another landing model: a column of its own
    assert fake_map == [2.0] and len(_data_lines(tmp_path / "basin.csv")) == 12


def test_a_row_cut_by_a_kill_is_solved_again_and_the_file_stays_whole(tmp_path, fake_map):
    from lipwalk_drake.analysis.basin_map import COLUMNS, read_rows

    _run(tmp_path, [0.0, 0.5])
    path = tmp_path / "basin.csv"
    lines = path.read_text().splitlines()
    # killed while appending phase 0.5's max row: it is cut short, without its newline
    path.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][:25])
    fake_map.clear()
    _run(tmp_path, [0.0, 0.5])
    assert fake_map == [2.2]  # the column with the cut row is incomplete: solved again
    rows = read_rows(path)
    assert len(rows) == 6 and all(set(r) == set(COLUMNS) for r in rows)
    assert all(len(ln.split(",")) == len(COLUMNS) for ln in _data_lines(path))


def test_a_kill_while_the_csv_is_rewritten_leaves_it_as_it_was(tmp_path, fake_map, monkeypatch):
    import csv

    _run(tmp_path, [0.0, 0.5])
    path = tmp_path / "basin.csv"
    before = path.read_text()
    calls = []
    writerow = csv.DictWriter.writerow

    def killed(self, row):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt  # the kill, two rows into the rewrite
        return writerow(self, row)

    monkeypatch.setattr(csv.DictWriter, "writerow", killed)
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, [0.0, 0.5])
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temp file


def test_a_row_appended_after_a_cut_line_replaces_it(tmp_path):
    """analysis.table (the basin's CSV I/O): a kill mid-append leaves a line without its
    newline; the next append removes it (the new row is not glued onto it), and reading
    leaves it out even when the cut is inside the last field (the right number of fields)."""
    from lipwalk_drake.analysis.table import append_csv, read_table

    path = tmp_path / "t.csv"
    append_csv(path, {"a": 1, "b": 2.5, "c": "x"}, ("a", "b", "c"))
    path.write_text(path.read_text() + "3,0.")  # cut in the middle of the second row
    append_csv(path, {"a": 4, "b": 0.25, "c": "y"}, ("a", "b", "c"))
    assert path.read_text() == "a,b,c\n1,2.5,x\n4,0.25,y\n"
    assert read_table(path) == [{"a": "1", "b": "2.5", "c": "x"}, {"a": "4", "b": "0.25", "c": "y"}]
    path.write_text(path.read_text() + "5,0.125,zz")  # cut inside its last field ("zzz")
    assert read_table(path) == [{"a": "1", "b": "2.5", "c": "x"}, {"a": "4", "b": "0.25", "c": "y"}]
    append_csv(path, {"a": 6, "b": 1.0, "c": "w"}, ("a", "b", "c"))
    assert path.read_text() == "a,b,c\n1,2.5,x\n4,0.25,y\n6,1.0,w\n"


def test_a_numpy_float_is_written_as_a_number_that_reads_back():
    """analysis.table.fmt: a numpy float64 (a float subclass whose repr under numpy 2 is
    "np.float64(...)") is written as the plain number, so the CSV reads back as floats (a
    basin run once wrote "np.float64(-0.43...)" and could not read its own table)."""
    from lipwalk_drake.analysis.table import fmt

    value = np.float64(-0.431085703474011)
    assert fmt(value) == "-0.431085703474011"
    assert float(fmt(value)) == value
    assert fmt(np.float64("nan")) == "nan"


def test_an_interrupted_atomic_rewrite_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    """files.write_atomic (under table.write_csv): interrupted at the rename, the file is the
    old one, whole, and the temporary file is removed."""
    import os

    from lipwalk_drake.analysis.table import write_csv

    path = tmp_path / "t.csv"
    write_csv(path, [{"a": 1}], ("a",))
    before = path.read_text()

    def killed(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        write_csv(path, [{"a": 2}, {"a": 3}], ("a",))
    assert path.read_text() == before == "a\n1\n"
    assert [p.name for p in tmp_path.iterdir()] == ["t.csv"]


def _map_row(phase, magnitude, status, impacts, kind="grid", **kw):
    """A basin row as read_rows gives it (numbers as floats) for paper_edes05's settings."""
    return {"scenario": "paper_edes05", "e_des": 0.5, "mu": 0.4, "duration": 0.1,
            "impacts": float(impacts), "direction": "forward", "phase": phase, "kind": kind,
            "magnitude": magnitude, "status": status, **kw}  # fmt: skip


@pytest.fixture
def drawn(monkeypatch):
    """plot_map's figures, caught as they are saved (no reference walk: no LIP bound)."""
    from matplotlib.figure import Figure

    from lipwalk_drake.analysis import basin_map as bmap

    figures: list = []
    save = Figure.savefig
    monkeypatch.setattr(bmap, "reference_arrays", lambda sc, after, cache=None: {})
    monkeypatch.setattr(Figure, "savefig", lambda self, p, **kw: (figures.append((self, p)),
                                                                 save(self, p, **kw)))  # fmt: skip
    return figures


def test_the_map_draws_one_landing_model_and_says_which(tmp_path, drawn):
    """Rows solved with rigid impacts and with soft landings (``--soft``) in one CSV: each map
    draws the rows of its own model, not the larger of the two."""
    from lipwalk_drake.analysis.basin_map import plot_map
    from lipwalk_drake.scenario import load_scenario

    rows = [
        *(_map_row(0.0, m, "recovered", 1) for m in (0.0, 100.0)),
        _map_row(0.0, 300.0, "recovered", 1, kind="max"),
        _map_row(0.5, 100.0, "recovered", 1),
        *(_map_row(ph, m, "recovered", 0) for ph in (0.0, 0.5) for m in (0.0, 100.0, 200.0)),
        _map_row(0.0, 500.0, "recovered", 0, kind="max"),
    ]
    sc = load_scenario("paper_edes05")
    for impacts, kind, bound in ((True, "rigid impacts", [300.0, 100.0]),
                                 (False, "soft landings", [500.0, 200.0])):  # fmt: skip
        plot_map(rows, tmp_path, [sc], 2.0, 0.1, **({} if impacts else {"impacts": False}))
        ax = drawn[-1][0].axes[0]
        (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "physical bound (found)"]
        np.testing.assert_allclose(line.get_xdata(), [0.0, 0.5])
        np.testing.assert_allclose(line.get_ydata(), bound)
        assert f"({kind})" in ax.get_title()
    (_, p_rigid), (_, p_soft) = drawn
    assert (p_rigid.name, p_soft.name) == ("basin_paper_edes05.png", "basin_paper_edes05_soft.png")


@pytest.mark.parametrize(
    ("maximum", "confirmed", "push", "capped"),
    [
        (600.0, True, 600.0, True),  # the search stopped at its 600 N cap: ">= 600 N"
        (599.5, True, 599.5, True),  # within CAP_TOL = 1 N of it
        (450.0, True, 450.0, False),  # a maximum below the cap is the search's own answer
        (600.0, False, 550.0, False),  # not confirmed at 600 N: bisected 200-600: 400, 500, 550
    ],
)
def test_the_largest_push_says_when_it_is_at_the_search_cap(
    monkeypatch, maximum, confirmed, push, capped
):
    """basin_map._bound with the solver replaced: 200 N recovered on the grid, the maximization
    reaches ``maximum``; the confirmation solve at that magnitude succeeds (``confirmed``) or,
    failing, three bisection solves each succeed."""
    from lipwalk_drake.analysis import basin_map as bmap
    from lipwalk_drake.analysis.basin import PUSH_MAX, Recovery

    assert PUSH_MAX == 600.0
    monkeypatch.setattr(bmap, "max_push", lambda *a, **k: Recovery("recovered", "m", push=maximum))

    def solve(pre, mag, *a, **k):
        ok = confirmed or mag != maximum
        return Recovery("recovered" if ok else "not_found", "m" if ok else None, push=mag)

    monkeypatch.setattr(bmap, "solve_recovery", solve)
    best = Recovery("recovered", "m", push=200.0)
    rec = bmap._bound(None, 1.0, 0.1, bm.BasinLimits(), COARSE, best, {}, ("snopt",))
    assert rec.push == pytest.approx(push) and rec.at_cap is capped


def test_a_max_row_at_the_cap_is_written_and_drawn_as_a_lower_bound(tmp_path, fake_map, drawn,
                                                                    monkeypatch):  # fmt: skip
    from lipwalk_drake.analysis import basin_map as bmap
    from lipwalk_drake.analysis.basin import Recovery
    from lipwalk_drake.scenario import load_scenario

    monkeypatch.setattr(bmap, "_bound", lambda *a: Recovery("recovered", None, push=600.0,
                                                            at_cap=True))  # fmt: skip
    _run(tmp_path, [0.0])
    rows = bmap.read_rows(tmp_path / "basin.csv")
    assert [(r["kind"], r["magnitude"], r["at_cap"]) for r in rows] == [
        ("grid", 0.0, 0.0), ("grid", 100.0, 0.0), ("max", 600.0, 1.0),
    ]  # fmt: skip
    rows.append(_map_row(0.5, 100.0, "recovered", 1))  # a phase whose bound is no cap
    bmap.plot_map(rows, tmp_path, [load_scenario("paper_edes05")], 2.0, 0.1)
    ax = drawn[-1][0].axes[0]
    assert [t.get_text() for t in ax.texts] == ["\u2265 600 N"]
    assert ax.texts[0].xy == (0.0, 600.0)
    assert "at the search's cap (a lower bound)" in ax.get_legend_handles_labels()[1]


def test_a_changed_setting_solves_the_columns_again(tmp_path, fake_map):
    """The rows depend on the whole scenario and the solve's settings, not only on E_des, mu
    and the push duration: a --set that changes the torque limit, the mesh or the time before
    the push must not reuse rows solved under the old ones."""
    from lipwalk_drake.analysis.basin_model import Discretization

    _run(tmp_path, [0.0])
    fake_map.clear()
    _run(tmp_path, [0.0], ["controller.torque_limit=120"])
    assert fake_map == [2.0]
    fake_map.clear()
    _run(tmp_path, [0.0], disc=Discretization(n_push=3))
    assert fake_map == [2.0]
    fake_map.clear()
    _run(tmp_path, [0.0], after=2.5)
    assert fake_map == [2.0]
    fake_map.clear()
    _run(tmp_path, [0.0])  # the first settings: still there, not solved again
    assert fake_map == []


def test_a_column_solved_again_leaves_its_old_rows_out_of_the_file_first(
    tmp_path, fake_map, monkeypatch
):
    """A kill while a column is solved again must not leave its old rows beside new ones (the
    union could look complete and be kept for good)."""
    from lipwalk_drake.analysis import basin_map as bmap

    _run(tmp_path, [0.0, 0.5])  # both columns complete for magnitudes 0 and 100
    path = tmp_path / "basin.csv"

    def killed(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(bmap, "_column", killed)
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, [0.0, 0.5], magnitudes=(0.0, 100.0, 200.0))  # phase 0 is incomplete
    phases = [float(r["phase"]) for r in bmap.read_rows(path)]
    assert phases == [0.5, 0.5, 0.5]  # phase 0's old rows are gone, phase 0.5's kept
