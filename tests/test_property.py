"""Property: any scenario either runs 0.2 s with finite logs or is rejected by validation.

Never a crash, a hang or a NaN. 200 scenarios drawn by hypothesis (derandomized, so CI is
repeatable), including values outside every limit.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lipwalk_drake.scenario import ScenarioError, load_scenario

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _maybe(strategy, default):
    """Mostly plausible values, sometimes anything at all (NaN and inf included)."""
    return st.one_of(strategy, strategy, strategy, st.just(default), floats)


overrides = st.fixed_dictionaries(
    {
        "contact.mu": _maybe(st.floats(-0.2, 1.2), 0.4),
        "plant.time_step": _maybe(st.floats(-0.001, 0.008), 0.001),
        "plant.contact_model": st.sampled_from(["point", "hydroelastic", "rigid"]),
        "plant.discrete_contact_approximation": st.sampled_from(
            ["sap", "similar", "lagged", "tamsi"]
        ),
        "planner.e_des": _maybe(st.floats(-0.5, 1.5), 0.5),
        "planner.height": _maybe(st.floats(0.3, 0.95), 0.75),
        "planner.t_min": _maybe(st.floats(-0.1, 0.6), 0.25),
        "swing.clearance": _maybe(st.floats(-0.02, 0.15), 0.04),
        "controller.torque_limit": _maybe(st.floats(-10.0, 500.0), 150.0),
        "controller.kp": st.lists(_maybe(st.floats(-10, 2000), 400.0), min_size=3, max_size=5),
        "contact.point_stiffness": _maybe(st.floats(-1e4, 1e7), 2e5),
        "push_force": _maybe(st.floats(-400, 400), 100.0),
        "push_duration": _maybe(st.floats(-0.1, 0.3), 0.1),
    }
)


def _yaml_float(x: float) -> str:
    if math.isnan(x):
        return ".nan"
    if math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    return repr(x)


@settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(overrides)
def test_scenario_runs_or_is_rejected(values):
    fields = []
    for key, value in values.items():
        if key.startswith("push_"):
            continue
        if isinstance(value, list):
            fields.append(f"{key}=[{', '.join(_yaml_float(v) for v in value)}]")
        elif isinstance(value, float):
            fields.append(f"{key}={_yaml_float(value)}")
        else:
            fields.append(f"{key}={value}")
    push = (
        f"pushes=[{{force_x: {_yaml_float(values['push_force'])}, start: 0.05, "
        f"duration: {_yaml_float(values['push_duration'])}}}]"
    )
    fields += [push, "duration=0.2", "output.meshcat=false", "fall.stop_on_fall=false"]
    try:
        scenario = load_scenario("paper_edes05", fields)
    except ScenarioError as err:
        assert str(err)  # rejected with a message
        return
    from lipwalk_drake.simulate import run

    result = run(scenario, progress=False)
    assert result.fall_cause != "non_finite_state", (fields, result.fall_cause)
    assert result.arrays["t"][-1] == pytest.approx(0.2)
    for key in ("q", "v", "tau", "force_left", "force_right", "orbit_energy"):
        assert np.all(np.isfinite(result.arrays[key])), (key, fields)
