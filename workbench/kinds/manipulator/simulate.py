"""A manipulator's scenario as python-control's ``TimeResponseData`` (:func:`workbench.simulate`)."""

from __future__ import annotations

import numpy as np

__all__ = ["manipulator_response"]


def manipulator_response(spec, scenario: str, optimise=False):
    """The manipulator's :func:`simulate`."""
    import control as ct

    from workbench.metrics import tracking_figures
    from workbench.sim.manipulator import simulate_manipulator
    from workbench.stages.design import design

    res = design(spec)
    s = next(x for x in spec.scenarios if x.name == scenario)
    b = simulate_manipulator(
        res, loads=[s.load], units=[s.length_unit], laws=[s.law], load_times=[s.load_time],
        load_known=[float(s.load_in_gravity)], initial_offsets=[s.initial_offset],
    )  # fmt: skip
    figs = tracking_figures(b.t, b.deviation, b.torque, b.blowup_time)
    outputs = np.vstack([b.deviation[0], b.hand[0].T, b.q[0].T])
    labels = ["deviation", "x", "y", "z", "q1", "q2", "q3"]
    units = {"deviation": "m", "x": "m", "y": "m", "z": "m", "q1": "rad", "q2": "rad", "q3": "rad"}
    units |= {f"T{j}": "N·m" for j in (1, 2, 3)}
    return ct.TimeResponseData(
        b.t, outputs, inputs=b.torque[0].T, output_labels=labels, input_labels=["T1", "T2", "T3"],
        title=f"{spec.meta.name} / {scenario}", sysname=spec.meta.name,
        params={"units": units, "figures": {k: np.asarray(v[0]).item() for k, v in figs.items()}},
    )  # fmt: skip
