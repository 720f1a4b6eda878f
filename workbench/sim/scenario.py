"""Closed-loop experiments of Sec. 6 on the batched engine.

One loop serves ``verify`` (a batch of one per scenario) and ``sweep`` (a batch of
many parameter samples): the compiled :func:`~workbench.sim.kernels.run_members`,
which takes one member at a time through all its steps (its arm's tables stay in
the cache). This module builds its inputs (references, the members' arms, noise,
tunings), runs it in two segments around the tuning of Sec. 5.2 at the end of the
estimation (Python: pole placement or a QP may run there) and computes the
figures. Per inner period T_i:

1. sensors: Θ with optional Gaussian noise, θ_m from the encoder;
2. the payload estimator (Sec. 5.1) on the measured signals passed through the
   first-order low-pass of Sec. 6.2.3 (introduced there for the identification;
   inside the loops its lag destabilises the coupling compensation);
3. every outer period T_o = k·T_i (zero-order hold, optional computation delay):
   the tip controller — the general scheme (Fig. 5/8: feedforward (21) and the
   LQR feedback Λ(x_r − x̂), velocities by (17)) or the minimum-phase scheme
   (Fig. 4/10: the linearising loop (7), G_c(z) of (27), the gain block m_n);
4. the inner loop of Fig. 3 with the compensation (4) from the nominal model;
5. the arm, exactly (:mod:`workbench.sim.arm`), with the true payload, friction
   and stiffness.

Precomputed references (θ̂'_mr, θ̂''_mr, θ_nr, Θ_r) are advanced by the known
outer computation delay, as a real implementation would.

A member whose state leaves 1e3 rad (or becomes NaN) has blown up: it is frozen
(nothing more is computed for it: its peak current is the peak before), its time
recorded, its figures null. ``stable`` is false when it blew up, or when
the tip's peak deviation over the last quarter of the run exceeds 1.05× that
over the quarter before (and 1 % of the move), or exceeds a quarter of the move.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from workbench.control.arm_controller import ArmController, arm_controller
from workbench.control.estimator import ESTIMATE_RANGE
from workbench.control.moves import Move, move_generator, move_references
from workbench.control.outer import MinimumPhaseLoop
from workbench.control.profiles import filter_profile, make_profile
from workbench.control.registries import FEEDFORWARDS
from workbench.control.retune import retune_gain
from workbench.errors import DesignError
from workbench.metrics import overshoot, rise_time, settling_time
from workbench.sim.arm import arm_batch
from workbench.sim.closed_loop import (
    LoopConfig,
    LoopMembers,
    LoopOut,
    LoopRefs,
    LoopState,
    advance,
)

__all__ = ["ScenarioRun", "run_scenario", "scenario_references", "BLOWUP", "loop_state", "loop_out", "loop_config"]

BLOWUP = 1e3  # rad: a state beyond this has diverged
#: Members per call of the compiled loop (a progress report after each).
BLOCK = 256


@dataclass(frozen=True, eq=False)
class ScenarioRun:
    """Figures per member (arrays of the batch) and, when traced, the time series."""

    name: str
    payload: np.ndarray
    figures: dict
    trace: dict | None = None
    phases: list = field(default_factory=list)
    controller: ArmController | None = None  # what the engine ran (the nominal tuning; retuned per member at k_est)
    loop: tuple | None = None  # (LoopConfig, LoopRefs): the numbers the compiled loop ran, as the C export writes them
    tuned: tuple | None = (
        None  # (Λ (B, 2n), m̂ (B,)): what the controller ran after the estimate (the nominal ones when not adaptive)
    )
    qp: object = None  # the nominal QP feedforward of phase 1 (QPFeedforward), when the scenario uses it
    online: tuple | None = None  # run-time moves: (MoveGenerator, ((command tick, goal, move_time), …)), as the C runs them


def _members(x, B):
    return np.broadcast_to(np.asarray(x, dtype=float), (B,)).copy()


def _per_outer_step(u: np.ndarray, L: int, ko: int, D: float) -> np.ndarray:
    """Commands u (B, M) held per outer step on an inner grid of L steps; D after the last."""
    i = np.arange(L) // ko
    M = u.shape[1]
    return np.where(i[None, :] < M, u[:, np.minimum(i, M - 1)], D)


def _not_smooth(spec, sc) -> DesignError:
    """A profile whose order the feedforward filters ĝ_n (11) need more derivatives of than it has."""
    return DesignError(
        f"the {sc.profile} profile is not smooth enough for ĝ_n (11) of this arm",
        file=spec.path,
        key=f"scenario.{sc.name}.profile",
        expected="'quasi-parabolic' (derivatives bounded to the 4th order, Fig. 6)",
    )


def loop_config(
    ctrl: ArmController, n: int, D: float, N: int = 0, window: int = 0, encoder: float = 0.0,
    strain_noise: float = 0.0, acceleration_noise: float = 0.0,
) -> LoopConfig:  # fmt: skip
    """The compiled loop's scalars and rows, read from the controller (``encoder``: the motor encoder's
    count, rad, 0: exact; ``strain_noise``, ``acceleration_noise``: the true sensors' noise, the filter's
    sensors). The true arm's constants travel with its flow tables (``ArmFlows``)."""
    il, outer, est, sched = ctrl.inner, ctrl.outer, ctrl.estimator, ctrl.schedule
    minphase = isinstance(outer, MinimumPhaseLoop)
    ko = ctrl.outer_ratio
    w2, w1 = est.weights()
    return LoopConfig(
        n=n,
        ko=ko,
        lead=outer.delay * ko,  # the outer computation delay in inner steps
        k_est=sched.k_est,
        k2=sched.k2,
        k3=sched.k3,
        experiment=sched.code,
        minphase=minphase,
        D=D,
        Ti=il.period,
        To=ko * il.period,
        pd=np.array([outer.K, outer.z0, outer.zp, outer.eta_gain], dtype=float) if minphase else np.zeros(4),
        theta_gains=np.asarray(outer.theta_gains, dtype=float) if minphase else np.zeros(n),
        est_kind=est.code,
        w2=w2,
        w1=w1,
        a_lp=est.lowpass_pole,
        f_row=np.asarray(est.force_row, dtype=float),
        A_in=np.asarray(il.A, dtype=float),
        B_in=np.asarray(il.B, dtype=float),
        compensation=il.compensation.as_row(),
        comp_delayed=il.compensation_delayed,
        current_limit=il.current_limit,
        k_window=N - 2 * window if window else N,
        window=window,
        blowup=BLOWUP,
        encoder=float(encoder),
        **_observer_config(ctrl.observer, strain_noise, acceleration_noise),
    )


