"""Measures of one run from its log and its scenario: the one home of the constants and helpers
that the comparison, the figures, the sweep, the suite, the study and the limit cycle share.

Plain arrays in, plain values out (the log of :class:`lipwalk_drake.simulate.Run`, or a run
re-loaded from disk). :mod:`lipwalk_drake.metrics` (floor 0) computes from logs alone; these add
what the scenario says (mu, the planner's LIP point and trigger, its energy target).
Units: t [s], positions [m], speeds [m/s], forces [N], orbit energies [J/kg].
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from lipwalk_drake import lip, metrics, model
from lipwalk_drake.control_config import (
    EnergyBound,
    WalkingConfig,
    energy_bound,
    planning_mu,
    walking_config,
)

if TYPE_CHECKING:  # pragma: no cover
    from lipwalk_drake.scenario import Scenario
    from lipwalk_drake.simulate import Run

__all__ = [
    "ENERGY_TOL",
    "FZ_LOADED",
    "ROUNDING",
    "SLIP_MAX",
    "TOUCHDOWN_WINDOW",
    "LipGeometry",
    "e_max_of",
    "energy_target",
    "lip_geometry",
    "lip_reference",
    "lip_series",
    "measure",
    "nanmax",
    "push_intervals",
    "recovery_steps",
    "stance_flags",
    "stance_force",
    "step_energies",
    "step_table",
]

#: Stance normal force [N] above which a foot counts as loaded (as in metrics.friction_ratio).
FZ_LOADED = 20.0
#: Touchdown transient [s] left out of per-step energies and friction ratios.
TOUCHDOWN_WINDOW = 0.03
#: Sliding target [m]: the stance foot's material contact point moves less than this in every
#: stance (the walking targets of issue 3).
SLIP_MAX = 0.002
#: Energy target [J/kg]: the per-step energy within +-ENERGY_TOL of E_des (the walking targets
#: of issue 3; the suite applies it to :func:`lipwalk_drake.metrics.judge_walk`'s
#: energy_error, and the push basin's terminal set to the planner's target).
ENERGY_TOL = 0.15
#: Relative rounding allowance [-] of the friction and torque targets: |Fx| / (mu Fz) <= 1 and
#: |tau| / limit <= 1 up to 1e-9. A contact sliding on its cone and a saturated torque sit at
#: exactly 1 in exact arithmetic, and their ratios, formed in floating point, can come out a
#: few ULP over (1 + 2.2e-16 measured); the sliding itself is judged by SLIP_MAX.
ROUNDING = 1e-9


class LipGeometry(NamedTuple):
    """The planner's LIP: which point it models, its step trigger and its height."""

    point: str  # "hip" | "com"
    X: float  # step trigger [m] (eq 11)
    z0: float  # LIP height [m]


def _walking(scenario: Scenario) -> WalkingConfig:
    """The scenario's walking settings (``scenario.walking_config_of``, through control_config:
    importing this module loads no Drake)."""
    s = scenario
    return walking_config(s.planner, s.swing, s.controller, s.contact.mu)


def lip_geometry(scenario: Scenario) -> LipGeometry:
    """The LIP point, step trigger X [m] and LIP height z0 [m] the scenario's planner uses.

    From :func:`lipwalk_drake.control_config.walking_config` (the COM LIP of the completed
    controller, or the paper's hip LIP); without a walking controller (controller.mode "hold")
    the paper's hip, X = trigger_ratio * mu * H, z0 = H (eq 11).
    """
    pl = scenario.planner
    try:
        m = _walking(scenario).lip
    except ValueError:  # no walking controller
        x = lip.step_trigger(planning_mu(scenario.contact.mu, pl), pl.height, pl.trigger_ratio)
        return LipGeometry("hip", x, pl.height)
    return LipGeometry(str(m.point), float(m.X), float(m.z0))


def lip_reference(
    arrays: dict[str, np.ndarray], t0: float, t1: float, scenario: Scenario, n: int = 100
) -> dict:
    """The planner's LIP over one step of an unpushed log, the reference of the LIP bound (the
    sweep's, and the basin's comparison with it).

    On ``n`` phases in [0, 1) of the step from the touchdown ``t0`` to the next one ``t1`` [s]
    (each phase p at the first sample at or after t0 + p (t1 - t0)): ``phases`` [-], the LIP
    point's ``x`` [m] from the stance foot and ``xdot`` [m/s] (:func:`lip_series`), its orbit
    energy ``e`` [J/kg] (eq 3); and the LIP's ``z0`` [m], step trigger ``X`` [m] and ``e_max``
    [J/kg] (:func:`e_max_of`). Lists and floats (plain data for any worker).
    """
    geo = lip_geometry(scenario)
    x, xd = lip_series(arrays, geo.point)
    phases = np.linspace(0.0, 1.0, n + 1)[:-1]
    t = arrays["t"]
    idx = np.clip(np.searchsorted(t, t0 + phases * (t1 - t0) - 1e-9), 0, len(t) - 1)
    return {
        "z0": geo.z0,
        "X": geo.X,
        "e_max": e_max_of(scenario),
        "phases": phases.tolist(),
        "x": x[idx].astype(float).tolist(),
        "xdot": xd[idx].astype(float).tolist(),
        "e": [lip.orbit_energy(float(a), float(b), geo.z0) for a, b in zip(x[idx], xd[idx])],
    }


