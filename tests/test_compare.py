"""``lipwalk compare`` and ``lipwalk diagram``; the per-step table and the run metrics.

The table is checked against each run's own summary.json and log.npz, read independently of
the analysis code, and against synthetic runs whose answers are known by construction.
"""

from __future__ import annotations

import csv
import json
import os
import re
import stat
import subprocess
import sys

import numpy as np
import pytest
from conftest import DIAGRAMS, REPO
from test_plots import synthetic_run

from lipwalk_drake.analysis import (
    comparison_rows,
    load_run,
    parse_variant,
    run_label,
    run_metrics,
    step_table,
    write_table,
)


def lipwalk(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "lipwalk_drake", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )


# --- synthetic ------------------------------------------------------------------------------


def test_step_table_of_a_known_gait():
    run = synthetic_run(stance_period=0.4)
    s = step_table(run)
    np.testing.assert_array_equal(s["number"], [1, 2, 3, 4, 5])
    np.testing.assert_allclose(s["length"], 0.3)
    np.testing.assert_allclose(s["period"], 0.4, atol=1.5e-3)
    np.testing.assert_allclose(s["L_des"], 0.15)
    # mean of 0.3 + 0.1 sin(t) over each stance after its first 30 ms
    t = run.arrays["t"]
    starts = np.flatnonzero(np.diff(run.arrays["stance"])) + 1
    for k in range(4):
        m = (t >= t[starts[k]] + 0.03) & (t < t[starts[k + 1]])
        assert s["energy"][k] == pytest.approx(np.mean(0.3 + 0.1 * np.sin(t[m])), abs=2e-4)


def test_run_metrics_of_a_known_gait():
    run = synthetic_run(mu=0.5, fell=True)
    m = run_metrics(run)
    assert m["falls"] == 1 and m["fall_time"] == 1.7
    assert m["steps"] == 5
    assert m["speed_last_3s"] == pytest.approx(0.75)  # hip x = 0.75 t
    assert m["peak_friction_ratio"] == pytest.approx(0.3, abs=1e-4)  # |Fx| = 0.3 Fz |sin|
    assert m["mu"] == 0.5
    assert m["max_slip"] == pytest.approx(0.0)  # each stance foot stands still
    assert m["peak_torque"] == pytest.approx(150.0, rel=1e-4)
    assert m["torque_limit"] == 120.0


def test_metrics_without_a_planner_are_nan_not_errors():
    run = synthetic_run(planner=False)
    s = step_table(run)
    assert np.isnan(s["L_des"]).all() and np.isnan(s["planned_length"]).all()
    m = run_metrics(run)
    assert m["steps"] == 5  # stance changes are still counted


def test_write_table_markdown_and_csv(tmp_path):
    a, b = synthetic_run("a"), synthetic_run("b", fell=True)
    rows = comparison_rows([a, b], ["run a", "run b"])
    files = write_table(rows, tmp_path)
    md = files["markdown"].read_text().splitlines()
    assert len(md) == 4 and md[0].startswith("| run |")
    # escaped pipes keep every row at the header's column count
    ncols = md[0].replace("\\|", "").count("|")
    assert all(line.replace("\\|", "").count("|") == ncols for line in md)
    with open(files["csv"]) as f:
        table = list(csv.DictReader(f))
    assert [r["label"] for r in table] == ["run a", "run b"]
    assert [r["falls"] for r in table] == ["0", "1"]
    assert table[0]["fall_time [s]"] == ""  # no fall: an empty cell, not "nan"
    assert "speed_last_3s [m/s]" in table[0] and "peak_torque [N*m]" in table[0]


def _walk_that_speeds_up() -> object:
    """5 s: the hip at 0.5 m/s for 2 s, then 1.0 m/s; the hip orbit energy 0.2 J/kg until
    1.99 s, then 0.45 J/kg; E_des 0.5. Over the run the mean speed is 0.9 m/s."""
    run = synthetic_run(n=5001)
    t = run.arrays["t"]
    x = np.where(t < 2.0, 0.5 * t, 1.0 + (t - 2.0))
    run.arrays["hip_xy"][:, 0] = x
    run.arrays["q"][:, 0] = x
    run.arrays["orbit_energy"] = np.where(t < 1.99, 0.2, 0.45)
    run.scenario.planner.e_des = 0.5
    return run