def _observer_config(obs, strain_noise: float, acceleration_noise: float) -> dict:
    """The Kalman filter's rows for :class:`LoopConfig` (none without a filter)."""
    if obs is None:
        return {}
    c = lambda a: np.ascontiguousarray(np.asarray(a, dtype=float))  # noqa: E731
    return {
        "obs_code": obs.sensor_codes(), "obs_A": c(obs.A), "obs_b": c(obs.b), "obs_C": c(obs.C), "obs_D": c(obs.D),
        "obs_L": c(obs.L), "strain_noise": float(strain_noise), "acceleration_noise": float(acceleration_noise),
    }  # fmt: skip


def loop_state(plant, ctrl: ArmController, fit: int) -> LoopState:
    """The compiled loop's state at rest for every member of ``plant`` under controller ``ctrl``."""
    B, n = plant.coulomb.shape[0], plant.n
    return LoopState(
        z=np.ascontiguousarray(plant.initial().z),
        mode=np.zeros(B),
        Th_e=np.zeros((B, n)),
        th_e=np.zeros(B),
        tip_hist=np.zeros((B, fit)),
        force_hist=np.zeros((B, fit)),
        sums=np.zeros((B, 5)),
        Th_prev=np.zeros((B, n)),
        th_m_prev=np.zeros(B),
        outer_line=np.zeros((B, ctrl.outer.delay)),
        theta_mr=np.zeros(B),
        ctl=np.zeros((B, 2)),
        inner_line=np.zeros((B, ctrl.inner.delay)),
        pd=np.zeros((B, 2)),
        blown=np.zeros(B, dtype=bool),
        blow_t=np.full(B, np.nan),
        est_at=np.full(B, np.nan),
        peak_cmd=np.zeros(B),
        saturated=np.zeros(B),
        residual=np.tile([np.inf, -np.inf], (B, 4)),
        xh=np.ascontiguousarray(plant.initial().z) if ctrl.observer is not None else np.zeros((B, 0)),
        i_prev=np.zeros(B),
        est_err=np.zeros(B),
    )


