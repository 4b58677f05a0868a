"""Soak: a 60 s walk at E_des = 0.5 and at E_des = 0 (``make soak``).

Pass when neither falls, and over the last 10 s the mean step period and the mean per-step hip
orbit energy are within 5 % (energy: or 0.02 J/kg, whichever is larger) of those between 10 s
and 20 s. Everything is judged from the log with lipwalk_drake.metrics (no controller code).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from lipwalk_drake import metrics  # noqa: E402
from lipwalk_drake.scenario import load_scenario  # noqa: E402
from lipwalk_drake.simulate import run  # noqa: E402


def window_stats(arrays: dict, t0: float, t1: float) -> tuple[float, float, int]:
    """Mean step period [s], mean per-step hip orbit energy [J/kg] and the number of whole
    steps that start and end inside [t0, t1)."""
    t = arrays["t"]
    segments = metrics.step_segments(arrays["stance"])
    inside = [(a, b) for a, b in segments[1:-1] if t0 <= t[a] and t[b - 1] < t1]
    periods = [t[b - 1] - t[a] + (t[1] - t[0]) for a, b in inside]
    energies = metrics.per_step_mean(arrays["orbit_energy"], inside)
    if not inside:
        return float("nan"), float("nan"), 0
    return float(np.mean(periods)), float(np.nanmean(energies)), len(inside)


def soak(name: str, duration: float) -> bool:
    scenario = load_scenario(name, [f"duration={duration}", "output.meshcat=false"])
    result = run(scenario, progress=True)
    a = result.arrays
    ok = not result.fell
    p_ref, e_ref, n_ref = window_stats(a, 10.0, 20.0)
    p_end, e_end, n_end = window_stats(a, duration - 10.0, duration)
    period_ok = abs(p_end - p_ref) <= 0.05 * p_ref
    e_tol = max(0.05 * abs(e_ref), 0.02)
    energy_ok = abs(e_end - e_ref) <= e_tol
    ok = ok and period_ok and energy_ok
    fall = f"FELL at {result.fall_time:.2f} s ({result.fall_cause})" if result.fell else "no fall"
    print(
        f"{name}: {a['t'][-1]:.1f} s simulated, {result.wall_time:.1f} s wall, {fall}, "
        f"{len(result.steps)} steps"
    )
    print(
        f"  step period  10-20 s: {p_ref:.4f} s ({n_ref} steps); last 10 s: {p_end:.4f} s "
        f"({n_end} steps); change {100 * (p_end - p_ref) / p_ref:+.2f} % "
        f"[{'ok' if period_ok else 'FAIL'}, limit 5 %]"
    )
    print(
        f"  step energy  10-20 s: {e_ref:.4f} J/kg; last 10 s: {e_end:.4f} J/kg; change "
        f"{e_end - e_ref:+.4f} [{'ok' if energy_ok else 'FAIL'}, limit {e_tol:.4f}]"
    )
    return ok


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0)
    args = p.parse_args()
    results = [soak(name, args.duration) for name in ("paper_edes05", "paper_edes0")]
    print("soak: PASS" if all(results) else "soak: FAIL")
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())
