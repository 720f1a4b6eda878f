"""The inner motor-position loop (Sec. 3, 6.1.1): the analysis of given A(z), B(z).

Analysis of given A(z), B(z): closed-loop poles of the sampled loop, 1 % settling
time, overshoot and peak current of the step response, with and without the
Coulomb-friction compensation (4), and whether the current limit is hit.

The optimisation of A(z), B(z) and the floor no controller beats are
:mod:`workbench.synthesis.inner_optimise`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.metrics import overshoot, settling_time
from workbench.plants.motor import motor_matrices, zoh
from workbench.sim.motor_loop import motor_step_responses
from workbench.spec.schema import InnerSpec, MotorSpec

__all__ = ["InnerMetrics", "InnerDesign", "FrictionFigures", "analyse_inner", "closed_loop_poles", "step_responses"]

SUBSTEPS = 10
HORIZON = 0.3
#: A(z) as Sec. 6.1.1 prints it: a0 = 17.442 A/rad is the current the paper's loop asks per rad of step.
PAPER_A = (17.442, -2.442)
#: The compensation (4)'s timings against the computation delay (``[inner] compensation_timing``).
TIMINGS = ("delayed", "immediate")


@dataclass(frozen=True)
class FrictionFigures:
    settling_time: float
    overshoot: float
    peak_current: float
    current_limit_hit: bool
    final_error: float


@dataclass(frozen=True, eq=False)
class InnerMetrics:
    """Figures of one controller pair on the step of ``[inner] step``."""

    A: tuple[float, float]
    B: tuple[float, float]
    closed_loop_poles: np.ndarray
    max_pole_radius: float
    settling_time: float
    overshoot: float
    peak_current: float
    current_limit_hit: bool
    friction_compensated: FrictionFigures | None  # with the file's compensation timing
    friction_uncompensated: FrictionFigures | None
    friction_by_timing: dict = (
        None  # timing → FrictionFigures, both timings of (4) (docs/explanation/decisions.md, "The inner loop")
    )

    def to_dict(self) -> dict:
        d = {
            "A": list(self.A),
            "B": list(self.B),
            "closed_loop_poles": [[float(z.real), float(z.imag)] for z in self.closed_loop_poles],
            "max_pole_radius": self.max_pole_radius,
            "settling_time": self.settling_time,
            "overshoot": self.overshoot,
            "peak_current": self.peak_current,
            "current_limit_hit": self.current_limit_hit,
        }
        if self.friction_compensated is not None:
            d["friction_compensated"] = self.friction_compensated.__dict__
            d["friction"] = self.friction_uncompensated.__dict__
            d["friction_by_timing"] = {t: f.__dict__ for t, f in (self.friction_by_timing or {}).items()}
        return d


@dataclass(frozen=True, eq=False)
class InnerDesign:
    """The paper's controllers analysed, and (optionally) the optimum and the floor."""

    spec: InnerSpec
    motor: MotorSpec
    paper: InnerMetrics
    optimised: InnerMetrics | None
    floor_settling_time: float | None
    solver: dict | None
    at_paper_ratio: dict | None = None  # the optimum and the floor with the printed A(z)'s peak current on the step
    reused: bool = False  # the optimisation's results read from the disk cache (:func:`_cached`), not recomputed

    def to_dict(self) -> dict:
        d = {
            "period": self.spec.period,
            "delay": self.spec.delay,
            "compensation_timing": self.spec.compensation_timing,
            "step": self.spec.step,
            "current_limit": self.motor.current_limit,
            "max_overshoot": self.spec.max_overshoot,
            "settle_band": self.spec.settle_band,
            **self.paper.to_dict(),
        }
        if self.optimised is not None:
            d["optimised"] = self.optimised.to_dict()
            d["floor_settling_time"] = self.floor_settling_time
            d["solver"] = self.solver
            d["optimised_reused"] = self.reused
        if self.at_paper_ratio is not None:
            r = self.at_paper_ratio
            d["at_paper_ratio"] = {
                "current_per_rad": r["current_per_rad"],
                "current_limit": r["current_limit"],
                "optimised": r["optimised"].to_dict() if r["optimised"] is not None else None,
                "floor_settling_time": r["floor"],
                "why_none": r["why"],
            }
        return d


# -- the sampled loop's poles ---------------------------------------------------------