def e_bound_of(scenario: Scenario) -> EnergyBound:
    """:func:`lipwalk_drake.control_config.energy_bound` of the scenario: E_max [J/kg] with the
    X [m], T_min [s] and z0 [m] it is computed from."""
    s = scenario
    return energy_bound(s.planner, s.swing, s.controller, s.contact.mu)


def e_max_of(scenario: Scenario) -> float:
    """The one E_max of eq (12) [J/kg]: for the planner's LIP with T_min of
    :func:`lipwalk_drake.control_config.step_time_min`
    (:func:`lipwalk_drake.control_config.energy_bound`)."""
    return e_bound_of(scenario).e_max


def energy_target(scenario: Scenario) -> float:
    """The energy the planner tracks [J/kg]: max(planner.e_des, planner.e_floor as the planner
    runs it: 0 with controller.mode "paper"; 0 without a walking controller)."""
    try:
        floor = float(_walking(scenario).planner.e_floor)
    except ValueError:  # no walking controller
        floor = 0.0
    return max(float(scenario.planner.e_des), floor)


def nanmax(x: np.ndarray) -> float:
    """The largest finite value of ``x``; NaN when there is none."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.max()) if x.size else math.nan


# --- per run (a Run: its log and its scenario) ---------------------------------------------------


def push_intervals(run: Run) -> list[tuple[float, float, float, float]]:
    """The scenario's pushes that overlap the logged time range.

    Returns (start [s], end [s], force_x [N], force_z [N]) per push, end clipped to the last
    logged time (a run that fell during a push shows the part it lived through).
    """
    t = run.arrays["t"]
    if len(t) == 0:
        return []
    t0, t1 = float(t[0]), float(t[-1])
    out = []
    for p in run.scenario.pushes:
        a, b = float(p.start), float(p.start + p.duration)
        if b > a and a <= t1 and b >= t0:
            out.append((max(a, t0), min(b, t1), float(p.force_x), float(p.force_z)))
    return out


def stance_force(run: Run) -> np.ndarray:
    """Ground force on the stance foot per sample, (N, 2) world [Fx, Fz] [N]."""
    return metrics.stance_foot_force(run.arrays)


def step_table(run: Run) -> dict[str, np.ndarray]:
    """One row per step (stance change) of ``run``.

    Keys (each an array of len(run.steps)):
        number: 1, 2, ...;  t: touchdown time [s];
        length: new stance foot x minus the previous one [m];
        period: time since the previous touchdown (the first: since t[0]) [s];
        L_des: the planner's L_des for that step [m] (NaN without a planner): the distance from
            the LIP point to the new foot, so the planned foot-to-foot length is X + L_des;
        planned_length: X + L_des [m], X of :func:`lip_geometry`;
        energy: mean hip orbit energy (eq 3) over the stance that follows, touchdown
            transient (the first 30 ms) left out [J/kg];
        energy_touchdown: hip orbit energy just after touchdown [J/kg].
    """
    a = run.arrays
    n = len(run.steps)
    t_steps = np.array([s["t"] for s in run.steps], dtype=float)
    foot = np.array([s["stance_foot_x"] for s in run.steps], dtype=float)
    foot0 = float(a["stance_foot_x"][0]) if len(a["t"]) else math.nan
    t0 = float(a["t"][0]) if len(a["t"]) else math.nan
    l_des = np.array(
        [math.nan if s.get("L_des") is None else s["L_des"] for s in run.steps], dtype=float
    )
    energy = np.full(n, math.nan)
    if n:
        segments = metrics.step_segments(a["stance"])
        e = np.array(a["orbit_energy"], dtype=float)
        e[metrics.touchdown_mask(a["t"], a["stance"], TOUCHDOWN_WINDOW)] = np.nan
        means = metrics.per_step_mean(e, segments)
        energy[: min(n, len(means) - 1)] = means[1 : n + 1]
    return {
        "number": np.arange(1, n + 1),
        "t": t_steps,
        "length": np.diff(np.concatenate(([foot0], foot))) if n else np.zeros(0),
        "period": np.diff(np.concatenate(([t0], t_steps))) if n else np.zeros(0),
        "L_des": l_des,
        "planned_length": lip_geometry(run.scenario).X + l_des,
        "energy": energy,
        "energy_touchdown": np.array([s["E"] for s in run.steps], dtype=float),
    }


# --- per log (plain arrays) ----------------------------------------------------------------------


def lip_series(arrays: dict[str, np.ndarray], lip_point: str) -> tuple[np.ndarray, np.ndarray]:
    """LIP point position relative to the stance foot [m] and its velocity [m/s] per sample.

    ``lip_point`` "hip": the hip (velocity v_x of the base); "com": the whole-body COM (velocity
    by central differences of its logged x).
    """
    t = arrays["t"]
    if lip_point == "com":
        px = arrays["com_xy"][:, 0]
        vx = metrics.finite_difference(t, px) if len(t) >= 3 else np.zeros_like(px)
    else:
        px = arrays["hip_xy"][:, 0]
        vx = arrays["v"][:, model.Q_X]
    return px - arrays["stance_foot_x"], vx


def step_energies(arrays: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per complete stance: (start time [s], end time [s], mean energy [J/kg]).

    The energy is the planner's own orbit energy (``planner_energy``) when logged, else the hip
    orbit energy, averaged over the stance without its first 30 ms. The last stance (cut by the
    end of the run or a fall) is not complete and is left out.
    """
    t = arrays["t"]
    stance = arrays["stance"]
    segs = metrics.step_segments(stance)[:-1]
    energy = np.asarray(arrays["planner_energy"], dtype=float)
    if not np.any(np.isfinite(energy)):
        energy = np.asarray(arrays["orbit_energy"], dtype=float)
    energy = energy.copy()
    energy[metrics.touchdown_mask(t, stance, TOUCHDOWN_WINDOW)] = np.nan
    means = metrics.per_step_mean(energy, segs)
    starts = np.array([t[a] for a, _ in segs], dtype=float)
    ends = np.array([t[b] for _, b in segs], dtype=float)
    return starts, ends, means