def loop_out(B: int, N: int, n: int, trace: bool, sensors: int = 0) -> LoopOut:
    """The compiled loop's records: the tip always, the rest when ``trace`` (``sensors``: the Kalman
    filter's rows, whose readings are recorded too)."""
    T = N if trace else 0
    return LoopOut(
        tip=np.full((B, N), np.nan),
        motor=np.full((B, T), np.nan),
        motor_ref=np.full((B, T), np.nan),
        current=np.full((B, T), np.nan),
        estimate=np.full((B, T), np.nan),
        masses=np.full((B, T, n), np.nan),
        estimated=np.full((B, T, n), np.nan),
        sensed=np.full((B, T if sensors else 0, sensors), np.nan),
    )


@dataclass(frozen=True, eq=False)
class _References:
    """What a scenario's loop follows on the references' time grid, and the tip's reference."""

    loop: LoopRefs
    tip: np.ndarray  # the tip's reference on the grid (the profile, or the profile through the filter (12))
    qp: object = None  # the nominal QP feedforward of phase 1, when the scenario runs the QP
    online: tuple | None = None  # run-time moves: (MoveGenerator, commands)


def _batch(result, sc, payload, coulomb, stiffness_scale, noise):
    """The members' true parameters (each an array of the batch; default: the scenario's) and their arms."""
    spec = result.spec
    arm, motor = spec.arm, spec.motor
    sizes = [np.size(v) for v in (payload, coulomb, stiffness_scale, noise) if v is not None]
    B = max(sizes) if sizes else 1
    payload = _members(sc.payload if payload is None else payload, B)
    coulomb = _members(sc.coulomb if coulomb is None else coulomb, B)
    sscale = _members(sc.stiffness_scale if stiffness_scale is None else stiffness_scale, B)
    noise = _members(sc.noise if noise is None else noise, B)
    masses = np.tile(np.asarray(arm.masses, dtype=float), (B, 1))
    masses[:, -1] = payload
    plant = arm_batch(
        masses, arm.stiffness, arm.input, arm.coupling, motor.inertia, motor.viscous, motor.torque_constant, coulomb,
        sscale, spec.inner.period,
    )  # fmt: skip
    return plant, payload, noise


