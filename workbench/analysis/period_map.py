"""The whole sampled loop of a flexible arm, linear: its period map, poles and margins.

The closed loop of Sec. 6 runs at two rates: the inner loop of Fig. 3 with its
computation delay and the compensation (4) every T_i, the tip controller with its
own delay every T_o = k_o·T_i (k_o whole). Over the common period T_o the loop is a
linear time-invariant map of its whole state

    X = (z, θ_m(k−1), e(k−1), the inner delay line, θ_mr, the outer delay line,
         Θ at the last outer sample (the velocities (17)), G_c's state (27)),

z = (θ_m, ω_m, Θ, Θ̇) the arm's, X(p+1) = Φ·X(p): the period map, one product of the
k_o inner-step maps (the outer loop acts on the first). Its eigenvalues are the
loop's exact poles (z-plane, period T_o); ρ = max |z| < 1 is stability. What is left
out, and why:

* Coulomb friction (and its compensation's sgn ω̂_m term): not linear; the arm flows
  in its moving mode with σ·CF = 0;
* the current limit: inactive (a saturated loop is not this loop);
* references and feedforward: they do not move poles (the four-phase experiment's
  feedback phases 2 and 4 and a move's Λ(x_r − x̂) have the same homogeneous loop).
  The open-loop phases (1 and 3) have no tip feedback.

Each inner step is written once, :func:`_step`, in the order of the compiled engine
(:func:`workbench.sim.kernels.run_members`), from the controller objects (:class:`~workbench.control.arm_controller.ArmController`)
and evaluated on the columns of the identity: the map is exact, not a fit.
The tests tie it to the engine: the engine's linear loop (no friction, no limit)
decays or grows at the rate ρ.

The margins of this loop are :mod:`workbench.analysis.margins`; a design's whole loop and the
retune readings :mod:`workbench.analysis.loop`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.control.inner import InnerLoop
from workbench.control.observer import Observer
from workbench.control.outer import MinimumPhaseLoop, OuterLQR
from workbench.plants.arm import arm_generator

__all__ = ["BREAK_POINTS", "SampledLoop", "sampled_arm", "sampled_loop", "OuterDesignModel", "outer_design_model", "equivalent_s"]

#: Where the loop can be broken for its margins: the motor reference θ_mr, the current input i.
BREAK_POINTS = ("reference", "current")


def sampled_arm(spec, tip_mass: float | None = None, stiffness_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The arm (1)–(3) sampled with a zero-order hold at the inner period: (A_d (d, d), b_d (d,)),
    z(k+1) = A_d·z(k) + b_d·i(k), the motor moving with σ·CF = 0 (Coulomb friction excluded).

    ``tip_mass``: the true tip mass (default: the file's); ``stiffness_scale``: the factor on EI.
    """
    from scipy import linalg

    arm, motor = spec.arm, spec.motor
    masses = np.asarray(arm.masses, dtype=float).copy()
    if tip_mass is not None:
        masses[-1] = tip_mass
    M = arm_generator(
        masses, arm.stiffness, arm.input, arm.coupling, motor.inertia, motor.viscous, motor.torque_constant, stiffness_scale
    )[0]
    d = M.shape[0] - 2
    E = linalg.expm(M * spec.inner.period)
    return E[:d, :d], E[:d, d]


@dataclass(frozen=True)
class _Feedback:
    """The feedback part of a controller: what the linear loop runs."""

    inner: InnerLoop
    outer: OuterLQR | MinimumPhaseLoop
    observer: Observer | None = None  # the Kalman filter whose estimates the controller uses
    full_state: bool = False  # the controller reads the arm's true (Θ, Θ̇) (the separation's other half)

    @property
    def outer_ratio(self) -> int:
        return int(round(self.outer.period / self.inner.period))


