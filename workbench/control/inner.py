"""The motor-position loop of Fig. 3 with the compensation (4): a sampled controller.

    e(k) = θ_mr(k) − B(z)·θ_m(k),  v(k) = A(z)·e(k),
    i(k) = sat( v(k − d) + i_c(k − d) )   (timing "delayed", Sec. 6.1.1), or
    i(k) = sat( v(k − d) + i_c(k) )       (timing "immediate"),
    i_c = (ℋ·Θ + h_{n+1}·θ_m + CF·sgn ω̂_m)/K   (4)

(sgn ω̂_m, the paper's relay, or a remedy for the limit cycle it drives: a deadband or a
saturated linear law, :func:`~workbench.control.laws.friction_sign`)

with ω̂_m the backward difference of θ_m, d the computation delay in samples, and
the amplifier's limit ±i_max (docs/explanation/decisions.md, "The inner loop").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.control import laws

__all__ = ["Compensation", "InnerLoop", "InnerState", "fig3_initial", "fig3_step"]


@dataclass(frozen=True)
class Compensation:
    """The coupling and friction compensation (4), from the nominal model.

    Attributes
    ----------
    coupling
        ℋ of (3) times ``[inner] coupling_gain`` κ: the coupling torque per rad of each mass angle Θ_j the
        compensation cancels (file's torque unit).
    motor_coupling
        h_{n+1}: the coupling torque per rad of θ_m.
    coulomb
        CF, the Coulomb friction torque compensated.
    torque_constant
        K, torque per ampere.
    friction
        The friction term's law (:data:`~workbench.control.laws.FRICTION_LAWS`: ``sign``, the paper's;
        ``deadband``; ``smooth``; ``error``) and its ``width`` (rad/s of ω̂_m; unused by ``sign``).
    error_width
        rad: the ``error`` law's width of the position error θ_mr − θ_m near rest.
    """

    coupling: tuple[float, ...]
    motor_coupling: float
    coulomb: float
    torque_constant: float
    friction: str = "sign"
    width: float = 0.0
    error_width: float = 1.0

    @property
    def friction_code(self) -> int:
        return laws.FRICTION_LAWS.index(self.friction)

    def as_row(self) -> np.ndarray:
        """(ℋ, h_{n+1}, CF, K, the friction law's code, its width, its error width): the layout the compiled
        engine and the C export read."""
        return np.array(
            [*self.coupling, self.motor_coupling, self.coulomb, self.torque_constant, self.friction_code, self.width,
             self.error_width],
            dtype=float,
        )  # fmt: skip


@dataclass(frozen=True, eq=False)
class InnerState:
    """What the inner loop carries from one sample to the next (arrays over a batch)."""

    theta_m_prev: np.ndarray  # θ_m(k−1): B(z) and ω̂_m
    e_prev: np.ndarray  # e(k−1): A(z)
    line: np.ndarray  # (batch, d): v(k−d)..v(k−1), oldest first


def fig3_initial(batch: int, delay: int, theta_m0=0.0) -> InnerState:
    """The state of Fig. 3 at rest at θ_m = ``theta_m0``, with an empty delay line of ``delay`` samples."""
    return InnerState(np.full(batch, theta_m0, dtype=float), np.zeros(batch), np.zeros((batch, delay)))


def fig3_step(state: InnerState, theta_mr, theta_m, A, B, delayed=0.0) -> tuple[InnerState, np.ndarray]:
    """One sample of Fig. 3 and its computation delay: (next state, (v + ``delayed``)(k − d)),
    the current before what is added undelayed and the amplifier's limit. ``delayed``: the
    part of the compensation (4) that waits the computation delay with v (all of it under
    the timing "delayed", nothing under "immediate"). ``A``, ``B``: (c0, c1) each, or (batch, 2)
    arrays (a batch of candidate controllers, as the inner-loop design simulates)."""
    A, B = np.atleast_2d(A), np.atleast_2d(B)
    e = laws.fig3_error(B[:, 0], B[:, 1], theta_mr, theta_m, state.theta_m_prev)
    v = laws.fig3_current(A[:, 0], A[:, 1], e, state.e_prev) + delayed
    if state.line.shape[1]:
        v, line = state.line[:, 0], np.concatenate([state.line[:, 1:], v[:, None]], axis=1)
    else:
        line = state.line
    return InnerState(np.asarray(theta_m, dtype=float) * np.ones_like(e), e, line), v


@dataclass(frozen=True)
class InnerLoop:
    """Fig. 3 and (4) at ``period`` s.

    Attributes
    ----------
    period
        T_i, s.
    A, B
        (c0, c1) of A(z) = c0 + c1·z⁻¹ (A/rad) and B(z) = c0 + c1·z⁻¹.
    delay
        Computation delay d, whole samples.
    current_limit
        i_max, A.
    compensation
        (4) from the nominal model.
    compensation_delayed
        Whether i_c of (4) waits the computation delay with v (``[inner]
        compensation_timing = "delayed"``, Sec. 6.1.1) or is added undelayed.
    """

    period: float
    A: tuple[float, float]
    B: tuple[float, float]
    delay: int
    current_limit: float
    compensation: Compensation
    compensation_delayed: bool = True

    def initial_state(self, batch: int = 1) -> InnerState:
        """At rest at θ_m = 0."""
        return fig3_initial(batch, self.delay)

    def step(self, state: InnerState, theta_mr, theta_m, Theta) -> tuple[InnerState, np.ndarray, np.ndarray]:
        """One sample: (next state, the current commanded before the limit, the current after it).

        ``theta_mr``, ``theta_m`` (batch,), ``Theta`` (batch, n): the held reference and the
        measurements at this sample.
        """
        theta_m = np.asarray(theta_m, dtype=float)
        prev = state.theta_m_prev
        c = self.compensation
        sign = laws.friction_sign(
            (theta_m - prev) / self.period, c.friction_code, c.width, np.asarray(theta_mr, dtype=float) - theta_m, c.error_width
        )
        torque = laws.compensation_torque(c.motor_coupling, c.coulomb, theta_m, sign)
        for j, hj in enumerate(c.coupling):
            torque = torque + np.asarray(Theta, dtype=float)[:, j] * hj
        ic = torque / c.torque_constant
        if self.compensation_delayed:
            state, command = fig3_step(state, np.asarray(theta_mr, dtype=float), theta_m, self.A, self.B, delayed=ic)
        else:
            state, v = fig3_step(state, np.asarray(theta_mr, dtype=float), theta_m, self.A, self.B)
            command = v + ic
        current = np.clip(command, -self.current_limit, self.current_limit)
        return state, command, current


#: A(z), B(z) as Sec. 6.1.1 prints them.
PAPER_INNER = ((17.442, -2.442), (6.667, -5.667))


def inner_label(inner: dict) -> str:
    """How to name a design's own A(z), B(z): the paper's only when they are the printed ones."""
    ab = (tuple(inner["A"]), tuple(inner["B"]))
    return "design file's A(z), B(z) = the paper's (Sec. 6.1.1)" if ab == PAPER_INNER else "design file's A(z), B(z)"