def _references(result, sc, prof, tg: np.ndarray, D: float, ko: int) -> _References:
    """The references of scenario ``sc`` on the grid ``tg``: the feedforward filters (11)/(12) of the
    profile, the run-time moves' generator, the QP's commands, or the minimum-phase scheme's profile and
    its derivatives (7)."""
    spec = result.spec
    Ti = spec.inner.period
    minphase = result.pd is not None
    ff = result.feedforward
    n = spec.arm.n
    online = None
    if sc.moves:  # commanded at run time: the online generator, a move at t starting at reference index t/T_i + lead
        lead = spec.outer.delay * ko
        try:
            gen = move_generator(None if minphase else ff, sc.profile, sc.transition, Ti, ko * Ti)
        except ValueError:
            raise _not_smooth(spec, sc) from None
        commands = tuple((int(round(t / Ti)), float(g), float(T)) for t, g, T in sc.moves)
        refs = move_references(gen, [Move(k + lead, g, T) for k, g, T in commands], len(tg))
        online = (gen, commands)
        if minphase:
            pdr, ref_tip = (refs["p0"], None, refs["p2"]), refs["p0"]
        else:
            ref_p, ref_s, ref_tip, ref_Th_p, ref_Th_s = refs["ref_p"], refs["ref_s"], refs["tip"], refs["Th_p"], refs["Th_s"]
    elif not minphase:
        try:
            ref_p = filter_profile(ff.g_hat_prime.num, ff.g_hat_prime.den, prof, tg)
            ref_s = filter_profile(ff.g_hat_second.num, ff.g_hat_second.den, prof, tg)
            ref_tip = filter_profile(ff.filter.num, ff.filter.den, prof, tg)
            ref_Th_p = np.stack([filter_profile(r.num, r.den, prof, tg) for r in ff.reference_prime], axis=1)
            ref_Th_s = np.stack([filter_profile(r.num, r.den, prof, tg) for r in ff.reference_second], axis=1)
        except ValueError:
            raise _not_smooth(spec, sc) from None
    else:
        pdr = prof.derivatives(tg)  # P_p, Ṗ_p, P̈_p
        ref_tip = pdr[0]
    L = len(tg)
    zeros_L = np.zeros(L)
    if minphase:
        return _References(_loop_refs(zeros_L, zeros_L, np.zeros((L, n)), np.zeros((L, n)), zeros_L, pdr[0], pdr[2]), ref_tip,
                           online=online)  # fmt: skip
    qp_nom = None
    if FEEDFORWARDS[sc.feedforward].qp:
        from workbench.control.qp_feedforward import qp_feedforward

        f = spec.feedforward
        qp_nom = qp_feedforward(
            result, prof, motor_max=f.motor_max, rate_max=f.rate_max, effort_weight=f.effort_weight, file=spec.path
        )
        cmd1 = _per_outer_step(qp_nom.u[None, :], L, ko, D)[0]  # the QP's commands per outer step, held after its horizon
    else:
        cmd1 = ref_p + float(spec.arm.masses[-1]) * ref_s
    return _References(_loop_refs(ref_p, ref_s, ref_Th_p, ref_Th_s, cmd1, zeros_L, zeros_L), ref_tip, qp_nom, online)


def _loop_refs(*arrays) -> LoopRefs:
    """The references as the compiled loop takes them: every array C-contiguous (the loop in lanes reads
    them so; numba compiles its loop once per layout of its arguments, and the moves commanded at run time
    come as columns of one array, strided: passed as they were, they cost numba a second compile of the
    whole loop, ~12 s from an empty cache)."""
    return LoopRefs(*(np.ascontiguousarray(a, dtype=float) for a in arrays))


def _draws(sc, ctrl: ArmController, sens, noise: np.ndarray, N: int, n: int, first_member: int):
    """The noise each member draws: the mass angles' without a filter, the filter's sensors' with one.
    Member b's streams are (seed, first_member + b) and (seed, first_member + b, 2), whatever the chunking."""
    B = noise.shape[0]
    draws = np.zeros((B, 0, n))
    if np.any(noise > 0) and ctrl.observer is None:
        draws = np.stack([np.random.default_rng([sc.seed, first_member + b]).standard_normal((N, n)) for b in range(B)])
    sensor_draws = np.zeros((B, 0, 2))
    if ctrl.observer is not None and (sens.strain_noise > 0 or sens.acceleration_noise > 0):
        sensor_draws = np.stack([np.random.default_rng([sc.seed, first_member + b, 2]).standard_normal((N, 2)) for b in range(B)])
    return draws, sensor_draws


