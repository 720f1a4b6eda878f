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
    "ManipulatorArmSpec",
    "TrajectorySpec",
    "ReferenceModelSpec",
    "AdaptationGainsSpec",
    "ControllerSpec",
    "ManipulatorScenarioSpec",
    "StudySpec",
    "ManipulatorDesignSpec",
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


# -- rigid manipulators (Hwang 1985) ---------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ManipulatorArmSpec:
    """``[arm]`` of a manipulator: Table 1 (SI). DH: T_i = Rz(θ_i + offset_i)·Tz(s_i)·Tx(a_i)·Rx(α_i).

    ``com`` and ``gyration`` are 3×3: row i is link i's (x̄, ȳ, z̄) in its own frame
    and its radii of gyration k_i11, k_i22, k_i33 about that frame's axes through
    its origin. ``hand`` is the hand point in frame 3 (Fig. 2 is missing).
    """

    a: np.ndarray
    s: np.ndarray
    alpha: np.ndarray  # rad
    offset: np.ndarray  # rad
    masses: np.ndarray
    com: np.ndarray
    gyration: np.ndarray
    gravity: float
    hand: np.ndarray


@dataclass(frozen=True, eq=False)
class TrajectorySpec:
    """``[trajectory]``: the circle C of Fig. 3 and the speed along it (Fig. 4, assumed)."""

    radius: float
    center: np.ndarray
    alpha: float  # rad (the file gives degrees)
    beta: float
    start: float  # φ at t = 0, rad
    revolutions: float
    duration: float  # s, the move along C
    ramp: float  # s, the speed's rise and fall
    hold: float  # s at rest on C after the move
    elbow: str
    max_condition: float


@dataclass(frozen=True, eq=False)
class ReferenceModelSpec:
    """``[reference_model]``: the diagonals of A_1, A_2 (39) and Γ_1, Γ_2 (41), (50)."""

    lam1: np.ndarray
    lam2: np.ndarray
    gam1: np.ndarray
    gam2: np.ndarray


@dataclass(frozen=True)
class AdaptationGainsSpec:
    """``[adaptation]`` of a manipulator: (51) and the controller's length unit.

    G_jp = G_p·I, G_ji = G_i·I for j = p, v, k; γ_p, γ_v, γ_k multiply them (38), (47).
    """

    G_p: float
    G_i: float
    gamma_p: float
    gamma_v: float
    gamma_k: float
    length_unit: str


@dataclass(frozen=True, eq=False)
class ControllerSpec:
    """``[controller]``: the sampled implementation of (19): period, plant substeps, torque limits."""

    period: float
    substeps: int
    torque_limit: np.ndarray | None


@dataclass(frozen=True, eq=False)
class ManipulatorScenarioSpec:
    """``[[scenario]]`` of a manipulator: one run along C.

    ``law``: ``full`` (38), ``simplified`` (47) or ``fixed`` (K_p = A_1, K_v = A_2,
    k = 0); ``load``: kg at the hand from ``load_time``; ``load_in_gravity``: the
    controller's g(q) includes the load's weight; ``baseline``: another scenario the
    maximum deviation is compared with.
    """

    name: str
    law: str
    load: float
    length_unit: str
    load_in_gravity: bool
    load_time: float
    initial_offset: np.ndarray
    baseline: str | None


@dataclass(frozen=True)
class StudySpec:
    """``[study]``: the maximum deviation over revolution times and length units (the paper states neither)."""

    durations: tuple[float, ...]
    length_units: tuple[str, ...]
    law: str


@dataclass(frozen=True, eq=False)
class ManipulatorDesignSpec:
    """A whole manipulator design file (Hwang 1985), validated."""

    path: str
    meta: Meta
    arm: ManipulatorArmSpec
    trajectory: TrajectorySpec
    model: ReferenceModelSpec
    adaptation: AdaptationGainsSpec
    controller: ControllerSpec
    study: StudySpec | None = None
    paper: tuple[PaperValue, ...] = field(default_factory=tuple)
    scenarios: tuple[ManipulatorScenarioSpec, ...] = field(default_factory=tuple)
    checks: tuple[CheckSpec, ...] = field(default_factory=tuple)
