"""Comparison study: the energy error, the Markdown table, resuming, and one small study."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lipwalk_drake.analysis import study
from lipwalk_drake.analysis.sweep import SerialExecutor


def test_steady_energy_error_is_the_rms_over_late_complete_stances():
    t = np.arange(0.0, 4.0, 0.001)
    stance = (t // 1.0).astype(np.int8) % 2
    energy = np.select([t < 1, t < 2, t < 3], [0.9, 0.6, 0.3], 0.0)
    a = {"t": t, "stance": stance, "planner_energy": energy, "orbit_energy": energy}
    # complete stances start at 0, 1, 2 (the one from 3 is cut); from t = 1: 0.6 and 0.3
    assert study.steady_energy_error(a, 0.5, 1.0) == pytest.approx(math.sqrt((0.01 + 0.04) / 2))
    assert math.isnan(study.steady_energy_error(a, 0.5, 2.5))


def _row(**kw):
    base = dict(
        scenario="paper_edes05",
        contact="point",
        approx="sap",
        time_step="0.001",
        mode="completed",
        duration="8.0",
        fell="0",
        fall_time="nan",
        fall_cause="",
        steps="20",
        max_slip="0.005",
        peak_friction_ratio="0.35",
        mu="0.4",
        planner_energy_error="0.02",
        e_target="0.5",
        wall_time="5.0",
    )
    base.update(kw)
    return base


def _cells(line: str) -> int:
    return len(line.replace("\\|", "").strip().strip("|").split("|"))


def test_markdown_table_rows_line_up():
    rows = [
        _row(),
        _row(
            mode="paper",
            fell="1",
            fall_time="0.12",
            fall_cause="torso_pitch",
            planner_energy_error="nan",
        ),
    ]
    md = study.markdown(rows)
    tables = [[ln for ln in block.splitlines() if ln.startswith("|")] for block in md.split("\n\n")]
    tables = [t for t in tables if t]
    assert len(tables) == 2
    for t in tables:
        assert len({_cells(ln) for ln in t}) == 1
    assert "| mode | paper | 1 / 1 |" in md
    assert "at 0.12 s (torso_pitch)" in md and "| 5.0 |" in md


class CountingExecutor(SerialExecutor):
    def __init__(self):
        self.n = 0

    def submit(self, fn, /, *args, **kwargs):
        self.n += 1
        return super().submit(fn, *args, **kwargs)


def test_small_study_runs_once_and_resumes(tmp_path):
    from lipwalk_drake.scenario import load_scenario
    from lipwalk_drake.simulate import run

    factors = {
        "scenario": ["paper_edes05"],
        "contact": ["point"],
        "approx": ["sap", "lagged"],
        "time_step": ["0.002"],
        "mode": ["completed"],
    }
    ex = CountingExecutor()
    rows = study.run_study(factors, tmp_path, duration=0.4, executor=ex, progress=False)
    assert ex.n == 2 and [r["approx"] for r in rows] == ["sap", "lagged"]
    for r in rows:
        assert r["time_step"] == "0.002" and r["fell"] == "0"  # 0.4 s of walking: no fall
        # Coulomb friction keeps the stance force in the cone, mu = 0.4: the foot sticks
        assert float(r["mu"]) == 0.4 and float(r["peak_friction_ratio"]) <= 0.4 + 1e-9
        assert float(r["max_slip"]) < 1e-3
        # the planner tracks max(E_des = 0.5, e_floor = 0.15) J/kg
        assert float(r["e_target"]) == 0.5
        # the push ends at 2.6 s, so the error counts stances from 2.6 + 1.5 s: none in 0.4 s
        assert r["planner_energy_error"] == "nan"
    # each row is its own combination: the lagged row is the direct run with those settings
    # (the two approximations give different contact forces, so a row of the wrong one fails)
    direct = run(
        load_scenario(
            "paper_edes05",
            [
                "output.meshcat=false",
                "plant.discrete_contact_approximation=lagged",
                "plant.time_step=0.002",
                "duration=0.4",
            ],
        ),
        progress=False,
    )
    from lipwalk_drake.analysis.measures import measure

    ratio = measure(direct.arrays, 0.0)["peak_friction_ratio"]
    assert float(rows[1]["peak_friction_ratio"]) == pytest.approx(ratio, rel=1e-9)
    assert float(rows[0]["peak_friction_ratio"]) != pytest.approx(ratio, rel=1e-9)
    md = (tmp_path / "study.md").read_text()
    assert md.count("| paper_edes05 | point |") == 2
    ex = CountingExecutor()
    again = study.run_study(factors, tmp_path, duration=0.4, executor=ex, progress=False)
    assert ex.n == 0 and again == rows


def test_cli_rejects_a_bad_level(capsys, tmp_path):
    import argparse

    p = argparse.ArgumentParser()
    study.add_subparser(p.add_subparsers())
    args = p.parse_args(["study", "--approx", "tamsi", "--out", str(tmp_path), "--workers", "0"])
    assert args.func(args) == 2
    assert "discrete_contact_approximation" in capsys.readouterr().err


def test_bad_input_creates_no_output_folder(capsys, tmp_path):
    import argparse

    p = argparse.ArgumentParser()
    study.add_subparser(p.add_subparsers())
    out = tmp_path / "out" / "study"
    args = p.parse_args(["study", "--set", "planner.e_dez=1", "--out", str(out), "--workers", "0"])
    assert args.func(args) == 2
    assert "planner.e_des" in capsys.readouterr().err  # the nearest field is named
    assert not (tmp_path / "out").exists()


def test_markdown_names_the_planner_energy_error_and_reads_old_tables(tmp_path):
    rows = [_row()]
    assert "planner_energy_error" in study.STUDY_COLUMNS
    assert "energy_error" not in study.STUDY_COLUMNS
    md = study.markdown(rows)
    assert "median planner energy error [J/kg]" in md and "| 0.020 (0.5) |" in md
    # a study.csv of before the rename still resumes, its values under the new name
    old = {k if k != "planner_energy_error" else "energy_error": v for k, v in _row().items()}
    assert study._renamed(old)["planner_energy_error"] == "0.02"