def _run(result, ctrl, plant, cfg, refs: _References, N: int, members, state, out, progress) -> tuple:
    """The compiled loop over every member in two segments: up to step k_est's estimate, then (after the
    tuning of Sec. 5.2: Λ by (35)/(36), the QP re-posed at the estimate) the rest. Returns what the
    controller ran after the estimate, (Λ, m̂)."""
    spec = result.spec
    B = plant.coulomb.shape[0]
    m_nom = float(spec.arm.masses[-1])
    minphase = result.pd is not None
    gain = np.asarray(ctrl.outer.gain, dtype=float) if not minphase else np.zeros(2 * spec.arm.n)
    k_est = ctrl.schedule.k_est
    nominal = members(np.full(B, m_nom), np.tile(gain, (B, 1)), np.zeros((B, 0)))
    tuned = (nominal.gain, nominal.use_m)
    segments = [(0, k_est, True, True), (k_est, N, False, False)] if k_est < N else [(0, N, True, False)]
    done, total = 0, B * N
    for j, (k0, k1, pre_first, pre_end) in enumerate(segments):
        seg = nominal
        if j == 1:
            seg = _tuned_members(result, ctrl, state.est_at, gain, refs.qp, nominal, members)
            tuned = (seg.gain, seg.use_m)
        for b0 in range(0, B, BLOCK):
            b1 = min(B, b0 + BLOCK)
            advance(b0, b1, k0, k1, pre_first, pre_end, cfg, refs.loop, seg, state, out)
            done += (b1 - b0) * (k1 - k0)
            if progress:
                progress(done / total)
    return tuned


def _tuned_members(result, ctrl, est: np.ndarray, gain: np.ndarray, qp_nom, nominal: LoopMembers, members) -> LoopMembers:
    """The members' controllers after the estimate (Sec. 5.2): an estimate outside the stated range tunes
    nothing (the nominal is kept); a fixed controller keeps the nominal."""
    m_nom = float(result.spec.arm.masses[-1])
    adaptive = ctrl.adaptive
    with np.errstate(invalid="ignore"):
        usable = np.isfinite(est) & (est >= m_nom / ESTIMATE_RANGE) & (est <= m_nom * ESTIMATE_RANGE)
    m_hat = np.where(usable, est, m_nom) if adaptive else np.full(est.shape, m_nom)
    gain_t = nominal.gain
    if adaptive and result.pd is None:
        gain_t = np.atleast_2d(retune_gain(gain, m_hat / m_nom, ctrl.retune, result.spec.arm, result.outer.closed_loop_poles))
    qp3 = nominal.qp3
    if qp_nom is not None:  # the QP re-posed at the estimate, solved exactly from the nominal active set
        from workbench.control.qp_feedforward import retuned_qp

        tuned = [retuned_qp(result, qp_nom, float(m), file=result.spec.path) if adaptive else qp_nom.u for m in m_hat]
        qp3 = np.ascontiguousarray(np.stack(tuned))
    return members(m_hat, np.ascontiguousarray(gain_t), qp3)


#: Members whose figures numpy computes at once (without the compiled figures): their (members, steps)
#: temporaries stay in the cache (all 10,000 of a batch at once made 100 MB temporaries, and the figures
#: cost 0.74 s against 0.02 s for 1,000: benchmarks/bench_batch.py).
FIGURE_BLOCK = 256

#: The figures each member's tip trace gives (figures.c's columns, in its order).
TIP_FIGURES = ("last", "prev", "max_err", "final_err", "ts", "os", "tr", "tip_pp", "tip_win_err", "tip_pp_prev")


def _step_of(sc, D: float, Ti: float, k_eval: int) -> tuple:
    """The step the figures describe: the move (or the evaluated one), or the last of the run-time moves,
    from its command: (its first inner step, where it starts from, the largest step of the moves)."""
    if not sc.moves:
        return k_eval, 0.0, abs(D)
    goals = [0.0] + [g for _, g, _ in sc.moves]
    return int(round(sc.moves[-1][0] / Ti)), goals[-2], max(abs(b - a) for a, b in zip(goals, goals[1:], strict=False))


