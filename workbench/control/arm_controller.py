"""The whole sampled controller of a flexible arm for one scenario, built from the design.

:func:`arm_controller` gathers what the compiled engine runs against the plant —
the inner loop with (4), the tip controller, the payload estimator, the experiment's
schedule and the retune method — as one frozen :class:`ArmController`. The engine
reads its numbers from it (:func:`workbench.sim.scenario.run_scenario`), and so do
the loop analysis and the C export: the numbers that define a controller exist once.
"""

from __future__ import annotations

from dataclasses import dataclass

from workbench.control.estimator import PayloadEstimator
from workbench.control.experiment import EXPERIMENTS, Schedule
from workbench.control.inner import Compensation, InnerLoop
from workbench.control.observer import Observer
from workbench.control.outer import MinimumPhaseLoop, OuterLQR
from workbench.control.registries import CONTROLLERS

__all__ = ["ArmController", "arm_controller", "inner_loop", "outer_controller"]


@dataclass(frozen=True)
class ArmController:
    """A flexible arm's controller for one scenario.

    Attributes
    ----------
    inner
        Fig. 3 with the compensation (4), at the inner period (the base period).
    outer
        The tip controller at the outer period: :class:`OuterLQR` or :class:`MinimumPhaseLoop`.
    estimator
        The payload estimator (Sec. 5.1); it runs for nominal controllers too (nothing is tuned).
    schedule
        The experiment's phases.
    adaptive
        Whether the estimate at ``schedule.k_est`` tunes the controller (Sec. 5.2).
    retune
        The retune method of Λ (general scheme), a name of
        :data:`workbench.control.retune.RETUNE_METHODS`.
    observer
        The Kalman filter (:class:`~workbench.control.observer.Observer`) whose estimates of Θ, Θ̇ the tip
        controller and the coupling compensation use, or None: Θ is measured (velocities by (17)).
    """

    inner: InnerLoop
    outer: OuterLQR | MinimumPhaseLoop
    estimator: PayloadEstimator
    schedule: Schedule
    adaptive: bool
    retune: str
    observer: Observer | None = None

    @property
    def outer_ratio(self) -> int:
        """The outer period in inner periods."""
        return int(round(self.outer.period / self.inner.period))


#: The friction remedies' default width with an exact encoder: as if it counted 1 mrad (rad).
EXACT_ENCODER_COUNT = 1e-3


def compensation_width(spec) -> float:
    """The width (rad/s of ω̂_m) of the friction law of (4): the file's ``[inner] compensation_width``,
    or two encoder counts per inner period — the smallest speed the backward difference of θ_m
    tells from standing still with some certainty (one count per period is what a motor at rest
    reads while its encoder dithers)."""
    if spec.inner.compensation_width > 0:
        return float(spec.inner.compensation_width)
    q = spec.sensors.encoder_resolution or EXACT_ENCODER_COUNT
    return 2.0 * q / spec.inner.period


def compensation_error_width(spec) -> float:
    """The ``error`` law's width (rad of θ_mr − θ_m) near rest: the file's ``[inner] compensation_error_width``,
    else two encoder counts (two milliradians with an exact encoder)."""
    if spec.inner.compensation_error_width > 0:
        return float(spec.inner.compensation_error_width)
    return 2.0 * (spec.sensors.encoder_resolution or EXACT_ENCODER_COUNT)


def inner_loop(spec) -> InnerLoop:
    """Fig. 3 with the compensation (4) from the nominal model of ``spec`` (a flexible arm's design)."""
    arm, motor, inner = spec.arm, spec.motor, spec.inner
    n = arm.n
    kappa = float(inner.coupling_gain)  # the share of the nominal coupling (4) cancels
    comp = Compensation(
        coupling=tuple(kappa * float(x) for x in arm.coupling[:n]) if arm.coupling is not None else (0.0,) * n,
        motor_coupling=kappa * float(arm.coupling[n]) if arm.coupling is not None else 0.0,
        coulomb=float(motor.coulomb),
        torque_constant=float(motor.torque_constant),
        friction=inner.compensation,
        width=compensation_width(spec),
        error_width=compensation_error_width(spec),
    )
    return InnerLoop(
        period=inner.period,
        A=(float(inner.A[0]), float(inner.A[1])),
        B=(float(inner.B[0]), float(inner.B[1])),
        delay=int(inner.delay),
        current_limit=float(motor.current_limit),
        compensation=comp,
        compensation_delayed=inner.compensation_timing == "delayed",
    )


def outer_controller(result) -> OuterLQR | MinimumPhaseLoop:
    """The tip controller of the design ``result`` at the outer period, tuned for the nominal tip mass."""
    spec = result.spec
    Ti = spec.inner.period
    To = int(round(spec.outer.period / Ti)) * Ti
    m_nom = float(spec.arm.masses[-1])
    if result.pd is not None:
        pd = result.pd
        return MinimumPhaseLoop(
            period=To, delay=spec.outer.delay, K=float(pd.K), z0=float(pd.z0), zp=float(pd.zp),
            eta_gain=float(pd.eta_gain), theta_gains=tuple(float(x) for x in pd.theta_gains), tip_mass=m_nom,
        )  # fmt: skip
    return OuterLQR(period=To, delay=spec.outer.delay, gain=tuple(float(x) for x in result.outer.gain), tip_mass=m_nom)


def arm_controller(result, sc, move_duration: float) -> ArmController:
    """The controller scenario ``sc`` runs, from the design ``result`` (a flexible arm's
    :class:`~workbench.synthesis.pipeline.DesignResult`); ``move_duration``: the profile's."""
    spec = result.spec
    arm, Ti = spec.arm, spec.inner.period
    est = PayloadEstimator(
        method=sc.estimator,
        period=Ti,
        fit=sc.fit,
        lowpass=float(sc.lowpass),
        force_row=(*(float(x) for x in arm.stiffness[-1]), float(arm.input[-1])),
        frozen_at=int(round(sc.estimation_time / Ti)),
    )
    schedule = EXPERIMENTS[sc.experiment].schedule(sc, Ti, move_duration)
    return ArmController(
        inner_loop(spec), outer_controller(result), est, schedule, adaptive=CONTROLLERS[sc.controller].adaptive, retune=sc.retune,
        observer=getattr(result, "observer", None),
    )  # fmt: skip
