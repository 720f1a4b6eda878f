"""The typed, immutable objects a design file loads into.

Arrays are read-only numpy arrays; every dataclass is frozen. Units are those
the design file declares in ``[design] units`` (the workbench never converts):
the beam submodel (1) only needs masses and ``EI·A``, ``EI·B`` in one mass unit,
the motor submodel (2) only torques in one torque unit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Meta",
    "ArmSpec",
    "OuterSpec",
    "PDSpec",
    "MotorSpec",
    "InnerSpec",
    "PaperValue",
    "DesignSpec",
    "SensorSpec",
    "FeedforwardSpec",
    "ScenarioSpec",
    "CheckSpec",
]


@dataclass(frozen=True)
class Meta:
    """``[design]``: what the design is and where it comes from."""

    name: str
    title: str
    kind: str
    source: str
    units: str


@dataclass(frozen=True, eq=False)
class ArmSpec:
    """``[arm]``: the lumped-mass beam (1) and its coupling torque (3).

    Attributes
    ----------
    masses
        m_1..m_n, tip last (the diagonal of ℳ in (1)).
    stiffness
        EI·𝒜 of (1), n×n.
    input
        EI·ℬ of (1), n.
    coupling
        h_1..h_{n+1} of (3): C_t = ℋ·Θ + h_{n+1}·θ_m. ``None`` when not given.
    lengths, EI
        The geometry the matrices were derived from, when the file gives
        ``lengths`` and ``EI`` instead (see :mod:`workbench.plants.geometry`).
    """

    masses: np.ndarray
    stiffness: np.ndarray
    input: np.ndarray
    coupling: np.ndarray | None
    lengths: np.ndarray | None = None
    EI: float | None = None

    @property
    def n(self) -> int:
        return len(self.masses)


@dataclass(frozen=True)
class PDSpec:
    """``[outer.pd]``: the continuous P.D. of the minimum-phase scheme (Fig. 4, (27)).

    G_c(s) = kp + kd·s, filtered by a first-order pole at ``filter_pole`` rad/s
    (the Tustin map of a pure P.D. has its pole at z = -1; (27) has one at 0.74).
    """

    kp: float
    kd: float
    filter_pole: float


@dataclass(frozen=True, eq=False)
class OuterSpec:
    """``[outer]``: the tip loop. LQR (13) on the state model (14).

    ``delay`` is the outer loop's computation delay, in outer periods.
    """

    period: float
    R1: np.ndarray
    R2: float
    pd: PDSpec | None = None
    delay: int = 0


@dataclass(frozen=True)
class MotorSpec:
    """``[motor]``: the D.C. motor submodel (2), in the file's torque unit."""

    inertia: float
    viscous: float
    torque_constant: float
    coulomb: float
    current_limit: float


@dataclass(frozen=True)
class InnerSpec:
    """``[inner]``: the sampled motor-position loop of Fig. 3.

    i(k) = z^-delay · A(z)·[θ_mr(k) − B(z)·θ_m(k)] + i_c(k), with
    A(z) = A[0] + A[1]·z⁻¹ and B(z) = B[0] + B[1]·z⁻¹.
    """

    period: float
    delay: int
    A: tuple[float, float]
    B: tuple[float, float]
    step: float
    optimise: bool
    max_overshoot: float
    settle_band: float


@dataclass(frozen=True)
class FeedforwardSpec:
    """``[feedforward]``: which feedforward to compute, and the QP's bounds."""

    method: str = "analytic"  # "analytic" | "qp" | "both"
    motor_max: float = float("inf")  # |θ_m| bound, rad
    rate_max: float = float("inf")  # |θ̇_m| bound the inner loop can follow, rad/s
    effort_weight: float = 1e-6
    distance: float = 0.2  # the move the design-time comparison uses, rad
    move_time: float = 0.4  # s
    profile: str = "quasi-parabolic"


@dataclass(frozen=True)
class SensorSpec:
    """``[sensors]``: what the outer loop measures (defaults for every scenario)."""

    noise: float = 0.0  # std of the position measurement noise on Θ, rad
    lowpass: float = 0.0  # cut-off of a first-order low-pass on Θ, rad/s (0: none; Sec. 6.2.3 uses 100)
    fit: int = 9  # samples of the parabola fitted for the tip acceleration (Sec. 6.2.3)


@dataclass(frozen=True)
class ScenarioSpec:
    """``[[scenario]]``: one closed-loop experiment.

    ``payload`` is the true tip mass in the file's mass unit; ``coulomb`` and
    ``stiffness_scale`` the true friction and a scale on EI (the controllers keep
    the nominal values); ``experiment`` is a plain ``move`` or the
    ``four-phase`` experiment of Sec. 6.2.3 (Fig. 17).
    """

    name: str
    payload: float
    controller: str
    experiment: str
    profile: str
    distance: float
    move_time: float
    duration: float
    estimator: str
    estimation_time: float
    retune: str
    return_time: float
    transition: float
    coulomb: float
    stiffness_scale: float
    noise: float
    lowpass: float
    fit: int
    seed: int
    feedforward: str = "analytic"


@dataclass(frozen=True, eq=False)
class CheckSpec:
    """``[[check]]``: one pass/fail criterion on a quantity of the verify result.

    ``quantity`` is a dotted key (``outer.closed_loop_poles``,
    ``scenarios.adaptive-54g.max_tip_error``); then either a bound (``max``,
    ``min``), an expected value (``expect``), a pole region in the manner of
    MATLAB's ``TuningGoal.Poles`` (``min_decay`` α: Re s ≤ −α; ``min_damping`` ζ:
    Re s ≤ −ζ|s|; ``max_frequency`` ω: |s| ≤ ω; discrete poles mapped by
    s = ln(z)/T), or listed pole ``values`` within a relative ``tolerance``.
    """

    name: str
    quantity: str
    max: float | None = None
    min: float | None = None
    expect: object = None
    min_decay: float | None = None
    min_damping: float | None = None
    max_frequency: float | None = None
    values: np.ndarray | None = None
    tolerance: float | None = None
    where: str = ""


@dataclass(frozen=True, eq=False)
class PaperValue:
    """``[[paper]]``: a number the paper prints, to be shown beside the computed one.

    ``key`` is a dotted path into the design result (its JSON form), e.g.
    ``outer.gain`` or ``plant.transfer_functions.1.gain``.
    """

    key: str
    value: np.ndarray
    where: str
    note: str = ""


@dataclass(frozen=True, eq=False)
class DesignSpec:
    """A whole design file, validated."""

    path: str
    meta: Meta
    arm: ArmSpec
    outer: OuterSpec
    motor: MotorSpec | None = None
    inner: InnerSpec | None = None
    paper: tuple[PaperValue, ...] = field(default_factory=tuple)
    sensors: SensorSpec = field(default_factory=SensorSpec)
    scenarios: tuple[ScenarioSpec, ...] = field(default_factory=tuple)
    checks: tuple[CheckSpec, ...] = field(default_factory=tuple)
    payload_range: tuple[float, float] | None = None
    feedforward: FeedforwardSpec = field(default_factory=FeedforwardSpec)