def _tip_figures(tip: np.ndarray, tip_ref: np.ndarray, *, Ti: float, D: float, y0: float, W: int, k_eval: int,
                 k_step: int, compiled: bool = True) -> dict:  # fmt: skip
    """Each member's :data:`TIP_FIGURES` from its tip (B, N) (a blown-up member's NaN) against ``tip_ref``:
    the errors' largest over the last two quarters, the evaluated move and the residual windows, the final
    error, the settling time (1 %), overshoot and 10–90 % rise time of the step from ``k_step``
    (:mod:`workbench.metrics`), the tip's peak-to-peak over the last window and the one before.

    ``figures.c`` reads each trace once, where a compiler is (``compiled``); numpy's path, a block of
    members at a time, computes the same bits (tests/test_engine.py)."""
    from workbench.sim.compiled import helpers

    B, N = tip.shape
    lib = helpers() if compiled else None
    if lib is not None:
        tip, ref = np.ascontiguousarray(tip, dtype=float), np.ascontiguousarray(tip_ref, dtype=float)
        out = np.empty((B, len(TIP_FIGURES)))
        if lib.figures(B, N, tip.ctypes.data, ref.ctypes.data, k_eval, k_step, Ti, D, y0, W, out.ctypes.data) == 0:
            return {k: out[:, j].copy() for j, k in enumerate(TIP_FIGURES)}
    parts = []
    for b0 in range(0, B, FIGURE_BLOCK):
        rows = slice(b0, min(B, b0 + FIGURE_BLOCK))
        parts.append(_block_tip_figures(tip[rows], tip_ref, Ti=Ti, D=D, y0=y0, W=W, k_eval=k_eval, k_step=k_step))
    return {k: np.concatenate([p[k] for p in parts]) for k in TIP_FIGURES}


def _block_tip_figures(tip: np.ndarray, tip_ref: np.ndarray, *, Ti, D, y0, W, k_eval, k_step) -> dict:
    """:func:`_tip_figures` of a block of members, numpy's way."""
    B, N = tip.shape
    t_axis = np.arange(N) * Ti
    err = tip - tip_ref[None, :]
    ev, step = slice(k_eval, N), slice(k_step, N)
    q = N // 4
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a blown-up member's all-NaN rows: NaN
        last = np.nanmax(np.abs(tip[:, N - q :] - tip_ref[None, N - q :]), axis=1)
        prev = np.nanmax(np.abs(tip[:, N - 2 * q : N - q] - tip_ref[None, N - 2 * q : N - q]), axis=1)
        max_err = np.nanmax(np.abs(err[:, ev]), axis=1)
        final_err = np.abs(tip[:, -1] - tip_ref[-1])
        t0 = t_axis[k_step]
        ts = settling_time(t_axis[step] - t0, tip[:, step], np.full(B, D), y0=np.full(B, y0), band=0.01)
        os_ = overshoot(tip[:, step], np.full(B, D), np.full(B, y0))
        tr_ = rise_time(t_axis[step] - t0, tip[:, step], np.full(B, D), y0=np.full(B, y0))
        tip_pp = np.ptp(tip[:, N - W :], axis=1) if W else np.zeros(B)
        tip_win_err = np.nanmax(np.abs(err[:, N - W :]), axis=1) if W else final_err
        tip_pp_prev = np.ptp(tip[:, N - 2 * W : N - W], axis=1) if W else np.zeros(B)
    return dict(zip(TIP_FIGURES, (last, prev, max_err, final_err, ts, os_, tr_, tip_pp, tip_win_err, tip_pp_prev),
                    strict=True))  # fmt: skip


