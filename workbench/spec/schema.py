"""The typed, immutable objects a design file loads into.

Arrays are read-only numpy arrays; every dataclass is frozen. Units are those
the design file declares in ``[design] units`` (the workbench never converts):
the beam submodel (1) only needs masses and ``EI·A``, ``EI·B`` in one mass unit,
the motor submodel (2) only torques in one torque unit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from workbench.control.experiment import FOUR_PHASE
from workbench.control.laws import FRICTION_LAWS
from workbench.control.profiles import PROFILES as _MOTION_PROFILES
from workbench.control.registries import CONTROLLERS, FEEDFORWARD_METHODS, FEEDFORWARDS, OUTER_METHODS
from workbench.paths.timing import PROFILES as PATH_PROFILES
from workbench.paths.timing import SPEED_PROFILES, cruise_speed
from workbench.spec.rules import RuleError, rule, validated


def _odd_fit(fit: int, section: str) -> None:
    if fit % 2 == 0:
        raise RuleError("fit", f"{fit} is even", "an odd number of samples ≥ 3 (the parabola's centre is a sample)", section)


def _positive_array(a, shape: tuple[int, ...], name: str, section: str) -> None:
    """An array parameter of the given shape whose entries are all > 0 (finite)."""
    if np.shape(a) != shape:
        raise RuleError(name, f"has shape {np.shape(a)}", f"{shape}", section)
    bad = np.argwhere(~(np.asarray(a, dtype=float) > 0) | ~np.isfinite(a))
    if bad.size:
        idx = "".join(f"[{i}]" for i in bad[0])
        raise RuleError(f"{name}{idx}", f"{np.asarray(a)[tuple(bad[0])]:g} is not positive", "a value > 0", section)


def _registry(module: str, name: str):
    """The names of a registry, looked up when a spec is checked (the registries import this module)."""

    def names():
        import importlib

        return tuple(getattr(importlib.import_module(module), name))

    return names


_EXPERIMENTS = _registry("workbench.control.experiment", "EXPERIMENTS")


def _experiment(name: str):
    from workbench.control.experiment import EXPERIMENTS

    return EXPERIMENTS[name]


_ESTIMATORS = _registry("workbench.control.estimator", "ESTIMATORS")
_RETUNES = _registry("workbench.control.retune", "RETUNE_METHODS")
PROFILES = tuple(_MOTION_PROFILES)
#: A flexible-arm scenario runs at most this many inner periods (50 minutes at 3 ms; a traced
#: run keeps ~(6 + 2n) numbers per period: ~80 MB at the bound).
MAX_STEPS = 1_000_000
from workbench.control.registries import LAWS, LENGTH_UNITS  # noqa: E402  (the controller's registry of laws and units)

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
    overrides: tuple = ()  # (key, value) pairs given by --set over the file's values


@validated("arm")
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

    def _check(self) -> None:
        m = np.asarray(self.masses, dtype=float)
        n = m.size
        for i, x in enumerate(m):
            if not x > 0:
                raise RuleError(f"masses[{i}]", f"{x:g} is not positive", "a value > 0", "arm")
        shapes = {"stiffness": (n, n), "input": (n,), "coupling": (n + 1,)}
        for name, shape in shapes.items():
            a = getattr(self, name)
            if a is not None and np.shape(a) != shape:
                raise RuleError(name, f"has shape {np.shape(a)}", f"{shape} for {n} masses", "arm")
            if a is not None and not np.all(np.isfinite(a)):
                raise RuleError(name, "has a value that is not finite", "finite numbers", "arm")


@validated("outer.pd")
@dataclass(frozen=True)
class PDSpec:
    """``[outer.pd]``: the continuous P.D. of the minimum-phase scheme (Fig. 4, (27)).

    G_c(s) = kp + kd·s, filtered by a first-order pole at ``filter_pole`` rad/s
    (the Tustin map of a pure P.D. has its pole at z = -1; (27) has one at 0.74).
    """

    kp: float = rule("number", positive=True, doc="proportional gain, rad/rad")
    kd: float = rule("number", positive=True, doc="derivative gain, rad·s/rad")
    filter_pole: float = rule("number", positive=True, doc="the derivative filter's pole p, rad/s")


@validated("outer")
@dataclass(frozen=True, eq=False, kw_only=True)
class OuterSpec:
    """``[outer]``: the tip loop. LQR (13) on the state model (14) (``method = "continuous"``, the
    paper's) or the same weights on the whole sampled loop (``"sampled"``:
    :mod:`workbench.synthesis.sampled_lqr`).

    ``delay`` is the outer loop's computation delay, in outer periods.
    """

    period: float = rule("number", positive=True, doc="outer-loop sampling period, s")
    R1: np.ndarray
    R2: float = rule("number", positive=True, doc="weight on the motor-angle input of (13)")
    pd: PDSpec | None = None
    delay: int = rule(
        "integer",
        0,
        minimum=0,
        maximum=100,
        expected="a whole number of outer periods: 0, 1, 2, …",
        doc="computation delay, outer periods",
    )
    method: str = rule(
        "string",
        "continuous",
        choices=tuple(OUTER_METHODS),
        doc="continuous: the LQR (13) on the arm alone (the paper's); sampled: Λ minimising the same "
        "cost on the whole sampled loop (ZOH, Fig. 3 with its delay, (4), the outer delay)",
    )


@validated("motor")
@dataclass(frozen=True)
class MotorSpec:
    """``[motor]``: the D.C. motor submodel (2), in the file's torque unit."""

    inertia: float = rule("number", positive=True, doc="J, torque·s²/rad")
    viscous: float = rule("number", nonnegative=True, doc="V, torque·s/rad")
    torque_constant: float = rule("number", positive=True, doc="K, torque per ampere")
    coulomb: float = rule("number", nonnegative=True, doc="Coulomb (and static) friction torque CF")
    current_limit: float = rule("number", positive=True, doc="the amplifier's limit, A")