@dataclass(frozen=True)
class _Layout:
    """Where each part of the loop's state X sits."""

    n: int
    d: int  # the arm's state size
    inner_delay: int
    outer_delay: int
    minphase: bool
    observer: bool = False

    @property
    def q_prev(self) -> int:  # θ_m(k−1)
        return self.d

    @property
    def e_prev(self) -> int:  # e(k−1)
        return self.d + 1

    @property
    def inner_line(self) -> slice:
        return slice(self.d + 2, self.d + 2 + self.inner_delay)

    @property
    def theta_mr(self) -> int:
        return self.d + 2 + self.inner_delay

    @property
    def outer_line(self) -> slice:
        s = self.theta_mr + 1
        return slice(s, s + self.outer_delay)

    @property
    def theta_prev(self) -> slice:
        s = self.theta_mr + 1 + self.outer_delay
        return slice(s, s + self.n)

    @property
    def pd(self) -> slice:
        s = self.theta_mr + 1 + self.outer_delay + self.n
        return slice(s, s + (2 if self.minphase else 0))

    @property
    def obs(self) -> slice:  # the Kalman filter's prediction x̂ of z
        return slice(self.pd.stop, self.pd.stop + (self.d if self.observer else 0))

    @property
    def size(self) -> int:
        return self.obs.stop

    def names(self) -> tuple[str, ...]:
        n = self.n
        out = ["θ_m", "ω_m", *(f"Θ_{j + 1}" for j in range(n)), *(f"Θ̇_{j + 1}" for j in range(n)), "θ_m(k−1)", "e(k−1)"]
        out += [f"inner line {j + 1}" for j in range(self.inner_delay)] + ["θ_mr"]
        out += [f"outer line {j + 1}" for j in range(self.outer_delay)] + [f"Θ_{j + 1}(p−1)" for j in range(n)]
        out += ["G_c e(p−1)", "G_c y(p−1)"] if self.minphase else []
        return tuple(out + ([f"x̂({s})" for s in out[: self.d]] if self.observer else []))


def _step(X, u, j: int, ctrl: _Feedback, lay: _Layout, Ad, bd, gain, m: float, brk: str | None):
    """One inner step of the linear loop on the columns of X (nx, c): (X⁺, y at the break point).

    ``j``: the step within the common period (the outer loop acts at j = 0); ``gain``: Λ the
    outer loop runs; ``m``: the tip mass it assumes (the minimum-phase loop's gain block);
    ``brk``: None (the loop closed; ``u`` ignored), a :data:`BREAK_POINTS` name or ``"command"``
    (the outer command before its delay line, at j = 0): there the loop takes ``u`` (c,) and
    returns what it would have taken in ``y``.
    """
    n, d = lay.n, lay.d
    il, outer = ctrl.inner, ctrl.outer
    Xn = X.copy()
    y = np.zeros(X.shape[1], dtype=X.dtype)
    th_m = X[0]
    obs = ctrl.observer
    if obs is not None:  # the filtered estimate ẑ = x̂ + L·C·(z − x̂) (the sensors' feedthrough cancels)
        xh = X[lay.obs]
        zc = xh + obs.L @ (obs.C @ (X[:d] - xh))
        Theta, Theta_dot = zc[2 : 2 + n], zc[2 + n : d]
    else:
        Theta, Theta_dot = X[2 : 2 + n], (X[2 + n : d] if ctrl.full_state else None)
    if j == 0:  # the tip controller at an outer sample, then its computation delay
        if isinstance(outer, MinimumPhaseLoop):  # (27) on the tip error, the gain block, (7)
            e_o = -Theta[n - 1]
            yo = outer.K * e_o - outer.K * outer.z0 * X[lay.pd.start] + outer.zp * X[lay.pd.start + 1]
            Xn[lay.pd.start], Xn[lay.pd.start + 1] = e_o, yo
            cmd = outer.eta_gain * m * yo + np.asarray(outer.theta_gains) @ Theta
        else:  # −Λ·x̂, the velocities by the difference (17) over T_o
            g = np.asarray(gain, dtype=float)
            vel = (Theta - X[lay.theta_prev]) / outer.period if Theta_dot is None else Theta_dot
            cmd = -(g[:n] @ Theta + g[n:] @ vel)
        if brk == "command":  # the tip controller's new command, before its delay line (the design's input)
            y, cmd = cmd, u
        Xn[lay.theta_prev] = Theta
        ol = lay.outer_line
        if lay.outer_delay:
            new_mr = X[ol.start]
            Xn[ol.start : ol.stop - 1] = X[ol.start + 1 : ol.stop]
            Xn[ol.stop - 1] = cmd
        else:
            new_mr = cmd
        if brk == "reference":
            y, new_mr = new_mr, u
        Xn[lay.theta_mr] = new_mr
    theta_mr = Xn[lay.theta_mr]
    # Fig. 3 and the linear part of (4): i_c = (ℋ·Θ + h_{n+1}·θ_m)/K
    c = il.compensation
    ic = (np.asarray(c.coupling) @ Theta + c.motor_coupling * th_m) / c.torque_constant
    e = theta_mr - (il.B[0] * th_m + il.B[1] * X[lay.q_prev])
    v = il.A[0] * e + il.A[1] * X[lay.e_prev]
    Xn[lay.q_prev], Xn[lay.e_prev] = th_m, e
    if il.compensation_delayed:
        v = v + ic
    if lay.inner_delay:
        s = lay.inner_line
        out = X[s.start]
        Xn[s.start : s.stop - 1] = X[s.start + 1 : s.stop]
        Xn[s.stop - 1] = v
        v = out
    i = v if il.compensation_delayed else v + ic
    i_ctrl = i  # what the controller commands (the filter's input), before a break at the current
    if brk == "current":
        y, i = i, u
    Xn[:d] = Ad @ X[:d] + np.outer(bd, i)
    if obs is not None:
        Xn[lay.obs] = obs.A @ zc + np.outer(obs.b, i_ctrl)
    return Xn, y


