"""The identification experiment: the arm driven the way one would on hardware, for ``workbench identify``.

The inner loop of Fig. 3 with the compensation (4) from the nominal model stays closed (the
compiled loop every scenario runs, :func:`run_excitation`) and its reference θ_mr is the
excitation: a logarithmic chirp

    θ_mr(t) = A·w(t)·sin(2π·f_0·T/ln(f_1/f_0)·(e^{t·ln(f_1/f_0)/T} − 1))

(w a 0.5 s raised-cosine taper at both ends) or a maximum-length PRBS of ±A whose clock is
1/(2.5·f_1). The outer loop is open. The true arm (payload, friction, EI scale) is integrated
exactly by :mod:`workbench.sim.arm`; the sensors add Gaussian noise to Θ and to the root bending
moment C_t = ℋ·Θ + h_{n+1}·θ_m of (3), what a strain gauge at the root reads once calibrated to torque.

The defaults come from the design (:func:`excitation_plan`): the band from 0.3× the lowest
natural frequency to 1.5× the highest mode of the arm (clamped or free) and at most a tenth of the
sampling rate, and an amplitude of 0.3·i_max/A(1) rad (a step of it asks A(1)·A = 0.3·i_max of
the loop's gain).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.plants.arm import arm_modes
from workbench.sim.arm import arm_batch

__all__ = ["ExcitationPlan", "ExcitationRun", "excitation_plan", "excitation_signal", "run_excitation"]


@dataclass(frozen=True)
class ExcitationPlan:
    """What the experiment drives: ``signal`` of ``amplitude`` rad over ``band`` Hz for ``duration`` s,
    and the arm's modes it is meant to excite (rad/s): ``clamped`` (hub held: the natural frequencies
    of (1)) and ``free`` (the motor free: the resonances of i → θ_m)."""

    signal: str
    amplitude: float
    band: tuple[float, float]
    duration: float
    period: float
    clamped: tuple[float, ...]
    free: tuple[float, ...]
    derived: tuple[str, ...]  # the keys taken from the design (not the file)


def excitation_plan(spec, sc) -> ExcitationPlan:
    """The excitation of scenario ``sc`` with the design's defaults filled in (module docstring)."""
    arm, motor = spec.arm, spec.motor
    clamped, free = arm_modes(
        arm.masses, arm.stiffness, arm.input, arm.coupling, motor.inertia, motor.viscous, motor.torque_constant
    )
    Ti = spec.inner.period
    derived = []
    lo, hi = sc.band
    if (lo, hi) == (0.0, 0.0):
        top = max(float(np.max(clamped)), float(np.max(free)) if free.size else 0.0)
        lo = 0.3 * float(np.min(clamped)) / (2 * np.pi)
        hi = min(1.5 * top / (2 * np.pi), 0.1 / Ti)
        derived.append("band")
    A = sc.amplitude
    if A == 0.0:
        A = 0.3 * spec.motor.current_limit / abs(float(spec.inner.A[0] + spec.inner.A[1]))
        derived.append("amplitude")
    return ExcitationPlan(
        signal=sc.signal, amplitude=float(A), band=(float(lo), float(hi)), duration=float(sc.duration), period=Ti,
        clamped=tuple(float(x) for x in clamped), free=tuple(float(x) for x in free), derived=tuple(derived),
    )  # fmt: skip


def excitation_signal(plan: ExcitationPlan, N: int) -> np.ndarray:
    """θ_mr over N inner samples (module docstring)."""
    Ti = plan.period
    t = np.arange(N) * Ti
    T = N * Ti
    f0, f1 = plan.band
    if plan.signal == "chirp":
        r = np.log(f1 / f0)
        u = np.sin(2 * np.pi * f0 * T / r * (np.exp(t * r / T) - 1.0))
        taper = np.clip(np.minimum(t, T - t) / 0.5, 0.0, 1.0)
        return plan.amplitude * u * 0.5 * (1 - np.cos(np.pi * taper))
    # PRBS: a maximum-length sequence (Fibonacci LFSR of n bits with these taps: period 2^n − 1, tested) held for its clock
    clock = max(1, int(round(1.0 / (2.5 * f1) / Ti)))
    taps = {5: (5, 3), 6: (6, 5), 7: (7, 6), 8: (8, 6, 5, 4), 9: (9, 5), 10: (10, 7), 11: (11, 9), 12: (12, 11, 10, 4)}
    need = 1.0 / (f0 * clock * Ti)  # the sequence's period covers the band's low edge
    nb = next((b for b in sorted(taps) if 2**b - 1 >= need), 12)
    reg = [1] * nb
    bits = []
    while len(bits) * clock < N:
        bit = 0
        for tp in taps[nb]:
            bit ^= reg[tp - 1]
        bits.append(reg[-1])
        reg = [bit] + reg[:-1]
    seq = np.repeat(2.0 * np.asarray(bits) - 1.0, clock)[:N]
    seq[: int(round(0.25 / Ti))] = 0.0  # at rest for the first 0.25 s
    return plan.amplitude * seq