def test_compare_metrics_are_the_judges_with_its_names():
    from lipwalk_drake import metrics, model
    from lipwalk_drake.analysis.compare import METRIC_NAMES, TABLE_COLUMNS

    run = _walk_that_speeds_up()
    m = run_metrics(run)
    assert m["speed_last_3s"] == pytest.approx(1.0)  # not 0.9, the mean over the run
    assert m["energy_last_3s"] == pytest.approx(0.45)
    assert m["energy_error_last_3s"] == pytest.approx(-0.05)  # signed, not an RMS
    j = metrics.judge_walk(run.arrays, run.scenario.contact.mu, 0.5, model.FOOT_RADIUS)
    assert (m["speed_last_3s"], m["energy_error_last_3s"]) == (j["speed"], j["energy_error"])
    # one name per metric: the judged columns carry METRIC_NAMES, and no two columns share one
    headers = {key: name for key, name, *_ in TABLE_COLUMNS}
    assert headers["speed_last_3s"] == METRIC_NAMES["speed"][0] == "speed, last 3 s"
    assert headers["energy_error_last_3s"] == METRIC_NAMES["energy_error"][0]
    assert len(set(headers.values())) == len(headers)
    assert not any(name in ("mean speed", "energy error (RMS)") for name in headers.values())


def test_parse_variant_keeps_list_values():
    assert parse_variant("") == []
    assert parse_variant("controller.mode=paper") == ["controller.mode=paper"]
    assert parse_variant("a.b=1, c=[0, 1, 2],d.e=x") == ["a.b=1", "c=[0, 1, 2]", "d.e=x"]
    assert run_label("s", ["a=1", "b=2"]) == "s [a=1, b=2]"


# --- real runs through the command line ----------------------------------------------------------


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    proc = lipwalk(
        "compare",
        "bare_plant_hold",
        "--variant",
        "duration=0.3",
        "--variant",
        "duration=1.2,fall.stop_on_fall=true",
        "--out",
        str(out),
        "--quiet",
    )
    assert proc.returncode == 0, proc.stderr
    return out, proc


def test_compare_table_matches_each_runs_summary(compared):
    out, proc = compared
    with open(out / "comparison.csv") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 2
    # each run's own folder, found by the duration it was run with
    by_duration = {}
    for folder in (out / "runs").iterdir():
        summary = json.loads((folder / "summary.json").read_text())
        by_duration[summary["scenario"]["duration"]] = (folder, summary)
    assert sorted(by_duration) == [0.3, 1.2]
    mu = 0.4  # diagrams/bare_plant_hold.yaml's contact.mu
    for row in table:
        duration = float(re.search(r"duration=([\d.]+)", row["label"]).group(1))
        folder, summary = by_duration[duration]
        # the hold controller has no planner: the right leg stays the stance leg, no step
        assert int(row["steps"]) == 0 and summary["steps"] == []
        log = np.load(folder / "log.npz")
        t, x = log["t"], log["hip_xy"][:, 0]
        assert x[0] == 0.0  # Table 2: the hip starts over the stance foot at x = 0
        # runs shorter than 3 s: the last 3 s are the whole run
        assert float(row["speed_last_3s [m/s]"]) == pytest.approx(x[-1] / t[-1])
        assert float(row["peak_torque [N*m]"]) == pytest.approx(np.max(np.abs(log["tau"])))
        # the PD starts on its targets at rest: no torque at t = 0
        assert np.all(log["tau"][0] == 0.0)
        # Coulomb friction: the stance force never leaves the cone |Fx| <= mu Fz
        assert float(row["mu"]) == mu
        assert float(row["peak_friction_ratio"]) <= mu + 1e-9
        if duration == 1.2:  # it fell, and stop_on_fall ended the log there
            assert 0.3 < float(row["fall_time [s]"]) < 1.2
            assert t[-1] == pytest.approx(float(row["fall_time [s]"]), abs=2e-3)
        else:
            assert row["fall_time [s]"] == "" and t[-1] == pytest.approx(0.3)
    # The bare plant tips over at about 0.85 s: standing at 0.3 s, fallen by 1.2 s.
    falls = {row["label"]: int(row["falls"]) for row in table}
    assert falls == {
        "bare_plant_hold [duration=0.3]": 0,
        "bare_plant_hold [duration=1.2, fall.stop_on_fall=true]": 1,
    }
    assert "| bare_plant_hold [duration=0.3] | 0 |" in proc.stdout


