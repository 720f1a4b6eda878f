"""``workbench.simulate``: one scenario of a design → its time series, as python-control's
``TimeResponseData`` (outputs and inputs named, with their units in ``params["units"]``)."""

from __future__ import annotations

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
