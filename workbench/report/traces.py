"""Scenario time series as CSV (for plotting elsewhere and for the HTML report)."""

from __future__ import annotations

import io

import numpy as np

__all__ = ["trace_csv"]


def trace_csv(run) -> str:
    """One row per inner sample: t, tip, tip_ref, motor, motor_ref, current, estimate (member 0)."""
    tr = run.trace
    cols = ["t", "tip", "tip_ref", "motor", "motor_ref", "current", "estimate"]
    data = np.stack(
        [tr["t"], tr["tip"][0], tr["tip_ref"], tr["motor"][0], tr["motor_ref"][0], tr["current"][0], tr["estimate"][0]], axis=1
    )
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    for row in data:
        buf.write(",".join("" if not np.isfinite(v) else repr(float(v)) for v in row) + "\n")
    return buf.getvalue()