def test_compare_again_keeps_only_its_own_runs(compared, tmp_path):
    import shutil

    out, _ = compared
    folder = tmp_path / "again"
    shutil.copytree(out, folder)
    (folder / "notes.txt").write_text("the user's own file")
    assert len(list((folder / "runs").iterdir())) == 2
    proc = lipwalk("compare", "bare_plant_hold", "--set", "duration=0.2", "--out", str(folder))
    assert proc.returncode == 0, proc.stderr
    assert [p.name for p in (folder / "runs").iterdir()] == ["bare_plant_hold"]
    assert len(list(csv.DictReader(open(folder / "comparison.csv")))) == 1
    assert (folder / "notes.txt").is_file()


def test_compare_writes_overlaid_figures(compared):
    out, _ = compared
    for name in ("orbit_energy", "friction", "torques", "steps"):
        for ext in ("png", "svg"):
            assert (out / "figures" / f"{name}.{ext}").stat().st_size > 1000
    svg = (out / "figures" / "orbit_energy.svg").read_text()
    assert "duration=0.3" in svg and "duration=1.2" in svg  # both runs in one legend
    # the limits drawn are the scenario's (bare_plant_hold: mu 0.4, torque limit 150 N*m), once
    friction = (out / "figures" / "friction.svg").read_text()
    assert friction.count("μ = 0.4") == 1
    torques = (out / "figures" / "torques.svg").read_text()
    assert torques.count("limit ±150 N·m") == 1


def test_compare_loads_run_folders(compared, tmp_path):
    out, _ = compared
    folder = next((out / "runs").glob("*0.3*"))
    run = load_run(folder)
    assert run.scenario.duration == 0.3 and run.built is None
    proc = lipwalk("compare", str(folder), str(folder), "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(open(tmp_path / "comparison.csv")))
    assert [r["label"] for r in rows] == [folder.name, folder.name]
    assert not (tmp_path / "runs").exists()  # nothing was simulated


def test_compare_bad_scenario_exits_2(tmp_path):
    proc = lipwalk("compare", "paper_edes05", "--set", "contact.mu=-1", "--out", str(tmp_path))
    assert proc.returncode == 2 and "contact.mu" in proc.stderr
    assert "Traceback" not in proc.stderr


# --- lipwalk diagram -----------------------------------------------------------------------------


def _fake_dot(folder, body: str):
    path = folder / "dot"
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return folder


def _env_with_path(path: str):
    env = dict(os.environ)
    env["PATH"] = path
    return env


def test_diagram_without_dot_writes_text_and_says_so(tmp_path):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    env = _env_with_path(f"{bin_dir}:{os.path.dirname(sys.executable)}:/usr/bin:/bin")
    if any(os.access(os.path.join(p, "dot"), os.X_OK) for p in env["PATH"].split(":")):
        pytest.skip("a real `dot` is on PATH")
    proc = lipwalk(
        "diagram", str(DIAGRAMS / "bare_plant_hold.yaml"), "--out", str(tmp_path), env=env
    )
    assert proc.returncode == 0, proc.stderr
    text = (tmp_path / "diagram.dot").read_text()
    assert text.startswith("digraph") and "joint_pd_standin" in text and "foot_contact" in text
    assert "dot" in proc.stderr and "not installed" in proc.stderr
    assert not (tmp_path / "diagram.svg").exists()


def test_diagram_with_dot_writes_svg(tmp_path):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    # A stand-in `dot`: checks it gets Graphviz text on stdin, answers with an SVG.
    _fake_dot(bin_dir, 'grep -q digraph && echo "<svg xmlns=\\"http://www.w3.org/2000/svg\\"/>"')
    env = _env_with_path(f"{bin_dir}:{os.environ['PATH']}")
    out = tmp_path / "out"
    proc = lipwalk("diagram", "bare_plant_hold", "--out", str(out), env=env)
    assert proc.returncode == 0, proc.stderr
    assert (out / "diagram.svg").read_text().startswith("<svg")
    assert str(out / "diagram.svg") in proc.stdout


def test_diagram_reports_a_failing_dot(tmp_path):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    _fake_dot(bin_dir, "echo 'syntax error' >&2; exit 3")
    env = _env_with_path(f"{bin_dir}:{os.environ['PATH']}")
    proc = lipwalk("diagram", "bare_plant_hold", "--out", str(tmp_path), env=env)
    assert proc.returncode == 0
    assert "syntax error" in proc.stderr and (tmp_path / "diagram.dot").is_file()
    assert not (tmp_path / "diagram.svg").exists()
