"""Figures: files in both formats, the axes a reader needs (labels with units, limits, the push).

Synthetic runs with known content (a push, a fall, NaN planner channels, chosen mu and torque
limit), so every check compares against what was put in, not what the code produced.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.patches import Polygon, Rectangle  # noqa: E402

from lipwalk_drake import plots  # noqa: E402
from lipwalk_drake.scenario import Push, Scenario  # noqa: E402
from lipwalk_drake.simulate import Run  # noqa: E402

UNIT = re.compile(r"\[[^\]]+\]")


def synthetic_run(
    name="synthetic",
    n=2001,
    dt=0.001,
    mu=0.5,
    torque_limit=120.0,
    push=(0.8, 0.1, 100.0),
    fell=False,
    planner=True,
    stance_period=0.4,
) -> Run:
    """A 2 s run: alternating stance every ``stance_period`` s, feet 0.3 m apart per step."""
    t = np.arange(n) * dt
    s = Scenario(name=name, duration=float(t[-1]))
    s.contact.mu = mu
    s.controller.torque_limit = torque_limit
    if push is not None:
        s.pushes = [Push(force_x=push[2], start=push[0], duration=push[1])]
    stance = (np.floor(t / stance_period).astype(int) % 2).astype(np.int8)
    k = np.floor(t / stance_period)
    stance_foot_x = 0.3 * k
    hip_x = 0.75 * t
    fz = np.full(n, 380.0)
    fx = 0.3 * fz * np.sin(2 * np.pi * t / stance_period)
    force = np.stack([fx, fz], axis=1)
    zero = np.zeros((n, 2))
    left = stance == 1
    tau = np.stack([150.0 * np.sin(t + j) for j in range(4)], axis=1)
    pushes = np.zeros((n, 2))
    if push is not None:
        pushes[(t >= push[0]) & (t < push[0] + push[1]), 0] = push[2]
    arrays = {
        "t": t,
        "q": np.zeros((n, 7)),
        "v": np.zeros((n, 7)),
        "tau": tau,
        "hip_xy": np.stack([hip_x, np.full(n, 0.76)], axis=1),
        "foot_right_xy": np.stack([stance_foot_x, np.full(n, 0.01)], axis=1),
        "foot_left_xy": np.stack([stance_foot_x, np.full(n, 0.01)], axis=1),
        "com_xy": np.stack([hip_x, np.full(n, 0.6)], axis=1),
        "force_right": np.where(left[:, None], zero, force),
        "force_left": np.where(left[:, None], force, zero),
        "push": pushes,
        "stance": stance,
        "stance_foot_x": stance_foot_x,
        "step_lengths": np.full((n, 2), 0.15 if planner else np.nan),
        "orbit_energy": 0.3 + 0.1 * np.sin(t),
        "planner_energy": np.full(n, 0.3 if planner else np.nan),
    }
    arrays["q"][:, 0] = hip_x
    arrays["q"][:, 1] = 0.76
    changes = np.flatnonzero(np.diff(stance)) + 1
    steps = [
        {
            "t": float(t[i]),
            "stance_foot_x": float(stance_foot_x[i]),
            "L_des": 0.15 if planner else None,
            "E": float(arrays["orbit_energy"][i]),
        }
        for i in changes
    ]
    return Run(
        scenario=s,
        arrays=arrays,
        steps=steps,
        fell=fell,
        fall_time=1.7 if fell else None,
        fall_cause="hip_too_low" if fell else None,
        wall_time=0.0,
    )


def _push_spans(ax):
    """(x0, x1) of the axvspan rectangles/polygons on ``ax``."""
    spans = []
    for p in ax.patches:
        if isinstance(p, Rectangle):
            spans.append((p.get_x(), p.get_x() + p.get_width()))
        elif isinstance(p, Polygon):
            xy = p.get_xy()
            spans.append((xy[:, 0].min(), xy[:, 0].max()))
    return spans


def _hlines(ax):
    """y values of horizontal lines spanning the axes (axhline)."""
    out = []
    for line in ax.get_lines():
        y = np.asarray(line.get_ydata(), dtype=float)
        if y.size == 2 and y[0] == y[1] and tuple(line.get_xdata()) == (0, 1):
            out.append(float(y[0]))
    return out


@pytest.mark.parametrize("make", list(plots.FIGURES.values()), ids=list(plots.FIGURES))
def test_every_axis_is_labelled_with_units(make):
    fig = make([synthetic_run()])
    for ax in fig.axes:
        if not ax.get_visible() or not ax.get_ylabel():
            continue
        assert UNIT.search(ax.get_ylabel()), ax.get_ylabel()
    xlabels = [ax.get_xlabel() for ax in fig.axes if ax.get_xlabel()]
    assert xlabels and all(UNIT.search(x) for x in xlabels), xlabels
    assert all(ax.get_ylabel() for ax in fig.axes), "an axes has no y label"


@pytest.mark.parametrize(
    "make",
    [plots.orbit_energy_figure, plots.friction_figure, plots.torque_figure],
    ids=["orbit_energy", "friction", "torques"],
)
def test_the_push_is_shaded_on_every_time_plot(make):
    fig = make([synthetic_run(push=(0.8, 0.1, 100.0))])
    for ax in fig.axes:
        spans = _push_spans(ax)
        assert any(abs(a - 0.8) < 1e-9 and abs(b - 0.9) < 1e-9 for a, b in spans), spans
    fig = make([synthetic_run(push=None)])
    assert all(not _push_spans(ax) for ax in fig.axes)


def test_torque_limits_are_drawn_at_the_scenarios_limit():
    fig = plots.torque_figure([synthetic_run(torque_limit=120.0)])
    assert len(fig.axes) == 4
    titles = sorted(ax.get_title() for ax in fig.axes)
    assert titles == sorted(plots.JOINT_LABELS)
    for ax in fig.axes:
        assert {120.0, -120.0} <= set(_hlines(ax))


def test_friction_bounds_are_mu_times_fz():
    run = synthetic_run(mu=0.5)
    fig = plots.friction_figure([run])
    ax_f, ax_r = fig.axes
    # the +-mu Fz curves: every stance sample has Fz = 380 N
    ys = [np.asarray(line.get_ydata(), float) for line in ax_f.get_lines()]
    assert any(np.allclose(y, 0.5 * 380.0) for y in ys)
    assert any(np.allclose(y, -0.5 * 380.0) for y in ys)
    assert 0.5 in _hlines(ax_r)
    ratio = [
        np.asarray(line.get_ydata(), float)
        for line in ax_r.get_lines()
        if len(line.get_ydata()) > 2
    ]
    assert np.nanmax(ratio[0]) == pytest.approx(0.3, abs=1e-3)  # |Fx|/Fz = 0.3 |sin|


def test_orbit_energy_draws_e_des_and_e_max():
    from lipwalk_drake import lip

    run = synthetic_run(mu=0.5)
    run.scenario.planner.e_des = 0.25
    run.scenario.controller.mode = "paper"  # the paper's hip LIP: X = 0.5 mu_plan H (eq 11)
    run.scenario.planner.mu_design = 0.6  # the plan counts on min(mu, mu_design) = 0.5
    fig = plots.orbit_energy_figure([run])
    (ax,) = fig.axes
    lines = _hlines(ax)
    assert 0.25 in lines
    # eq (12) with T_min = sqrt(6 * 4 X / a) (no weight transfer in paper mode), a = the
    # hip torque limit (synthetic_run: 120 N m) x 0.8 m over the stretched leg's hip inertia
    a = 120 * 0.8 / (2 * 0.06766 + 5.024 * (0.2**2 + 0.6**2))
    x = 0.5 * 0.5 * 0.75
    e_max = lip.e_max(x, (24 * x / a) ** 0.5, 0.75)
    assert any(abs(y - e_max) < 1e-5 for y in lines), (lines, e_max)
    # A floor with more friction than the plan counts on does not raise E_max.
    run.scenario.planner.mu_design = 0.4
    lines = _hlines(plots.orbit_energy_figure([run]).axes[0])
    x = 0.5 * 0.4 * 0.75
    e_max = lip.e_max(x, (24 * x / a) ** 0.5, 0.75)
    assert any(abs(y - e_max) < 1e-5 for y in lines), (lines, e_max)


def test_a_fall_is_marked():
    fig = plots.orbit_energy_figure([synthetic_run(fell=True)])
    xs = [
        float(line.get_xdata()[0])
        for line in fig.axes[0].get_lines()
        if tuple(line.get_ydata()) == (0, 1)
    ]
    assert 1.7 in xs


def test_steps_figure_against_step_number():
    run = synthetic_run(stance_period=0.4)  # changes at 0.4, 0.8, 1.2, 1.6, 2.0 s
    fig = plots.steps_figure([run])
    ax_l, ax_p, ax_e = fig.axes
    (length,) = [line for line in ax_l.get_lines() if line.get_label().endswith("foot to foot")]
    assert list(length.get_xdata()) == [1, 2, 3, 4, 5]
    np.testing.assert_allclose(length.get_ydata(), 0.3)  # feet 0.3 m apart, by construction
    (period,) = [line for line in ax_p.get_lines() if len(line.get_xdata()) == 5]
    np.testing.assert_allclose(period.get_ydata(), 0.4, atol=1.5e-3)


def test_nan_planner_channels_do_not_break_any_figure(tmp_path):
    run = synthetic_run(planner=False, push=None)
    written = plots.write_figures(run, tmp_path)
    assert len(written) == 2 * len(plots.FIGURES)


def test_write_figures_png_and_svg(tmp_path):
    written = plots.write_figures(synthetic_run(), tmp_path / "figures")
    for name in plots.FIGURES:
        png = tmp_path / "figures" / f"{name}.png"
        svg = tmp_path / "figures" / f"{name}.svg"
        assert png in written and svg in written
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        root = ET.parse(svg).getroot()
        assert root.tag.endswith("svg")
    assert not list((tmp_path / "figures").glob(".*")), "temporary files left behind"


def test_comparison_overlays_runs_on_the_same_axes():
    a, b = synthetic_run("a"), synthetic_run("b")
    a.scenario.planner.e_des, b.scenario.planner.e_des = 0.0, 0.5
    fig = plots.orbit_energy_figure([a, b], ["E_des = 0", "E_des = 0.5"])
    (ax,) = fig.axes
    labels = [line.get_label() for line in ax.get_lines()]
    assert any(lab.startswith("E_des = 0:") for lab in labels)
    assert any(lab.startswith("E_des = 0.5:") for lab in labels)
    assert {0.0, 0.5} <= set(_hlines(ax))
    with pytest.raises(ValueError):
        plots.orbit_energy_figure([a, b], ["only one"])


def test_snapshot_figure_draws_the_scene():
    run = synthetic_run()
    fig = plots.snapshot_figure(run, 0.85)  # during the push
    (ax,) = fig.axes
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("push" in lab for lab in labels)
    assert any("friction cone" in lab for lab in labels)
    assert "world x [m]" == ax.get_xlabel()


def test_lipwalk_run_writes_figures(tmp_path):
    import subprocess
    import sys

    from conftest import REPO

    def lipwalk(*args):
        return subprocess.run(
            [sys.executable, "-m", "lipwalk_drake", "run", "bare_plant_hold", *args],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=600,
        )

    proc = lipwalk("--out", str(tmp_path / "a"), "--set", "duration=0.2", "--no-replay")
    assert proc.returncode == 0, proc.stderr
    for name in plots.FIGURES:
        for ext in ("png", "svg"):
            assert (tmp_path / "a" / "figures" / f"{name}.{ext}").stat().st_size > 1000
    assert str(tmp_path / "a" / "figures") in proc.stdout
    proc = lipwalk(
        "--out", str(tmp_path / "b"), "--set", "duration=0.2", "--no-replay", "--no-figures"
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "b" / "log.npz").is_file() and not (tmp_path / "b" / "figures").exists()


# --- issue 14: the data stays on the axes, the legend off the curves -------------------------


def test_orbit_energy_axis_holds_the_post_push_peak():
    from lipwalk_drake.analysis.compare import e_max_of

    run = synthetic_run()
    t = run.arrays["t"]
    e = run.arrays["orbit_energy"].copy()
    peak = (t >= 0.95) & (t < 0.965)  # a 15 ms spike after the push: under 1 % of the samples
    top = e_max_of(run.scenario) + 0.5  # above every line the figure draws
    e[peak] = top
    run.arrays["orbit_energy"] = e
    (ax,) = plots.orbit_energy_figure([run]).axes
    low, high = ax.get_ylim()
    assert high >= top and low <= np.nanmin(e)


def test_a_falls_wild_tail_does_not_squash_the_energy_axis():
    run = synthetic_run(fell=True)  # falls at 1.7 s
    t = run.arrays["t"]
    e = run.arrays["orbit_energy"].copy()
    e[t > 1.65] = 1e4  # the last samples before and after the fall blow up
    run.arrays["orbit_energy"] = e
    (ax,) = plots.orbit_energy_figure([run]).axes
    assert ax.get_ylim()[1] < 5.0


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


@pytest.mark.parametrize("make", list(plots.FIGURES.values()), ids=list(plots.FIGURES))
def test_with_many_runs_the_legend_covers_no_curves(make):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    names = [f"a_long_scenario_name_{i} [controller.mode=completed]" for i in range(6)]
    runs = [synthetic_run(name) for name in names]
    fig = make(runs)
    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    assert legends
    frame = fig.bbox
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            assert not _overlaps(box, ax.get_window_extent(renderer)), ax.get_title()
        # and the legend itself is inside the figure, not cut off
        assert box.x0 >= frame.x0 - 1 and box.x1 <= frame.x1 + 1 and box.y0 >= frame.y0 - 1
    # every run is named in the legend
    text = " ".join(t.get_text() for legend in legends for t in legend.get_texts())
    for r in runs:
        assert r.scenario.name in text
