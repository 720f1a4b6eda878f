"""The manipulator (Hwang 1985): model-reference adaptive trajectory control of a
3-DOF arm in a frame moving along the target path.

Everything particular to the kind is in this folder: its file is read by ``parse.py``, designed by
:func:`workbench.synthesis.manipulator.manipulator_design`, written as named quantities by
``quantities.py``, verified on the compiled casadi step by ``verify.py``, swept by ``sweep.py``, drawn
on a page by ``page.py`` and as terminal tables by ``tables.py``; ``template.toml`` is ``workbench new``'s file.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from workbench.kinds import register
from workbench.kinds.base import DesignKind, SweepPlan

__all__ = ["Manipulator", "PATH_VARIABLES"]

#: Sweep variables that change the path (each sample is then designed anew; the compiled step is shared).
PATH_VARIABLES = ("speed", "blend")


@dataclass(frozen=True)
class Manipulator(DesignKind):
    name: str = "manipulator"
    top_level: tuple[str, ...] = (
        "design", "arm", "trajectory", "reference_model", "adaptation", "controller", "study", "paper", "scenario", "check",
    )  # fmt: skip
    #: ``--vary`` keys: the load at the hand (kg) and when it is put there (s) — the scenario's —, and the
    #: path's scalars: its top speed (m/s) and a polyline's corner radius ``blend`` (m) (:data:`PATH_VARIABLES`).
    sweep_variables: dict[str, str] = field(
        default_factory=lambda: {"load": "load", "load_time": "load_time", "speed": "speed", "blend": "blend"}
    )
    path_variables: tuple[str, ...] = PATH_VARIABLES
    #: Samples per batch (each logs its deviation at every period: ~80 kB).
    sweep_chunk: int = 100
    sweep_distributable: bool = False  # the compiled casadi step cannot be pickled
    sweep_prestart_workers: bool = False  # forked after the design, they inherit it
    worst_figure: str = "max_error_mm"
    worst_label: str = "max deviation"
    sweep_shown: tuple[str, ...] = ("stable", "max_error_mm", "rms_error_mm", "max_error_ratio")
    behaviour_figures: tuple[tuple[str, str], ...] = (
        ("max deviation from C (mm)", "max_error_mm"),
        ("rms deviation (mm)", "rms_error_mm"),
        ("final deviation (mm)", "final_error_mm"),
        ("peak |T| (N·m)", "peak_torque"),
    )
    key_figures: tuple[tuple[str, str], ...] = (
        ("reference model eigenvalues (1/s)", "mrac.eigenvalues"),
        ("time constants (45) (s)", "mrac.time_constants"),
        ("Lyapunov residual (42)", "mrac.lyapunov_residual"),
        ("cruise speed along C (m/s)", "trajectory.cruise_speed"),
        ("peak acceleration (m/s²)", "trajectory.peak_acceleration"),
        ("max condition number of J on C", "trajectory.max_condition_number"),
        ("peak joint rates (rad/s)", "trajectory.peak_joint_rates"),
        ("controller period (s)", "mrac.controller_period"),
    )

    def variant(self, spec, var: str, x: float):
        """``spec`` with the path's ``var`` (a :data:`PATH_VARIABLES` key) at ``x``, checked as a file
        would be (reach, singular poses, the hand's acceleration): DesignFileError otherwise."""
        from dataclasses import replace

        from workbench.synthesis.trajectory import check_path

        tr = spec.trajectory
        tr = tr.at_speed(x) if var == "speed" else tr.with_blend(x, spec.path)
        new = replace(spec, trajectory=tr)
        check_path(replace(new, study=None))  # a sample runs its scenario, not the study
        return new

    def template(self, *, masses: int = 2, geometry: bool = False) -> str:
        """Hwang's 3-DOF arm (Table 1, SI) along the 10 cm circle with the simplified law (47) (``template.toml``;
        ``masses`` and ``geometry`` are a flexible arm's)."""
        from importlib import resources

        return resources.files("workbench.kinds.manipulator").joinpath("template.toml").read_text(encoding="utf-8")

    def simulate(self, spec, scenario: str, optimise=False):
        from workbench.kinds.manipulator.simulate import manipulator_response

        return manipulator_response(spec, scenario, optimise)

    def parse(self, root, meta, file: str):
        from workbench.kinds.manipulator.parse import parse_manipulator
        from workbench.synthesis.trajectory import check_path

        spec = parse_manipulator(root, meta, file)
        check_path(spec)  # bad input: refused at load, before anything is designed or written
        return spec

    def design(self, spec, *, optimise: bool | None = None, progress=None):
        from workbench.synthesis.manipulator import manipulator_design

        return manipulator_design(spec, progress=progress)

    def quantities(self, result) -> dict:
        from workbench.kinds.manipulator.quantities import manipulator_quantities

        return manipulator_quantities(result)

    def verify(self, spec, *, progress=None, optimise: bool | None = None):
        from workbench.kinds.manipulator.verify import verify_manipulator

        return verify_manipulator(spec, progress=progress, optimise=optimise)

    def sweep_bytes_per_sample(self, spec, scenario) -> int:
        tr = spec.trajectory
        periods = int((tr.duration + tr.hold) / spec.controller.period) + 1
        return 8 * periods * 25  # the logged signals per period (casadi's mapaccum keeps them all)

    def sweep_plan(self, spec, scenario) -> SweepPlan:
        import numpy as np

        from workbench.kinds.manipulator.sweep import run_manipulator_chunk

        res = self.design(spec)
        res.step_function()  # compiled once, here: every sample's design shares it (forked workers inherit it)
        base, bsc = None, None
        if scenario.baseline is not None:  # each sample is compared with the declared baseline at its own values
            bsc = next(s for s in spec.scenarios if s.name == scenario.baseline)
            base = float(run_manipulator_chunk(res, bsc, [], np.zeros((1, 0)), 0)["max_error_mm"][0])
        return SweepPlan(design=res, runner=run_manipulator_chunk, extra=(base, bsc))

    def base_period(self, spec) -> float:
        """The period the exported ``step`` is called at (s)."""
        return float(spec.controller.period)

    def export_refusal(self, spec) -> str | None:
        return None if spec.scenarios else "it declares no [[scenario]]: there is no closed-loop controller to export"

    def export_sources(self, vr, prefix: str, precision: str, version: str):
        from workbench.export.c_manipulator import manipulator_c_sources

        return manipulator_c_sources(vr, prefix, precision, version)

    def page(self, vr, d: dict, version: str, when, sweep_files: tuple[str, ...]) -> str:
        from workbench.kinds.manipulator.page import manipulator_page

        return manipulator_page(vr, d, version, when, sweep_files=sweep_files)

    def design_tables(self, console, d: dict) -> None:
        from workbench.kinds.manipulator.tables import manipulator_design_tables

        manipulator_design_tables(console, d)

    def scenario_tables(self, console, d: dict) -> None:
        from workbench.kinds.manipulator.tables import manipulator_scenarios

        manipulator_scenarios(console, d)


register(Manipulator())