@validated("inner")
@dataclass(frozen=True, kw_only=True)
class InnerSpec:
    """``[inner]``: the sampled motor-position loop of Fig. 3.

    i(k) = z^-delay · (A(z)·[θ_mr(k) − B(z)·θ_m(k)] + i_c(k)) (``compensation_timing =
    "delayed"``, the default: Sec. 6.1.1 puts the computation delay on the whole control
    signal) or z^-delay · A(z)·[…] + i_c(k) (``"immediate"``), with
    A(z) = A[0] + A[1]·z⁻¹ and B(z) = B[0] + B[1]·z⁻¹.
    """

    period: float = rule("number", positive=True, doc="s")
    delay: int = rule(
        "integer", 1, minimum=0, maximum=100, expected="a whole number of samples of inner.period: 0, 1, 2, …", doc="samples"
    )
    A: tuple[float, float]
    B: tuple[float, float]
    step: float = rule("number", positive=True, doc="the design step of θ_mr, rad")
    optimise: bool = rule("boolean", False, doc="run the optimisation with workbench design")
    max_overshoot: float = rule("number", 0.0, nonnegative=True, doc="the bound the optimiser holds, a fraction")
    settle_band: float = rule("number", 0.01, positive=True, doc="the settling band, a fraction")
    compensation_timing: str = rule(
        "string",
        "delayed",
        choices=("delayed", "immediate"),
        doc="whether the compensation (4) waits the computation delay with A(z)'s output (Sec. 6.1.1: the delay is on the whole control signal)",
    )
    compensation: str = rule(
        "string",
        "sign",
        choices=FRICTION_LAWS,
        doc="the friction term of (4): CF·sgn ω̂_m (the paper's relay), zero below a velocity (deadband), "
        "CF·sat(ω̂_m/width) (smooth), or near rest CF·sat((θ_mr − θ_m)/error width) (error): the remedies for the "
        "motor's limit cycle",
    )
    coupling_gain: float = rule(
        "number",
        1.0,
        nonnegative=True,
        doc="κ on the coupling part of (4), (ℋ·Θ + h_(n+1)·θ_m)/K: 1 cancels the nominal coupling (the paper's); "
        "below 1 cancels part of it (one computation delay late, full cancellation can eat the current's margin)",
    )
    compensation_width: float = rule(
        "number",
        0.0,
        nonnegative=True,
        doc="rad/s: the deadband's or the smooth law's width (0: two encoder counts per sample, "
        "2·[sensors] encoder_resolution/period, or 2 mrad per sample with an exact encoder)",
    )
    compensation_error_width: float = rule(
        "number",
        0.0,
        nonnegative=True,
        doc="rad: the error law's width of θ_mr − θ_m near rest (0: two encoder counts, 2 mrad with an exact encoder)",
    )
    use: str = rule(
        "string", "file", choices=("file", "optimised"),
        doc="which A(z), B(z) the loops run: the file's, or the optimum of Sec. 6.1.1 (needs optimise = true)",
    )  # fmt: skip

    def _check(self) -> None:
        if self.use == "optimised" and not self.optimise:
            raise RuleError("use", "'optimised' runs the optimum, but optimise is false", "optimise = true", "inner")
        if self.settle_band >= 1:
            raise RuleError(
                "settle_band", f"{self.settle_band:g} is not a fraction", "a fraction below 1, e.g. 0.01 for 1 %", "inner"
            )
        if abs(self.B[0] + self.B[1]) <= 1e-12 * max(abs(self.B[0]), abs(self.B[1]), 1.0):
            raise RuleError(
                "B",
                f"B(1) = {self.B[0]:g} + {self.B[1]:g} is 0: θ_m would not follow θ_mr",
                "B(1) ≠ 0 (the paper's B(1) = 1)",
                "inner",
            )


@validated("feedforward")
@dataclass(frozen=True)
class FeedforwardSpec:
    """``[feedforward]``: which feedforward to compute, and the QP's bounds."""

    method: str = rule("string", "analytic", choices=tuple(FEEDFORWARD_METHODS))
    motor_max: float = rule("number", float("inf"), positive=True, unbounded=True, doc="|θ_m| bound, rad")
    rate_max: float = rule(
        "number", float("inf"), positive=True, unbounded=True, doc="|θ̇_m| bound the inner loop can follow, rad/s"
    )
    effort_weight: float = rule("number", 1e-6, nonnegative=True, doc="weight on (u_k − u_{k−1})²")
    distance: float = rule("number", 0.2, doc="the move the design-time comparison uses, rad")
    move_time: float = rule("number", 0.4, positive=True, doc="s")
    profile: str = rule("string", "quasi-parabolic", choices=PROFILES)

    def _check(self) -> None:
        if FEEDFORWARD_METHODS[self.method].qp and not (np.isfinite(self.motor_max) or np.isfinite(self.rate_max)):
            raise RuleError("method", f"'{self.method}' needs bounds", "motor_max and/or rate_max for the QP", "feedforward")


def _distinct_names(names, allowed, key: str, what: str, expected: str, section: str) -> None:
    """``names`` must be a non-empty list of distinct names of ``allowed``; else one :class:`RuleError`."""
    if not names or len(set(names)) != len(names) or any(x not in allowed for x in names):
        raise RuleError(key, f"{list(names)} is not a list of distinct {what}", expected, section)