@dataclass(frozen=True, eq=False)
class ExcitationRun:
    """An identification experiment's record (member 0) and figures.

    ``trace``: t, motor (θ_m, the encoder), motor_ref (θ_mr as the inner loop held it), current (after
    the limit), masses (Θ true), measured (Θ with noise), moment (C_t true) and moment_measured.
    """

    name: str
    plan: ExcitationPlan
    trace: dict
    figures: dict
    design: str = ""  # the design file it ran (the CSV's header names it for identify)


def run_excitation(result, sc, *, progress=None) -> ExcitationRun:
    """Drive the true arm of scenario ``sc`` (:class:`~workbench.spec.schema.ExcitationSpec`) with its excitation.

    The compiled closed loop of every scenario (:func:`~workbench.sim.kernels.run_members`) with the
    experiment ``IDENTIFICATION``: the tip controller's task at each outer sample is to hand the
    excitation to the inner loop (through the outer computation delay, the reference advanced by it
    as for every scenario), so θ_mr is the excitation held over each outer period. A run whose state
    leaves 1e3 rad is stopped there: ``stable`` false, its record NaN after.
    """
    from workbench.control.arm_controller import ArmController, inner_loop, outer_controller
    from workbench.control.estimator import PayloadEstimator
    from workbench.control.experiment import identification_schedule
    from workbench.sim.closed_loop import LoopMembers, LoopRefs, advance
    from workbench.sim.scenario import loop_config, loop_out, loop_state

    spec = result.spec
    arm, motor = spec.arm, spec.motor
    plan = excitation_plan(spec, sc)
    Ti, n = spec.inner.period, arm.n
    ko = int(round(spec.outer.period / Ti))
    N = int(round(sc.duration / Ti))
    masses = np.asarray(arm.masses, dtype=float).copy()
    masses[-1] = sc.payload
    plant = arm_batch(
        masses[None, :], arm.stiffness, arm.input, arm.coupling, motor.inertia, motor.viscous, motor.torque_constant,
        np.array([sc.coulomb]), np.array([sc.stiffness_scale]), Ti,
    )  # fmt: skip
    est = PayloadEstimator(  # it runs, as in every scenario; nothing is tuned by it (k_est = N)
        method="acceleration", period=Ti, fit=spec.sensors.fit, lowpass=0.0,
        force_row=(*(float(x) for x in arm.stiffness[-1]), float(arm.input[-1])), frozen_at=N,
    )  # fmt: skip
    ctrl = ArmController(
        inner_loop(spec), outer_controller(result), est, identification_schedule(N), adaptive=False, retune="none"
    )
    cfg = loop_config(ctrl, n, 0.0, N=N, window=0, encoder=spec.sensors.encoder_resolution)
    L = N + 2 * ko * (spec.outer.delay + 1)
    zeros = np.zeros(L)
    ref = np.concatenate([excitation_signal(plan, N), np.zeros(L - N)])
    refs = LoopRefs(zeros, zeros, np.zeros((L, n)), np.zeros((L, n)), ref, zeros, zeros)
    draws = np.random.default_rng([sc.seed, 0]).standard_normal((1, N, n))
    mem = LoopMembers(
        np.array([float(arm.masses[-1])]), np.zeros((1, 2 * n)), np.zeros((1, 0)), np.array([sc.noise]), draws, np.zeros((1, 0, 2)),
        plant.coulomb, plant.flows,
    )  # fmt: skip
    state, out = loop_state(plant, ctrl, spec.sensors.fit), loop_out(1, N, n, True)
    chunk = 2500
    for k0 in range(0, N, chunk):
        advance(0, 1, k0, min(N, k0 + chunk), True, False, cfg, refs, mem, state, out)
        if progress:
            progress(min(N, k0 + chunk) / N)
    motor_t, Th = out.motor[0], out.masses[0]
    row = plant.coupling_row[0]
    moment = row[0] * motor_t + Th @ row[2 : 2 + n]
    trace = {
        "t": np.arange(N) * Ti, "motor": motor_t, "motor_ref": out.motor_ref[0], "current": out.current[0], "masses": Th,
        "measured": Th + sc.noise * draws[0], "moment": moment,
        "moment_measured": moment + sc.strain_noise * np.random.default_rng([sc.seed, 1]).standard_normal(N),
    }  # fmt: skip
    blown = bool(state.blown[0])
    with np.errstate(invalid="ignore"):
        figures = {
            "stable": not blown,
            "peak_current": float(state.peak_cmd[0]),
            "saturation_time": float(state.saturated[0] * Ti),
            "motor_rms": float(np.sqrt(np.nanmean((motor_t - np.nanmean(motor_t)) ** 2))),
            "current_rms": float(np.sqrt(np.nanmean(out.current[0] ** 2))),
            "blowup_time": float(state.blow_t[0]) if blown else None,
        }
    return ExcitationRun(name=sc.name, plan=plan, trace=trace, figures=figures, design=spec.path)