def _plant_z(motor: MotorSpec, T: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH transfer function θ_m/i of (5) at period T: (num, den) in z, descending."""
    Ac, Bc = motor_matrices(motor.inertia, motor.viscous, motor.torque_constant)
    Phi, Gam = zoh(Ac, Bc, T)
    den = np.poly(Phi)
    C = np.array([1.0, 0.0])
    # num(z) = C·adj(zI − Φ)·Γ = det(zI − Φ + Γ C) − det(zI − Φ)
    num = (np.poly(Phi - Gam @ C[None, :]) - den)[1:]
    return num, den


def closed_loop_poles(A, B, motor: MotorSpec, T: float, delay: int) -> np.ndarray:
    """Poles of the sampled loop: den(z)·z^{2+d} + num(z)·(a0 z + a1)(b0 z + b1) = 0.

    Batched: A, B are (batch, 2); returns (batch, 4 + d).
    """
    A = np.atleast_2d(A)
    B = np.atleast_2d(B)
    num, den = _plant_z(motor, T)
    base = np.polymul(den, np.r_[1.0, np.zeros(2 + delay)])
    out = []
    for a, b in zip(A, B, strict=True):
        char = np.polyadd(base, np.polymul(num, np.polymul(a, b)))
        out.append(np.roots(char))
    return np.array(out)


# -- analysis --------------------------------------------------------------------------


def step_responses(
    A,
    B,
    spec: InnerSpec,
    motor: MotorSpec,
    coulomb: float = 0.0,
    compensate: bool = True,
    horizon: float | None = None,
    timing: str | None = None,
    compiled: bool = False,
):
    """Step responses of the loop of Fig. 3 for a batch of controllers (see :func:`motor_step_responses`);
    ``timing`` of the compensation (4): ``"delayed"`` or ``"immediate"`` (default: the file's);
    ``compiled``: the loop without friction by the compiled kernel (what the optimisation runs)."""
    timing = spec.compensation_timing if timing is None else timing
    return motor_step_responses(
        A,
        B,
        step=spec.step,
        period=spec.period,
        delay=spec.delay,
        J=motor.inertia,
        V=motor.viscous,
        K=motor.torque_constant,
        current_limit=motor.current_limit,
        coulomb=coulomb,
        compensate=compensate,
        compensation_delayed=timing == "delayed",
        horizon=HORIZON if horizon is None else horizon,
        substeps=SUBSTEPS,
        compiled=compiled,
    )


def _friction_figures(A, B, spec: InnerSpec, motor: MotorSpec, compensate: bool, timing: str | None = None) -> FrictionFigures:
    r = step_responses(A, B, spec, motor, coulomb=motor.coulomb, compensate=compensate, timing=timing)
    y = r.theta[0]
    return FrictionFigures(
        settling_time=float(settling_time(r.t, y, spec.step, band=spec.settle_band)),
        overshoot=float(overshoot(y, spec.step)),
        peak_current=float(np.max(np.abs(r.current[0]))),
        current_limit_hit=bool(r.saturated[0]),
        final_error=float(abs(y[-1] - spec.step)),
    )


def analyse_inner(A, B, spec: InnerSpec, motor: MotorSpec, *, friction: bool = True) -> InnerMetrics:
    """Figures of the loop of Fig. 3 with controllers A(z), B(z) (see module doc)."""
    A = tuple(float(x) for x in A)
    B = tuple(float(x) for x in B)
    poles = closed_loop_poles(np.array([A]), np.array([B]), motor, spec.period, spec.delay)[0]
    poles = poles[np.lexsort((np.round(poles.imag, 12), np.round(poles.real, 12)))]
    r = step_responses(np.array([A]), np.array([B]), spec, motor)
    y = r.theta[0]
    fc = fu = None
    by_timing = {}
    if friction and motor.coulomb > 0:
        by_timing = {t: _friction_figures(np.array([A]), np.array([B]), spec, motor, True, t) for t in TIMINGS}
        fc = by_timing[spec.compensation_timing]
        fu = _friction_figures(np.array([A]), np.array([B]), spec, motor, compensate=False)
    radius = float(np.max(np.abs(poles)))
    ts = float(settling_time(r.t, y, spec.step, band=spec.settle_band))
    return InnerMetrics(
        A=A,
        B=B,
        closed_loop_poles=poles,
        max_pole_radius=radius,
        settling_time=ts if radius < 1 else float("inf"),
        overshoot=float(overshoot(y, spec.step)),
        peak_current=float(np.max(np.abs(r.current[0]))),
        current_limit_hit=bool(r.saturated[0]),
        friction_compensated=fc,
        friction_uncompensated=fu,
        friction_by_timing=by_timing,
    )
