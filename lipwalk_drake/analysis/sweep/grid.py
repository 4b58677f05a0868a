"""The sweep's grid: ``--grid name=v1,v2,...`` or ``name=start:stop:n``, and the cells it spans.

A *cell* is one push: magnitude [N], onset as a phase of a step (0 at a touchdown, 1 at the next
touchdown), direction (``forward`` = +x, ``backward`` = -x, ``up``, ``down``, or an angle in
degrees from +x towards +z), its duration [s], and the friction coefficient mu and E_des
[J/kg] of the scenario it is applied to.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable

import numpy as np

__all__ = ["GRID_KEYS", "canon_number", "direction_angle", "grid_cells", "parse_grid"]

#: Grid dimensions: name -> (scenario meaning, unit).
GRID_KEYS: dict[str, str] = {
    "magnitude": "push force magnitude [N]",
    "phase": "onset as a phase of the pushed step [0, 1)",
    "direction": "forward | backward | up | down | angle from +x towards +z [deg]",
    "duration": "push duration [s]",
    "mu": "contact.mu [-]",
    "e_des": "planner.e_des [J/kg]",
}
_DIRECTIONS = {"forward": 0.0, "backward": 180.0, "up": 90.0, "down": -90.0}


def canon_number(value: float) -> str:
    """A grid value's canonical text (``%.10g``): the resume key of its column."""
    return f"{float(value):.10g}"


def _canon_direction(text: str) -> str:
    t = str(text).strip().lower()
    if t in _DIRECTIONS:
        return t
    try:
        return canon_number(float(t))
    except ValueError:
        raise ValueError(
            f"--grid direction: {text!r} is not forward/backward/up/down or an angle [deg]"
        ) from None


def direction_angle(direction: str) -> float:
    """The push direction's angle from +x towards +z [rad]."""
    if direction in _DIRECTIONS:
        return math.radians(_DIRECTIONS[direction])
    return math.radians(float(direction))


def parse_grid(specs: Iterable[str]) -> dict[str, list[str]]:
    """Parse ``name=v1,v2,...`` or ``name=start:stop:n`` (n values, ends included) specs.

    Returns canonical value strings per grid key (numbers as ``%.10g``), in the order given.

    Raises:
        ValueError: unknown name, empty list, non-numeric value, phase outside [0, 1).
    """
    grid: dict[str, list[str]] = {}
    for spec in specs:
        if "=" not in spec:
            raise ValueError(f"--grid {spec!r}: expected name=v1,v2,... or name=start:stop:n")
        name, _, text = spec.partition("=")
        name = name.strip().replace("-", "_")
        if name not in GRID_KEYS:
            raise ValueError(f"--grid {name!r}: unknown; one of {', '.join(GRID_KEYS)}")
        text = text.strip()
        if name == "direction":
            values = [_canon_direction(v) for v in text.split(",") if v.strip()]
        elif text.count(":") == 2 and "," not in text:
            a, b, n = text.split(":")
            try:
                nums = np.linspace(float(a), float(b), int(n))
            except ValueError:
                raise ValueError(f"--grid {spec!r}: start:stop:n needs numbers") from None
            values = [canon_number(v) for v in nums]
        else:
            try:
                values = [canon_number(float(v)) for v in text.split(",") if v.strip()]
            except ValueError:
                raise ValueError(f"--grid {spec!r}: values must be numbers") from None
        if not values:
            raise ValueError(f"--grid {spec!r}: no values")
        if name == "phase" and any(not 0.0 <= float(v) < 1.0 for v in values):
            raise ValueError(f"--grid {spec!r}: a phase must be in [0, 1)")
        if name in ("magnitude", "duration") and any(float(v) < 0 for v in values):
            raise ValueError(f"--grid {spec!r}: values must be >= 0")
        grid[name] = list(dict.fromkeys(values))
    return grid


def grid_cells(
    grid: dict[str, list[str]],
    *,
    e_des: float,
    mu: float,
    duration: float,
    scenario: str,
    base: str,
) -> tuple[dict[str, list[str]], list[dict[str, str]]]:
    """The axes (a missing key takes the scenario's value: ``e_des``, ``mu``, the push
    ``duration`` [s]; magnitude 100 N, phase 0.5, forward) and every cell of their product, in
    grid order, each a dict of the key columns (``scenario`` and ``base`` included)."""
    axes = {
        "e_des": grid.get("e_des", [canon_number(e_des)]),
        "mu": grid.get("mu", [canon_number(mu)]),
        "duration": grid.get("duration", [canon_number(duration)]),
        "direction": grid.get("direction", ["forward"]),
        "magnitude": grid.get("magnitude", ["100"]),
        "phase": grid.get("phase", ["0.5"]),
    }
    cells = [
        dict(zip(axes, combo), scenario=scenario, base=base)
        for combo in itertools.product(*axes.values())
    ]
    return axes, cells