def _figures(sc, tip: np.ndarray, tip_ref: np.ndarray, state: LoopState, payload: np.ndarray, *, D: float, Ti: float,
             W: int, k_eval: int, adaptive: bool, observer: bool) -> dict:  # fmt: skip
    """Each member's figures from its tip (a blown-up member's NaN) and the loop's final state: a blown-up
    member's figures are null. ``W``: the residual's window (steps); ``k_eval``: the evaluated move's start."""
    B = tip.shape[0]
    blown = state.blown
    k_step, y0, scale = _step_of(sc, D, Ti, k_eval)
    f = _tip_figures(tip, tip_ref, Ti=Ti, D=D, y0=y0, W=W, k_eval=k_eval, k_step=k_step)
    last, prev, tip_pp, tip_pp_prev = f["last"], f["prev"], f["tip_pp"], f["tip_pp_prev"]
    with np.errstate(invalid="ignore"):
        growing = (last > 1.05 * prev) & (last > 0.01 * scale)
        stable = ~blown & ~growing & (last <= 0.25 * scale)
    est_used = state.est_at if adaptive else np.full(B, np.nan)
    # residual oscillation: peak-to-peak over the last window W and the one before it
    res = state.residual
    motor_pp, motor_pp_prev = res[:, 5] - res[:, 4], res[:, 1] - res[:, 0]
    current_pp = res[:, 7] - res[:, 6]
    # sustained: the last window swings at least 80 % of the one before, and visibly (> 1e-5 rad)
    sustained = lambda last, prev: (last > 1e-5) & (last >= 0.8 * prev)  # noqa: E731
    with np.errstate(invalid="ignore"):
        limit_cycle = ~blown & (sustained(motor_pp, motor_pp_prev) | sustained(tip_pp, tip_pp_prev))
    null = lambda x: np.where(blown, np.nan, x)  # noqa: E731
    figures = {
        "stable": stable,
        "max_tip_error": null(f["max_err"]),
        "final_tip_error": null(f["final_err"]),
        "estimated_payload": est_used,
        "payload_error": np.abs(est_used - payload) / payload,
        "tip_settling_time": null(f["ts"]),
        "tip_overshoot": null(f["os"]),
        "tip_rise_time": null(f["tr"]),
        "peak_current": state.peak_cmd,
        "saturation_time": state.saturated * Ti,
        "residual_tip_pp": null(tip_pp),
        "residual_tip_error": null(f["tip_win_err"]),
        "residual_motor_pp": null(motor_pp),
        "residual_current_pp": null(current_pp),
        "limit_cycle": limit_cycle,
        "blowup_time": state.blow_t,
    }
    if observer:  # the Kalman filter's worst tip estimate over the run, |Θ̂_n − Θ_n|, rad
        figures["max_estimate_error"] = null(state.est_err)
    return figures


def _grid(result, sc) -> tuple:
    """The scenario's profile, the references' time grid (long enough for the shifted phase-3 copy and the
    lead), the distance held at the end, the outer period in inner steps, the run's inner steps."""
    spec = result.spec
    Ti = spec.inner.period
    ko = int(round(spec.outer.period / Ti))
    N = int(round(sc.duration / Ti))
    D = sc.moves[-1][1] if sc.moves else sc.distance  # run-time moves: the last goal, where the arm is held
    prof = make_profile(sc.profile, D, sc.move_time, ko * Ti, sc.transition)
    tg = np.arange(N + 2 * ko * (spec.outer.delay + 1)) * Ti
    return prof, tg, float(D), ko, N


def scenario_references(result, sc) -> _References:
    """What scenario ``sc`` of a designed arm follows, the same for every member of a batch: the feedforward
    filters' responses (11)/(12) to its profile, the QP's commands, the run-time moves' references, or the
    minimum-phase scheme's profile (7). A sweep computes it once for all its chunks
    (:func:`run_scenario`'s ``references``): the members vary the arm, never the references."""
    prof, tg, D, ko, _ = _grid(result, sc)
    return _references(result, sc, prof, tg, D, ko)


