"""A flexible arm's scenario as python-control's ``TimeResponseData`` (:func:`workbench.simulate`)."""

from __future__ import annotations

import numpy as np

__all__ = ["flexible_arm_response"]


def flexible_arm_response(spec, scenario: str, optimise=False):
    """The flexible arm's :func:`simulate`."""
    import control as ct

    from workbench.sim.scenario import run_scenario
    from workbench.stages.design import design

    res = design(spec, optimise=optimise)
    sc = next(s for s in spec.scenarios if s.name == scenario)
    run = run_scenario(res, sc, trace=True)
    tr = run.trace
    n = spec.arm.n
    outputs = np.vstack([tr["tip"][0], tr["masses"][0].T, tr["motor"][0]])
    inputs = np.vstack([tr["current"][0], tr["motor_ref"][0]])
    out_labels = ["tip", *(f"theta_{j + 1}" for j in range(n)), "theta_m"]
    units = {k: "rad" for k in out_labels} | {"current": "A", "theta_mr": "rad"}
    figures = {k: (v[0].item() if hasattr(v[0], "item") else v[0]) for k, v in run.figures.items()}
    return ct.TimeResponseData(
        tr["t"], outputs, inputs=inputs, output_labels=out_labels, input_labels=["current", "theta_mr"],
        title=f"{spec.meta.name} / {scenario}", sysname=spec.meta.name, params={"units": units, "figures": figures},
    )  # fmt: skip
