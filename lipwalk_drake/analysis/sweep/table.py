"""The sweep's CSV: one row per cell, its key columns (the resume key) then its results.

Units of the result columns: onset, fall_time [s]; impulse_x [N s]; peak_friction_ratio [-];
max_slip [m]; recovery_steps, steps_after [steps]; e_target, e_pre, e_push, e_max [J/kg];
survived, within_bound 1/0; note: free text (why a cell has no result, or where it was decided).
"""

from __future__ import annotations

__all__ = ["COLUMNS", "KEY_COLUMNS", "RESULT_COLUMNS"]

#: Columns that identify a cell (the resume key), in order.
KEY_COLUMNS = ("scenario", "base", "e_des", "mu", "duration", "direction", "magnitude", "phase")
#: Result columns, in order (units above).
RESULT_COLUMNS = (
    "onset",
    "impulse_x",
    "survived",
    "fall_cause",
    "fall_time",
    "peak_friction_ratio",
    "max_slip",
    "recovery_steps",
    "steps_after",
    "e_target",
    "e_pre",
    "e_push",
    "e_max",
    "within_bound",
    "note",
)
COLUMNS = KEY_COLUMNS + RESULT_COLUMNS
