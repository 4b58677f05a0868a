"""Run metrics computed from logged arrays only (no controller or simulator imports).

Conventions: ``t`` in s; horizontal positions in m in the world frame unless stated;
velocities m/s; forces N; orbit energies J/kg. ``stance`` is an integer array of the
stance-leg id per sample. Segments are half-open index ranges ``[start, end)``.
"""

from __future__ import annotations

import numpy as np

from lipwalk_drake.lip import GRAVITY


def orbit_energy_series(
    hip_x: np.ndarray,
    hip_xdot: np.ndarray,
    stance_foot_x: np.ndarray | float,
    y0: float,
    g: float = GRAVITY,
) -> np.ndarray:
    """Orbit energy (J/kg) of the hip per sample, eq (3), vectorised.

    E = hip_xdot^2 / 2 - g (hip_x - stance_foot_x)^2 / (2 y0): ``hip_x`` and
    ``stance_foot_x`` in one common frame (m), so their difference is the hip position in
    the stance-foot frame; ``hip_xdot`` in m/s; ``y0`` the LIP height (m).
    """
    x = np.asarray(hip_x, dtype=float) - np.asarray(stance_foot_x, dtype=float)
    v = np.asarray(hip_xdot, dtype=float)
    return 0.5 * v * v - 0.5 * g / y0 * x * x


