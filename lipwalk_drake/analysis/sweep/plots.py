"""The sweep's heat maps and the LIP bound drawn over them.

The bound: a horizontal impulse J = F_x d changes the whole-body COM velocity by dv = J / m, so
the LIP's orbit energy becomes E_push = E_pre + xdot dv + dv^2 / 2 (eq 3, instantaneous push). A
forward push is within the bound while E_push <= E_max of eq (12); a backward one while the
divergent component x + Tc (xdot + dv) stays positive (otherwise the LIP point can never reach the
step trigger and falls back).

With a ``lipwalk basin`` CSV (:mod:`.physical`) the physical bound -- the largest push a motion
within the torque and friction limits was found to recover from -- is drawn beside it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lipwalk_drake import lip, model
from lipwalk_drake.analysis.sweep.grid import direction_angle
from lipwalk_drake.analysis.sweep.physical import LANDINGS, capped_points, physical_bound

if TYPE_CHECKING:  # matplotlib is imported where a figure is drawn: a sweep's workers never do
    from matplotlib.figure import Figure

__all__ = ["bound_magnitude", "mark_capped", "plot_sweep", "sweep_figures"]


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


def mark_capped(ax, points: Sequence[tuple[float, float]], color: str) -> None:
    """Mark the physical bound's points at the search's cap ((phase, magnitude [N]),
    :func:`.physical.capped_points`) as lower bounds: an open triangle and ">= F N"."""
    if not points:
        return
    ph, mag = zip(*points)
    ax.scatter(ph, mag, marker="^", s=70, facecolors="none", edgecolors=color, zorder=4,
               label="at the search's cap (a lower bound)")  # fmt: skip
    for p, m in points:
        ax.annotate(f"\u2265 {m:.0f} N", (p, m), textcoords="offset points", xytext=(0, 7),
                    ha="center", fontsize=8, color=color)  # fmt: skip


def sweep_figures(
    rows: Sequence[dict],
    refs: dict,
    basin: Sequence[dict] | None = None,
    basin_impacts: bool = True,
) -> dict[str, Figure]:
    """One heat map per E_des (its text as in the CSV): magnitude x phase per (direction,
    duration, mu), the LIP bound drawn over it and, given the rows of a ``lipwalk basin`` CSV
    (``basin``), the physical bound of its rows with rigid impacts (soft landings when not
    ``basin_impacts``), named in the legend. Colour: steps until the energy is back (fell: red,
    no recovery: grey)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    figures: dict[str, Figure] = {}
    by_e: dict[str, list[dict]] = {}
    for r in rows:
        by_e.setdefault(r["e_des"], []).append(r)
    for e_des, er in by_e.items():
        panels = list(dict.fromkeys((r["direction"], r["duration"], r["mu"]) for r in er))
        fig = Figure(figsize=(max(5.0 * len(panels), 6.4), 4.6), layout="constrained")
        axs = fig.subplots(1, len(panels), squeeze=False)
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
            top = _edges(mags)[-1]
            if ref and ref.get("ok"):
                ph, fb = bound_magnitude(ref, direction, float(duration), ref["e_max"], ref["z0"])
                ax.plot(ph, fb, "k--", lw=1.5, label="LIP bound")
            if basin:
                key = (pr[0]["scenario"], direction, duration, mu, e_des)
                ph, fb = physical_bound(basin, *key, impacts=basin_impacts)
                if len(ph):
                    label = f"physical bound (found, {LANDINGS[bool(basin_impacts)]})"
                    ax.plot(ph, fb, "b*-", lw=1.5, label=label)
                    mark_capped(ax, capped_points(basin, *key, basin_impacts), "b")
                    if not np.isnan(fb).all():
                        top = max(top, 1.05 * float(np.nanmax(fb)))
            if ax.get_legend_handles_labels()[0]:
                ax.set_ylim(_edges(mags)[0], top)
                ax.set_xlim(_edges(phases)[0], _edges(phases)[-1])
                ax.legend(loc="upper right", fontsize=8)
            ax.set_xlabel("push onset, phase of the step [-]")
            ax.set_ylabel("push magnitude [N]")
            ax.set_title(f"{direction}, {float(duration):g} s, mu {float(mu):g}", fontsize=10)
        # Two short lines, laid out with the axes (constrained layout): a one-line title wider
        # than a single panel's figure was cut at both edges.
        fig.suptitle(
            f"push recovery, E_des = {float(e_des):g} J/kg\n"
            "digits: steps until |E - E_target| <= tol;  F: fell;  -: not recovered",
            fontsize=10,
        )
        figures[e_des] = fig
    return figures


def plot_sweep(
    rows: Sequence[dict],
    refs: dict,
    out_prefix: str | Path,
    basin: Sequence[dict] | None = None,
    basin_impacts: bool = True,
) -> list[Path]:
    """Write :func:`sweep_figures` as ``<out_prefix>_edes<E>.png``; returns the files."""
    out_prefix = Path(out_prefix)
    written: list[Path] = []
    for e_des, fig in sweep_figures(rows, refs, basin, basin_impacts).items():
        path = out_prefix.with_name(f"{out_prefix.name}_edes{float(e_des):g}.png")
        fig.savefig(path, dpi=110)
        written.append(path)
    return written