@dataclass(frozen=True, eq=False)
class _Steps:
    """The k_o inner-step maps of one common period, closed (A_j) and broken at a point
    (A_j + B_j·C_j is A_j closed: the break point's input B_j, output C_j)."""

    closed: tuple
    broken: dict  # break point → (A_j, B_j, C_j) per step


def _steps(ctrl, lay, Ad, bd, gain, m) -> _Steps:
    nx, ko = lay.size, ctrl.outer_ratio
    eye, zero, none = np.eye(nx), np.zeros(nx), np.zeros(nx)
    closed, broken = [], {b: [] for b in BREAK_POINTS}
    for j in range(ko):
        closed.append(_step(eye, none, j, ctrl, lay, Ad, bd, gain, m, None)[0])
        for b in BREAK_POINTS:
            Aj, Cj = _step(eye, zero, j, ctrl, lay, Ad, bd, gain, m, b)
            Bj, _ = _step(np.zeros((nx, 1)), np.ones(1), j, ctrl, lay, Ad, bd, gain, m, b)
            if b == "reference" and j:  # θ_mr is held between outer samples: no input, no output there
                Bj, Cj = np.zeros((nx, 1)), np.zeros(nx)
            broken[b].append((Aj, Bj[:, 0], Cj))
    return _Steps(tuple(closed), broken)


def _product(maps) -> np.ndarray:
    P = np.eye(maps[0].shape[0], dtype=np.result_type(*maps))
    for A in maps:
        P = A @ P
    return P


def equivalent_s(z: np.ndarray, period: float) -> np.ndarray:
    """s = ln(z)/T (principal branch) of z-plane poles: the continuous poles the samples match."""
    z = np.asarray(z, dtype=complex)
    with np.errstate(divide="ignore"):
        return np.log(z) / period


