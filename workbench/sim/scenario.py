"""Closed-loop experiments of Sec. 6 on the batched engine.

One loop serves ``verify`` (a batch of one per scenario) and ``sweep`` (a batch of
many parameter samples): there is no scalar copy. Per inner period T_i:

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

A member whose state leaves 1e3 rad (or becomes NaN) has blown up: it is frozen,
its time recorded, its figures null. ``stable`` is false when it blew up, or when
the tip's peak deviation over the last quarter of the run exceeds 1.05× that
over the quarter before (and 1 % of the move), or exceeds a quarter of the move.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workbench.errors import DesignError
from workbench.metrics import overshoot, settling_time
from workbench.sim.arm import arm_batch
from workbench.sim.estimators import estimate, estimator_init, estimator_update
from workbench.sim.motor_loop import inner_controller_init, inner_controller_step
from workbench.sim.profiles import filter_profile, make_profile
from workbench.synthesis.adaptation import retune_gain

__all__ = ["ScenarioRun", "run_scenario", "BLOWUP"]

BLOWUP = 1e3  # rad: a state beyond this has diverged


@dataclass(frozen=True, eq=False)
class ScenarioRun:
    """Figures per member (arrays of the batch) and, when traced, the time series."""

    name: str
    payload: np.ndarray
    figures: dict
    trace: dict | None = None
    phases: list = field(default_factory=list)


def _members(x, B):
    return np.broadcast_to(np.asarray(x, dtype=float), (B,)).copy()


def run_scenario(
    result, sc, *, payload=None, coulomb=None, stiffness_scale=None, noise=None, trace=True, progress=None, first_member: int = 0
) -> ScenarioRun:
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
    """
    spec = result.spec
    arm, motor, inner = spec.arm, spec.motor, spec.inner
    sizes = [np.size(v) for v in (payload, coulomb, stiffness_scale, noise) if v is not None]
    B = max(sizes) if sizes else 1
    payload = _members(sc.payload if payload is None else payload, B)
    coulomb = _members(sc.coulomb if coulomb is None else coulomb, B)
    sscale = _members(sc.stiffness_scale if stiffness_scale is None else stiffness_scale, B)
    noise = _members(sc.noise if noise is None else noise, B)
    n = arm.n
    Ti = inner.period
    ko = int(round(spec.outer.period / Ti))
    To = ko * Ti
    N = int(round(sc.duration / Ti))
    masses = np.tile(np.asarray(arm.masses, dtype=float), (B, 1))
    masses[:, -1] = payload
    plant = arm_batch(
        masses, arm.stiffness, arm.input, arm.coupling, motor.inertia, motor.viscous, motor.torque_constant, coulomb, sscale, Ti
    )
    st = plant.initial()
    ctl = inner_controller_init(B, inner.delay)
    A_in = np.array(inner.A)
    B_in = np.array(inner.B)
    m_nom = float(arm.masses[-1])
    minphase = result.pd is not None
    D = sc.distance
    lead = spec.outer.delay * To

    if minphase and sc.experiment == "four-phase":
        raise DesignError(
            "the four-phase experiment is for the general scheme",
            file=spec.path,
            key=f"scenario.{sc.name}.experiment",
            expected="'move' for a minimum-phase design with [outer.pd]",
        )
    prof = make_profile(sc.profile, D, sc.move_time, To, sc.transition)
    # time grid of the references: long enough for the shifted phase-3 copy and the lead
    tg = np.arange(N + 2 * ko * (spec.outer.delay + 1)) * Ti
    ff = result.feedforward
    if not minphase:
        try:
            ref_p = filter_profile(ff.g_hat_prime.num, ff.g_hat_prime.den, prof, tg)
            ref_s = filter_profile(ff.g_hat_second.num, ff.g_hat_second.den, prof, tg)
            ref_tip = filter_profile(ff.filter.num, ff.filter.den, prof, tg)
            ref_Th_p = np.stack([filter_profile(r.num, r.den, prof, tg) for r in ff.reference_prime], axis=1)
            ref_Th_s = np.stack([filter_profile(r.num, r.den, prof, tg) for r in ff.reference_second], axis=1)
        except ValueError:
            raise DesignError(
                f"the {sc.profile} profile is not smooth enough for ĝ_n (11) of this arm",
                file=spec.path,
                key=f"scenario.{sc.name}.profile",
                expected="'quasi-parabolic' (derivatives bounded to the 4th order, Fig. 6)",
            ) from None
    else:
        pdr = prof.derivatives(tg)  # P_p, Ṗ_p, P̈_p
        ref_tip = pdr[0]
    # phase boundaries (inner steps)
    k_est = int(round(sc.estimation_time / Ti))
    if sc.experiment == "four-phase":
        k2 = k_est + int(round(sc.return_time / Ti))
        k3 = k2 + int(round(prof.duration / Ti))
        phases = [
            ("1: open loop, estimating", 0),
            ("2: tuned feedback, return", k_est),
            ("3: tuned feedforward", k2),
            ("4: tuned feedback", k3),
        ]
        k_eval = k2
    else:
        k2 = k3 = None
        phases = [("move", 0)]
        k_eval = 0
    if N <= k_eval + 4:
        raise DesignError(
            f"duration {sc.duration:g} s ends before the evaluated move", file=spec.path, key=f"scenario.{sc.name}.duration"
        )

    qp_nom = None
    if sc.feedforward == "qp":
        if minphase or sc.experiment != "four-phase":
            raise DesignError(
                "the QP feedforward drives the open-loop phases of the four-phase experiment",
                file=spec.path,
                key=f"scenario.{sc.name}.feedforward",
                expected="experiment = 'four-phase'",
            )
        from workbench.synthesis.qp_feedforward import qp_feedforward

        f = spec.feedforward
        qp_nom = qp_feedforward(
            result, prof, motor_max=f.motor_max, rate_max=f.rate_max, effort_weight=f.effort_weight, file=spec.path
        )
        qp_tuned = None

    def qp_cmd(q, j):
        i = j // ko
        return q.u[i] if i < len(q.u) else D

    adaptive = sc.controller == "adaptive"
    gain = np.asarray(result.outer.gain)
    est = estimator_init(sc.estimator, B, Ti, sc.fit)
    f_row_A = np.asarray(arm.stiffness[-1])
    f_row_B = float(arm.input[-1])
    H_nom = np.asarray(arm.coupling[:n]) if arm.coupling is not None else np.zeros(n)
    h_nom = float(arm.coupling[n]) if arm.coupling is not None else 0.0
    a_lp = np.exp(-sc.lowpass * Ti) if sc.lowpass > 0 else 0.0

    rng_noise = None
    if np.any(noise > 0):
        rngs = [np.random.default_rng([sc.seed, first_member + b]) for b in range(B)]
        rng_noise = np.stack([g.standard_normal((N, n)) for g in rngs], axis=0)  # (B, N, n) per member

    Th_e = np.zeros((B, n))
    th_e = np.zeros(B)
    Th_prev_outer = np.zeros((B, n))
    th_m_prev = np.zeros(B)
    delay_line = [np.zeros(B) for _ in range(spec.outer.delay)]
    theta_mr = np.zeros(B)
    m_hat = np.full(B, m_nom)
    gain_t = np.tile(gain, (B, 1))
    pd_y = np.zeros(B)
    pd_e = np.zeros(B)
    blown = np.zeros(B, dtype=bool)
    blow_t = np.full(B, np.nan)
    est_at = np.full(B, np.nan)
    tip = np.empty((B, N))
    refs = np.empty(N)
    keep = {}
    if trace:
        keep = {k: np.empty((B, N)) for k in ("motor", "motor_ref", "current", "estimate")}
        keep["masses"] = np.empty((B, N, n))
    peak_cmd = np.zeros(B)

    for k in range(N):
        t = k * Ti
        z = st.z
        Th_true = z[:, 2 : 2 + n]
        Th_f = Th_true + (noise[:, None] * rng_noise[:, k, :] if rng_noise is not None else 0.0)
        th_m = z[:, 0]
        # the estimator sees Θ and θ_m through the low-pass of Sec. 6.2.3 (both, so that
        # m_n·θ̈_n = f holds for the filtered signals too); the control loops see them raw
        if a_lp:
            Th_e = a_lp * Th_e + (1 - a_lp) * Th_f if k else Th_f.copy()
            th_e = a_lp * th_e + (1 - a_lp) * th_m if k else th_m.copy()
        else:
            Th_e, th_e = Th_f, th_m
        force = Th_e @ f_row_A + f_row_B * th_e
        est = estimator_update(est, Th_e[:, -1], force)
        if k == k_est:
            est_at = estimate(est)
            if adaptive:
                m_hat = np.where(np.isfinite(est_at) & (est_at > 0), est_at, m_nom)
                if not minphase:
                    rho = m_hat / m_nom
                    gain_t = np.stack([retune_gain(gain, r, sc.retune, arm, result.outer.closed_loop_poles) for r in rho])

        # -- reference of the tip for the error figures
        if sc.experiment == "four-phase":
            ref = ref_tip[k] if k < k_est else (0.0 if k < k2 else (ref_tip[k - k2] if k < k3 else D))
        else:
            ref = ref_tip[k]
        refs[k] = ref

        # -- outer loop
        if k % ko == 0:
            vel = (Th_f - Th_prev_outer) / To if k else np.zeros((B, n))
            Th_prev_outer = Th_f.copy()
            kl = k + int(round(lead / Ti))
            if minphase:
                pd = result.pd
                e = pdr[0][k] - Th_f[:, -1]
                y = pd.K * e - pd.K * pd.z0 * pd_e + pd.zp * pd_y if k else pd.K * e
                pd_e, pd_y = e, y
                m_blk = m_hat if (adaptive and k >= k_est) else np.full(B, m_nom)
                eta = m_blk * (pdr[2][kl] + y)
                cmd = pd.eta_gain * eta + Th_f @ pd.theta_gains
            else:
                x_hat = np.concatenate([Th_f, vel], axis=1)
                use_m = m_hat if (adaptive and k >= k_est) else np.full(B, m_nom)
                if sc.experiment == "four-phase":
                    if k < k_est:  # phase 1: open loop, nominal feedforward
                        cmd = np.full(B, qp_cmd(qp_nom, kl) if qp_nom is not None else ref_p[kl] + m_nom * ref_s[kl])
                    elif k < k2:  # phase 2: (tuned) feedback to the initial state
                        cmd = -np.einsum("bi,bi->b", gain_t, x_hat)
                    elif k < k3:  # phase 3: (tuned) feedforward
                        j = kl - k2
                        if qp_nom is None:
                            cmd = ref_p[j] + use_m * ref_s[j]
                        else:  # the QP re-solved for the estimate, warm-started from the nominal one
                            if qp_tuned is None:
                                qp_tuned = [
                                    qp_feedforward(
                                        result,
                                        prof,
                                        tip_mass=float(m),
                                        motor_max=f.motor_max,
                                        rate_max=f.rate_max,
                                        effort_weight=f.effort_weight,
                                        warm=qp_nom.u,
                                        file=spec.path,
                                    )
                                    if adaptive
                                    else qp_nom
                                    for m in use_m
                                ]
                            cmd = np.array([qp_cmd(q, j) for q in qp_tuned])
                    else:  # phase 4: (tuned) feedback at the goal
                        xr = np.concatenate([np.full(n, D), np.zeros(n)])
                        cmd = D + np.einsum("bi,bi->b", gain_t, xr[None, :] - x_hat)
                else:
                    Th_r = ref_Th_p[kl][None, :] + use_m[:, None] * ref_Th_s[kl][None, :]
                    Th_r_prev = ref_Th_p[max(kl - ko, 0)][None, :] + use_m[:, None] * ref_Th_s[max(kl - ko, 0)][None, :]
                    xr = np.concatenate([Th_r, (Th_r - Th_r_prev) / To], axis=1)
                    cmd = ref_p[kl] + use_m * ref_s[kl] + np.einsum("bi,bi->b", gain_t, xr - x_hat)
            if delay_line:
                delay_line.append(np.asarray(cmd, dtype=float) * np.ones(B))
                theta_mr = delay_line.pop(0)
            else:
                theta_mr = np.asarray(cmd, dtype=float) * np.ones(B)

        # -- inner loop (Fig. 3) with the compensation (4) from the nominal model
        ctl, v = inner_controller_step(ctl, theta_mr, th_m, A_in, B_in)
        w_hat = (th_m - th_m_prev) / Ti
        th_m_prev = th_m.copy()
        ic = (Th_f @ H_nom + h_nom * th_m + motor.coulomb * np.sign(w_hat)) / motor.torque_constant
        i_cmd = v + ic
        peak_cmd = np.maximum(peak_cmd, np.abs(i_cmd))
        current = np.clip(i_cmd, -motor.current_limit, motor.current_limit)

        tip[:, k] = Th_true[:, -1]
        if trace:
            keep["motor"][:, k] = th_m
            keep["motor_ref"][:, k] = theta_mr
            keep["current"][:, k] = current
            keep["estimate"][:, k] = estimate(est)
            keep["masses"][:, k, :] = Th_true
        st = plant.step(st, np.where(blown, 0.0, current))
        bad = ~(st.size <= BLOWUP)  # NaN or beyond BLOWUP (inf included)
        new = bad & ~blown
        if np.any(new):
            blow_t[new] = t + Ti
            blown |= new
            zz = st.z.copy()
            zz[blown] = 0.0
            st = type(st)(z=zz, mode=np.where(blown, 0.0, st.mode))
        if progress and k % 50 == 0:
            progress(k / N)

    t_axis = np.arange(N) * Ti
    tip[blown] = np.nan
    err = tip - refs[None, :]
    ev = slice(k_eval, N)
    q = N // 4
    with np.errstate(invalid="ignore"):
        last = np.nanmax(np.abs(tip[:, N - q :] - refs[None, N - q :]), axis=1)
        prev = np.nanmax(np.abs(tip[:, N - 2 * q : N - q] - refs[None, N - 2 * q : N - q]), axis=1)
        growing = (last > 1.05 * prev) & (last > 0.01 * abs(D))
        stable = ~blown & ~growing & (last <= 0.25 * abs(D))
        max_err = np.nanmax(np.abs(err[:, ev]), axis=1)
        final_err = np.abs(tip[:, -1] - refs[-1])
        t0 = t_axis[k_eval]
        ts = settling_time(t_axis[ev] - t0, tip[:, ev], np.full(B, D), y0=0.0, band=0.01)
        os_ = overshoot(tip[:, ev], np.full(B, D), 0.0)
    est_used = est_at if adaptive else np.full(B, np.nan)
    figures = {
        "stable": stable,
        "max_tip_error": np.where(blown, np.nan, max_err),
        "final_tip_error": np.where(blown, np.nan, final_err),
        "estimated_payload": est_used,
        "payload_error": np.abs(est_used - payload) / payload,
        "tip_settling_time": np.where(blown, np.nan, ts),
        "tip_overshoot": np.where(blown, np.nan, os_),
        "peak_current": peak_cmd,
        "blowup_time": blow_t,
    }
    tr = None
    if trace:
        tr = {"t": t_axis, "tip": tip, "tip_ref": refs, **keep}
    return ScenarioRun(name=sc.name, payload=payload, figures=figures, trace=tr, phases=[(nm, k * Ti) for nm, k in phases])
