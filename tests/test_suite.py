"""The generalization suite: the sampler (ranges, case i independent of N, deterministic), and
two cases run in this process, written, resumed and summarised.

Only seeds 1..5 are used here: the held-out seed of the README is never run while tuning."""

from __future__ import annotations

import dataclasses as dc
import json

import pytest

from lipwalk_drake.analysis import suite
from lipwalk_drake.analysis.executor import SerialExecutor

SEEDS = (1, 2, 3, 4, 5)


def test_every_sampled_parameter_is_inside_its_documented_range():
    cases = [suite.sample_case(seed, i) for seed in SEEDS for i in range(200)]
    for c in cases:
        assert 0.0 <= c.e_des <= 0.6
        assert 0.35 <= c.mu <= 0.9
        assert c.contact_model in ("point", "hydroelastic")
        assert c.approximation in ("sap", "similar")
        assert 0.0005 - 1e-12 <= c.time_step <= 0.002 + 1e-12
        assert round(c.time_step * 1e4, 9) == round(c.time_step * 1e4)  # 0.1 ms grid
        assert 120.0 <= c.torque_limit <= 200.0
        if c.push_force != 0.0:  # 0: no push (a drawn magnitude of 0 N too)
            assert abs(c.push_force) <= 120.0 and 1.5 <= c.push_start <= 5.5
        else:
            assert "pushes=[]" in c.overrides()
    no_push = sum(1 for c in cases if c.push_force == 0.0) / len(cases)
    assert 0.15 < no_push < 0.25  # P_NO_PUSH = 0.2 (plus the rare magnitude of 0)
    backward = sum(1 for c in cases if c.push_force < 0) / len(cases)
    assert 0.35 < backward < 0.45  # half of the pushed 80 %
    for field in ("e_des", "mu", "torque_limit"):  # spread over the range, not a corner
        values = sorted(getattr(c, field) for c in cases)
        lo, hi = values[len(values) // 10], values[9 * len(values) // 10]
        assert hi - lo > 0.6 * (values[-1] - values[0])


def test_case_i_depends_on_seed_and_index_only():
    for seed in SEEDS:
        ten = suite.sample_cases(seed, 10)
        assert suite.sample_cases(seed, 3, start=7) == ten[7:]
        assert suite.sample_cases(seed, 40)[:10] == ten
        assert [c.index for c in ten] == list(range(10))
        assert suite.sample_cases(seed, 10) == ten  # deterministic
    assert suite.sample_cases(1, 10) != suite.sample_cases(2, 10)


def test_a_case_is_the_base_scenario_with_its_overrides():
    from lipwalk_drake.scenario import load_scenario

    c = suite.sample_case(3, 11)
    s = load_scenario("paper_edes05", c.overrides())
    assert s.planner.e_des == c.e_des and s.contact.mu == c.mu
    assert s.plant.time_step == c.time_step and s.controller.torque_limit == c.torque_limit
    assert s.plant.contact_model == c.contact_model
    assert s.plant.discrete_contact_approximation == c.approximation
    assert [(p.force_x, p.start, p.duration) for p in s.pushes] == [
        (c.push_force, c.push_start, 0.1)
    ]


class CountingExecutor(SerialExecutor):
    def __init__(self):
        self.n = 0

    def submit(self, fn, /, *args, **kwargs):
        self.n += 1
        return super().submit(fn, *args, **kwargs)


@pytest.mark.slow
def test_two_cases_run_in_process_write_resume_and_summarise(tmp_path):
    # seed 5, cases 3 and 4 (mu 0.375 and 0.369 are valid scenarios today); 2 s walks
    out = tmp_path / "suite.csv"
    ex = CountingExecutor()
    res = suite.run_suite(
        5, 2, overrides=["duration=2.0"], start=3, out=out, executor=ex, progress=False
    )
    assert ex.n == 2 and res.ran == 2 and res.skipped == 0 and not res.errors
    assert [r["index"] for r in res.results] == [3, 4]
    direct = suite.suite_task(
        {"seed": 5, "index": 4, "base": "paper_edes05", "overrides": ["duration=2.0"]}
    )
    again = res.results[1]
    for k, v in direct.items():  # what the CSV gives back is what the worker returned
        if k != "wall_time":
            assert again[k] == v or (v != v and again[k] != again[k]), k
    case = suite.sample_case(5, 3)
    assert {k: res.results[0][k] for k in dc.asdict(case)} == dc.asdict(case)
    summary = res.files["markdown"].read_text()
    assert "| 3 | " in summary and "| 4 | " in summary and "passed " in summary
    doc = json.loads(res.files["json"].read_text())  # strict JSON (no NaN)
    assert doc["seed"] == 5 and [c["index"] for c in doc["cases"]] == [3, 4]
    # resumed: nothing runs again; one more case runs only that one
    ex = CountingExecutor()
    res2 = suite.run_suite(
        5, 3, overrides=["duration=2.0"], start=3, out=out, executor=ex, progress=False
    )
    assert ex.n == 1 and res2.skipped == 2 and [r["index"] for r in res2.results] == [3, 4, 5]
    assert json.dumps(res2.results[:2]) == json.dumps(res.results)  # NaN == NaN here


def test_cli_rejects_a_bad_base(capsys, tmp_path):
    import argparse

    p = argparse.ArgumentParser()
    suite.add_subparser(p.add_subparsers())
    args = p.parse_args(
        ["suite", "--seed", "1", "--n", "1", "--base", "nosuch", "--out", str(tmp_path / "s.csv")]
    )
    assert args.func(args) == 2
    assert "nosuch" in capsys.readouterr().err
    assert not (tmp_path / "s.csv").exists()
