"""Analysis of finished runs: per-step tables, run metrics and multi-run comparisons.

Everything here works from a :class:`lipwalk_drake.simulate.Run` (fresh, or re-loaded from an
output folder with :func:`load_run`) and never needs the controller: planner channels may be
NaN (the bare plant) and every metric then degrades to NaN instead of failing.
"""

from lipwalk_drake.analysis.compare import (
    TABLE_COLUMNS,
    CompareResult,
    compare,
    comparison_rows,
    e_max_of,
    load_run,
    parse_variant,
    push_intervals,
    run_label,
    run_metrics,
    step_table,
    write_table,
)

__all__ = [
    "TABLE_COLUMNS",
    "CompareResult",
    "compare",
    "comparison_rows",
    "e_max_of",
    "load_run",
    "parse_variant",
    "push_intervals",
    "run_label",
    "run_metrics",
    "step_table",
    "write_table",
]
