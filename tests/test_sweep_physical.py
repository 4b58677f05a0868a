"""The physical bound of a ``lipwalk basin`` CSV on the sweep's map and in its summary."""

import argparse
import csv

import numpy as np
import pytest

from lipwalk_drake.analysis.basin_map import COLUMNS as BASIN_COLUMNS
from lipwalk_drake.analysis.sweep import physical as phys
from lipwalk_drake.analysis.sweep.plots import sweep_figures


def _basin_row(phase, magnitude, status, direction="forward", **kw):
    return {
        "scenario": "s",
        "direction": direction,
        "phase": str(phase),
        "magnitude": str(magnitude),
        "status": status,
        **kw,
    }


# phase 0: 0-200 N recovered, a max row at 350 N; phase 0.5: 200 N not found, 150 N recovered;
# phase 1 (only the old columns, no e_des/mu/duration: matches any panel): 100 N
BASIN = [
    *(_basin_row(0.0, m, "recovered", kind="grid") for m in (0, 100, 200)),
    _basin_row(0.0, 350, "recovered", kind="max"),
    _basin_row(0.5, 150, "recovered", e_des="0.5", mu="0.4", duration="0.1"),
    _basin_row(0.5, 200, "not_found", e_des="0.5", mu="0.4", duration="0.1"),
    _basin_row(0.5, 900, "inaccurate", e_des="0.5", mu="0.4", duration="0.1"),
    _basin_row(1.0, 100, "recovered"),
    _basin_row(0.5, 500, "recovered", direction="backward"),
    _basin_row(0.5, 500, "recovered", e_des="0.2", mu="0.4", duration="0.1"),  # other E_des
]
PANEL = ("s", "forward", "0.1", "0.4", "0.5")


def test_the_bound_is_the_largest_recovered_push_per_phase():
    ph, fb = phys.physical_bound(BASIN, *PANEL)
    np.testing.assert_allclose(ph, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(fb, [350.0, 150.0, 100.0])  # not_found / inaccurate do not count
    assert len(phys.physical_bound(BASIN, "other", "forward", "0.1", "0.4", "0.5")[0]) == 0
    # the row for another E_des is no part of this panel's bound, an old row (no e_des) is
    ph2, fb2 = phys.physical_bound(BASIN, "s", "forward", "0.1", "0.4", "0.2")
    np.testing.assert_allclose(fb2, [350.0, 500.0, 100.0])


def test_inside_is_linear_in_phase_and_unjudged_outside_the_phases():
    b = phys.physical_bound(BASIN, *PANEL)
    assert phys.within_physical(b, 0.25, 250.0) is True  # bound 250 N at 0.25
    assert phys.within_physical(b, 0.25, 251.0) is False
    assert phys.within_physical(b, 1.2, 0.0) is None
    assert phys.within_physical((np.array([]), np.array([])), 0.5, 0.0) is None


def _cell(phase, magnitude, survived, direction="forward"):
    return {
        "scenario": "s",
        "base": "b",
        "e_des": "0.5",
        "mu": "0.4",
        "duration": "0.1",
        "direction": direction,
        "phase": str(phase),
        "magnitude": str(magnitude),
        "survived": survived,
        "recovery_steps": "1.0" if survived == "1" else "nan",
    }


def test_the_summary_counts_the_pushes_inside_that_walk_on():
    rows = [
        _cell(0.0, 100, "1"),
        _cell(0.0, 300, "0"),  # inside (350 N), fell
        _cell(0.5, 100, "1"),
        _cell(0.5, 200, "1"),  # above the bound, walked on: the bound is a lower one
        _cell(0.5, 250, "0"),
        _cell(1.2, 50, "1"),  # no bound at that phase
        {**_cell(0.5, 50, ""), "survived": ""},  # no result: left out
        _cell(0.5, 400, "1", direction="backward"),
    ]
    s = phys.physical_summary(rows, BASIN)
    assert s["forward"] == {
        "inside": 3,
        "walk_on": 2,
        "outside": 2,
        "outside_walk_on": 1,
        "unjudged": 1,
    }
    assert s["backward"]["inside"] == 1 and s["backward"]["walk_on"] == 1
    assert s["all"]["inside"] == 4 and s["all"]["walk_on"] == 3
    lines = phys.summary_lines(s)
    assert lines[0].startswith("forward: 2 of 3 pushes inside the physical bound walk on (67 %)")


def test_the_heat_map_draws_the_physical_bound_beside_the_lip_bound():
    rows = [_cell(ph, m, "1") for ph in (0.0, 0.5, 1.0) for m in (0, 100, 200)]
    fig = sweep_figures(rows, {}, BASIN)["0.5"]
    (ax,) = fig.axes
    label = "physical bound (found, rigid impacts)"
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    np.testing.assert_allclose(line.get_ydata(), [350.0, 150.0, 100.0])
    assert ax.get_ylim()[1] >= 350.0  # the bound is shown above the grid
    assert not any(ln.get_label().startswith("physical") for ln in sweep_figures(rows, {})["0.5"]
                   .axes[0].get_lines())  # fmt: skip


def test_a_basin_csv_round_trips_and_a_wrong_file_is_refused(tmp_path):
    path = tmp_path / "basin.csv"
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=BASIN_COLUMNS)
        w.writeheader()
        for r in BASIN:
            w.writerow({c: r.get(c, "") for c in BASIN_COLUMNS})
    back = phys.read_basin(path)
    ph, fb = phys.physical_bound(back, *PANEL)
    np.testing.assert_allclose(fb, [350.0, 150.0, 100.0])
    bad = tmp_path / "sweep.csv"
    bad.write_text("scenario,phase\ns,0\n")
    with pytest.raises(ValueError, match="not a lipwalk basin CSV"):
        phys.read_basin(bad)


