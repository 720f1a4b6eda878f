"""The curves a flexible arm's report page draws, computed here so that the page only draws.

Pole–zero map (open loop (14), the LQR closed loop (34), the tip zeros of g_n),
Bode curves of g_n(s) (6), of the LQR loop broken at θ_m, L(s) = Λ(sI − A)⁻¹B, and of
the filter g_n·ĝ_n (12); the inner loop's step response and current (Fig. 3, Sec.
6.1.1) for the file's A(z), B(z) and the optimised ones; θ_nr against P_p and the two
feedforward components (21) on the first scenario's profile (Figs. 15/16).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ArmCurves", "InnerStepCurves", "FeedforwardCurves", "arm_curves"]


@dataclass(frozen=True, eq=False)
class InnerStepCurves:
    """Step responses of the inner loop: one row per controller (``labels``)."""

    labels: tuple[str, ...]
    t: np.ndarray
    theta: np.ndarray  # (rows, len(t))
    t_samples: np.ndarray
    current: np.ndarray  # (rows, len(t_samples))
    step: float
    current_limit: float


@dataclass(frozen=True, eq=False)
class FeedforwardCurves:
    t: np.ndarray
    profile: np.ndarray  # P_p
    tip_reference: np.ndarray  # θ_nr = g_n·ĝ_n·P_p (12)
    prime: np.ndarray  # θ̂'_mr (21)
    second: np.ndarray  # θ̂''_mr per unit tip mass


@dataclass(frozen=True, eq=False)
class ArmCurves:
    """Everything a flexible arm's page plots besides the scenarios' time series."""

    open_loop_poles: np.ndarray
    closed_loop_poles: np.ndarray
    tip_zeros: np.ndarray
    w: np.ndarray  # rad/s
    tip_response: np.ndarray  # g_n(jω)
    loop_response: np.ndarray  # Λ(jωI − A)⁻¹B
    filter_response: np.ndarray  # g_n·ĝ_n(jω)
    inner: InnerStepCurves | None
    feedforward: FeedforwardCurves | None
    loop: object = None  # the whole sampled loop (workbench.analysis.loop.LoopAnalysis): poles, margins' curves
    retune: object = None  # each retune reading's loop over the payload range (workbench.analysis.loop.RetuneSurvey)


def arm_curves(res, retune=None) -> ArmCurves:
    """The curves of a flexible arm's design result (a :class:`~workbench.synthesis.pipeline.DesignResult`)."""
    p = res.plant
    g, f = p.tip, res.feedforward.filter
    wmin = max(1e-1, 0.1 * float(np.min(p.natural_frequencies)))
    w = np.logspace(np.log10(wmin), np.log10(100 * float(np.max(p.natural_frequencies))), 600)
    s = 1j * w
    A, B, K = p.A, p.B, res.outer.gain
    loop = np.array([K @ np.linalg.solve(si * np.eye(A.shape[0]) - A, B[:, 0]) for si in s])
    return ArmCurves(
        open_loop_poles=np.linalg.eigvals(p.A),
        closed_loop_poles=np.asarray(res.outer.closed_loop_poles),
        tip_zeros=np.asarray(p.tip_zeros),
        w=w,
        tip_response=np.polyval(g.num, s) / np.polyval(g.den, s),
        loop_response=loop,
        filter_response=np.polyval(f.num, s) / np.polyval(f.den, s),
        inner=_inner_steps(res),
        feedforward=_feedforward(res),
        loop=res.loop,
        retune=retune,
    )


def _inner_steps(res) -> InnerStepCurves | None:
    if res.inner is None:
        return None
    from workbench.synthesis.inner import step_responses

    ins, mot = res.inner.spec, res.inner.motor
    from workbench.control.inner import inner_label

    rows = [(inner_label({"A": ins.A, "B": ins.B}), ins.A, ins.B)]
    if res.inner.optimised is not None:
        rows.append(("optimised", res.inner.optimised.A, res.inner.optimised.B))
    r = step_responses(np.array([x[1] for x in rows]), np.array([x[2] for x in rows]), ins, mot, horizon=0.15)
    return InnerStepCurves(
        labels=tuple(x[0] for x in rows), t=r.t, theta=r.theta, t_samples=r.t_samples, current=r.current,
        step=float(ins.step), current_limit=float(mot.current_limit),
    )  # fmt: skip


def _feedforward(res) -> FeedforwardCurves | None:
    if res.pd is not None or not res.spec.scenarios:
        return None
    from workbench.control.profiles import filter_profile, make_profile

    sc = res.spec.scenarios[0]
    T = res.spec.inner.period
    prof = make_profile(sc.profile, sc.distance, sc.move_time, res.spec.outer.period, sc.transition)
    t = np.arange(int(round((prof.duration + 0.3) / T))) * T
    ff = res.feedforward
    return FeedforwardCurves(
        t=t,
        profile=prof.derivatives(t)[0],
        tip_reference=filter_profile(ff.filter.num, ff.filter.den, prof, t),
        prime=filter_profile(ff.g_hat_prime.num, ff.g_hat_prime.den, prof, t),
        second=filter_profile(ff.g_hat_second.num, ff.g_hat_second.den, prof, t),
    )
