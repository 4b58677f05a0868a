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