def test_sweep_cli_refuses_a_missing_basin_file(tmp_path, capsys):
    from lipwalk_drake.analysis.sweep import cli

    p = argparse.ArgumentParser()
    cli.add_subparser(p.add_subparsers(dest="command"))
    args = p.parse_args(["sweep", "paper_edes05", "--basin", str(tmp_path / "none.csv")])
    assert args.basin == tmp_path / "none.csv" and not args.soft_landings
    assert p.parse_args(["sweep", "paper_edes05", "--soft-landings"]).soft_landings
    assert cli.main(args) == 2
    assert "none.csv" in capsys.readouterr().err


def test_a_phase_where_nothing_was_recovered_bounds_no_cell_next_to_it():
    """Phases 0 and 1 recovered 200 N, phase 0.5 nothing: no bound is known between 0 and 1,
    so no cell there is judged (not a straight line from 200 to 200 N across it)."""
    basin = [
        _basin_row(0.0, 200, "recovered"),
        _basin_row(0.5, 100, "not_found"),
        _basin_row(1.0, 200, "recovered"),
    ]
    ph, fb = phys.physical_bound(basin, "s", "forward", "0.1", "0.4", "0.5")
    assert list(ph) == [0.0, 0.5, 1.0]
    assert fb[0] == 200.0 and np.isnan(fb[1]) and fb[2] == 200.0
    b = (ph, fb)
    assert phys.within_physical(b, 0.0, 150.0) is True  # at a recovered phase
    assert phys.within_physical(b, 1.0, 250.0) is False
    assert phys.within_physical(b, 0.25, 50.0) is None  # beside the empty phase
    assert phys.within_physical(b, 0.5, 50.0) is None
    assert phys.within_physical(b, 0.75, 50.0) is None


def test_rigid_impact_and_soft_landing_rows_make_separate_bounds():
    """``lipwalk basin --soft`` writes into the same CSV: the bound of one landing model (rigid
    impacts unless asked) never takes the other's rows -- in the bound, the summary and the
    heat map, which names the model it drew."""
    basin = [
        _basin_row(0.0, 200, "recovered", impacts="1"),
        _basin_row(0.0, 450, "recovered", impacts="0"),
        _basin_row(0.5, 150, "recovered", impacts="1"),
        _basin_row(0.5, 300, "recovered", impacts="0"),
        _basin_row(1.0, 100, "not_found", impacts="1"),
        _basin_row(1.0, 250, "recovered", impacts="0"),
    ]
    ph, fb = phys.physical_bound(basin, *PANEL)
    assert list(ph) == [0.0, 0.5, 1.0]
    assert fb[0] == 200.0 and fb[1] == 150.0 and np.isnan(fb[2])  # nothing rigid at phase 1
    _, soft = phys.physical_bound(basin, *PANEL, impacts=False)
    np.testing.assert_allclose(soft, [450.0, 300.0, 250.0])
    cells = [_cell(0.0, 300, "1"), _cell(1.0, 200, "1")]
    rigid = phys.physical_summary(cells, basin)["forward"]
    assert (rigid["inside"], rigid["outside"], rigid["unjudged"]) == (0, 1, 1)
    landed = phys.physical_summary(cells, basin, impacts=False)["forward"]
    assert (landed["inside"], landed["walk_on"], landed["outside"]) == (2, 2, 0)
    rows = [_cell(ph, m, "1") for ph in (0.0, 0.5, 1.0) for m in (0, 100, 200)]
    for impacts, want in ((True, [200.0, 150.0, np.nan]), (False, [450.0, 300.0, 250.0])):
        (ax,) = sweep_figures(rows, {}, basin, impacts)["0.5"].axes
        (line,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("physical")]
        kind = "rigid impacts" if impacts else "soft landings"
        assert line.get_label() == f"physical bound (found, {kind})"
        np.testing.assert_allclose(line.get_ydata(), want)


def test_a_bound_at_the_search_cap_is_marked_as_a_lower_bound():
    """A max row with at_cap 1 (the largest-push search stopped at its 600 N cap) is the bound
    at its phase, drawn as ">= 600 N"; a max row below its phase's grid is not marked."""
    basin = [
        _basin_row(0.0, 200, "recovered", kind="grid"),
        _basin_row(0.0, 600, "recovered", kind="max", at_cap="1"),
        _basin_row(0.5, 650, "recovered", kind="grid"),  # the grid went beyond the cap
        _basin_row(0.5, 600, "recovered", kind="max", at_cap="1"),
        _basin_row(1.0, 300, "recovered", kind="max", at_cap="0"),
    ]
    assert phys.capped_points(basin, *PANEL) == [(0.0, 600.0)]
    assert phys.at_cap({"at_cap": 1.0}) and not phys.at_cap({}) and not phys.at_cap({"at_cap": ""})
    rows = [_cell(ph, m, "1") for ph in (0.0, 0.5, 1.0) for m in (0, 100, 200)]
    (ax,) = sweep_figures(rows, {}, basin)["0.5"].axes
    assert [(t.get_text(), t.xy) for t in ax.texts if t.get_text().startswith("\u2265")] == [
        ("\u2265 600 N", (0.0, 600.0))
    ]