#: What ``[sensors] measured`` may name: the motor encoder, every mass angle (no observer), a strain gauge at
#: the root (the moment C_t of (3)), an accelerometer at the tip (Θ̈_n).
from workbench.control.observer import SENSOR_SIGNALS  # noqa: E402  (the observer owns its signal names)


@validated("sensors")
@dataclass(frozen=True)
class SensorSpec:
    """``[sensors]``: what the outer loop measures (defaults for every scenario)."""

    noise: float = rule("number", 0.0, nonnegative=True, doc="std of the position measurement noise on Θ, rad")
    lowpass: float = rule("number", 0.0, nonnegative=True, doc="first-order low-pass on Θ, rad/s (0: none; Sec. 6.2.3: 100)")
    fit: int = rule(
        "integer", 9, minimum=3, maximum=1001, expected="an odd number of samples ≥ 3 (the parabola's centre is a sample)"
    )
    encoder_resolution: float = rule(
        "number", 0.0, nonnegative=True, doc="the motor encoder's count, rad: θ_m is measured to whole counts (0: exactly)"
    )
    measured: tuple[str, ...] = ("Theta",)
    strain_noise: float = rule(
        "number",
        0.0,
        nonnegative=True,
        doc="std of the root strain gauge's noise, the file's torque unit (the root moment C_t of (3))",
    )
    acceleration_noise: float = rule("number", 0.0, nonnegative=True, doc="std of the tip accelerometer's noise, rad/s² of Θ̈_n")
    process_noise: float = rule(
        "number",
        0.0,
        nonnegative=True,
        doc="A: std of the unmodelled current per inner step the Kalman filter allows for "
        "(0: the Coulomb friction's CF/K, the compensation's largest error; 1 % of the current limit without friction)",
    )

    beam_noise: float = rule(
        "number", 1.0, nonnegative=True,
        doc="rad/s²: std of each mass's unmodelled acceleration per inner step the Kalman filter allows for "
        "(payload and stiffness unlike the model's; it sets how fast the filter follows the beam's modes)",
    )  # fmt: skip

    @property
    def observer(self) -> bool:
        """Whether the outer loop runs on a Kalman filter's estimates (Θ is not measured)."""
        return "Theta" not in self.measured

    def _check(self) -> None:
        _odd_fit(self.fit, "sensors")
        m = self.measured
        _distinct_names(m, SENSOR_SIGNALS, "measured", "signals", "some of " + ", ".join(map(repr, SENSOR_SIGNALS)), "sensors")
        if "Theta" in m and not set(m) <= {"Theta", "theta_m"}:
            raise RuleError(
                "measured", f"{list(m)} mixes Θ with an observer's sensors",
                '["Theta"] (every mass angle measured) or e.g. ["theta_m", "root_strain"] (a Kalman filter estimates Θ)', "sensors",
            )  # fmt: skip
        if not self.observer:
            return
        if "theta_m" not in m:
            raise RuleError(
                "measured", "has no 'theta_m'", "the motor encoder among the signals (the inner loop reads it)", "sensors"
            )
        needs = {"theta_m": ("encoder_resolution", self.encoder_resolution), "root_strain": ("strain_noise", self.strain_noise),
                 "tip_acceleration": ("acceleration_noise", self.acceleration_noise)}  # fmt: skip
        for signal in m:
            key, value = needs[signal]
            if not value > 0:
                raise RuleError(
                    key, f"is 0 but '{signal}' feeds the Kalman filter",
                    "the sensor's noise (the filter's R; the encoder's count q gives q²/12)", "sensors",
                )  # fmt: skip


