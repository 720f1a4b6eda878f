"""Rigid 3-DOF manipulator of Hwang 1985 (Table 1): kinematics and dynamics (1)/(48).

Kinematics: standard Denavit–Hartenberg, T_i = Rz(θ_i)·Tz(s_i)·Tx(a_i)·Rx(α_i),
with Table 1's angle offsets (θ_1 + π, θ_2 + π, θ_3 + π/2). Each link carries its
mass m_i at the centre (x̄_i, ȳ_i, z̄_i) of its own frame and radii of gyration
k_i11, k_i22, k_i33 about the axes of that frame through its origin (that is what
(48) uses: I_33 = m_3·k_322² is link 3 about the joint-3 axis y_3 = z_2 through the
frame origin, and I_22 holds m_2·[l_2(l_2 + 2x̄_2) + k²], the parallel-axis shift
from the frame origin to joint 2).

Dynamics by Lagrange, derived symbolically with casadi:
T = Σ ½·m_i·|v_ci|² + ½·ω_iᵀ·R_i·I_ci·R_iᵀ·ω_i, V = Σ m_i·g·z_ci, and (1)
I(q)q̈ = −c(q, q̇) + g(q) + T with c = İq̇ − ∂T/∂q and g = −∂V/∂q.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "inverse_kinematics",
    "ManipulatorParams",
    "HWANG_TABLE_1",
    "ArmExpressions",
    "manipulator_expressions",
    "inverse_dynamics",
    "manipulator_functions",
    "dynamics_48",
]


@dataclass(frozen=True, eq=False)
class ManipulatorParams:
    """Table 1 in SI units (m, kg)."""

    a: np.ndarray
    s: np.ndarray
    alpha: np.ndarray
    offset: np.ndarray
    masses: np.ndarray
    com: np.ndarray  # (3 links, 3): x̄, ȳ, z̄ in the link's frame
    gyration: np.ndarray  # (3 links, 3): k_i11, k_i22, k_i33
    gravity: float = 9.81
    hand: np.ndarray | None = None  # the hand point in frame 3 (Fig. 2 is missing: the design file states it)


#: Table 1 of Hwang 1985, cm converted to m.
HWANG_TABLE_1 = ManipulatorParams(
    a=np.array([0.0, 0.30, 0.0]),
    s=np.array([0.40, 0.0, 0.0]),
    alpha=np.array([np.pi / 2, 0.0, np.pi / 2]),
    offset=np.array([np.pi, np.pi, np.pi / 2]),
    masses=np.array([16.7, 4.86, 3.12]),
    com=np.array([[0.0, -0.20, 0.0], [-0.5187, 0.0, 0.0], [0.0, 0.0, 0.108]]),
    gyration=np.array([[0.21, 0.10, 0.21], [0.061, 0.536, 0.536], [0.178, 0.178, 0.036]]),
)


def _dh(ca, theta, s, a, alpha):
    ct, st = ca.cos(theta), ca.sin(theta)
    cal, sal = np.cos(alpha), np.sin(alpha)
    return ca.vertcat(
        ca.horzcat(ct, -st * cal, st * sal, a * ct),
        ca.horzcat(st, ct * cal, -ct * sal, a * st),
        ca.horzcat(0, sal, cal, s),
        ca.horzcat(0, 0, 0, 1),
    )


@dataclass(frozen=True)
class ArmExpressions:
    """casadi SX expressions of the arm in the symbols ``q``, ``dq`` and ``load`` (kg at the hand)."""

    q: object
    dq: object
    load: object
    I: object  # inertia matrix I(q) of (1)
    c: object  # Coriolis and centrifugal c(q, q̇) of (1)
    g: object  # gravity force g(q) of (1), on the right-hand side
    energy: object
    r: object | None  # the hand point r = f(q) of (2), when the hand is known
    origins: object  # 3×3: the origins of frames 1, 2, 3 (columns)


def manipulator_expressions(p: ManipulatorParams = HWANG_TABLE_1, hand: np.ndarray | None = None) -> ArmExpressions:
    """Lagrange's equations of Table 1's arm, symbolically (casadi SX).

    T = Σ ½·m_i·|v_ci|² + ½·ω_iᵀ·R_i·I_ci·R_iᵀ·ω_i (+ ½·m_L·|v_h|²), V = Σ m_i·g·z_ci
    (+ m_L·g·z_h), and I(q)q̈ = −c(q, q̇) + g(q) + T of (1) with I = ∂²T/∂q̇²,
    c = İq̇ − ∂T/∂q and g = −∂V/∂q. The point load m_L sits at the hand point
    (``hand``, or ``p.hand``, in frame 3); without a hand point it is ignored.
    """
    import casadi as ca

    if hand is None:
        hand = p.hand
    q = ca.SX.sym("q", 3)
    dq = ca.SX.sym("dq", 3)
    mL = ca.SX.sym("load")
    T = ca.SX.eye(4)
    z_axes = [ca.DM([0, 0, 1])]
    kin = 0
    pot = 0
    origins = []
    for i in range(3):
        T = T @ _dh(ca, q[i] + p.offset[i], p.s[i], p.a[i], p.alpha[i])
        origins.append(T[:3, 3])
        R = T[:3, :3]
        pc = T[:3, 3] + R @ ca.DM(p.com[i])
        vc = ca.jacobian(pc, q) @ dq
        w = sum((z_axes[j] * dq[j] for j in range(i + 1)), ca.SX.zeros(3))
        z_axes.append(R[:, 2])
        m = p.masses[i]
        c = p.com[i]
        I_c = np.diag(m * p.gyration[i] ** 2) - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))  # parallel axis to the centre
        kin += 0.5 * m * ca.dot(vc, vc) + 0.5 * ca.dot(w, R @ ca.DM(I_c) @ R.T @ w)
        pot += m * p.gravity * pc[2]
    r = None
    if hand is not None:
        r = T[:3, 3] + T[:3, :3] @ ca.DM(np.asarray(hand, dtype=float))
        vh = ca.jacobian(r, q) @ dq
        kin += 0.5 * mL * ca.dot(vh, vh)  # a point mass: no inertia about its own centre
        pot += mL * p.gravity * r[2]
    Iq = ca.hessian(kin, dq)[0]
    cq = ca.jacobian(Iq @ dq, q) @ dq - ca.gradient(kin, q)
    return ArmExpressions(
        q=q, dq=dq, load=mL, I=Iq, c=cq, g=-ca.gradient(pot, q), energy=kin + pot, r=r, origins=ca.horzcat(*origins)
    )


def inverse_dynamics(p: ManipulatorParams = HWANG_TABLE_1, hand: np.ndarray | None = None):
    """τ(q, q̇, q̈, m_L) by the recursive Newton–Euler equations (casadi SX), gravity included.

    (1) reads I(q)q̈ + c(q, q̇) − g(q) = τ: this computes the left-hand side link by
    link (velocities and accelerations outwards, forces and moments about each joint
    inwards), with the point load m_L at the hand. It is an independent derivation of
    the same dynamics as :func:`manipulator_expressions` (tests compare them) and much
    more compact, so the simulation uses it.
    """
    import casadi as ca

    if hand is None:
        hand = p.hand
    q, dq, ddq = ca.SX.sym("q", 3), ca.SX.sym("dq", 3), ca.SX.sym("ddq", 3)
    mL = ca.SX.sym("load")
    T = ca.SX.eye(4)
    z_prev = ca.DM([0, 0, 1])
    p_prev = ca.DM.zeros(3)
    w = ca.SX.zeros(3)
    al = ca.SX.zeros(3)
    acc = ca.DM([0, 0, p.gravity])  # the base accelerates upwards at g: gravity on every body
    links = []
    for i in range(3):
        T = T @ _dh(ca, q[i] + p.offset[i], p.s[i], p.a[i], p.alpha[i])
        R, o = T[:3, :3], T[:3, 3]
        al = al + z_prev * ddq[i] + ca.cross(w, z_prev * dq[i])
        w = w + z_prev * dq[i]
        m = p.masses[i]
        c = p.com[i]
        I_c = np.diag(m * p.gyration[i] ** 2) - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        pc = o + R @ ca.DM(c)

        def point_acc(x, a0=acc, o0=p_prev, w=w, al=al):
            d = x - o0
            return a0 + ca.cross(al, d) + ca.cross(w, ca.cross(w, d))

        links.append((z_prev, p_prev, m, pc, point_acc(pc), R @ ca.DM(I_c) @ R.T, w, al))
        acc = point_acc(o)
        z_prev, p_prev = R[:, 2], o
    extra_f = ca.SX.zeros(3)
    extra_n = ca.SX.zeros(3)  # about the joint-3 axis point
    if hand is not None:
        rh = T[:3, 3] + T[:3, :3] @ ca.DM(np.asarray(hand, dtype=float))
        _, o2, *_ = links[2]
        w3, al3 = links[2][6], links[2][7]
        d = rh - o2
        ah = links[2][4] - ca.cross(al3, links[2][3] - o2) - ca.cross(w3, ca.cross(w3, links[2][3] - o2))
        ah = ah + ca.cross(al3, d) + ca.cross(w3, ca.cross(w3, d))  # acceleration of the hand point
        extra_f = mL * ah
        extra_n = ca.cross(d, extra_f)
    tau = []
    f_out, n_out, o_out = extra_f, extra_n, links[2][1]
    for i in (2, 1, 0):
        z, o, m, pc, ac, Iw, w, al = links[i]
        f = m * ac + f_out
        n = n_out + ca.cross(o_out - o, f_out) + ca.cross(pc - o, m * ac) + Iw @ al + ca.cross(w, Iw @ w)
        tau.append(ca.dot(z, n))
        f_out, n_out, o_out = f, n, o
    return q, dq, ddq, mL, ca.vertcat(*reversed(tau))


def manipulator_functions(p: ManipulatorParams = HWANG_TABLE_1, hand: np.ndarray | None = None, load: bool = False) -> dict:
    """casadi Functions of the arm (1), (2), (4).

    Always ``I(q)``, ``c(q, dq)``, ``g(q)``, ``energy(q, dq)``; with a hand point
    (``hand``, or ``p.hand``, in frame 3) also ``r(q)`` (2), ``J(q)`` and
    ``Jdot_dq(q, dq)`` = (dJ/dt)·q̇ (4), ``rJ(q)`` (r and J) and ``rJ_many`` (a :class:`BufferedRJ`). With ``load``, I, c, g and energy take
    one more argument last: the mass (kg) of a point load at the hand.

    ``Jdot_dq_numeric`` is ``Jdot_dq`` as casadi's generated C (:func:`workbench.native.compiled_function`:
    the same numbers, for numbers only: it cannot enter an expression), as ``rJ_many`` evaluates ``rJ``.
    """
    import casadi as ca

    from workbench.native import compiled_function

    e = manipulator_expressions(p, hand)
    if load and e.r is None:
        raise ValueError("a load at the hand needs the hand point")
    q, dq = e.q, e.dq
    if not load:  # the free arm: the load symbol set to zero
        I, c, g, en = (ca.substitute(x, e.load, 0) for x in (e.I, e.c, e.g, e.energy))
    else:
        I, c, g, en = e.I, e.c, e.g, e.energy
    extra = [e.load] if load else []
    out = {
        "I": ca.Function("I", [q, *extra], [I]),
        "c": ca.Function("c", [q, dq, *extra], [c]),
        "g": ca.Function("g", [q, *extra], [g]),
        "energy": ca.Function("energy", [q, dq, *extra], [en]),
        "origins": ca.Function("origins", [q], [e.origins]),
    }
    if e.r is not None:
        J = ca.jacobian(e.r, q)
        out["r"] = ca.Function("r", [q], [e.r])
        out["J"] = ca.Function("J", [q], [J])
        out["Jdot_dq"] = ca.Function("Jdot_dq", [q, dq], [ca.jacobian(J @ dq, q) @ dq])
        out["rJ"] = ca.Function("rJ", [q], [e.r, J])
        out["rJ_many"] = BufferedRJ(out["rJ"])  # the same, for M joint vectors without conversions
        out["Jdot_dq_numeric"] = compiled_function(out["Jdot_dq"], "jdot")
    return out


def dynamics_48(q: np.ndarray, dq: np.ndarray, p: ManipulatorParams = HWANG_TABLE_1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """I, c, g of (48) as printed, with two readings (docs/papers.md): c_1's first product is
    θ̇_1θ̇_2 (printed θ̇_2θ̇_2), and k_i jj subscripts as k_{i,jj} (k_222 ≡ k_233 here)."""
    t1, t2, t3 = q
    d1, d2, d3 = dq
    m1, m2, m3 = p.masses
    l2 = p.a[1]
    x2 = p.com[1, 0]
    z3 = p.com[2, 2]
    k122 = p.gyration[0, 1]
    k211, k222 = p.gyration[1, 0], p.gyration[1, 1]
    k311, k322, k333 = p.gyration[2]
    A2 = l2 * (l2 + 2 * x2) + k222**2
    c2, s2 = np.cos(t2), np.sin(t2)
    c23, s23 = np.cos(t2 + t3), np.sin(t2 + t3)
    I = np.zeros((3, 3))
    I[0, 0] = (
        m1 * k122**2
        + m2 * (A2 * c2**2 + k211**2 * s2**2)
        + m3 * (l2**2 * c2**2 + 2 * l2 * z3 * c2 * c23 + k311**2 * c23**2 + k333**2 * s23**2)
    )
    I[1, 1] = m2 * A2 + m3 * (l2**2 + 2 * l2 * z3 * np.cos(t3) + k322**2)
    I[1, 2] = I[2, 1] = m3 * (l2 * z3 * np.cos(t3) + k322**2)
    I[2, 2] = m3 * k322**2
    c = np.zeros(3)
    c[0] = (
        -m2 * (A2 - k211**2) * np.sin(2 * t2)
        + m3 * (-(l2**2) * np.sin(2 * t2) - 2 * l2 * z3 * np.sin(2 * t2 + t3) + (k333**2 - k311**2) * np.sin(2 * (t2 + t3)))
    ) * d1 * d2 - 2 * m3 * (l2 * z3 * c2 + (k311**2 - k333**2) * c23) * s23 * d1 * d3
    c[1] = (
        (
            m2 * (l2 * (l2 + 2 * x2) - k211**2 + k222**2) * s2 * c2
            + m3 * (l2**2 * s2 * c2 + l2 * z3 * np.sin(2 * t2 + t3) + (k311**2 - k333**2) * s23 * c23)
        )
        * d1**2
        - m3 * l2 * z3 * np.sin(t3) * d3**2
        - 2 * m3 * l2 * z3 * np.sin(t3) * d2 * d3
    )
    c[2] = m3 * (l2 * z3 * c2 + (k311**2 - k333**2) * c23) * s23 * d1**2 + m3 * l2 * z3 * np.sin(t3) * d2**2
    g = p.gravity * np.array([0.0, m2 * (l2 + x2) * c2 + m3 * (l2 * c2 + z3 * c23), m3 * z3 * c23])
    return I, c, g


def _rJ(F, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """r(q) (M, 3) and J(q) (M, 3, 3) for M joint vectors at once."""
    m = qs.shape[0]
    many = F.get("rJ_many")
    if many is not None and many.available:
        return many(qs)
    r, J = (np.asarray(x) for x in F["rJ"].map(m)(qs.T))
    return r.T, J.reshape(3, m, 3).transpose(1, 0, 2)  # casadi stacks the M Jacobians side by side


def rJ_one(F, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """r(q) (3,) and J(q) (3, 3) for one joint vector: :func:`_rJ` of one."""
    r, J = _rJ(F, np.asarray(q, dtype=float).reshape(1, 3))
    return r[0], J[0]


class BufferedRJ:
    """``rJ`` of M joint vectors called through casadi's ``Function.buffer`` (casadi ≥ 3.8): numpy arrays
    read and written in place, the same evaluation as a call with its conversions, which cost more than
    the kinematics (a joint path's Newton steps: 0.27 of a design's 0.63 s). J is densified, so its
    structural zero is written too. The buffers are made on first use, one set per M.
    ``available`` is False where casadi has no buffer (then :func:`_rJ` calls the function)."""

    def __init__(self, rj) -> None:
        import casadi as ca

        from workbench.native import compiled_function

        q = ca.SX.sym("q", 3)
        r, J = rj(q)
        # casadi's C of the kinematics: a joint path's 9,001 samples in 1.7 ms against 10.6 in its virtual machine
        self._dense = compiled_function(ca.Function("rJ_dense", [q], [r, ca.densify(J)]), "rj")
        self._by_m: dict[int, tuple] = {}

    @property
    def available(self) -> bool:
        return hasattr(self._dense, "buffer")

    def __call__(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = qs.shape[0]
        if m not in self._by_m:
            fn = self._dense if m == 1 else self._dense.map(m)
            buf, run = fn.buffer()
            q_in, r_out, J_out = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3, 3))
            buf.set_arg(0, memoryview(q_in.reshape(-1)))  # column-major (3, m) is C order (m, 3)
            buf.set_res(0, memoryview(r_out.reshape(-1)))
            buf.set_res(1, memoryview(J_out.reshape(-1)))  # (3, 3m) column-major: J_out[member, j, i] = J_ij
            self._by_m[m] = (fn, buf, run, q_in, r_out, J_out)
        _, _, run, q_in, r_out, J_out = self._by_m[m]
        q_in[...] = qs
        run()
        return r_out.copy(), J_out.transpose(0, 2, 1).copy()


def inverse_kinematics(F, targets: np.ndarray, q0: np.ndarray, iters: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Damped Gauss-Newton for M targets at once: q and the remaining distance |r(q) − target|.

    Where a target is out of reach the iteration settles at a nearest reachable point
    (a local minimum of the distance), so the distance says how far out it is.
    """
    q = np.array(q0, dtype=float)
    mu = np.full(q.shape[0], 1e-9)
    r, J = _rJ(F, q)
    err = targets - r
    for _ in range(iters):
        JtJ = J.transpose(0, 2, 1) @ J + mu[:, None, None] * np.eye(3)
        step = np.linalg.solve(JtJ, (J.transpose(0, 2, 1) @ err[..., None]))[..., 0]
        step *= np.minimum(1.0, 0.5 / np.maximum(np.linalg.norm(step, axis=1), 1e-300))[:, None]
        rn, Jn = _rJ(F, q + step)
        en = targets - rn
        better = np.linalg.norm(en, axis=1) < np.linalg.norm(err, axis=1)
        q[better] += step[better]
        err[better], J[better] = en[better], Jn[better]
        mu = np.where(better, mu * 0.1, mu * 10)
        if np.all((np.linalg.norm(err, axis=1) < 1e-13) | (mu > 1e6)):
            break
    return q, np.linalg.norm(err, axis=1)
