"""The controller (19) of Hwang 1985 as casadi expressions: the trajectory coordinates in the path's
moving frame, the reference model (21)/(40) and its error v (25), the gains of each adaptation law
— fixed (32), simplified (47), full (38) with I_e (18) and A_p (17) —, the torques (11).

The engine (:mod:`workbench.sim.manipulator`) closes these expressions around the arm; ``workbench
export`` writes them as C. The path enters as samples per period (:data:`REF_LAYOUT`), the same for
every shape (:mod:`workbench.paths`):

* trajectory coordinates δr_s = J_s(r − r_d), δṙ_s = d(δr_s)/dt = J_s(ṙ − ṙ_d) + J̇_s(r − r_d)
  (so that d/dt δr_s = δṙ_s, as (13) needs);
* the error from the reference model (21)/(22): e = δz − δz_M, v = P_21·e_1 + P_22·e_2 (25), (43);
* gains: ``fixed`` K_p = A_1, K_v = A_2, k = 0 (the baseline of (32)); ``simplified`` (47);
  ``full`` (38) with I_e of (18) from the nominal model at the measured q and A_p1, A_p2 of (17)
  along the desired motion;
* F_s = −(J_sJ)^{-T}·g(q) − K_v·δṙ_s − K_p·δr_s + k (19), T = (J_sJ)ᵀ·F_s (11), i.e.
  T = −g(q) + (J_sJ)ᵀ(−K_v·δṙ_s − K_p·δr_s + k): the gravity term the text prints as (J_sJ)^{-1}
  must be (J_sJ)^{-T} to cancel g (docs/papers.md);
* the integrals of (38)/(47) advance by h·(v·δr_sᵀ, v·δṙ_sᵀ, v) (forward Euler).

The controller works in its own length unit u (``m``, ``cm``, ``mm``; docs/papers.md: the adaptive
parts of (47) scale by u⁻²): δr_s, δṙ_s, v are expressed in u and F_s comes out in kg·u/s², converted
back to newtons. The fixed parts A_1, A_2 and k do not depend on u.
"""

from __future__ import annotations

import numpy as np

from workbench.control.registries import ADAPTATION_LAWS, FIXED_GAINS, LAWS, LENGTH_UNITS, AdaptationLaw, law_flags  # noqa: F401

__all__ = [
    "ADAPTATION_LAWS", "AdaptationLaw", "FIXED_GAINS", "LAWS", "LENGTH_UNITS", "REF_LAYOUT", "NREF", "law_parts", "law_functions",
    "ap_along_path", "controller_references", "law_flags",
]  # fmt: skip


#: What the controller reads per period (row of the reference table): t, r_d (3), ṙ_d (3), J_s (9),
#: J̇_s (9) row-major — the path's samples (workbench.paths), the same for every shape — and
#: A_p1 (9), A_p2 (9) of (17) (zeros unless the full law (38) runs).
REF_LAYOUT = (("t", 1), ("r_d", 3), ("dr_d", 3), ("J_s", 9), ("dJ_s", 9), ("A_p1", 9), ("A_p2", 9))
NREF = sum(n for _, n in REF_LAYOUT)


def _ref_parts(ca, ref):
    """The reference row's pieces as casadi expressions: t, r_d, ṙ_d, J_s, J̇_s, A_p1, A_p2."""
    out, i = [], 0
    for _name, n in REF_LAYOUT:
        x = ref[i : i + n]
        out.append(ca.reshape(x, 3, 3).T if n == 9 else x)
        i += n
    return out


def _trajectory_state(ca, arm, q, dq, rd, drd, Js, dJs):
    """δr_s = J_s(r − r_d), δṙ_s = J_s(ṙ − ṙ_d) + J̇_s(r − r_d) (SI) and the pieces the controller reuses."""
    r = arm.r
    J = ca.jacobian(r, arm.q)
    sub = lambda x: ca.substitute([x], [arm.q, arm.dq], [q, dq])[0]  # noqa: E731
    r_q, J_q = sub(r), sub(J)
    dr_s = Js @ (r_q - rd)
    ddr_s = Js @ (J_q @ dq - drd) + dJs @ (r_q - rd)
    return dr_s, ddr_s, Js, J_q, r_q, rd