def run_scenario(
    result, sc, *, payload=None, coulomb=None, stiffness_scale=None, noise=None, trace=True, progress=None,
    first_member: int = 0, references: _References | None = None,
) -> ScenarioRun:  # fmt: skip
    """Simulate scenario ``sc`` of a designed arm for a batch of true parameters.

    Parameters
    ----------
    result
        The :class:`~workbench.synthesis.pipeline.DesignResult`.
    sc
        The :class:`~workbench.spec.schema.ScenarioSpec`.
    payload, coulomb, stiffness_scale, noise
        Per-member true values (arrays, or scalars); default: the scenario's.
    trace
        Keep the time series (for reports); figures are always computed.
    first_member
        Global index of the first member: member b draws its noise from the stream
        (seed, first_member + b), so results do not depend on how a sweep is chunked.
    references
        :func:`scenario_references` of ``result`` and ``sc``, computed before (a sweep's chunks share
        them); default: computed here.

    The file's rules between the scenario and the design (the four-phase experiment on the general
    scheme, the QP only there) are the spec's: ``DesignSpec`` refuses them at load.
    """
    spec = result.spec
    n, Ti = spec.arm.n, spec.inner.period
    plant, payload, noise = _batch(result, sc, payload, coulomb, stiffness_scale, noise)
    B = payload.shape[0]
    prof, tg, D, ko, N = _grid(result, sc)
    refs = _references(result, sc, prof, tg, D, ko) if references is None else references
    ctrl = arm_controller(result, sc, prof.duration)
    sched = ctrl.schedule
    if N <= sched.k_eval + 4:
        raise DesignError(
            f"duration {sc.duration:g} s ends before the evaluated move", file=spec.path, key=f"scenario.{sc.name}.duration"
        )
    tip_ref = sched.tip_reference(refs.tip, N, D)  # the tip's reference for the error figures
    W = min(int(round(sc.residual_window / Ti)), N // 2)  # the residual's window, steps
    sens = spec.sensors
    cfg = loop_config(
        ctrl, n, float(D), N=N, window=W, encoder=sens.encoder_resolution,
        strain_noise=sens.strain_noise, acceleration_noise=sens.acceleration_noise,
    )  # fmt: skip
    draws, sensor_draws = _draws(sc, ctrl, sens, noise, N, n, first_member)

    def members(use_m, gain_t, qp3):
        return LoopMembers(use_m, gain_t, qp3, noise, draws, sensor_draws, plant.coulomb, plant.flows)

    state = loop_state(plant, ctrl, sc.fit)
    out = loop_out(B, N, n, trace, len(ctrl.observer.sensors) if ctrl.observer is not None else 0)
    tuned = _run(result, ctrl, plant, cfg, refs, N, members, state, out, progress)
    tip = out.tip
    tip[state.blown] = np.nan
    figures = _figures(sc, tip, tip_ref, state, payload, D=D, Ti=Ti, W=W, k_eval=sched.k_eval, adaptive=ctrl.adaptive,
                       observer=ctrl.observer is not None)  # fmt: skip
    tr = None
    if trace:
        tr = {
            "t": np.arange(N) * Ti, "tip": tip, "tip_ref": tip_ref, "motor": out.motor, "motor_ref": out.motor_ref,
            "current": out.current, "estimate": out.estimate, "masses": out.masses,
            # Θ as the controller measured it (the noise added as the compiled loop adds it), or estimated it
            "measured": out.masses + noise[:, None, None] * draws[:, :N] if draws.shape[1] else out.masses,
        }  # fmt: skip
        if ctrl.observer is not None:  # Θ as the filter estimated it, and what its sensors read
            tr["measured"] = out.estimated
            tr["sensed"] = {name: out.sensed[:, :, r] for r, name in enumerate(ctrl.observer.sensors)}
    return ScenarioRun(
        name=sc.name, payload=payload, figures=figures, trace=tr, phases=[(nm, k * Ti) for nm, k in sched.phases],
        controller=ctrl, loop=(cfg, refs.loop), tuned=tuned, qp=refs.qp, online=refs.online,
    )  # fmt: skip