@dataclass(frozen=True, eq=False)
class SampledLoop:
    """The linear sampled loop of one controller on one arm.

    Attributes
    ----------
    period
        The common period T_o (s): the period map's.
    inner_period
        T_i, s.
    ratio
        k_o = T_o/T_i.
    states
        The names of X's components.
    matrix
        Φ, the period map X(p+1) = Φ·X(p).
    poles
        Φ's eigenvalues (z-plane, period T_o), by decreasing |z|.
    steps
        The inner-step maps (for the margins).
    payload, stiffness_scale
        The true arm's tip mass and EI factor.
    """

    period: float
    inner_period: float
    ratio: int
    states: tuple[str, ...]
    matrix: np.ndarray
    poles: np.ndarray
    steps: _Steps
    payload: float
    stiffness_scale: float

    @property
    def spectral_radius(self) -> float:
        """ρ = max |z|: the loop is stable when ρ < 1; a state decays as ρ^p over p periods."""
        return float(np.max(np.abs(self.poles))) if self.poles.size else 0.0

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    @property
    def equivalent_s_poles(self) -> np.ndarray:
        """ln z / T_o: rad/s (poles at z = 0 — pure delays — have none and are left out)."""
        z = self.poles[np.abs(self.poles) > 1e-12]
        return equivalent_s(z, self.period)

    @property
    def slowest_time_constant(self) -> float:
        """−T_o/ln ρ, s: how slowly the slowest mode decays (inf when ρ ≥ 1)."""
        r = self.spectral_radius
        return float(-self.period / np.log(r)) if 0 < r < 1 else (0.0 if r == 0 else float("inf"))

    def with_gain(self, k: complex, at: str) -> np.ndarray:
        """Φ(k): the period map with a scalar gain ``k`` at the break point ``at``."""
        return _product([A + k * np.outer(B, C) for A, B, C in self.steps.broken[at]])

    @property
    def masses(self) -> int:
        """n, the lumped masses (the arm's states, (θ_m, ω_m, Θ, Θ̇), come first in :attr:`states`)."""
        return sum(1 for s in self.states if s.startswith("Θ̇_"))

    def __repr__(self) -> str:
        return f"SampledLoop(period={self.period:g} s, {len(self.states)} states, |z|max={self.spectral_radius:.6g})"

    def system(self):
        """The closed loop as a python-control ``StateSpace`` at the period T_o (``dt = period``).

        States: :attr:`states` (X at an outer sample). Inputs, held over the period: ``theta_mr``
        (added to the motor reference the inner loop follows, from the outer sample on) and
        ``current`` (added to the current at every inner step). Outputs at the outer sample:
        ``tip`` (Θ_n), ``theta_m``, ``current`` (the current the loop applies at the sample),
        ``Theta_1 … Theta_n``. Its poles are :attr:`poles`; ``ct.step_response``, ``ct.bode``
        work on it (frequencies up to π/T_o).
        """
        import control as ct

        nx = self.matrix.shape[0]
        n = self.masses
        B = np.zeros((nx, 2))
        for col, at in enumerate(BREAK_POINTS):  # a disturbance d at the break point: u = y + d
            after = np.eye(nx)
            for A, Bj, Cj in reversed(self.steps.broken[at]):
                B[:, col] += after @ Bj
                after = after @ (A + np.outer(Bj, Cj))
        C = np.zeros((3 + n, nx))
        C[0, 1 + n] = 1.0
        C[1, 0] = 1.0
        C[2] = self.steps.broken["current"][0][2]
        C[3:, 2 : 2 + n] = np.eye(n)
        names = [s.replace("θ", "theta").replace("ω", "omega").replace("Θ̇", "dTheta").replace("Θ", "Theta") for s in self.states]
        return ct.ss(
            self.matrix, B, C, np.zeros((3 + n, 2)), self.period,
            inputs=["theta_mr", "current"], outputs=["tip", "theta_m", "current", *(f"Theta_{j + 1}" for j in range(n))],
            states=[f"x{i}_{s}" for i, s in enumerate(names)], name="sampled_loop",
        )  # fmt: skip

    def loop_transfer(self, at: str = "reference"):
        """The loop transfer L at the break point ``at`` as a python-control ``StateSpace`` (dt = T_o), signed
        for negative feedback (the closed loop is L/(1 + L)), so that ``ct.margin(loop.loop_transfer())``
        gives :func:`loop_margins`' gain and phase margins. ``reference`` only: the current break is
        periodic (k_o inputs and outputs over T_o), which a SISO margin cannot describe."""
        import control as ct

        if at != "reference":
            raise ValueError("the current break point is k_o-periodic: its lifted loop is MIMO (loop_margins handles it)")
        A, B, C, D = _lifted(self, at)
        return ct.ss(A, B, -C, -D, self.period, inputs=["u"], outputs=["y"], name="loop_transfer_theta_mr")

    def unstable_mode(self) -> dict | None:
        """The least stable mode when the loop is unstable (None if stable): its z, equivalent s,
        frequency (Hz), damping and the arm's states it lives in (each one's share of the eigenvector's energy, the
        velocities divided by |s| so that they weigh as the angles they move; the largest first, those above 5 %)."""
        if self.stable:
            return None
        w, V = np.linalg.eig(self.matrix)
        i = int(np.argmax(np.abs(w)))
        z = complex(w[i])
        s = complex(np.log(z) / self.period)
        d = 2 * self.masses + 2  # the arm's states come first
        v = np.abs(V[:d, i])
        velocity = np.array([name.startswith(("ω", "Θ̇")) for name in self.states[:d]])
        v = np.where(velocity, v / max(abs(s), 1e-12), v) ** 2  # a velocity in rad: the same units as the angles
        v = v / max(v.sum(), 1e-300)
        order = np.argsort(-v)
        return {
            "z": z,
            "s": s,
            "frequency_hz": abs(s.imag) / (2 * np.pi),
            "damping": -s.real / abs(s) if abs(s) > 0 else 0.0,
            "states": [(self.states[j], float(v[j])) for j in order[:4] if v[j] >= 0.05],
        }