def law_parts(design, h: float, torque_limit) -> dict:
    """The controller (19) of one period as casadi SX expressions of its inputs (see module doc):
    the symbols ``x, a, zm, ref, par`` and ``T`` (after the limit), ``a_next``, ``zm_next``, ``log``
    (what the engine records), ``z0`` (δr_s, δṙ_s in SI: the model's start) and ``m`` (the true load
    at the hand now, for the plant)."""
    import casadi as ca

    arm = design.expressions
    ad = design.spec.adaptation
    rm = design.reference_model
    k = 3
    x = ca.SX.sym("x", 6)
    a = ca.SX.sym("a", 21)
    zm = ca.SX.sym("zm", 6)
    ref = ca.SX.sym("ref", NREF)  # REF_LAYOUT
    par = ca.SX.sym("par", 6)  # load (kg), unit u (m), adapt flag, full-law flag, load known to g (0/1), load time
    q, dq = x[:3], x[3:]
    t_ref, rd_, drd_, Js_, dJs_, Ap1, Ap2 = _ref_parts(ca, ref)
    load, u, adapt, full, known = par[0], par[1], par[2], par[3], par[4]
    load_on = t_ref >= par[5]

    dr_s, ddr_s, Js, J, r_q, rd = _trajectory_state(ca, arm, q, dq, rd_, drd_, Js_, dJs_)
    d1, d2 = dr_s / u, ddr_s / u
    e1, e2 = d1 - zm[:3], d2 - zm[3:]
    P = rm.P
    v = ca.DM(P[k:, :k]) @ e1 + ca.DM(P[k:, k:]) @ e2
    Ip = ca.reshape(a[:9], 3, 3).T
    Iv = ca.reshape(a[9:18], 3, 3).T
    Ik = a[18:21]
    Gp, Gi = ad.G_p, ad.G_i  # G_jp = G_p·I_k, G_ji = G_i·I_k, G_p/G_i = 2/100 by (51)
    A1, A2 = ca.DM(np.diag(rm.lam1)), ca.DM(np.diag(rm.lam2))
    Kp_ad = ad.gamma_p * (Gp * (v @ d1.T) + Gi * Ip)  # (47); (38) multiplies by I_e⁻¹ below
    Kv_ad = ad.gamma_v * (Gp * (v @ d2.T) + Gi * Iv)
    k_ad = -ad.gamma_k * (Gp * v + Gi * Ik)
    rq, rdq, rddq, rload, tau = design.rnea  # I(q)q̈ + c − g = τ by Newton–Euler (compact)
    I_expr = ca.jacobian(tau, rddq)
    bias = ca.substitute(tau, rddq, ca.DM.zeros(3))  # c − g
    I_nom = ca.substitute([I_expr], [rq, rload], [q, 0])[0]
    g_nom = -ca.substitute([bias], [rq, rdq, rload], [q, ca.DM.zeros(3), known * load * load_on])[0]
    JsJ = Js @ J
    Ie = JsJ @ ca.solve(I_nom, JsJ.T)  # (18)
    Kp_full = ca.solve(Ie, Kp_ad + Ap1 + A1)  # (38)
    Kv_full = ca.solve(Ie, Kv_ad + Ap2 + A2)
    k_full = ca.solve(Ie, k_ad)
    Kp = (1 - adapt) * A1 + adapt * ((1 - full) * (A1 + Kp_ad) + full * Kp_full)  # (32) / (47) / (38)
    Kv = (1 - adapt) * A2 + adapt * ((1 - full) * (A2 + Kv_ad) + full * Kv_full)
    kk = adapt * ((1 - full) * k_ad + full * k_full)
    F = u * (-Kv @ d2 - Kp @ d1 + kk)  # (19) without the gravity term, in N
    T = -g_nom + JsJ.T @ F  # (11) with (19)
    if torque_limit is not None:
        lim = ca.DM(np.asarray(torque_limit, dtype=float))
        T = ca.fmin(ca.fmax(T, -lim), lim)

    m = load * load_on
    a_next = a + adapt * h * ca.vertcat(ca.reshape((v @ d1.T).T, 9, 1), ca.reshape((v @ d2.T).T, 9, 1), v)
    from scipy import linalg

    Phi = linalg.expm(rm.A_M * h)
    zm_next = ca.DM(Phi) @ zm
    log = ca.vertcat(dr_s, ca.norm_2(r_q - rd), T, v, u * kk, ca.diag(Kp), ca.diag(Kv), r_q, q, dq)
    return {
        "x": x, "a": a, "zm": zm, "ref": ref, "par": par, "T": T, "a_next": a_next, "zm_next": zm_next,
        "log": log, "z0": ca.vertcat(dr_s, ddr_s), "m": m,
    }  # fmt: skip


def law_functions(design):
    """``law(x, a, zm, ref, par) → (T, a⁺, zm⁺)`` (the torques after the limit, the integrals of
    (38)/(47) and the reference model after one period) and ``init(x, ref)`` (δr_s, δṙ_s: the model's
    start, SI), as casadi Functions of the engine's own expressions. ``workbench export`` writes them as C."""
    import casadi as ca

    c = design.spec.controller
    L = law_parts(design, c.period, c.torque_limit)
    x, a, zm, ref, par = (L[k] for k in ("x", "a", "zm", "ref", "par"))
    law = ca.Function(
        "law",
        [x, a, zm, ref, par],
        [L["T"], L["a_next"], L["zm_next"]],
        ["x", "a", "zm", "ref", "par"],
        ["T", "a_next", "zm_next"],
    )
    return law, ca.Function("init", [x, ref], [L["z0"]])


