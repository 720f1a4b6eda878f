"""``workbench.simulate``: one scenario of a design → its time series, as python-control's
``TimeResponseData`` (outputs and inputs named, with their units in ``params["units"]``)."""

from __future__ import annotations

import numpy as np

__all__ = ["simulate"]


def simulate(spec, scenario: str, *, optimise: bool | None = False):
    """Design ``spec`` and simulate its ``[[scenario]]`` named ``scenario`` on the engine ``verify`` uses.

    Parameters
    ----------
    spec
        A validated design (:func:`workbench.load_design`; vary it with ``spec.with_values``).
    scenario
        The scenario's name.
    optimise
        Run the inner-loop optimisation first (flexible arms; it does not change the loops simulated).

    Returns
    -------
    control.TimeResponseData
        ``time`` (s); ``outputs`` named by ``output_labels`` — a flexible arm's ``tip``, ``theta_1``…
        ``theta_n`` (rad), ``theta_m`` (rad); a manipulator's ``deviation`` (m), ``x``, ``y``, ``z`` (m),
        ``q1``…``q3`` (rad) —; ``inputs`` by ``input_labels`` — ``current`` (A) and ``theta_mr`` (rad),
        or the torques ``T1``…``T3`` (N·m). ``params`` holds ``units`` (label → unit) and the scenario's
        ``figures`` (as ``verify`` reports them).
    """
    from workbench import kinds
    from workbench.spec.load import require_scenario

    require_scenario(spec, scenario, "scenario")
    return kinds.of(spec).simulate(spec, scenario, optimise=optimise)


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