def sampled_loop(
    spec,
    inner: InnerLoop,
    outer: OuterLQR | MinimumPhaseLoop,
    *,
    tip_mass: float | None = None,
    stiffness_scale: float = 1.0,
    gain=None,
    assumed_mass=None,
    observer: Observer | None = None,
    full_state: bool = False,
) -> SampledLoop:
    """The period map of the inner loop ``inner`` and the tip controller ``outer`` closed
    around the arm of ``spec``.

    Parameters
    ----------
    spec
        The flexible arm's :class:`~workbench.spec.schema.DesignSpec` (its arm and motor).
    inner, outer
        The controller's loops (a scenario's :class:`~workbench.control.arm_controller.ArmController`
        has both; :func:`~workbench.control.arm_controller.inner_loop` and
        :func:`~workbench.control.arm_controller.outer_controller` build the nominal ones).
    tip_mass, stiffness_scale
        The true arm (default: the file's tip mass, EI as given).
    gain
        Λ the outer loop runs (default: the controller's nominal Λ; an adaptive run's
        retuned one after the estimate).
    assumed_mass
        The tip mass the controller assumes (the minimum-phase gain block m̂_n of Fig. 4;
        default: the nominal one).
    observer
        The Kalman filter (:class:`~workbench.control.observer.Observer`) whose estimates of Θ, Θ̇ the
        controller uses (the design's ``result.observer``): its prediction x̂ joins X. None: Θ is
        measured, its velocities by (17).
    full_state
        Without an observer: the controller reads the arm's true Θ and Θ̇ (no difference (17)) — the
        loop whose poles an observer-based controller keeps, its filter's poles beside them.

    Returns
    -------
    SampledLoop
    """
    n = spec.arm.n
    ctrl = _Feedback(inner, outer, observer, full_state and observer is None)
    lay = _Layout(
        n, 2 + 2 * n, ctrl.inner.delay, ctrl.outer.delay, isinstance(ctrl.outer, MinimumPhaseLoop), observer is not None
    )
    Ad, bd = sampled_arm(spec, tip_mass, stiffness_scale)
    g = np.asarray(ctrl.outer.gain if gain is None else gain, dtype=float) if not lay.minphase else np.zeros(2 * n)
    m = float(ctrl.outer.tip_mass if assumed_mass is None else assumed_mass)
    steps = _steps(ctrl, lay, Ad, bd, g, m)
    Phi = _product(steps.closed)
    z = np.linalg.eigvals(Phi)
    z = z[np.argsort(-np.abs(z), kind="stable")]
    return SampledLoop(
        period=ctrl.outer_ratio * ctrl.inner.period,
        inner_period=ctrl.inner.period,
        ratio=ctrl.outer_ratio,
        states=lay.names(),
        matrix=Phi,
        poles=z,
        steps=steps,
        payload=float(spec.arm.masses[-1] if tip_mass is None else tip_mass),
        stiffness_scale=float(stiffness_scale),
    )


@dataclass(frozen=True, eq=False)
class OuterDesignModel:
    """The loop the tip controller sees, over one outer period, open at its command (the input
    of :mod:`workbench.synthesis.sampled_lqr`): X(p+1) = F·X(p) + G·u(p), with u the command the
    controller computes at sample p (it reaches θ_mr after the outer delay line), and the state
    before inner step j of the period X_j = M_j·X(p) + N_j·u(p).

    The controller's law is u = −Λ·S·X: S reads x̂ = (Θ, (Θ − Θ(p−1))/T_o), the positions and
    their backward differences (17). ``Px`` reads the arm's true x = (Θ, Θ̇) (the LQR's state of
    (13)); ``E`` maps an arm state z = (θ_m, ω_m, Θ, Θ̇) into X at rest (θ_m(k−1) = θ_m,
    Θ(p−1) = Θ, the controller's lines empty). State order: :attr:`states`.
    """

    period: float
    inner_period: float
    states: tuple[str, ...]
    F: np.ndarray
    G: np.ndarray
    S: np.ndarray
    M: np.ndarray
    N: np.ndarray
    Px: np.ndarray
    E: np.ndarray

    def closed(self, gain) -> np.ndarray:
        """Φ(Λ) = F − G·Λ·S: the period map with the tip loop closed by Λ."""
        return self.F - np.outer(self.G, np.asarray(gain, dtype=float) @ self.S)