@validated(lambda sc: f"scenario.{sc.name}")
@dataclass(frozen=True, kw_only=True)
class ScenarioSpec:
    """``[[scenario]]``: one closed-loop experiment.

    ``payload`` is the true tip mass in the file's mass unit; ``coulomb`` and
    ``stiffness_scale`` the true friction and a scale on EI (the controllers keep
    the nominal values); ``experiment`` is a plain ``move`` or the
    ``four-phase`` experiment of Sec. 6.2.3 (Fig. 17).
    """

    name: str
    payload: float = rule("number", positive=True, doc="the true tip mass, the file's mass unit")
    controller: str = rule("string", choices=tuple(CONTROLLERS))
    # "identification" is read as an ExcitationSpec by the loader; it is a choice here for the message
    experiment: str = rule("string", "move", choices=lambda: (*_EXPERIMENTS(), "identification"))
    profile: str = rule("string", "quasi-parabolic", choices=PROFILES)
    distance: float = rule("number", doc="the move, rad")
    move_time: float = rule("number", positive=True, doc="s")
    duration: float = rule("number", positive=True, doc="simulated time, s")
    estimator: str = rule("string", "acceleration", choices=_ESTIMATORS)
    estimation_time: float = rule("number", 0.15, positive=True, doc="when the estimate tunes the controller, s")
    retune: str = rule(
        "string",
        "tip-rule",
        choices=_RETUNES,
        doc='how Λ is retuned for the estimate (docs/explanation/decisions.md, "Retuning"): stable over the payload range on the shipped arm',
    )
    return_time: float = rule("number", 1.0, positive=True, doc="four-phase: length of phase 2, s")
    transition: float = rule("number", 0.2, positive=True, doc="the profile's transition, a fraction of the half-move")
    coulomb: float = rule("number", 0.0, nonnegative=True, doc="the true Coulomb friction (default: the motor's)")
    stiffness_scale: float = rule("number", 1.0, positive=True, doc="a scale on EI")
    noise: float = rule("number", 0.0, nonnegative=True, doc="std of the Θ noise, rad (default: [sensors])")
    lowpass: float = rule("number", 0.0, nonnegative=True, doc="rad/s (default: [sensors])")
    fit: int = rule("integer", 9, minimum=3, maximum=1001, doc="parabola points (default: [sensors])")
    seed: int = rule("integer", 0, minimum=0, doc="the noise stream")
    feedforward: str = rule("string", "analytic", choices=tuple(FEEDFORWARDS))
    residual_window: float = rule(
        "number", 0.5, positive=True, doc="the final window of the residual oscillation figures, s (at most half the run)"
    )
    #: Moves commanded at run time, (t_start s, goal rad, move_time s) each, in place of one ``distance``:
    #: the online generator of :mod:`workbench.control.moves` (``distance`` is then the last goal).
    moves: tuple = ()

    def _check(self) -> None:
        if self.moves:
            self._check_moves()
        if self.experiment == "identification":
            raise RuleError(
                "experiment", "'identification' is not a closed-loop experiment", "an ExcitationSpec", f"scenario.{self.name}"
            )
        _odd_fit(self.fit, f"scenario.{self.name}")
        if 2 * self.residual_window > self.duration:
            raise RuleError(
                "residual_window", f"{self.residual_window:g} s is more than half the run ({self.duration:g} s)",
                "a window the run holds twice (the last one and the one before, for the limit-cycle test)",
                f"scenario.{self.name}",
            )  # fmt: skip
        if self.distance == 0 and not self.moves:
            raise RuleError("distance", "is 0", "a non-zero move, rad", f"scenario.{self.name}")
        if self.transition >= 0.5:
            raise RuleError(
                "transition", f"{self.transition:g} is too long", "a fraction below 0.5 of the half-move", f"scenario.{self.name}"
            )
        if self.move_time >= self.duration:
            raise RuleError(
                "move_time", f"{self.move_time:g} s is not shorter than duration = {self.duration:g} s",
                "a move that ends inside the run", f"scenario.{self.name}",
            )  # fmt: skip

    def _check_moves(self) -> None:
        """Each move starts at or after the end of the one before, goes somewhere, and ends inside the run;
        the online generator serves a plain move with the analytic feedforward."""
        sec = f"scenario.{self.name}"
        if self.experiment != "move" or FEEDFORWARDS[self.feedforward].qp:
            raise RuleError(
                "moves", f"is given with experiment = '{self.experiment}', feedforward = '{self.feedforward}'",
                "moves with experiment = 'move' and feedforward = 'analytic' (the run-time generator)", sec,
            )  # fmt: skip
        end, last = 0.0, 0.0
        for i, (t0, goal, T) in enumerate(self.moves):
            key = f"moves[{i}]"
            if not (np.isfinite(t0) and np.isfinite(goal) and np.isfinite(T)) or t0 < 0 or T <= 0:
                raise RuleError(key, f"is [{t0:g}, {goal:g}, {T:g}]", "[t_start ≥ 0 s, goal rad, move_time > 0 s]", sec)
            if t0 < end - 1e-12:
                raise RuleError(
                    key, f"starts at {t0:g} s, before the move before it ends ({end:g} s)",
                    "moves one after another: a move commanded while one runs is refused", sec,
                )  # fmt: skip
            if goal == last:
                raise RuleError(key, f"goes nowhere (its goal {goal:g} rad is where the arm already is)", "a new goal", sec)
            end, last = t0 + T, goal
        if end >= self.duration:
            raise RuleError(
                "moves", f"the last move ends at {end:g} s, not before duration = {self.duration:g} s",
                "moves that end inside the run", sec,
            )  # fmt: skip


#: The excitation signals of an identification experiment.
SIGNALS = ("chirp", "prbs")


@validated(lambda sc: f"scenario.{sc.name}")
@dataclass(frozen=True, kw_only=True)
class ExcitationSpec:
    """``[[scenario]]`` with ``experiment = "identification"``: the arm driven for identification.

    The inner loop of Fig. 3 with the compensation (4) from the nominal model stays closed and
    its reference θ_mr is a logarithmic chirp or a PRBS of ``amplitude`` over ``band``; the
    outer loop is open (docs/how-to/identification.md, "Identification"). ``payload``, ``coulomb``, ``stiffness_scale``
    and the sensor noise are the true arm's, as in any scenario. 0 for ``amplitude`` or ``band``
    means "derived from the design" (:func:`workbench.sim.excitation.excitation_plan`).
    """

    name: str
    experiment: str = rule("string", "identification", choices=("identification",))
    payload: float = rule("number", positive=True, doc="the true tip mass, the file's mass unit (default: the design's)")
    signal: str = rule("string", "chirp", choices=SIGNALS)
    amplitude: float = rule("number", 0.0, nonnegative=True, doc="of θ_mr, rad (0: 0.3·i_max/A(1))")
    band: tuple[float, float] = (0.0, 0.0)  # Hz; (0, 0): from the design's natural frequencies
    duration: float = rule("number", 30.0, positive=True, doc="the record, s")
    coulomb: float = rule("number", 0.0, nonnegative=True, doc="the true Coulomb friction (default: the motor's)")
    stiffness_scale: float = rule("number", 1.0, positive=True, doc="a scale on EI")
    noise: float = rule("number", 0.0, nonnegative=True, doc="std of the Θ noise, rad (default: [sensors])")
    strain_noise: float = rule(
        "number", 0.0, nonnegative=True, doc="std of the root-moment (strain-gauge) noise, the file's torque unit"
    )
    seed: int = rule("integer", 0, minimum=0, doc="the noise stream")

    def _check(self) -> None:
        lo, hi = self.band
        if (lo, hi) != (0.0, 0.0) and not 0 < lo < hi:
            raise RuleError(
                "band", f"[{lo:g}, {hi:g}] Hz is empty", "[low, high] Hz with 0 < low < high", f"scenario.{self.name}"
            )


