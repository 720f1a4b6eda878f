"""``design(spec)``: the whole design of one arm, as one immutable result."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from workbench.control.registries import FEEDFORWARD_METHODS, OUTER_METHODS
from workbench.errors import DesignError
from workbench.plants.beam import BeamModel, beam_model
from workbench.spec.schema import DesignSpec
from workbench.synthesis.feedforward import Feedforward, optimal_feedforward
from workbench.synthesis.lqr import LQRResult, outer_lqr

__all__ = ["DesignResult", "design_flexible_arm", "CONDITION_BOUND", "RIGID_TOLERANCE"]

#: Condition numbers past this are warned about: a relative perturbation of the
#: data of 1e-16 (double precision) can then move results by more than 1e-8.
CONDITION_BOUND = 1e8
#: Rows of [EI·𝒜 | EI·ℬ] should sum to zero (a rigid rotation strains nothing).
RIGID_TOLERANCE = 1e-4


@dataclass(frozen=True, eq=False)
class DesignResult:
    """Everything ``workbench design`` computes for a design file.

    Attributes
    ----------
    spec
        The validated design file.
    plant
        The beam model (1), (6), (14).
    outer
        The LQR (13) → Λ (34).
    feedforward
        The optimal filter (11)/(12) and its split (21)/(22).
    inner
        The inner motor loop analysis (Sec. 3), when ``[inner]`` is given.
    pd
        The minimum-phase scheme (7), (8), (27), when ``[outer.pd]`` is given.
    loop
        The nominal controller's whole sampled loop, its margins and bandwidths
        (:class:`workbench.analysis.loop.LoopAnalysis`), when ``[inner]`` is given.
    observer
        The Kalman filter of ``[sensors] measured`` (:class:`workbench.control.observer.Observer`),
        when Θ is not measured.
    warnings
        Numerical-honesty warnings (ill-conditioning, a non-rigid model).
    """

    spec: DesignSpec
    plant: BeamModel
    outer: LQRResult
    feedforward: Feedforward
    inner: object | None = None
    pd: object | None = None
    warnings: tuple[str, ...] = field(default_factory=tuple)
    qp: object | None = None
    paper: tuple = ()  # the paper comparison (workbench.paper.PaperRow), attached by design()
    quantities: dict | None = None  # the named quantities (the JSON contract), built once by the design stage
    loop: object | None = None  # the whole sampled loop (workbench.analysis.loop.LoopAnalysis), with an [inner]
    tune: object | None = None  # what `design --tune` reached (workbench.synthesis.tuning.TuneResult)
    observer: object | None = None  # the Kalman filter (workbench.control.observer.Observer) when Θ is not measured

    # python-control views, for a notebook
    @property
    def plant_ss(self):
        """The beam (14) as a python-control ``StateSpace`` (outputs Θ)."""
        return self.plant.ss()

    @property
    def tip_tf(self):
        """g_n(s) (6) as a python-control ``TransferFunction``."""
        return self.plant.tf()

    @property
    def closed_loop(self):
        """The LQR closed loop ẋ = (A − BΛ)x + Bv as a python-control ``StateSpace`` (input ``v``,
        outputs the state; DC gain from v to Θ_j is 1/(1 + Σ Λ_θj): see :meth:`LQRResult.feedback`)."""
        return self.outer.feedback(self.plant)

    @property
    def filter_tf(self):
        """g_n·ĝ_n (12) as a python-control ``TransferFunction``: the tip reference θ_nr per unit of the
        profile P_p (input ``P_p``, output ``theta_nr``)."""
        import control as ct

        f = self.feedforward.filter
        return ct.tf(f.num, f.den, inputs="P_p", outputs="theta_nr", name="feedforward")


def _warnings(spec: DesignSpec, plant: BeamModel, outer: LQRResult) -> tuple[str, ...]:
    out = []
    if plant.stiffness_condition > CONDITION_BOUND:
        out.append(
            f"arm.stiffness is ill-conditioned (condition number {plant.stiffness_condition:.3g} > {CONDITION_BOUND:.0e}): "
            "zeros and gains may carry large round-off"
        )
    spread = float(np.max(spec.arm.masses) / np.min(spec.arm.masses))
    if spread > CONDITION_BOUND:
        out.append(f"arm.masses span {spread:.3g}:1 (> {CONDITION_BOUND:.0e}): the model is numerically stiff")
    if plant.rigid_residual > RIGID_TOLERANCE:
        out.append(
            f"rows of [EI·A | EI·B] do not sum to zero (relative residual {plant.rigid_residual:.3g}): "
            f"a rigid rotation would strain the beam; tip DC gain {plant.tip.dc_gain:.6g} instead of 1"
        )
    xcond = float(np.linalg.cond(outer.riccati))
    if xcond > CONDITION_BOUND:
        out.append(f"the Riccati solution of (13) is ill-conditioned (condition number {xcond:.3g} > {CONDITION_BOUND:.0e})")
    if outer.riccati_residual > 1e-8:
        out.append(f"the Riccati residual of (13) is {outer.riccati_residual:.3g} (> 1e-8): Λ is inaccurate")
    return tuple(out)


#: The inner loop's bandwidth should be at least this many times the tip loop's (a cascade).
BANDWIDTH_RATIO = 3.0


def _loop_warnings(spec: DesignSpec, loop) -> tuple[str, ...]:
    """What the whole sampled loop says before anything is simulated."""
    out = []
    if spec.inner is not None:
        b1 = spec.inner.B[0] + spec.inner.B[1]
        if abs(b1 - 1) > 1e-9:
            out.append(f"inner.B: B(1) = {b1:.6g}, not 1: θ_m settles at θ_mr/B(1), not at θ_mr (Fig. 3)")
    if loop is None:
        return tuple(out)
    if loop.bandwidth_ratio < BANDWIDTH_RATIO:
        out.append(
            f"the tip loop's bandwidth ({loop.outer_bandwidth:.4g} rad/s) is not well below the inner loop's "
            f"({loop.inner_bandwidth:.4g} rad/s): ratio {loop.bandwidth_ratio:.3g} < {BANDWIDTH_RATIO:g}"
        )
    if not loop.loop.stable:
        from workbench.analysis.loop import describe_mode

        out.append(
            f"the whole sampled loop is unstable at the nominal payload: |z|max = {loop.loop.spectral_radius:.6g} "
            f'(period map over {loop.loop.period:g} s, docs/explanation/decisions.md, "The whole sampled loop"); '
            + describe_mode(loop.loop.unstable_mode())
        )
    return tuple(out)


def _sampled_outer(spec: DesignSpec, plant: BeamModel, continuous: LQRResult) -> LQRResult:
    """Λ of ``[outer] method = "sampled"`` (:mod:`workbench.synthesis.sampled_lqr`)."""
    from workbench.analysis.period_map import outer_design_model
    from workbench.control.arm_controller import inner_loop
    from workbench.synthesis.sampled_lqr import sampled_lqr

    il = inner_loop(spec)
    To = int(round(spec.outer.period / spec.inner.period)) * spec.inner.period
    model = outer_design_model(spec, il, To, spec.outer.delay, velocity="state" if spec.sensors.observer else "difference")
    return sampled_lqr(model, continuous, plant, file=spec.path)


def design_flexible_arm(spec: DesignSpec, *, optimise: bool | None = None, progress=None) -> DesignResult:
    """A flexible arm's design (Feliu et al. 1989): the beam model, the LQR (13), the feedforward
    (11)/(12), the inner loop (Sec. 3), the minimum-phase scheme (27), the QP feedforward.
    Parameters as for :func:`design`."""
    plant = beam_model(spec.arm)
    outer = outer_lqr(plant, spec.outer.R1, spec.outer.R2, file=spec.path)
    ff = optimal_feedforward(plant, file=spec.path)
    inner = None
    pd = None
    observer = None
    if spec.sensors.observer:
        from workbench.synthesis.observer import arm_observer

        observer = arm_observer(spec)
    if spec.inner is not None:
        from workbench.synthesis.inner_optimise import inner_loop_design

        do_opt = spec.inner.optimise if optimise is None else optimise
        if spec.inner.use == "optimised" and not do_opt:
            raise DesignError(
                "[inner] use = 'optimised' runs the optimum, which this run does not compute", file=spec.path,
                key="inner.use", expected="the optimisation run (not --no-optimise), or use = 'file'",
            )  # fmt: skip
        inner = inner_loop_design(spec, optimise=do_opt, progress=progress)
        if spec.inner.use == "optimised":  # the loops run the optimum (Sec. 6.1.1), not the file's A(z), B(z)
            o = inner.optimised
            spec = replace(spec, inner=replace(spec.inner, A=tuple(map(float, o.A)), B=tuple(map(float, o.B))))
    if OUTER_METHODS[spec.outer.method].on_the_loop:  # the same weights on the loop that runs (the spec ensures an [inner])
        outer = _sampled_outer(spec, plant, outer)
    if spec.outer.pd is not None:
        from workbench.synthesis.minphase import minimum_phase_design

        pd = minimum_phase_design(spec, plant)
    qp = None
    if FEEDFORWARD_METHODS[spec.feedforward.method].qp:
        from workbench.control.profiles import make_profile
        from workbench.control.qp_feedforward import qp_feedforward

        f = spec.feedforward
        prof = make_profile(f.profile, f.distance, f.move_time, spec.outer.period)
        partial = DesignResult(spec=spec, plant=plant, outer=outer, feedforward=ff)
        if progress:
            progress("feedforward QP (OSQP)", 0.0)
        qp = qp_feedforward(
            partial, prof, motor_max=f.motor_max, rate_max=f.rate_max, effort_weight=f.effort_weight, file=spec.path
        )
        if progress:
            progress("feedforward QP (OSQP)", 1.0)
    res = DesignResult(spec=spec, plant=plant, outer=outer, feedforward=ff, inner=inner, pd=pd, qp=qp, observer=observer)
    from workbench.analysis.loop import loop_analysis

    loop = loop_analysis(res)
    return replace(res, loop=loop, warnings=_warnings(spec, plant, outer) + _loop_warnings(spec, loop))