def outer_design_model(
    spec, inner: InnerLoop, period: float, delay: int, tip_mass: float | None = None, velocity: str = "difference"
) -> OuterDesignModel:
    """The :class:`OuterDesignModel` of the arm of ``spec`` (its tip mass, or ``tip_mass``) under the
    inner loop ``inner``, the tip controller sampling every ``period`` with ``delay`` periods of
    computation delay: built from :func:`_step` (the analysis's and the engine's order), so the
    loop it designs for is the loop :func:`sampled_loop` analyses.

    ``velocity``: ``"difference"`` (Θ measured, its velocities by (17): S reads them) or ``"state"``
    (S reads the arm's Θ̇: the loop of a controller on a Kalman filter's estimates, whose filter's
    poles join the design's by the separation principle; the coupling compensation reads the true Θ)."""
    n = spec.arm.n
    m = float(spec.arm.masses[-1] if tip_mass is None else tip_mass)
    outer = OuterLQR(period=period, delay=delay, gain=(0.0,) * (2 * n), tip_mass=m)
    ctrl = _Feedback(inner, outer, None, velocity == "state")
    lay = _Layout(n, 2 + 2 * n, inner.delay, delay, False)
    Ad, bd = sampled_arm(spec, tip_mass)
    nx, ko, g0 = lay.size, ctrl.outer_ratio, np.zeros(2 * n)
    eye = np.eye(nx)
    M, N = [eye], [np.zeros(nx)]
    A0, _ = _step(eye, np.zeros(nx), 0, ctrl, lay, Ad, bd, g0, m, "command")
    B0, _ = _step(np.zeros((nx, 1)), np.ones(1), 0, ctrl, lay, Ad, bd, g0, m, "command")
    X, u = A0, B0[:, 0]
    for j in range(1, ko):
        M.append(X)
        N.append(u)
        X = _step(X, None, j, ctrl, lay, Ad, bd, g0, m, None)[0]
        u = _step(u[:, None], None, j, ctrl, lay, Ad, bd, g0, m, None)[0][:, 0]
    th = np.arange(2, 2 + n)
    S = np.zeros((2 * n, nx))
    S[np.arange(n), th] = 1.0
    if velocity == "state":
        S[n + np.arange(n), 2 + n + np.arange(n)] = 1.0
    else:
        S[n + np.arange(n), th] = 1.0 / period
        S[n + np.arange(n), np.arange(lay.theta_prev.start, lay.theta_prev.stop)] = -1.0 / period
    Px = np.zeros((2 * n, nx))
    Px[np.arange(2 * n), 2 + np.arange(2 * n)] = 1.0
    E = np.zeros((nx, lay.d))
    E[np.arange(lay.d), np.arange(lay.d)] = 1.0
    E[lay.q_prev, 0] = 1.0
    E[np.arange(lay.theta_prev.start, lay.theta_prev.stop), th] = 1.0
    return OuterDesignModel(
        period=ko * inner.period, inner_period=inner.period, states=lay.names(), F=X, G=u, S=S,
        M=np.array(M), N=np.array(N), Px=Px, E=E,
    )  # fmt: skip


def _lifted(loop: SampledLoop, at: str):
    """The loop broken at ``at``, lifted over T_o: (A_L, B_L, C_L, D_L) with k_o inputs and
    outputs (the reference break: one, at the outer sample)."""
    steps = loop.steps.broken[at]
    ko = len(steps)
    nx = steps[0][0].shape[0]
    A_L = np.eye(nx)
    B_L = np.zeros((nx, ko))
    C_L = np.zeros((ko, nx))
    D_L = np.zeros((ko, ko))
    for j, (A, B, C) in enumerate(steps):
        # y_j = C·(state before step j); the state before step j is A_L·X + B_L·u (steps < j)
        C_L[j] = C @ A_L
        D_L[j] = C @ B_L
        B_L = A @ B_L
        B_L[:, j] += B
        A_L = A @ A_L
    if at == "reference":
        return A_L, B_L[:, :1], C_L[:1], D_L[:1, :1]
    return A_L, B_L, C_L, D_L
