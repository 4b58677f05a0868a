"""The paper's section-5 figures, from one run or several on the same axes (matplotlib only).

Every function builds a ``matplotlib.figure.Figure`` directly (no pyplot, so no GUI backend and
no global state: safe under ``MPLBACKEND=Agg``, in tests and in worker processes) and takes a
sequence of runs, drawn in the colour cycle; one run is a sequence of one.

* :func:`orbit_energy_figure` -- the hip's orbit energy (eq 3) against E_des (Fig 6);
* :func:`friction_figure` -- the stance foot's tangential force inside +-mu Fz, and |Fx|/Fz
  against mu (Fig 7);
* :func:`torque_figure` -- the four joint torques with their limits (Figs 8-9);
* :func:`steps_figure` -- step length, step period and per-step energy against step number.

On every time plot the push interval is shaded and a fall is marked. Each figure has one
legend, below its axes (never over the curves, however many runs), and its y range holds every
value up to :data:`FALL_MARGIN` s before a fall (the fall itself is marked, its last wild
samples may leave the axes). Units: s, m, N, N*m, J/kg.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from lipwalk_drake.analysis.measures import (
    e_bound_of,
    e_max_of,
    push_intervals,
    stance_force,
    step_table,
)

if TYPE_CHECKING:  # pragma: no cover
    from lipwalk_drake.simulate import Run

__all__ = [
    "FIGURES",
    "JOINT_LABELS",
    "friction_figure",
    "orbit_energy_figure",
    "save_figure",
    "snapshot_figure",
    "steps_figure",
    "to_png",
    "torque_figure",
    "write_comparison_figures",
    "write_figures",
]

JOINT_LABELS = ("right hip", "right knee", "left hip", "left knee")
PUSH_COLOR = "#f4a261"
LIMIT_COLOR = "tab:green"
FALL_COLOR = "tab:red"
#: Samples this long [s] before a fall are left out of a figure's y range.
FALL_MARGIN = 0.1


def _colors(n: int) -> list[str]:
    cycle = ["tab:blue", "tab:red", "tab:purple", "tab:orange", "tab:brown", "tab:cyan"]
    return [cycle[i % len(cycle)] for i in range(n)]


def _labels(runs: Sequence[Run], labels: Sequence[str] | None) -> list[str]:
    if labels is not None:
        if len(labels) != len(runs):
            raise ValueError(f"{len(labels)} labels for {len(runs)} runs")
        return list(labels)
    return [r.scenario.name for r in runs]


def _decorate_time(ax: Axes, runs: Sequence[Run], legend_once: list[bool]) -> None:
    """Shade every push interval and mark every fall (one legend entry each)."""
    seen: set[tuple[float, float]] = set()
    for r in runs:
        for a, b, fx, fz in push_intervals(r):
            if (a, b) in seen:
                continue
            seen.add((a, b))
            label = None
            if not legend_once[0]:
                label = f"push {fx:+.0f} N" + (f", {fz:+.0f} N up" if fz else "")
                legend_once[0] = True
            ax.axvspan(a, b, color=PUSH_COLOR, alpha=0.35, lw=0, label=label, zorder=0)
        if r.fell and r.fall_time is not None:
            label = None if legend_once[1] else "fall"
            legend_once[1] = True
            ax.axvline(r.fall_time, color=FALL_COLOR, ls=":", lw=1.2, label=label)


def _time_axes(axes: Sequence[Axes], runs: Sequence[Run]) -> None:
    for ax in axes:
        _decorate_time(ax, runs, [False, False])
        ax.grid(True, alpha=0.3)
    t_end = max((float(r.arrays["t"][-1]) for r in runs if len(r.arrays["t"])), default=1.0)
    t_start = min((float(r.arrays["t"][0]) for r in runs if len(r.arrays["t"])), default=0.0)
    for ax in axes:
        ax.set_xlim(t_start, max(t_end, t_start + 1e-3))
    axes[-1].set_xlabel("time t [s]")


def _before_fall(run: Run, values: np.ndarray) -> np.ndarray:
    """The finite ``values`` (one per sample, any trailing shape) of the samples up to
    :data:`FALL_MARGIN` s before the run's fall (all of them when it did not fall)."""
    v = np.asarray(values, dtype=float)
    t = np.asarray(run.arrays["t"], dtype=float)
    if run.fell and run.fall_time is not None:
        v = v[t < float(run.fall_time) - FALL_MARGIN]
    v = v.reshape(-1)
    return v[np.isfinite(v)]