@validated("check")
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

    def _check(self) -> None:
        sec = f"check.{self.name}"
        region = any(getattr(self, k) is not None for k in ("min_decay", "min_damping", "max_frequency"))
        if not region and all(getattr(self, k) is None for k in ("max", "min", "expect", "values")):
            raise RuleError(
                "name", f"check '{self.name}' has no criterion", "one of max, min, expect, values, or a pole region", sec
            )
        if self.expect is not None and (
            isinstance(self.expect, str | list | dict) or not isinstance(self.expect, bool | int | float)
        ):
            raise RuleError("expect", f"is {type(self.expect).__name__}", "true, false or a number", sec)
        if self.min is not None and self.max is not None and self.min > self.max:
            raise RuleError("min", f"{self.min:g} is above max = {self.max:g}", "min ≤ max", sec)
        if self.values is not None and self.tolerance is None:
            raise RuleError("tolerance", "is missing", "a relative tolerance for the listed poles", sec)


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


class _WithValues:
    """``spec.with_values({"outer.R2": 1, "scenario.adaptive-54g.payload": 0.2})``: the spec with those
    values, every rule checked again (as ``--set`` does on a file), recorded in ``meta.overrides``."""

    def with_values(self, values):
        """A copy of the design with the dotted ``values`` (file keys: ``outer.R2``, ``scenario.NAME.payload``)."""
        spec = self
        for key, value in dict(values).items():
            spec = _replace_at(spec, key, key.split("."), value)
        return dataclasses.replace(
            spec, meta=dataclasses.replace(spec.meta, overrides=(*spec.meta.overrides, *dict(values).items()))
        )


#: File tables whose spec attribute has another name.
_ATTRIBUTE = {"scenario": "scenarios", "check": "checks", "design": "meta"}


def _replace_at(obj, key: str, parts: list[str], value):
    from workbench.errors import OptionError

    head = _ATTRIBUTE.get(parts[0], parts[0])
    if not dataclasses.is_dataclass(obj) or head not in {f.name for f in dataclasses.fields(obj)}:
        raise OptionError(f"'{key}': no '{parts[0]}' here", key="with_values", expected="a key as the design file writes it")
    current = getattr(obj, head)
    if len(parts) == 1:
        new = (
            np.asarray(value, dtype=float)
            if isinstance(current, np.ndarray)
            else (tuple(value) if isinstance(current, tuple) and isinstance(value, list) else value)
        )
        return dataclasses.replace(obj, **{head: new})
    if isinstance(current, tuple) and head in ("scenarios", "checks"):
        name, rest = parts[1], parts[2:]
        if head == "scenarios" and not any(x.name == name for x in current) and any(x.name == name for x in obj.excitations):
            head, current = "excitations", obj.excitations  # an identification experiment, by its scenario name
        items = list(current)
        at = [i for i, x in enumerate(items) if x.name == name]
        if not at or not rest:
            raise OptionError(
                f"'{key}': no [[{parts[0]}]] named '{name}'", key="with_values", expected=", ".join(x.name for x in items) or None
            )
        items[at[0]] = _replace_at(items[at[0]], key, rest, value)
        return dataclasses.replace(obj, **{head: tuple(items)})
    return dataclasses.replace(obj, **{head: _replace_at(current, key, parts[1:], value)})


#: The default checks every flexible arm with an [inner] gets (``[default_checks]``; docs/reference/design-files.md, "Verdicts").
DEFAULT_CHECKS = ("margins", "saturation", "limit_cycle")


@validated("default_checks")
@dataclass(frozen=True)
class DefaultChecksSpec:
    """``[default_checks]``: the verdicts every design gets unless its file says otherwise, and why.

    ``off``: default check name (:data:`DEFAULT_CHECKS`) → the reason it does not apply. A margin or
    saturation bound looser than its default, or any ``limit_cycle`` (its default follows the
    encoder), needs a ``reason``.
    """

    gain_margin: float = rule("number", 2.0, positive=True, doc="×: the least gain margin at θ_mr and at the current (both ways)")
    phase_margin: float = rule("number", 30.0, positive=True, doc="degrees: the least phase margin at θ_mr and at the current")
    saturation_share: float = rule(
        "number",
        0.05,
        nonnegative=True,
        doc="the most of a scenario's run the commanded current may exceed the limit, a fraction",
    )
    limit_cycle: float = rule(
        "number",
        0.0,
        nonnegative=True,
        doc="rad: the most θ_m may swing peak to peak over a scenario's last window (0: the encoder's count, "
        "or 1 mrad with an exact encoder)",
    )
    reason: str = rule("string", "", doc="why a bound looser than its default is right (required then)")
    off: tuple[tuple[str, str], ...] = ()

    def _check(self) -> None:
        if self.gain_margin <= 1:
            raise RuleError("gain_margin", f"{self.gain_margin:g} is not above 1", "a factor above 1, e.g. 2", "default_checks")
        looser = [
            k
            for k, v, d in (("gain_margin", self.gain_margin, 2.0), ("phase_margin", self.phase_margin, 30.0),
                            ("saturation_share", self.saturation_share, 0.05))
            if v < d or (k == "saturation_share" and v > d)
        ] + (["limit_cycle"] if self.limit_cycle > 0 else [])  # fmt: skip
        if looser and not self.reason.strip():
            raise RuleError(
                "reason", f"is missing for {', '.join(looser)}", "a reason string for a looser bound", "default_checks"
            )
        for name, why in self.off:
            if name not in DEFAULT_CHECKS:
                raise RuleError(f"off.{name}", "is not a default check", "one of " + ", ".join(DEFAULT_CHECKS), "default_checks")
            if not why.strip():
                raise RuleError(f"off.{name}", "has no reason", "a string saying why the check does not apply", "default_checks")


