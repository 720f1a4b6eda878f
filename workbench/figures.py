"""The figures a scenario produces, declared once (issue 32): the engine computes them under these
names, verify writes them into the JSON, the loader accepts a ``[[check]]`` on exactly these, and the
checks know which are flags (``expect = true/false``) — all read these lists
(``tests/test_layers.py`` and ``tests/test_spec_rules.py`` hold the engine to them).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Figure", "ARM_RUN_FIGURES", "ARM_LOOP_FIGURES", "SCENARIO_FIGURES", "SCENARIO_FLAGS", "EXCITATION_FIGURES",
    "MANIPULATOR_FIGURES",
]  # fmt: skip


@dataclass(frozen=True)
class Figure:
    name: str
    flag: bool = False  # a yes/no figure (a check says expect = true/false)
    optional: bool = False  # produced only by some designs (the observer's estimate error)


#: A flexible arm's scenario, per simulated run (:func:`workbench.sim.scenario.run_scenario`).
ARM_RUN_FIGURES = (
    Figure("stable", flag=True),
    Figure("max_tip_error"),
    Figure("final_tip_error"),
    Figure("estimated_payload"),
    Figure("payload_error"),
    Figure("tip_settling_time"),
    Figure("tip_overshoot"),
    Figure("tip_rise_time"),
    Figure("peak_current"),
    Figure("saturation_time"),
    Figure("residual_tip_pp"),
    Figure("residual_motor_pp"),
    Figure("residual_current_pp"),
    Figure("residual_tip_error"),
    Figure("limit_cycle", flag=True),
    Figure("blowup_time"),
    Figure("max_estimate_error", optional=True),
)
#: A flexible arm's scenario, of its sampled loop (verify's whole-loop analysis at the scenario's payload).
ARM_LOOP_FIGURES = (Figure("loop.spectral_radius"), Figure("loop.stable", flag=True), Figure("loop.slowest_time_constant"))
#: The keys a check may name under ``scenarios.<name>.`` of a flexible arm.
SCENARIO_FIGURES = tuple(f.name for f in ARM_RUN_FIGURES + ARM_LOOP_FIGURES)
#: The scenario figures that are flags (checked with expect = true/false).
SCENARIO_FLAGS = tuple(f.name for f in ARM_RUN_FIGURES + ARM_LOOP_FIGURES if f.flag)
#: An identification experiment's figures (under ``identification.<name>.``).
EXCITATION_FIGURES = ("stable", "peak_current", "saturation_time", "motor_rms", "current_rms", "blowup_time")
#: A manipulator's scenario (:func:`workbench.metrics.tracking_figures` and the baseline comparison).
MANIPULATOR_FIGURES = (
    "stable",
    "max_error_mm",
    "rms_error_mm",
    "final_error_mm",
    "max_error_change_mm",
    "max_error_ratio",
    "peak_torque",
    "blowup_time",
)
