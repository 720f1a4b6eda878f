"""Scenario time series as CSV (for plotting elsewhere and for the HTML report)."""

from __future__ import annotations

import io

import numpy as np

__all__ = ["trace_csv"]


def trace_csv(run) -> str:
    """One row per inner sample: t, tip, tip_ref, motor, motor_ref, current, estimate (member 0).

    A manipulator run (Hwang 1985) gives one row per controller period instead: t, the
    target r_d and the hand r (m), the deviation |r − r_d| (m), δr_s in (tangent,
    normal, binormal) (m), the torques (N·m), v (controller unit) and k (N).
    """
    if not hasattr(run, "trace"):
        return _manipulator_csv(run)
    tr = run.trace
    cols = ["t", "tip", "tip_ref", "motor", "motor_ref", "current", "estimate"]
    data = np.stack(
        [tr["t"], tr["tip"][0], tr["tip_ref"], tr["motor"][0], tr["motor_ref"][0], tr["current"][0], tr["estimate"][0]], axis=1
    )
    return _rows(cols, data)


def _manipulator_csv(run) -> str:
    cols = ["t", "xd", "yd", "zd", "x", "y", "z", "deviation", "dr_t", "dr_n", "dr_b", "T1", "T2", "T3"]
    cols += ["v1", "v2", "v3", "k1", "k2", "k3"]
    data = np.column_stack([run.t, run.target, run.hand, run.deviation, run.dr_s, run.torque, run.v, run.k])
    return _rows(cols, data, lambda v: f"{v:.9g}")


def _rows(cols, data, fmt=lambda v: repr(float(v))) -> str:
    """CSV rows; a value that is not finite (a diverged run: NaN or ±inf) is an empty field, as
    the JSON's null."""
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    for row in data:
        buf.write(",".join(fmt(v) if np.isfinite(v) else "" for v in row) + "\n")
    return buf.getvalue()