def finite_difference(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """dy/dt by second-order central differences (one-sided second order at the ends).

    ``t`` (s, shape (N,), strictly increasing, possibly non-uniform), ``y`` shape (N, ...)
    in any unit u; returns u/s with the shape of ``y``. Needs N >= 3. Used to get
    velocities from logged positions for eq (3).
    """
    t = np.asarray(t, dtype=float)
    if t.shape[0] < 3:
        raise ValueError("finite_difference: need at least 3 samples")
    return np.gradient(np.asarray(y, dtype=float), t, axis=0, edge_order=2)


def step_segments(stance: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges [start, end) of each run of constant ``stance`` value."""
    s = np.asarray(stance)
    if s.size == 0:
        return []
    cuts = np.flatnonzero(s[1:] != s[:-1]) + 1
    bounds = [0, *cuts.tolist(), int(s.size)]
    return [(bounds[i], bounds[i + 1]) for i in range(len(bounds) - 1)]


def per_step_mean(values: np.ndarray, segments: list[tuple[int, int]]) -> np.ndarray:
    """Mean of ``values`` over each segment, ignoring NaNs (NaN if a segment has none)."""
    v = np.asarray(values, dtype=float)
    out = np.full(len(segments), np.nan)
    for i, (a, b) in enumerate(segments):
        seg = v[a:b]
        seg = seg[np.isfinite(seg)]
        if seg.size:
            out[i] = seg.mean()
    return out


def friction_ratio(force_xz: np.ndarray, fz_min: float = 20.0) -> np.ndarray:
    """Required friction coefficient |Fx| / Fz per sample, eq (7) (dimensionless).

    ``force_xz`` is an (N, 2) array of the contact force (N) on the stance foot, columns
    (tangential Fx, normal Fz). Returns NaN where Fz <= ``fz_min`` (N), i.e. the foot is
    not loaded enough for the ratio to be meaningful. Contact is consistent while the
    ratio stays below mu.
    """
    f = np.asarray(force_xz, dtype=float)
    fx, fz = f[:, 0], f[:, 1]
    loaded = fz > fz_min
    out = np.full(fx.shape, np.nan)
    out[loaded] = np.abs(fx[loaded]) / fz[loaded]
    return out


def stance_slip(
    contact_point_x: np.ndarray,
    segments: list[tuple[int, int]],
    loaded_mask: np.ndarray,
) -> np.ndarray:
    """Horizontal slip (m) of the stance contact point within each stance segment.

    For each segment, max - min of ``contact_point_x`` (m, world frame) over the samples
    where ``loaded_mask`` is True; NaN for a segment with no loaded sample. Zero slip is
    the contact consistency the paper aims for (eqs 7, 10).
    """
    x = np.asarray(contact_point_x, dtype=float)
    m = np.asarray(loaded_mask, dtype=bool)
    out = np.full(len(segments), np.nan)
    for i, (a, b) in enumerate(segments):
        seg = x[a:b][m[a:b]]
        if seg.size:
            out[i] = seg.max() - seg.min()
    return out


def touchdown_mask(t: np.ndarray, stance: np.ndarray, window: float = 0.03) -> np.ndarray:
    """Boolean mask of samples within ``window`` (s) after a stance change or the run start.

    True where t_change <= t < t_change + window, t_change being the time of the most
    recent stance change (the first sample whose stance differs from its predecessor) or
    t[0]. Used to exclude touchdown transients from metrics.
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(stance)
    if t.size == 0:
        return np.zeros(0, dtype=bool)
    starts = np.concatenate(([0], np.flatnonzero(s[1:] != s[:-1]) + 1))
    last = np.searchsorted(starts, np.arange(t.size), side="right") - 1
    return (t - t[starts[last]]) < window


def contact_onset_mask(
    t: np.ndarray, fz: np.ndarray, window: float = 0.03, threshold: float = 1.0
) -> np.ndarray:
    """True within ``window`` s after each physical touchdown of one foot: its normal force
    ``fz`` [N] rising from <= ``threshold`` to > ``threshold``."""
    t = np.asarray(t, dtype=float)
    fz = np.asarray(fz, dtype=float)
    mask = np.zeros(t.size, dtype=bool)
    onsets = np.flatnonzero((fz[1:] > threshold) & (fz[:-1] <= threshold)) + 1
    for k in onsets:
        mask[k : np.searchsorted(t, t[k] + window - 1e-12)] = True
    return mask


def material_point_x(foot_x: np.ndarray, shank_angle: np.ndarray, foot_radius: float) -> np.ndarray:
    """World x [m] of the foot sphere's material point that touched the ground, up to a
    constant: the centre x minus radius times the shank's absolute angle [rad] (rotation about
    +y). Rolling without sliding leaves it fixed; only sliding moves it."""
    return np.asarray(foot_x, dtype=float) - foot_radius * np.asarray(shank_angle, dtype=float)


def stance_foot_force(arrays: dict) -> np.ndarray:
    """(N, 2) world [Fx, Fz] [N] on the stance foot of each sample (``stance`` 0 right, 1 left)."""
    right = np.asarray(arrays["stance"]) == 0
    return np.where(right[:, None], arrays["force_right"], arrays["force_left"])


def stance_material_point_x(arrays: dict, foot_radius: float) -> np.ndarray:
    """(N,) world x [m], up to a constant per stance, of the stance foot sphere's material
    contact point (see :func:`material_point_x`). Plant order: q[:, 2] pitch, (hip, knee) at
    (3, 4) right and (5, 6) left."""
    q = np.asarray(arrays["q"], dtype=float)
    right = np.asarray(arrays["stance"]) == 0
    foot_x = np.where(right, arrays["foot_right_xy"][:, 0], arrays["foot_left_xy"][:, 0])
    shank = np.where(right, q[:, 2] + q[:, 3] + q[:, 4], q[:, 2] + q[:, 5] + q[:, 6])
    return material_point_x(foot_x, shank, foot_radius)


def consistency_ratio(arrays: dict, window: float = 0.03, fz_min: float = 20.0) -> np.ndarray:
    """(N,) |Fx|/Fz on the loaded stance foot, NaN where unloaded and within ``window`` s after
    each touchdown (a stance change, or either foot's Fz rising through 1 N) and the start."""
    t = np.asarray(arrays["t"], dtype=float)
    ratio = friction_ratio(stance_foot_force(arrays), fz_min)
    ratio[touchdown_mask(t, np.asarray(arrays["stance"]), window)] = np.nan
    for side in ("force_right", "force_left"):
        ratio[contact_onset_mask(t, arrays[side][:, 1], window)] = np.nan
    return ratio


def stance_slips(
    arrays: dict, foot_radius: float, fz_min: float = 20.0, t_from: float = -np.inf
) -> np.ndarray:
    """Per stance that ends at or after ``t_from`` [s]: sliding [m] of the loaded stance foot's
    material point (rolling excluded)."""
    t = np.asarray(arrays["t"], dtype=float)
    segments = [
        (a, b) for a, b in step_segments(np.asarray(arrays["stance"])) if t[b - 1] >= t_from
    ]
    loaded = stance_foot_force(arrays)[:, 1] > fz_min
    return stance_slip(stance_material_point_x(arrays, foot_radius), segments, loaded)


def judge_walk(
    arrays: dict,
    mu: float,
    e_des: float,
    foot_radius: float,
    last: float = 3.0,
    window: float = 0.03,
    fz_min: float = 20.0,
) -> dict:
    """The walking targets of a run, computed from its log alone.

    ``arrays`` is a run log (see lipwalk_drake.simulate.Run: t, q, v, stance, force_right,
    force_left, foot_right_xy, foot_left_xy, orbit_energy, tau). Returns:
        steps: number of stance changes;
        speed: mean hip speed over the last ``last`` s [m/s];
        energy_steps: per-step mean hip orbit energy of the stances that start in the last
            ``last`` s [J/kg]; energy_mean / energy_error: their mean, and mean - e_des;
        peak_ratio: max |Fx|/Fz on the loaded (Fz > fz_min) stance foot outside the
            ``window`` s after each touchdown (a stance change, or either foot's Fz rising
            through 1 N) and after the start; ratio_excess: peak_ratio - mu;
        max_slip: largest sliding of the stance foot's material point in one stance while
            loaded [m]; peak_torque [N*m].
    Plant position order: q[:, 2] pitch, legs (hip, knee) at (3, 4) right, (5, 6) left.
    """
    t = np.asarray(arrays["t"], dtype=float)
    q = np.asarray(arrays["q"], dtype=float)
    n = len(t)
    segments = step_segments(np.asarray(arrays["stance"]))
    ratio = consistency_ratio(arrays, window, fz_min)
    slip = stance_slips(arrays, foot_radius, fz_min)
    t_end = t[-1] if n else 0.0
    recent = [(a, b) for a, b in segments if t[a] >= t_end - last and b - a > 5]
    energies = per_step_mean(np.asarray(arrays["orbit_energy"], dtype=float), recent)
    k0 = int(np.searchsorted(t, t_end - last)) if n else 0
    span = t_end - t[k0] if n else 0.0
    speed = float((q[-1, 0] - q[k0, 0]) / span) if span > 0 else float("nan")
    energy_mean = float(np.nanmean(energies)) if len(energies) else float("nan")
    peak_ratio = float(np.nanmax(ratio)) if np.any(np.isfinite(ratio)) else float("nan")
    return {
        "steps": max(len(segments) - 1, 0),
        "speed": speed,
        "energy_steps": energies,
        "energy_mean": energy_mean,
        "energy_error": energy_mean - e_des,
        "peak_ratio": peak_ratio,
        "ratio_excess": peak_ratio - mu,
        "max_slip": float(np.nanmax(slip)) if np.any(np.isfinite(slip)) else float("nan"),
        "peak_torque": float(np.max(np.abs(arrays["tau"]))) if n else float("nan"),
    }
