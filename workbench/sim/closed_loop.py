"""The closed loop of Sec. 6, compiled: its data, and one inner period after another.

:func:`advance` (its inputs are the named tuples here) advances members ``b0..b1`` of a batch over inner
steps ``k0..k1``, by one of two compiled loops that are the same operations in the same order:
:mod:`workbench.sim.loop_lanes` (C, W members in lockstep in SIMD lanes, where a C compiler is) or
:func:`~workbench.sim.kernels.run_members` (numba, member by member: each member's whole run stays in the
cache). No per-step array operation is dispatched from Python. Per inner step k, in this order (the order of
:mod:`workbench.sim.scenario`, which sets everything up):

*pre* — sensors and the payload estimator (Sec. 5.1) on the low-passed signals;
*post* — every ``ko``-th step the tip controller (general scheme with its phases,
or the minimum-phase loop), the outer delay, the inner loop of Fig. 3, the
compensation (4), the amplifier's limit, and the arm (:func:`~workbench.sim.kernels.arm_member_step`).

A run stops between *pre* and *post* of step ``k_est`` (``pre_end``) so that the
tuning of Sec. 5.2 — Python, it may re-place poles or re-solve a QP — acts before
that step's controller; the next call resumes with ``pre_first=False``.

A member whose state leaves ``blowup`` (or becomes NaN) is frozen at that step:
its blow-up time is recorded and nothing more is computed for it (its traces stay
NaN from there).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from workbench.control.experiment import FOUR_PHASE, MOVE

__all__ = [
    "advance",
    "LoopConfig",
    "LoopRefs",
    "LoopMembers",
    "LoopState",
    "LoopOut",
    "warm",
    "engine_ready",
    "engine_name",
    "MOVE",
    "FOUR_PHASE",
]


class LoopConfig(NamedTuple):
    """Scalars and nominal-model rows shared by every member."""

    n: int
    ko: int  # outer period in inner steps
    lead: int  # the outer computation delay in inner steps (references run ahead by it)
    k_est: int
    k2: int  # phase boundaries of the four-phase experiment (inner steps)
    k3: int
    experiment: int  # MOVE or FOUR_PHASE
    minphase: bool
    D: float  # the move's distance
    Ti: float
    To: float
    pd: np.ndarray  # minimum phase: K, z0, zp, eta_gain of G_c(z) (27) and the gain block
    theta_gains: np.ndarray  # (n,) of the linearising loop (7)
    est_kind: int
    w2: np.ndarray  # parabola weights (18)
    w1: np.ndarray
    a_lp: float  # the estimator's low-pass pole (0: none)
    f_row: np.ndarray  # (n+1,): f = f_row[:n]·Θ + f_row[n]·θ_m, the tip row of (1)
    A_in: np.ndarray  # A(z), B(z) of Fig. 3
    B_in: np.ndarray
    compensation: np.ndarray  # (n+5,): H (n), h, CF, K of the nominal model for (4), the friction law's code and width
    comp_delayed: bool  # (4) through the inner computation delay with v (Sec. 6.1.1), else added after it
    current_limit: float
    k_window: int  # the residual's windows: W = window steps from k_window, then the last W (k_window = N − 2W)
    window: int
    blowup: float
    encoder: float = 0.0  # the motor encoder's count, rad (0: θ_m measured exactly)
    # the Kalman filter (workbench.control.observer), p sensors; p = 0: Θ measured, no filter
    obs_code: np.ndarray = np.zeros(0)  # (p,) each row's sensor: 0 θ_m, 2 root strain, 3 tip acceleration
    obs_A: np.ndarray = np.zeros((0, 0))  # (d, d), (d,): the nominal arm at T_i
    obs_b: np.ndarray = np.zeros(0)
    obs_C: np.ndarray = np.zeros((0, 0))  # (p, d), (p,): y = C·z + D·i(k−1)
    obs_D: np.ndarray = np.zeros(0)
    obs_L: np.ndarray = np.zeros((0, 0))  # (d, p) the filter's gain
    strain_noise: float = 0.0  # std of the strain gauge's and the accelerometer's noise
    acceleration_noise: float = 0.0


class LoopRefs(NamedTuple):
    """References on the inner time grid, shared by the members."""

    ref_p: np.ndarray  # θ̂'_mr, θ̂''_mr of (21)
    ref_s: np.ndarray
    Th_p: np.ndarray  # (L, n) Θ'_r, Θ''_r
    Th_s: np.ndarray
    cmd1: np.ndarray  # phase-1 open-loop command (nominal feedforward)
    p0: np.ndarray  # minimum phase: P_p and P̈_p
    p2: np.ndarray


class ArmFlows(NamedTuple):
    """The members' arm (:class:`~workbench.sim.arm.ArmBatch`) as one record for the kernels: its constants and
    flow tables."""

    row: np.ndarray  # (B, d) the coupling row: the torque the arm puts on the motor
    Em: np.ndarray  # (B, d, d + 2) the exact flow over h, moving
    Es: np.ndarray  # and stuck
    Pm: np.ndarray  # (B, levels + 1, d + 2, d + 2) binary powers expm(M·h/2^k), moving
    Ps: np.ndarray  # and stuck
    Mm: np.ndarray  # (B, d + 2, d + 2) the generators, moving
    Ms: np.ndarray  # and stuck
    K: float  # the motor's torque constant
    h: float  # the step the flows are over (T_i)
    max_events: int  # friction events located inside one step, at most


class LoopMembers(NamedTuple):
    """Per-member data: the controller's tuning, noise, and the true arm."""

    use_m: np.ndarray  # (B,) the tip mass the controller assumes in this segment
    gain: np.ndarray  # (B, 2n) Λ in this segment
    qp3: np.ndarray  # (B, L3) the phase-3 QP commands per outer step, or (B, 0): ref_p + m·ref_s
    noise: np.ndarray  # (B,)
    draws: np.ndarray  # (B, N, n) standard normal, or (B, 0, n)
    sensor_draws: np.ndarray  # (B, N, 2) standard normal for the strain gauge and the accelerometer, or (B, 0, 2)
    CF: np.ndarray  # (B,) Coulomb friction
    arm: ArmFlows  # the true arm's flow tables


