"""The flexible arm (Feliu, Rattan & Brown 1989): single-link arms with lumped masses.

Everything particular to the kind is in this folder: its file is read by ``parse.py``, designed by
:func:`workbench.synthesis.pipeline.design_flexible_arm`, written as named quantities by
``quantities.py``, verified on the compiled engine by ``verify.py``, swept by ``sweep.py``, drawn on
a page by ``page.py`` and as terminal tables by ``tables.py``; ``template.py`` is ``workbench new``'s file.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from workbench.control.registries import FEEDFORWARD_METHODS, FEEDFORWARDS
from workbench.kinds import register
from workbench.kinds.base import DesignKind, SweepPlan

__all__ = ["FlexibleArm"]


@dataclass(frozen=True)
class FlexibleArm(DesignKind):
    name: str = "flexible-arm"
    top_level: tuple[str, ...] = (
        "design", "arm", "outer", "motor", "inner", "paper", "sensors", "adaptation", "feedforward", "scenario", "check",
        "default_checks", "tune",
    )  # fmt: skip
    #: ``--vary`` keys → the engine's per-sample input.
    sweep_variables: dict[str, str] = field(
        default_factory=lambda: {
            "payload": "payload",
            "coulomb": "coulomb",
            "motor.coulomb": "coulomb",
            "stiffness_scale": "stiffness_scale",
            "arm.stiffness_scale": "stiffness_scale",
            "noise": "noise",
            "sensors.noise": "noise",
        }
    )
    #: Samples per batch: bounds the engine's memory (~25 kB of matrices per sample).
    sweep_chunk: int = 2500
    sweep_distributable: bool = True
    sweep_prestart_workers: bool = True  # the workers start numba while the parent designs
    worst_figure: str = "max_tip_error"
    worst_label: str = "max tip error"
    sweep_shown: tuple[str, ...] = ("stable", "max_tip_error", "final_tip_error", "estimated_payload")
    behaviour_figures: tuple[tuple[str, str], ...] = (
        ("max tip error (rad)", "max_tip_error"),
        ("settling 1 % (s)", "tip_settling_time"),
        ("overshoot (fraction)", "tip_overshoot"),
        ("residual tip p-p (rad)", "residual_tip_pp"),
        ("residual θ_m p-p (rad)", "residual_motor_pp"),
        ("peak current (A)", "peak_current"),
        ("saturated (s)", "saturation_time"),
    )
    key_figures: tuple[tuple[str, str], ...] = (
        ("natural frequencies (rad/s)", "plant.natural_frequencies"),
        ("tip zeros (1/s)", "plant.tip_zeros"),
        ("Λ (rad/rad, rad·s/rad)", "outer.gain"),
        ("LQR closed-loop poles (1/s)", "outer.closed_loop_poles"),
        ("whole sampled loop |z|max", "loop.spectral_radius"),
        ("slowest mode's time constant (s)", "loop.slowest_time_constant"),
        ("bandwidth ratio inner/tip", "loop.bandwidth_ratio"),
        ("gain margin at θ_mr (×)", "loop.margins.reference.gain_margin"),
        ("phase margin at θ_mr (deg)", "loop.margins.reference.phase_margin"),
        ("delay margin at θ_mr (s)", "loop.margins.reference.delay_margin_s"),
        ("peak |S| at θ_mr", "loop.margins.reference.peak_sensitivity"),
        ("gain margin at the current (×)", "loop.margins.current.gain_margin"),
        ("phase margin at the current (deg)", "loop.margins.current.phase_margin"),
        ("inner loop: settling (s)", "inner.settling_time"),
        ("inner loop: overshoot (fraction)", "inner.overshoot"),
        ("feedforward cost J (10)", "feedforward.cost"),
    )

    def template(self, *, masses: int = 2, geometry: bool = False) -> str:
        """A commented flexible arm of ``masses`` lumped masses (``template.py``), by matrices or ``geometry``."""
        from workbench.kinds.flexible_arm.template import flexible_arm_template

        return flexible_arm_template(masses, geometry)

    def simulate(self, spec, scenario: str, optimise=False):
        from workbench.kinds.flexible_arm.simulate import flexible_arm_response

        return flexible_arm_response(spec, scenario, optimise)

    def parse(self, root, meta, file: str):
        from workbench.kinds.flexible_arm.parse import parse_flexible_arm

        return parse_flexible_arm(root, meta, file)

    def design(self, spec, *, optimise: bool | None = None, progress=None):
        from workbench.synthesis.pipeline import design_flexible_arm

        return design_flexible_arm(spec, optimise=optimise, progress=progress)

    def quantities(self, result) -> dict:
        from workbench.kinds.flexible_arm.quantities import arm_quantities

        return arm_quantities(result)

    def verify(self, spec, *, progress=None, optimise: bool | None = None):
        from workbench.kinds.flexible_arm.verify import verify_flexible_arm

        return verify_flexible_arm(spec, progress=progress, optimise=optimise)

    def sweep_bytes_per_sample(self, spec, scenario) -> int:
        steps = int(scenario.duration / spec.inner.period) + 1
        # the tip's trace, the noise draws (n per step), the arm's flow tables (~25 kB)
        return 8 * steps * (1 + spec.arm.n) + 25_000

    def sweep_plan(self, spec, scenario) -> SweepPlan:
        from workbench.kinds.flexible_arm.sweep import run_flexible_arm_chunk, sweep_base

        spec = self._sweep_spec(spec, scenario)
        design, refs, cached = sweep_base(spec, scenario, lambda: self.design(spec, optimise=False))
        return SweepPlan(design=design, runner=run_flexible_arm_chunk, extra=(refs,), cached=cached)

    def cached_sweep_plan(self, spec, scenario) -> SweepPlan | None:
        from workbench.kinds.flexible_arm.sweep import cached_sweep_base, run_flexible_arm_chunk

        hit = cached_sweep_base(self._sweep_spec(spec, scenario), scenario)
        if hit is None:
            return None
        return SweepPlan(design=hit[0], runner=run_flexible_arm_chunk, extra=(hit[1],), cached=True)

    @staticmethod
    def _sweep_spec(spec, scenario):
        """The spec a sweep designs: the design-time QP comparison left out unless the scenario runs the QP."""
        from dataclasses import replace

        if not FEEDFORWARDS[scenario.feedforward].qp and FEEDFORWARD_METHODS[spec.feedforward.method].qp:
            return replace(spec, feedforward=replace(spec.feedforward, method="analytic"))
        return spec

    def base_period(self, spec) -> float:
        """The period the exported ``step`` is called at (s)."""
        return float(spec.inner.period)

    def export_refusal(self, spec) -> str | None:
        return None if spec.scenarios else "it declares no [[scenario]]: there is no closed-loop controller to export"

    def sil_refusal(self, spec) -> str | None:
        return self.export_refusal(spec)

    def export_sources(self, vr, prefix: str, precision: str, version: str):
        from workbench.export.c_arm import arm_c_sources

        return arm_c_sources(vr, prefix, precision, version)

    def page(self, vr, d: dict, version: str, when, sweep_files: tuple[str, ...]) -> str:
        from workbench.kinds.flexible_arm.page import design_page

        return design_page(vr, d, version, when, sweep_files=sweep_files)

    def design_tables(self, console, d: dict) -> None:
        from workbench.kinds.flexible_arm.tables import flexible_arm_design_tables

        flexible_arm_design_tables(console, d)

    def scenario_tables(self, console, d: dict) -> None:
        from workbench.kinds.flexible_arm.tables import flexible_arm_scenarios

        flexible_arm_scenarios(console, d)


register(FlexibleArm())