#: What ``[tune] tunables`` may name (:mod:`workbench.synthesis.tuning`).
TUNABLES = ("R2", "inner.A", "inner.B", "inner.coupling_gain")
#: Tunables a file may name besides: R1's diagonal entries ("R1.0", …, "R1.<2n−1>", each on a log scale)
#: and the outer period (a whole number of inner periods, 1 to 4).
MORE_TUNABLES = ("outer.period",)


@validated("tune")
@dataclass(frozen=True)
class TuneSpec:
    """``[tune]``: goals on the whole sampled loop that ``workbench design --tune`` meets by the tunables."""

    gain_margin: float = rule("number", 2.0, positive=True, doc="×: the least gain margin, both ways, at θ_mr and at the current")
    phase_margin: float = rule("number", 30.0, positive=True, doc="degrees: the least phase margin at both break points")
    max_spectral_radius: float = rule("number", 0.99, positive=True, doc="the largest |z| of the loop's poles")
    min_damping: float = rule(
        "number", 0.0, nonnegative=True, doc="ζ: the least damping of the loop's poles (s = ln z/T_o; 0: no goal)"
    )
    max_time_constant: float = rule(
        "number", 0.0, nonnegative=True, doc="s: the slowest mode's time constant −T_o/ln ρ at most (0: no goal)"
    )
    scenario: str = rule("string", "", doc="a scenario whose simulated figures are goals too (max_peak_current, max_residual)")
    max_peak_current: float = rule(
        "number", 0.0, nonnegative=True, doc="A: the scenario's peak commanded current (0 with a scenario: the amplifier's limit)"
    )
    max_residual: float = rule(
        "number", 0.0, nonnegative=True, doc="rad: the scenario's residual tip error over its last window (0: no goal)"
    )
    tunables: tuple[str, ...] = TUNABLES

    def _check(self) -> None:
        if self.gain_margin <= 1:
            raise RuleError("gain_margin", f"{self.gain_margin:g} is not above 1", "a factor above 1, e.g. 2", "tune")
        if self.max_spectral_radius >= 1:
            raise RuleError("max_spectral_radius", f"{self.max_spectral_radius:g} is not below 1", "a radius below 1", "tune")
        if not self.scenario and (self.max_peak_current or self.max_residual):
            raise RuleError(
                "scenario", "is missing", "the scenario whose max_peak_current / max_residual the goals bound", "tune"
            )
        allowed = (*TUNABLES, *MORE_TUNABLES, *(f"R1.{i}" for i in range(64)))
        _distinct_names(
            self.tunables, allowed, "tunables", "tunables",
            "some of " + ", ".join((*TUNABLES, *MORE_TUNABLES)) + ", R1.<i> (R1's diagonal entry i)", "tune",
        )  # fmt: skip


@validated("")
@dataclass(frozen=True, eq=False)
class DesignSpec(_WithValues):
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
    #: ``[[scenario]]`` tables with ``experiment = "identification"`` (:class:`ExcitationSpec`)
    excitations: tuple[ExcitationSpec, ...] = field(default_factory=tuple)
    default_checks: DefaultChecksSpec = field(default_factory=DefaultChecksSpec)
    tune: TuneSpec | None = None

    def _check(self) -> None:
        if self.inner is not None and self.motor is None:
            raise RuleError("motor", "is missing", "a [motor] table when [inner] is given")
        if self.tune is not None:
            names = [sc.name for sc in self.scenarios]
            if self.tune.scenario and self.tune.scenario not in names:
                raise RuleError("tune.scenario", f"'{self.tune.scenario}' is not a scenario", "one of " + ", ".join(names))
            for t in self.tune.tunables:
                if t.startswith("R1.") and int(t[3:]) >= 2 * self.arm.n:
                    raise RuleError("tune.tunables", f"{t} is past R1's diagonal", f"R1.0 to R1.{2 * self.arm.n - 1}")
        if self.tune is not None and (self.inner is None or self.outer.pd is not None):
            raise RuleError("tune", "tunes the general scheme's whole sampled loop", "[motor] and [inner] tables, no [outer.pd]")
        if OUTER_METHODS[self.outer.method].on_the_loop and (self.inner is None or self.outer.pd is not None):
            raise RuleError(
                "outer.method",
                "'sampled' designs Λ on the whole sampled loop: it needs [motor] and [inner], and no [outer.pd]",
                "'continuous', or [motor] and [inner] tables",
            )
        if self.inner is not None:
            k = round(self.outer.period / self.inner.period)
            if not (k >= 1 and abs(self.outer.period - k * self.inner.period) <= 1e-9 * self.outer.period):
                raise RuleError(
                    "outer.period",
                    f"{self.outer.period:g} s is not a whole multiple of inner.period = {self.inner.period:g} s",
                    "outer.period = k * inner.period for a whole k",
                )
        if self.sensors.observer and (self.motor is None or self.inner is None):
            raise RuleError(
                "sensors.measured", "estimates Θ with a Kalman filter at the inner period", "[motor] and [inner] tables"
            )
        if (self.scenarios or self.excitations) and (self.motor is None or self.inner is None):
            raise RuleError("scenario", "scenarios need the motor and the inner loop", "[motor] and [inner] tables")
        names = [sc.name for sc in (*self.scenarios, *self.excitations)]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise RuleError(f"scenario[{i}].name", f"'{name}' is used twice", "unique scenario names")
        for i, sc in enumerate(self.scenarios):
            if sc.name in names[:i]:
                raise RuleError(f"scenario[{i}].name", f"'{sc.name}' is used twice", "unique scenario names")
            f = self.feedforward
            if FEEDFORWARDS[sc.feedforward].qp and not np.isfinite(f.motor_max) and not np.isfinite(f.rate_max):
                raise RuleError(
                    f"scenario.{sc.name}.feedforward",
                    "asks for the QP feedforward without bounds",
                    "[feedforward] motor_max and/or rate_max",
                )
            if CONTROLLERS[sc.controller].adaptive and self.sensors.observer:
                raise RuleError(
                    f"scenario.{sc.name}.controller",
                    "'adaptive' estimates the payload by (18)/(19) from the measured Θ, which [sensors] measured does not have",
                    "'nominal', or measured = [\"Theta\"]",
                )
            if _experiment(sc.experiment).general_scheme_only and self.outer.pd is not None:
                raise RuleError(
                    f"scenario.{sc.name}.experiment",
                    "the four-phase experiment is for the general scheme",
                    "'move' for a minimum-phase design with [outer.pd]",
                )
            if FEEDFORWARDS[sc.feedforward].qp and (self.outer.pd is not None or _experiment(sc.experiment).code != FOUR_PHASE):
                raise RuleError(
                    f"scenario.{sc.name}.feedforward",
                    "the QP feedforward drives the open-loop phases of the four-phase experiment",
                    "experiment = 'four-phase'",
                )
        for sc in (*self.scenarios, *self.excitations):
            steps = sc.duration / self.inner.period
            if steps > MAX_STEPS:
                raise RuleError(
                    f"scenario.{sc.name}.duration",
                    f"{sc.duration:g} s is {steps:.3g} inner periods",
                    f"at most {MAX_STEPS:,} periods of inner.period = {self.inner.period:g} s per run",
                )
        if self.payload_range is not None and not 0 < self.payload_range[0] < self.payload_range[1]:
            lo, hi = self.payload_range
            raise RuleError("adaptation.payload_range", f"[{lo:g}, {hi:g}] is empty", "[low, high] with low < high")