def _value_range(chunks: Sequence[np.ndarray], marks: Sequence[float] = ()) -> tuple[float, float]:
    """(low, high) over every value of ``chunks`` and the horizontal ``marks``, padded by 8 %;
    (0, 1) when there is nothing."""
    values = np.concatenate([np.asarray(c, float).reshape(-1) for c in chunks] + [np.zeros(0)])
    values = np.concatenate([values, np.asarray(marks, float)])
    values = values[np.isfinite(values)]
    if not values.size:
        return 0.0, 1.0
    lo, hi = float(values.min()), float(values.max())
    pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.1
    return lo - pad, hi + pad


def _legend_below(fig: Figure, axes: Sequence[Axes]) -> None:
    """One legend for the whole figure, below its axes (every distinct label of ``axes`` in
    order); the figure grows by the legend's height so the axes keep theirs."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab and not lab.startswith("_") and lab not in labels:
                handles.append(h)
                labels.append(lab)
    if not labels:
        return
    width, height = fig.get_size_inches()
    longest = max(len(lab) for lab in labels)
    ncol = max(1, min(4, len(labels), int(width / (0.05 * longest + 0.6))))
    rows = math.ceil(len(labels) / ncol)
    fig.set_size_inches(width, height + 0.17 * rows + 0.15)
    fig.legend(handles, labels, loc="outside lower center", ncol=ncol, fontsize=7, frameon=False)


def orbit_energy_figure(runs: Sequence[Run], labels: Sequence[str] | None = None) -> Figure:
    """Fig 6: the hip's orbit energy about the stance foot (eq 3, y0 = H) against E_des.

    Per run: the hip orbit energy (solid), its E_des (dashed, same colour) and, when the
    planner logged one, the planner's own orbit energy of its LIP point (thin). E_max of eq (12)
    is dotted. Energies in J/kg.
    """
    labels = _labels(runs, labels)
    fig = Figure(figsize=(8.0, 4.2), layout="constrained")
    ax = fig.add_subplot()
    e_max_drawn: set[float] = set()
    for r, lab, c in zip(runs, labels, _colors(len(runs)), strict=True):
        t = r.arrays["t"]
        ax.plot(t, r.arrays["orbit_energy"], color=c, lw=1.3, label=f"{lab}: hip E (eq 3)")
        pe = np.asarray(r.arrays["planner_energy"], dtype=float)  # NaN without a planner
        if np.isfinite(pe).any():
            ax.plot(t, pe, color=c, lw=0.8, alpha=0.6, label=f"{lab}: planner's LIP-point E")
        e_des = r.scenario.planner.e_des
        ax.axhline(e_des, color=c, ls="--", lw=1.0, label=f"{lab}: E_des = {e_des:g}")
        e_max = round(e_max_of(r.scenario), 6)
        if e_max not in e_max_drawn:
            e_max_drawn.add(e_max)
            ax.axhline(e_max, color="0.4", ls=":", lw=1.0, label=f"E_max = {e_max:.3f} (eq 12)")
    _time_axes([ax], runs)
    ax.set_ylabel("orbit energy E [J/kg]")
    ax.set_title("Hip orbit energy (paper Fig. 6)")
    # Every value (the post-push peak too) but a fall's last wild samples; 0, E_des and E_max.
    chunks = [_before_fall(r, r.arrays["orbit_energy"]) for r in runs]
    chunks += [_before_fall(r, r.arrays["planner_energy"]) for r in runs]
    marks = [0.0, *(r.scenario.planner.e_des for r in runs), *e_max_drawn]
    ax.set_ylim(*_value_range(chunks, marks))
    _legend_below(fig, [ax])
    return fig


def friction_figure(runs: Sequence[Run], labels: Sequence[str] | None = None) -> Figure:
    """Fig 7: the stance foot's tangential force Fx inside +-mu Fz, and |Fx|/Fz against mu.

    Top: Fx [N] (solid) and the friction bounds +-mu Fz [N] (dashed, mu from the scenario's
    contact). Bottom: the required friction coefficient |Fx|/Fz (eq 7) while the foot is loaded
    (Fz > 20 N) and mu (dashed); samples within 30 ms of a touchdown (which the contact
    consistency target leaves out) are drawn faint. Contact is consistent while the solid lines
    stay inside; |Fx|/Fz at mu means the foot slides.
    """
    from lipwalk_drake import metrics
    from lipwalk_drake.analysis.measures import FZ_LOADED

    labels = _labels(runs, labels)
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    ax_f, ax_r = fig.subplots(2, 1, sharex=True)
    mus: set[float] = set()
    forces: list[np.ndarray] = []  # per run: Fx and +mu Fz before the fall, for the y range
    for r, lab, c in zip(runs, labels, _colors(len(runs)), strict=True):
        t = r.arrays["t"]
        f = stance_force(r)
        mu = float(r.scenario.contact.mu)
        forces += [_before_fall(r, f[:, 0]), _before_fall(r, mu * f[:, 1])]
        ax_f.plot(t, f[:, 0], color=c, lw=1.0, label=f"{lab}: stance Fx")
        cb = LIMIT_COLOR if len(runs) == 1 else c
        ax_f.plot(t, mu * f[:, 1], color=cb, ls="--", lw=0.8, label=f"{lab}: ±μ·Fz")
        ax_f.plot(t, -mu * f[:, 1], color=cb, ls="--", lw=0.8)
        judged = metrics.consistency_ratio(r.arrays, fz_min=FZ_LOADED)
        raw = metrics.friction_ratio(f, FZ_LOADED)
        raw[np.isfinite(judged)] = np.nan
        ax_r.plot(t, judged, color=c, lw=1.0, label=f"{lab}: |Fx|/Fz")
        ax_r.plot(
            t,
            raw,
            color=c,
            lw=0.6,
            alpha=0.3,
            label=f"{lab}: within 30 ms of a touchdown" if len(runs) == 1 else None,
        )
        if mu not in mus:
            mus.add(mu)
            ax_r.axhline(mu, color=LIMIT_COLOR, ls="--", lw=1.2, label=f"μ = {mu:g}")
    _time_axes([ax_f, ax_r], runs)
    ax_f.set_ylabel("stance-foot force [N]")
    ax_f.set_title("Stance-foot tangential force and the friction cone (paper Fig. 7)")
    lo, hi = _value_range(forces)
    bound = max(abs(lo), abs(hi))  # the cone is symmetric: so is the axis
    ax_f.set_ylim(-bound, bound)
    ax_r.set_ylabel("|Fx| / Fz [-]")
    ax_r.set_ylim(0.0, max(1.5 * max(mus), 0.1))
    _legend_below(fig, [ax_f, ax_r])
    return fig


def torque_figure(runs: Sequence[Run], labels: Sequence[str] | None = None) -> Figure:
    """Figs 8-9: the four joint torques [N*m] with +-torque_limit (the scenario's controller)."""
    labels = _labels(runs, labels)
    fig = Figure(figsize=(9.0, 6.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True, sharey=True).ravel()
    limits: set[float] = set()
    for r, lab, c in zip(runs, labels, _colors(len(runs)), strict=True):
        tau = np.asarray(r.arrays["tau"], dtype=float)
        for j, ax in enumerate(axes):
            ax.plot(r.arrays["t"], tau[:, j], color=c, lw=0.9, label=lab)
        limits.add(float(r.scenario.controller.torque_limit))
    for j, ax in enumerate(axes):
        for k, lim in enumerate(sorted(limits)):
            label = f"limit ±{lim:g} N·m" if k == 0 or len(limits) > 1 else None
            ax.axhline(lim, color=LIMIT_COLOR, ls="--", lw=1.1, label=label)
            ax.axhline(-lim, color=LIMIT_COLOR, ls="--", lw=1.1)
        ax.set_title(JOINT_LABELS[j], fontsize=10)
        ax.set_ylabel("torque τ [N·m]")
    _time_axes(list(axes), runs)
    for ax in axes[:2]:
        ax.set_xlabel("")
    axes[2].set_xlabel(axes[3].get_xlabel())
    lim = max(limits) if limits else 1.0
    axes[0].set_ylim(-1.3 * lim, 1.3 * lim)
    fig.suptitle("Joint torques and their limits (paper Figs. 8-9)")
    _legend_below(fig, list(axes))
    return fig


def steps_figure(runs: Sequence[Run], labels: Sequence[str] | None = None) -> Figure:
    """Step length [m], step period [s] and per-step hip orbit energy [J/kg] against step number.

    Step length is the new stance foot's x minus the previous one; the planned one, X + L_des
    (eqs 11, 18), is drawn as open markers (when the planner logged L_des). The period panel
    shows T_min; the energy panel (mean over each stance, touchdown transient left out) shows
    E_des and E_max.
    """
    labels = _labels(runs, labels)
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    ax_l, ax_p, ax_e = fig.subplots(3, 1, sharex=True)
    t_mins: set[float] = set()
    e_marks: set[tuple[str, float]] = set()
    for r, lab, c in zip(runs, labels, _colors(len(runs)), strict=True):
        s = step_table(r)
        n = s["number"]
        ax_l.plot(n, s["length"], "o-", color=c, ms=4, lw=1.0, label=f"{lab}: foot to foot")
        if np.isfinite(s["planned_length"]).any():
            ax_l.plot(
                n, s["planned_length"], "s", mfc="none", color=c, ms=5, label=f"{lab}: X + L_des"
            )
        ax_p.plot(n, s["period"], "o-", color=c, ms=4, lw=1.0, label=f"{lab}: period")
        ax_e.plot(n, s["energy"], "o-", color=c, ms=4, lw=1.0, label=f"{lab}: mean E")
        bound = e_bound_of(r.scenario)
        t_mins.add(round(bound.t_min, 6))
        e_marks.add(("E_des", float(r.scenario.planner.e_des)))
        e_marks.add(("E_max", round(bound.e_max, 6)))
    for tm in sorted(t_mins):
        ax_p.axhline(tm, color=LIMIT_COLOR, ls="--", lw=1.0, label=f"T_min = {tm:g} s")
    for name, v in sorted(e_marks):
        style = "--" if name == "E_des" else ":"
        color = LIMIT_COLOR if name == "E_des" else "0.4"
        ax_e.axhline(v, color=color, ls=style, lw=1.0, label=f"{name} = {v:.3g}")
    ax_l.set_ylabel("step length [m]")
    ax_p.set_ylabel("step period [s]")
    ax_e.set_ylabel("orbit energy [J/kg]")
    ax_e.set_xlabel("step number [-]")
    ax_e.xaxis.set_major_locator(MaxNLocator(integer=True))
    for ax in (ax_l, ax_p, ax_e):
        ax.grid(True, alpha=0.3)
    if not any(len(r.steps) for r in runs):
        ax_l.text(0.5, 0.5, "no steps taken", transform=ax_l.transAxes, ha="center")
        ax_l.set_xlim(0, 1)
    fig.suptitle("Per-step gait")
    _legend_below(fig, [ax_l, ax_p, ax_e])
    return fig


def snapshot_figure(run: Run, t: float, window: float = 1.0) -> Figure:
    """A still of the replay at time ``t`` [s], drawn from the log in the sagittal plane.

    The links as sticks, the ground force on each loaded foot as an arrow (1 m per 800 N, as
    in the Meshcat replay), the friction cone |Fx| <= mu Fz at the stance foot, the planned
    foothold (stance foot x + X + L_des, when the planner logged L_des), the push arrow ending
    at the torso COM while it acts, and the hip's path over the last ``window`` seconds.
    Axes in m.
    """
    from lipwalk_drake import model
    from lipwalk_drake.analysis.measures import lip_geometry
    from lipwalk_drake.replay import NEWTONS_PER_METER

    a = run.arrays
    k = int(np.clip(np.searchsorted(a["t"], t), 0, len(a["t"]) - 1))
    q = a["q"][k]
    hip = np.array([q[model.Q_X], q[model.Q_Z]])
    th = q[model.Q_PITCH]
    fig = Figure(figsize=(8.0, 4.6), layout="constrained")
    ax = fig.add_subplot()
    ax.axhline(0.0, color="0.35", lw=2.0)
    k0 = int(np.searchsorted(a["t"], a["t"][k] - window))
    ax.plot(
        a["hip_xy"][k0 : k + 1, 0],
        a["hip_xy"][k0 : k + 1, 1],
        color="0.6",
        lw=1.0,
        ls=":",
        label="hip path",
    )
    top = hip + model.TORSO_LENGTH * np.array([np.sin(th), np.cos(th)])
    ax.plot(*np.array([hip, top]).T, color="0.2", lw=6, solid_capstyle="round")
    colors = ("tab:blue", "tab:red")
    names = ("right leg", "left leg")
    for leg, (ih, _ik) in enumerate(model.LEG_Q):
        a1 = th + q[ih]
        knee = hip + model.LINK_LENGTH * np.array([-np.sin(a1), -np.cos(a1)])
        foot = a[("foot_right_xy", "foot_left_xy")[leg]][k]
        ax.plot(
            *np.array([hip, knee, foot]).T,
            color=colors[leg],
            lw=4,
            marker="o",
            ms=4,
            solid_capstyle="round",
            label=names[leg],
        )
        f = a[("force_right", "force_left")[leg]][k]
        if np.all(np.isfinite(f)) and np.hypot(*f) > 5.0:
            d = f / NEWTONS_PER_METER
            ax.annotate(
                "",
                xy=foot + d,
                xytext=foot,
                arrowprops={"arrowstyle": "-|>", "color": "navy", "lw": 2},
            )
    stance = int(a["stance"][k])
    sfoot = a[("foot_right_xy", "foot_left_xy")[stance]][k]
    mu = float(run.scenario.contact.mu)
    h = 0.3
    ax.fill(
        [sfoot[0], sfoot[0] - mu * h, sfoot[0] + mu * h],
        [sfoot[1], sfoot[1] + h, sfoot[1] + h],
        color="tab:green",
        alpha=0.25,
        label=f"friction cone (μ = {mu:g})",
    )
    l_des = a["step_lengths"][k, 1]
    if np.isfinite(l_des):
        x_f = a["stance_foot_x"][k] + lip_geometry(run.scenario).X + l_des
        ax.plot(
            [x_f], [0.0], marker="^", ms=11, color="goldenrod", ls="none", label="planned foothold"
        )
    push = a["push"][k]
    if np.all(np.isfinite(push)) and np.hypot(*push) > 5.0:
        com = hip + model.TORSO_COM * np.array([np.sin(th), np.cos(th)])
        d = 2.0 * push / NEWTONS_PER_METER
        ax.annotate(
            "",
            xy=com,
            xytext=com - d,
            arrowprops={"arrowstyle": "-|>", "color": "darkorange", "lw": 3},
        )
        ax.plot([], [], color="darkorange", lw=3, label=f"push {push[0]:+.0f} N")
    ax.plot([], [], color="navy", lw=2, label="ground force (1 m : 800 N)")
    ax.set_aspect("equal")
    ax.set_xlim(hip[0] - 0.7, hip[0] + 0.7)
    ax.set_ylim(-0.05, 1.15)
    ax.set_xlabel("world x [m]")
    ax.set_ylabel("world z [m]")
    ax.set_title(f"{run.scenario.name} at t = {a['t'][k]:.2f} s")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.grid(True, alpha=0.3)
    return fig


#: name -> figure function; the files are ``<name>.png`` and ``<name>.svg``.
FIGURES = {
    "orbit_energy": orbit_energy_figure,
    "friction": friction_figure,
    "torques": torque_figure,
    "steps": steps_figure,
}


def to_png(fig: Figure, dpi: int = 100) -> bytes:
    """The figure as PNG bytes (for ``IPython.display.Image`` in notebooks, any backend)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def save_figure(fig: Figure, stem: Path, dpi: int = 110) -> list[Path]:
    """Write ``stem.png`` and ``stem.svg`` atomically; returns both paths."""
    from lipwalk_drake.files import write_atomic

    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in ("png", "svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=dpi)
        path = stem.with_suffix(f".{ext}")
        write_atomic(path, buf.getvalue())
        paths.append(path)
    return paths


def write_comparison_figures(
    runs: Sequence[Run], labels: Sequence[str] | None, out: Path
) -> list[Path]:
    """Draw every figure of :data:`FIGURES` for ``runs`` on shared axes into ``out``."""
    written: list[Path] = []
    for name, make in FIGURES.items():
        fig = make(runs, labels)
        written += save_figure(fig, out / name)
    return written


def write_figures(run: Run, out: Path) -> list[Path]:
    """The figures of one run into ``out`` (``DIR/figures`` of ``lipwalk run``)."""
    return write_comparison_figures([run], None, out)