def ap_along_path(design, path, ref) -> np.ndarray:
    """A_p1, A_p2 of (17) along the desired motion, (samples, 18) row-major.

    The linearisation of the trajectory-coordinate dynamics about the desired motion,
    with the controller's gravity term −(J_sJ)^{-T}g(q) applied (so g cancels):
    δż = [δṙ_s; δr̈_s] as a function of (q, q̇), A = ∂δż/∂x·(∂δz/∂x)^{-1}, x = (q, q̇).
    Its upper blocks are [0, I] by construction; the lower ones are A_p1, A_p2. The path enters
    through its samples: d/dt of r_d, ṙ_d, J_s, J̇_s are ṙ_d, r̈_d, J̇_s, J̈_s (any shape).

    Evaluated at every sample by casadi's generated C (:func:`workbench.native.compiled_function`,
    compiled once per arm and cached): 0.03–0.04 s for a path of 6,001–9,001 samples against
    0.34–0.51 s in casadi's virtual machine, with the same numbers bit for bit (tests/test_hwang.py).
    """
    import casadi as ca

    from workbench.native import compiled_function

    arm = design.expressions
    q, dq = arm.q, arm.dq
    rd, drd, ddrd = (ca.SX.sym(n, 3) for n in ("rd", "drd", "ddrd"))
    Js, dJs, ddJs = (ca.SX.sym(n, 3, 3) for n in ("Js", "dJs", "ddJs"))
    rq, rdq, rddq, rload, tau = design.rnea
    I_expr = ca.jacobian(tau, rddq)
    c_expr = ca.substitute(tau, rddq, ca.DM.zeros(3)) - ca.substitute(tau, ca.vertcat(rdq, rddq), ca.DM.zeros(6))
    I0, c0 = (ca.substitute([x], [rq, rdq, rload], [q, dq, 0])[0] for x in (I_expr, c_expr))
    qdd = ca.solve(I0, -c0)  # g cancelled by the controller's gravity term
    dr_s, ddr_s, *_ = _trajectory_state(ca, arm, q, dq, rd, drd, Js, dJs)
    xs = ca.vertcat(q, dq)
    z = ca.vertcat(dr_s, ddr_s)
    vec = lambda m: ca.reshape(m, 9, 1)  # noqa: E731
    # d/dt of z along the motion: ∂z/∂x·ẋ + ∂z/∂(path samples)·(their rates)
    zdot = (
        ca.jacobian(z, xs) @ ca.vertcat(dq, qdd)
        + ca.jacobian(z, rd) @ drd
        + ca.jacobian(z, drd) @ ddrd
        + ca.jacobian(z, vec(Js)) @ vec(dJs)
        + ca.jacobian(z, vec(dJs)) @ vec(ddJs)
    )
    A = ca.solve(ca.jacobian(z, xs).T, ca.jacobian(zdot, xs).T).T
    n = path.q.shape[0]
    f = compiled_function(ca.Function("Ap", [q, dq, rd, drd, ddrd, vec(Js), vec(dJs), vec(ddJs)], [A[3:, :3], A[3:, 3:]]), "ap")
    f = f.map(n)
    col = lambda m: m.transpose(0, 2, 1).reshape(n, 9).T  # noqa: E731  (casadi's reshape is column-major)
    A1, A2 = (
        np.asarray(x) for x in f(path.q.T, path.dq.T, ref.r.T, ref.dr.T, ref.ddr.T, col(ref.Js), col(ref.dJs), col(ref.ddJs))
    )
    A1 = A1.reshape(3, n, 3).transpose(1, 0, 2).reshape(n, 9)
    A2 = A2.reshape(3, n, 3).transpose(1, 0, 2).reshape(n, 9)
    return np.concatenate([A1, A2], axis=1)


def controller_references(design, with_ap: bool) -> np.ndarray:
    """What the controller reads per period along the path: (samples, :data:`NREF`) in
    :data:`REF_LAYOUT`'s order (A_p1, A_p2 of (17) zeros without ``with_ap``: only the full law
    (38) reads them)."""
    ref = design.reference
    t = ref.t
    n = t.size
    Ap = design.ap if with_ap else np.zeros((n, 18))
    return np.concatenate([t[:, None], ref.r, ref.dr, ref.Js.reshape(n, 9), ref.dJs.reshape(n, 9), Ap], axis=1)