# -- rigid manipulators (Hwang 1985) ---------------------------------------------------------


@validated("arm")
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

    def _check(self) -> None:
        for name in ("a", "s", "alpha", "offset", "hand"):
            if np.shape(getattr(self, name)) != (3,):
                raise RuleError(name, f"has shape {np.shape(getattr(self, name))}", "3 numbers", "arm")
        _positive_array(self.masses, (3,), "masses", "arm")
        _positive_array(self.gyration, (3, 3), "gyration", "arm")
        if np.shape(self.com) != (3, 3):
            raise RuleError("com", f"has shape {np.shape(self.com)}", "3x3", "arm")
        if not (np.isfinite(self.gravity) and self.gravity >= 0):
            raise RuleError("gravity", f"{self.gravity:g} is negative", "a value >= 0", "arm")
        if not np.any(self.hand):
            raise RuleError(
                "hand", "is the origin of frame 3 (the elbow)", "the hand point in frame 3, e.g. [0, 0, 0.30] m", "arm"
            )


@validated("trajectory")
@dataclass(frozen=True, eq=False, kw_only=True)
class TrajectorySpec:
    """``[trajectory]``: the path the hand follows (``kind``: workbench.paths) and the speed along it.

    The circle C of Fig. 3 is the default kind; Fig. 4 (the speed along C) is missing, so the
    profile is the file's (default ``cosine``).
    """

    path: object  # a workbench.paths.Path (its keys are the kind's)
    profile: str = rule("string", "cosine", choices=PATH_PROFILES, doc="the speed along the path: s(t)")
    revolutions: float = rule("number", 1.0, positive=True, maximum=1000.0, doc="times round a closed path")
    duration: float = rule("number", positive=True, doc="s, the move along the path (or give speed)")
    speed: float | None = None  # m/s, the cruise speed the file gave instead of duration (read by the loader)
    ramp: float = rule("number", positive=True, doc="s, the speed's rise and fall (default: duration / 4)")
    hold: float = rule("number", 1.0, nonnegative=True, doc="s at rest on the path after the move")
    elbow: str = rule("string", "up", choices=("up", "down"))
    max_condition: float = rule("number", 1e3, positive=True, doc="κ(J) above this is a singular pose")
    max_acceleration: float = rule(
        "number", 9.81, positive=True, doc="m/s², the hand's largest |r̈_d| (default 1 g, an assumption)"
    )

    @property
    def kind(self) -> str:
        return self.path.kind

    @property
    def length(self) -> float:
        """The arc length of the whole move (m): the path's, times ``revolutions`` on a closed path."""
        return self.path.length * (self.revolutions if self.path.closed else 1.0)

    @property
    def cruise_speed(self) -> float:
        return cruise_speed(self.profile, self.length, self.duration, self.ramp)

    def with_blend(self, blend: float, file: str = "<design>") -> TrajectorySpec:
        """The same polyline with its corners blended by arcs of radius ``blend`` (m);
        :class:`DesignFileError` (at ``trajectory.blend``) where the path is no polyline or a corner
        cannot take the blend."""
        from workbench.errors import DesignFileError
        from workbench.paths.polyline import Polyline, polyline

        if not isinstance(self.path, Polyline):
            raise DesignFileError(
                f"blend is a polyline's; this path is a {self.kind}", file=file, key="trajectory.blend",
                expected="a polyline design, or --vary speed / load / load_time",
            )  # fmt: skip

        def error(key, message, expected=None):
            return DesignFileError(message, file=file, key=f"trajectory.{key}", expected=expected)

        return dataclasses.replace(self, path=polyline(self.path.points, blend, self.path.closed, error))

    def at_speed(self, speed: float) -> TrajectorySpec:
        """The same path with the top speed ``speed`` (m/s): the duration that gives it, the ramps the
        same share of it."""
        from workbench.paths.timing import duration_for_ramp_share

        return self.retimed(duration_for_ramp_share(self.profile, self.length, speed, self.ramp / self.duration))

    def retimed(self, duration: float) -> TrajectorySpec:
        """The same path with the move taking ``duration`` s (ramps scaled alike)."""
        return dataclasses.replace(self, duration=duration, ramp=self.ramp * duration / self.duration, speed=None)

    def _check(self) -> None:
        if SPEED_PROFILES[self.profile].ramps and not 2 * self.ramp <= self.duration:
            raise RuleError(
                "ramp",
                f"{self.ramp:g} s is more than half of duration = {self.duration:g} s",
                "ramp ≤ duration / 2",
                "trajectory",
            )
        if not self.max_condition > 1:
            raise RuleError(
                "max_condition", f"{self.max_condition:g} is not above 1", "a condition-number bound > 1, e.g. 1000", "trajectory"
            )


