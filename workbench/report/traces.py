"""Scenario time series as CSV (for plotting elsewhere and for the HTML report)."""

from __future__ import annotations

import numpy as np

__all__ = ["trace_csv", "excitation_csv"]


def trace_csv(run) -> str:
    """One row per inner sample (member 0): the tick k, t, tip, tip_ref, the motor angle θ_m (the encoder:
    what the controller measures), the held reference θ_mr, the current after the amplifier's
    limit, the payload estimate, the mass angles Θ and Θ as measured (with the sensor noise; with a
    Kalman filter, ``theta_j_estimated`` and the readings of its sensors, ``root_strain_measured``
    in the file's torque unit, ``tip_acceleration_measured`` in rad/s²): every
    input and output of the controller, so that a recorded run can be replayed through it
    (``workbench export``).

    A manipulator run (Hwang 1985) gives one row per controller period instead: the period k,
    t, the target r_d and the hand r (m), the deviation |r − r_d| (m), δr_s in (tangent,
    normal, binormal) (m), the torques (N·m), v (controller unit) and k (N), and the joint
    angles q (rad) and rates q̇ (rad/s) the controller measured: its inputs, with its outputs
    T1..T3, so that the run can be replayed through the exported controller.
    """
    if not hasattr(run, "trace"):
        return _manipulator_csv(run)
    tr = run.trace
    n = tr["masses"].shape[2]
    cols = ["k", "t", "tip", "tip_ref", "motor", "motor_ref", "current", "estimate"]
    sensed = tr.get("sensed", {})
    # with a Kalman filter the controller reads its sensors and estimates Θ: the columns say which
    cols += [f"theta_{j + 1}" for j in range(n)] + [f"theta_{j + 1}_{'estimated' if sensed else 'measured'}" for j in range(n)]
    cols += [f"{name}_measured" for name in sensed if name != "theta_m"]
    data = np.column_stack(
        [np.arange(tr["t"].size), tr["t"], tr["tip"][0], tr["tip_ref"], tr["motor"][0], tr["motor_ref"][0], tr["current"][0],
         tr["estimate"][0], tr["masses"][0], tr["measured"][0], *(v[0] for k, v in sensed.items() if k != "theta_m")]
    )  # fmt: skip
    return _rows(cols, data)


def _manipulator_csv(run) -> str:
    cols = ["k", "t", "xd", "yd", "zd", "x", "y", "z", "deviation", "dr_t", "dr_n", "dr_b", "T1", "T2", "T3"]
    cols += ["v1", "v2", "v3", "k1", "k2", "k3", "q1", "q2", "q3", "dq1", "dq2", "dq3"]
    data = np.column_stack(
        [np.arange(run.t.size), run.t, run.target, run.hand, run.deviation, run.dr_s, run.torque, run.v, run.k, run.q, run.dq]
    )
    # the controller's inputs and outputs exactly (17 digits, as the flexible arm's); the rest to 9
    exact = {c for c in cols if c[0] in "qT" or c.startswith("dq") or c in ("k", "t")}
    formats = ["int" if c == "k" else "exact" if c in exact else "9g" for c in cols]
    return _table(cols, data, formats)


def _column(values: np.ndarray, kind: str) -> list[str]:
    """One column's cells: ``exact`` the shortest repr that reads back to the same double, ``9g`` nine
    significant digits, ``int`` an integer; a value that is not finite (a diverged run: NaN or ±inf) is an
    empty field, as the JSON's null. Column by column over Python floats: the same text as formatting
    each value, several times faster (a 9,001-period manipulator run has 240,000 cells)."""
    v = values.tolist()
    if kind == "int":
        out = [str(int(x)) if x == x and abs(x) != float("inf") else "" for x in v]
    else:
        out = list(map(repr, v)) if kind == "exact" else [format(x, ".9g") for x in v]
        for i in np.flatnonzero(~np.isfinite(values)).tolist():
            out[i] = ""
    return out


def _table(cols, data: np.ndarray, formats) -> str:
    """The CSV text: the header, then one row per row of ``data`` (columns formatted by :func:`_column`)."""
    columns = [_column(data[:, j], f) for j, f in enumerate(formats)]
    return ",".join(cols) + "\n" + "".join(",".join(row) + "\n" for row in zip(*columns, strict=True))


def _rows(cols, data) -> str:
    """CSV rows, every value exactly (the shortest repr that reads back to the same double); a value that
    is not finite is an empty field."""
    return _table(cols, data, ["exact"] * len(cols))


def excitation_csv(run, torque_unit: str = "torque") -> str:
    """An identification experiment's record (docs/how-to/identification.md, "Identification"): a first comment line naming
    its design (``# design: PATH``), then one row per inner sample with the unit of every column in
    its header: what ``workbench identify`` reads without an identification file. ``moment`` is the
    root bending moment C_t of (3) (what a calibrated root strain gauge reads), in the design's torque
    unit (``torque_unit``: the file's declared one, :mod:`workbench.spec.units`); ``*_measured`` carry the
    sensor noise of the scenario."""
    tr = run.trace
    n = tr["masses"].shape[1]
    cols = ["k", "t [s]", "motor [rad]", "motor_ref [rad]", "current [A]"]
    cols += [f"theta_{j + 1} [rad]" for j in range(n)] + [f"theta_{j + 1}_measured [rad]" for j in range(n)]
    cols += [f"moment [{torque_unit}]", f"moment_measured [{torque_unit}]"]
    data = np.column_stack(
        [np.arange(tr["t"].size), tr["t"], tr["motor"], tr["motor_ref"], tr["current"], tr["masses"], tr["measured"],
         tr["moment"], tr["moment_measured"]]
    )  # fmt: skip
    head = f"# design: {run.design}\n# experiment: identification '{run.name}' ({run.plan.signal}, {run.plan.amplitude:g} rad, "
    head += f"{run.plan.band[0]:.4g}-{run.plan.band[1]:.4g} Hz)\n"
    return head + _rows(cols, data)