class LoopState(NamedTuple):
    """Everything a member carries from one step to the next (updated in place)."""

    z: np.ndarray  # (B, d) arm
    mode: np.ndarray  # (B,) friction mode
    Th_e: np.ndarray  # (B, n) estimator's low-passed Θ
    th_e: np.ndarray  # (B,) and θ_m
    tip_hist: np.ndarray  # (B, fit) estimator rings and sums
    force_hist: np.ndarray
    sums: np.ndarray
    Th_prev: np.ndarray  # (B, n) Θ at the last outer sample (velocities (17))
    th_m_prev: np.ndarray  # (B,) θ_m at the last inner sample (ω̂ for (4))
    outer_line: np.ndarray  # (B, delay) outer computation delay, oldest first
    theta_mr: np.ndarray  # (B,) the held motor reference
    ctl: np.ndarray  # (B, 2): y_prev, e_prev of Fig. 3
    inner_line: np.ndarray  # (B, delay) inner computation delay
    pd: np.ndarray  # (B, 2): e_prev, y_prev of G_c(z)
    blown: np.ndarray  # (B,) bool
    blow_t: np.ndarray
    est_at: np.ndarray  # m̂ at k_est
    peak_cmd: np.ndarray
    saturated: np.ndarray  # (B,) steps whose command exceeded the current limit
    residual: np.ndarray  # (B, 8): (min, max) of θ_m, then of the current, over the window before the last, then the last
    xh: np.ndarray  # (B, d) the Kalman filter's prediction of z (B, 0) without one
    i_prev: np.ndarray  # (B,) the current applied over the last step (the accelerometer's feedthrough)
    est_err: np.ndarray  # (B,) max |Θ̂_n − Θ_n| so far (the filter's tip estimate)


class LoopOut(NamedTuple):
    """Series written per step; ``motor``…``masses`` are (B, 0) / (B, 0, n) when not traced."""

    tip: np.ndarray  # (B, N)
    motor: np.ndarray
    motor_ref: np.ndarray
    current: np.ndarray
    estimate: np.ndarray
    masses: np.ndarray  # (B, N, n)
    estimated: np.ndarray  # (B, N, n) Θ the controller used (measured, or the filter's estimate)
    sensed: np.ndarray  # (B, N, p) what the filter's sensors read (B, 0, 0 without a filter)


def advance(b0, b1, k0, k1, pre_first, pre_end, cfg, refs, mem, s, out) -> None:
    """Advance members b0..b1−1 over steps k0..k1−1: :func:`~workbench.sim.loop_lanes.run_lanes` (members in
    SIMD lanes, C) where this machine compiles it, else :func:`~workbench.sim.kernels.run_members` (numba,
    imported only then); the same arguments, the same loop."""
    from workbench.sim.loop_lanes import lane_loop, run_lanes

    if lane_loop() is not None:
        run_lanes(b0, b1, k0, k1, pre_first, pre_end, cfg, refs, mem, s, out)
    else:
        from workbench.sim.kernels import run_members, work_array

        run_members(b0, b1, k0, k1, pre_first, pre_end, cfg, refs, mem, s, out, work_array(s.z.shape[1]))


def engine_name() -> str:
    """The loop :func:`advance` runs here: ``"lanes"`` (C, members in SIMD lanes) or ``"numba"``."""
    from workbench.sim.loop_lanes import lanes_state

    return "numba" if lanes_state() == "off" else "lanes"


def engine_ready() -> bool:
    """Whether the closed loop's first run in this process only loads it and its helpers (the flow tables,
    the figures: :mod:`workbench.sim.compiled`); False: that run compiles them, about 6 s in C, 20–40 s
    with numba, once per cache."""
    from workbench.sim.compiled import helpers_state as tables_state
    from workbench.sim.loop_lanes import lanes_state

    if tables_state() == "to build":
        return False
    state = lanes_state()
    if state == "off":
        from workbench.sim import kernels

        return kernels.engine_ready()
    return state == "ready"


def warm() -> None:
    """Load the closed loop and its helpers into this process (a sweep's worker does so while the
    parent designs), building them the first time."""
    from workbench.sim.compiled import helpers
    from workbench.sim.loop_lanes import lane_loop

    helpers()

    if lane_loop() is None:
        from workbench.sim import kernels

        kernels.warm()