@validated("reference_model")
@dataclass(frozen=True, eq=False)
class ReferenceModelSpec:
    """``[reference_model]``: the diagonals of A_1, A_2 (39) and Γ_1, Γ_2 (41), (50)."""

    lam1: np.ndarray
    lam2: np.ndarray
    gam1: np.ndarray
    gam2: np.ndarray

    def _check(self) -> None:
        for name, key in (("lam1", "A1"), ("lam2", "A2"), ("gam1", "Gamma1"), ("gam2", "Gamma2")):
            _positive_array(getattr(self, name), (3,), key, "reference_model")


@validated("adaptation")
@dataclass(frozen=True)
class AdaptationGainsSpec:
    """``[adaptation]`` of a manipulator: (51) and the controller's length unit.

    G_jp = G_p·I, G_ji = G_i·I for j = p, v, k; γ_p, γ_v, γ_k multiply them (38), (47).
    """

    G_p: float = rule("number", nonnegative=True)
    G_i: float = rule("number", positive=True)
    gamma_p: float = rule("number", positive=True)
    gamma_v: float = rule("number", positive=True)
    gamma_k: float = rule("number", positive=True)
    length_unit: str = rule("string", choices=tuple(LENGTH_UNITS))


@validated("controller")
@dataclass(frozen=True, eq=False, kw_only=True)
class ControllerSpec:
    """``[controller]``: the sampled implementation of (19): period, plant substeps, torque limits."""

    period: float = rule("number", positive=True, doc="the sampling period of (19), s")
    substeps: int = rule("integer", 2, minimum=1, maximum=100, expected="a whole number of RK4 steps per period ≥ 1")
    torque_limit: np.ndarray | None = None


@validated(lambda sc: f"scenario.{sc.name}")
@dataclass(frozen=True, eq=False, kw_only=True)
class ManipulatorScenarioSpec:
    """``[[scenario]]`` of a manipulator: one run along C.

    ``law``: ``full`` (38), ``simplified`` (47) or ``fixed`` (K_p = A_1, K_v = A_2,
    k = 0); ``load``: kg at the hand from ``load_time``; ``load_in_gravity``: the
    controller's g(q) includes the load's weight; ``baseline``: another scenario the
    maximum deviation is compared with.
    """

    name: str
    law: str = rule("string", choices=LAWS)
    load: float = rule("number", 0.0, nonnegative=True, doc="kg at the hand")
    length_unit: str = rule("string", choices=tuple(LENGTH_UNITS), doc="(default: [adaptation]'s)")
    load_in_gravity: bool = rule("boolean", False)
    load_time: float = rule("number", 0.0, nonnegative=True, doc="s")
    initial_offset: np.ndarray
    baseline: str | None = None

    def check_against(self, tr: TrajectorySpec) -> None:
        """The rules between a scenario and the trajectory: the load comes before the run ends, the
        initial offset is small beside the path (the circle's radius; a path's length/2π)."""
        sec = f"scenario.{self.name}"
        if self.load_time >= tr.duration + tr.hold:
            raise RuleError(
                "load_time", f"{self.load_time:g} s is after the run ends", f"a time before {tr.duration + tr.hold:g} s", sec
            )
        size = tr.path.size
        if np.linalg.norm(self.initial_offset) >= size:
            raise RuleError(
                "initial_offset", f"is as large as the path ({size:g} m)", f"an offset (m) well below {size:g} m", sec
            )


@validated("study")
@dataclass(frozen=True)
class StudySpec:
    """``[study]``: the maximum deviation over the move's duration (the speed along the path) and the
    controller's length unit (the paper states neither), for each adaptive law in ``laws`` (the file's
    ``law`` or ``laws``: (47) ``simplified``, (38) ``full``) beside fixed gains."""

    durations: tuple[float, ...]
    length_units: tuple[str, ...]
    laws: tuple[str, ...] = ("simplified",)

    @property
    def law(self) -> str:
        return self.laws[0]

    def _check(self) -> None:
        _positive_array(np.array(self.durations, dtype=float), (len(self.durations),), "durations", "study")
        for u in self.length_units:
            if u not in LENGTH_UNITS:
                raise RuleError(
                    "length_units", f"'{u}' is not a length unit", "one of " + ", ".join(map(repr, LENGTH_UNITS)), "study"
                )


@validated("")
@dataclass(frozen=True, eq=False)
class ManipulatorDesignSpec(_WithValues):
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

    def _check(self) -> None:
        for sc in self.scenarios:
            sc.check_against(self.trajectory)