def recovery_steps(
    starts: np.ndarray,
    energies: np.ndarray,
    t_end_push: float,
    target: float,
    tol: float,
    hold: int = 2,
) -> float:
    """Steps after a push until the per-step energy is back within ``tol`` of ``target``.

    Counts the complete stances that begin after ``t_end_push`` [s]; returns the number of them
    before the first one from which every later one is within ``tol`` [J/kg] (0: the first stance
    after the push already is). NaN when fewer than ``hold`` stances at the end are within tol
    (not recovered within the run).
    """
    e = np.asarray(energies, dtype=float)[np.asarray(starts) >= t_end_push]
    ok = np.isfinite(e) & (np.abs(e - target) <= tol)
    k = len(ok)
    while k > 0 and ok[k - 1]:
        k -= 1
    if len(ok) - k < hold:
        return math.nan
    return float(k)


def measure(arrays: dict[str, np.ndarray], t_from: float = 0.0) -> dict[str, float]:
    """Contact measures from ``t_from`` [s] on.

    peak_friction_ratio: largest stance |Fx|/Fz while loaded (Fz > 20 N), the first 30 ms after
    each touchdown excluded (eq 7); max_slip: largest sliding [m] of the loaded stance foot's
    material point within one stance (rolling excluded), over the stances that end after
    ``t_from`` (lipwalk_drake.metrics).
    """
    t = arrays["t"]
    if len(t) == 0:
        return {"peak_friction_ratio": math.nan, "max_slip": math.nan}
    ratio = metrics.consistency_ratio(arrays, TOUCHDOWN_WINDOW, FZ_LOADED)
    ratio[t < t_from] = np.nan
    slip = metrics.stance_slips(arrays, model.FOOT_RADIUS, FZ_LOADED, t_from)
    return {"peak_friction_ratio": nanmax(ratio), "max_slip": nanmax(slip)}


def stance_flags(
    arrays: dict[str, np.ndarray], t_from: float, target: float, tol: float, mu: float
) -> list[bool]:
    """Per complete stance that begins at or after ``t_from`` [s]: whether it is inside every
    target. The stance's mean energy (:func:`step_energies`) is within ``tol`` [J/kg] of
    ``target``, its sliding is below :data:`SLIP_MAX`, and its peak |Fx|/Fz on the loaded
    stance foot outside the touchdown windows is at most ``mu`` (up to :data:`ROUNDING`;
    :func:`measure`'s quantities, stance by stance)."""
    t = arrays["t"]
    segs = metrics.step_segments(arrays["stance"])[:-1]
    if not segs:
        return []
    _, _, energies = step_energies(arrays)
    ratio = metrics.consistency_ratio(arrays, TOUCHDOWN_WINDOW, FZ_LOADED)
    loaded = metrics.stance_foot_force(arrays)[:, 1] > FZ_LOADED
    slip = metrics.stance_slip(
        metrics.stance_material_point_x(arrays, model.FOOT_RADIUS), segs, loaded
    )
    flags = []
    for (a, b), e, sl in zip(segs, energies, slip, strict=True):
        if t[a] < t_from:
            continue
        e_ok = bool(np.isfinite(e) and abs(e - target) <= tol)
        slip_ok = not (sl >= SLIP_MAX)
        fric_ok = not (nanmax(ratio[a:b]) > mu * (1.0 + ROUNDING))
        flags.append(e_ok and slip_ok and fric_ok)
    return flags
