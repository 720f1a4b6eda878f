"""Batched closed-loop engine of Hwang 1985: the arm (1)/(48), the task-space
controller (19) in the moving frame of C, and the adaptation laws (38) / (47).

One engine for ``verify`` and ``sweep``: a whole batch of members (load at the hand,
the controller's length unit, the law) advances one controller period per call of
one casadi function mapped over the batch. A batch of one is ``verify``.

Per controller period h (zero-order hold on the torques):

* measure q, q̇; hand r = f(q), ṙ = J·q̇ (2), (4);
* trajectory coordinates δr_s = J_s(φ)(r − r_d), δṙ_s = d(δr_s)/dt
  = J_s(ṙ − ṙ_d) + J̇_s(r − r_d) with J_s of (49) (so that d/dt δr_s = δṙ_s, as (13) needs);
* the error from the reference model (21)/(22): e = δz − δz_M, v = P_21·e_1 + P_22·e_2 (25), (43);
* gains: ``fixed`` K_p = A_1, K_v = A_2, k = 0 (the baseline of (32));
  ``simplified`` (47); ``full`` (38) with I_e of (18) from the nominal model at the
  measured q and A_p1, A_p2 of (17) along the desired motion;
* F_s = −(J_sJ)^{-T}·g(q) − K_v·δṙ_s − K_p·δr_s + k (19), T = (J_sJ)ᵀ·F_s (11), i.e.
  T = −g(q) + (J_sJ)ᵀ(−K_v·δṙ_s − K_p·δr_s + k): the gravity term the text prints as
  (J_sJ)^{-1} must be (J_sJ)^{-T} to cancel g (docs/papers.md);
* the integrals of (38)/(47) advance by h·(v·δr_sᵀ, v·δṙ_sᵀ, v) (forward Euler).

The controller works in its own length unit u (``m``, ``cm``, ``mm``; docs/papers.md:
the adaptive parts of (47) scale by u⁻²): δr_s, δṙ_s, v are expressed in u and
F_s comes out in kg·u/s², converted back to newtons. The fixed parts A_1, A_2 and
k do not depend on u.

The plant runs with the true load (a point mass at the hand) by RK4 substeps
under the held torque; the controller keeps the nominal (free-arm) g(q) and I(q).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from workbench.spec.manipulator import LAWS, LENGTH_UNITS

__all__ = [
    "LAWS",
    "UNITS",
    "ManipulatorBatch",
    "simulate_manipulator",
    "ap_along_path",
    "controller_functions",
    "controller_references",
]

UNITS = LENGTH_UNITS  # declared once, with the file's keys
#: A member whose hand strays this far (m) from C has diverged: its samples from then on are NaN.
BLOWUP = 1.0
NLOG = 28  # δr_s (3), |r − r_d|, T (3), v (3), k (3), diag K_p (3), diag K_v (3), r (3), q (3), q̇ (3)
CHUNK = 250


@dataclass(frozen=True, eq=False)
class ManipulatorBatch:
    """Time series of a batch: arrays (members, samples, …), SI units except ``v`` (controller unit)."""

    t: np.ndarray
    dr_s: np.ndarray  # δr_s (m) in (tangent, normal, binormal)
    deviation: np.ndarray  # |r − r_d| (m)
    torque: np.ndarray  # T (N·m); without ``trace``, the peak |T_i| (members, 1, 3)
    v: np.ndarray  # v of (25), in the controller's length unit
    k: np.ndarray  # k of (19), N
    Kp: np.ndarray  # diagonal of K_p (kg/s²)
    Kv: np.ndarray  # diagonal of K_v (kg/s)
    q: np.ndarray  # joint angles (rad)
    dq: np.ndarray  # joint rates (rad/s): with q, what the controller measures
    hand: np.ndarray  # r (m)
    blowup_time: np.ndarray  # first time the member diverged (NaN: never)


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


def _step_function(design, h: float, substeps: int, torque_limit):
    """The casadi Function of one controller period for one member, and ``init`` (the model's start)."""
    fn, init, _, _ = _step_parts(design, h, substeps, torque_limit)
    return fn, init


def controller_functions(design):
    """The controller (19) alone and the arm alone, as casadi Functions from the engine's own expressions:
    ``law(x, a, zm, ref, par) → (T, a⁺, zm⁺)`` (the torques after the limit, the integrals of (38)/(47)
    and the reference model after one period), ``plant(x, T, par, ref) → x⁺`` (RK4 substeps with the
    true load), and ``init(x, ref)`` (δr_s, δṙ_s: the model's start, in SI). ``workbench export``
    writes ``law`` as C; the tests close it around ``plant``."""
    c = design.spec.controller
    _, init, law, plant = _step_parts(design, c.period, c.substeps, c.torque_limit)
    return law, plant, init


def _step_parts(design, h: float, substeps: int, torque_limit):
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

    # the plant with the true load, RK4 under the held torque
    m = load * load_on
    Tsym = ca.SX.sym("Tin", 3)
    f_acc = ca.Function("acc", [rq, rdq, rload, Tsym], [ca.solve(I_expr, Tsym - bias)])
    hs = h / substeps

    def rk4(torque):
        """The arm over one period under the held ``torque``: RK4 substeps (x⁺)."""
        xq, xd = q, dq
        for _ in range(substeps):
            k1q, k1d = xd, f_acc(xq, xd, m, torque)
            k2q, k2d = xd + 0.5 * hs * k1d, f_acc(xq + 0.5 * hs * k1q, xd + 0.5 * hs * k1d, m, torque)
            k3q, k3d = xd + 0.5 * hs * k2d, f_acc(xq + 0.5 * hs * k2q, xd + 0.5 * hs * k2d, m, torque)
            k4q, k4d = xd + hs * k3d, f_acc(xq + hs * k3q, xd + hs * k3d, m, torque)
            xq = xq + hs / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            xd = xd + hs / 6 * (k1d + 2 * k2d + 2 * k3d + k4d)
        return ca.vertcat(xq, xd)

    x_next = rk4(T)
    a_next = a + adapt * h * ca.vertcat(ca.reshape((v @ d1.T).T, 9, 1), ca.reshape((v @ d2.T).T, 9, 1), v)
    Phi = linalg.expm(rm.A_M * h)
    zm_next = ca.DM(Phi) @ zm
    log = ca.vertcat(dr_s, ca.norm_2(r_q - rd), T, v, u * kk, ca.diag(Kp), ca.diag(Kv), r_q, q, dq)
    fn = ca.Function("step", [x, a, zm, ref, par], [x_next, a_next, zm_next, log])
    init = ca.Function("init", [x, ref], [ca.vertcat(dr_s, ddr_s)])
    law = ca.Function(
        "law", [x, a, zm, ref, par], [T, a_next, zm_next], ["x", "a", "zm", "ref", "par"], ["T", "a_next", "zm_next"]
    )
    Tin = ca.SX.sym("T", 3)
    plant = ca.Function("plant", [x, Tin, par, ref], [rk4(Tin)])  # the same arm, on a torque input
    return fn, init, law, plant


def compiled(fn, flags: tuple[str, ...] = ("-O1",)):
    """``fn`` as C code compiled with the system's C compiler, cached on disk.

    The casadi virtual machine evaluates the step at ≈ 75 µs per member; compiled
    (``cc -O1``) it takes ≈ 10 µs (benchmarks/bench_manipulator.py). The library is
    cached under ``$XDG_CACHE_HOME/workbench`` (default ``~/.cache/workbench``) by the
    hash of its source, so it compiles once per design. Without a compiler (or with
    ``WORKBENCH_NO_COMPILE=1``) the virtual machine runs the same function.
    """
    import hashlib
    import os
    import shutil
    import subprocess
    import tempfile
    from pathlib import Path

    import casadi as ca

    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if os.environ.get("WORKBENCH_NO_COMPILE") or cc is None:
        return fn
    try:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "workbench"
    except (RuntimeError, KeyError):  # no home folder: no cache, the virtual machine runs it
        return fn
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator("wbstep.c", {"with_header": False})
        cg.add(fn)
        src_path = Path(tmp) / "wbstep.c"
        cg.generate(tmp + os.sep)
        src = src_path.read_bytes()
        key = hashlib.sha256(src + " ".join(flags).encode() + ca.__version__.encode()).hexdigest()[:20]
        lib = base / f"step-{key}.so"
        if not lib.is_file():
            try:
                base.mkdir(parents=True, exist_ok=True)
                part = Path(tmp) / "wbstep.so"
                subprocess.run(
                    [cc, *flags, "-shared", "-fPIC", str(src_path), "-o", str(part), "-lm"],
                    check=True,
                    capture_output=True,
                    timeout=300,
                )
                os.replace(shutil.copy(part, base / f".{key}.{os.getpid()}.so"), lib)  # atomic: concurrent runs are safe
            except (OSError, subprocess.SubprocessError):
                return fn
    return ca.external(fn.name(), str(lib))


def ap_along_path(design, path, ref) -> np.ndarray:
    """A_p1, A_p2 of (17) along the desired motion, (samples, 18) row-major.

    The linearisation of the trajectory-coordinate dynamics about the desired motion,
    with the controller's gravity term −(J_sJ)^{-T}g(q) applied (so g cancels):
    δż = [δṙ_s; δr̈_s] as a function of (q, q̇), A = ∂δż/∂x·(∂δz/∂x)^{-1}, x = (q, q̇).
    Its upper blocks are [0, I] by construction; the lower ones are A_p1, A_p2. The path enters
    through its samples: d/dt of r_d, ṙ_d, J_s, J̇_s are ṙ_d, r̈_d, J̇_s, J̈_s (any shape).
    """
    import casadi as ca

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
    f = ca.Function("Ap", [q, dq, rd, drd, ddrd, vec(Js), vec(dJs), vec(ddJs)], [A[3:, :3], A[3:, 3:]]).map(n)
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


def simulate_manipulator(
    design,
    *,
    loads,
    units,
    laws,
    load_times=None,
    load_known=None,
    initial_offsets=None,
    trace: bool = True,
    progress=None,
) -> ManipulatorBatch:
    """Run a batch of members along C.

    Parameters
    ----------
    design
        A :class:`workbench.synthesis.manipulator.ManipulatorDesign`.
    loads, units, laws
        Per member: the point load at the hand (kg), the controller's length unit
        (a key of :data:`UNITS`) and the law (a member of :data:`LAWS`).
    load_times
        Per member, when the load is put on the hand (s; default 0: from the start, Fig. 9).
    load_known
        Per member, 1 when the controller's g(q) includes the load's weight (default 0).
    initial_offsets
        Per member, the hand's start away from C in (tangent, normal, binormal), m.
    trace
        Keep every logged signal (for reports); without, only the deviation and
        the torques' running peak are kept (sweeps: 8 bytes per member and period).
    progress
        Optional callable ``progress(fraction)``.
    """
    loads = np.asarray(loads, dtype=float)
    nm = loads.size
    u = np.array([UNITS[x] for x in units])
    adapt = np.array([0.0 if x == "fixed" else 1.0 for x in laws])
    full = np.array([1.0 if x == "full" else 0.0 for x in laws])
    step, init = design.step_function()
    t = design.reference.t
    n = t.size
    path = design.path
    ref = design.reference
    refs = controller_references(design, bool(np.any(full)))
    # start: on C (or off it by the initial offset), at rest
    offs = np.zeros((nm, 3)) if initial_offsets is None else np.asarray(initial_offsets, dtype=float).reshape(nm, 3)
    q0 = np.tile(path.q[0], (nm, 1))
    moved = np.flatnonzero(np.any(offs != 0, axis=1))
    if moved.size:
        from workbench.synthesis.trajectory import inverse_kinematics

        targets = ref.r[0] + offs[moved] @ ref.Js[0]
        q0[moved] = inverse_kinematics(design.functions, targets, q0[moved])[0]
    x = np.concatenate([q0, np.zeros((nm, 3))], axis=1).T
    a = np.zeros((21, nm))
    z0 = np.asarray(init.map(nm)(x, refs[0])) / u[None, :]
    zm = z0  # the model starts where the arm does (e = 0)
    known = np.zeros(nm) if load_known is None else np.asarray(load_known, dtype=float)
    t_on = np.zeros(nm) if load_times is None else np.asarray(load_times, dtype=float)
    par = np.stack([loads, u, adapt, full, known, t_on])
    logs = np.empty((nm, n, NLOG if trace else 1))
    peak = np.zeros((nm, 3))
    # CHUNK periods per call: one casadi call advances every member CHUNK steps
    # (mapaccum over time, map over members), so Python is out of the inner loop.
    chunk = step.mapaccum("chunk", CHUNK, [0, 1, 2], [0, 1, 2]).map(nm)
    pars = np.repeat(par, CHUNK, axis=1)  # member-major: CHUNK columns per member
    for i0 in range(0, n, CHUNK):
        m = min(CHUNK, n - i0)
        rr = refs[i0 : i0 + m]
        if m < CHUNK:  # pad the last chunk (the padding is discarded)
            rr = np.concatenate([rr, np.repeat(rr[-1:], CHUNK - m, axis=0)])
        x_, a_, z_, lg = (np.asarray(v) for v in chunk(x, a, zm, rr.T, pars))
        # the log columns are member-major, CHUNK per member; the state after the chunk is final
        lg = lg.reshape(NLOG, nm, CHUNK).transpose(1, 2, 0)[:, :m]
        if trace:
            logs[:, i0 : i0 + m] = lg
        else:
            logs[:, i0 : i0 + m, 0] = lg[..., 3]
            with np.errstate(invalid="ignore"):
                peak = np.fmax(peak, np.max(np.abs(lg[..., 4:7]), axis=1))
        if m == CHUNK:  # mapaccum returns the state after every step: keep each member's last
            x, a, zm = (v.reshape(v.shape[0], nm, CHUNK)[:, :, -1] for v in (x_, a_, z_))
        if progress:
            progress(min(1.0, (i0 + m) / n))
    dev = logs[..., 3] if trace else logs[..., 0]
    blow = np.full(nm, np.nan)
    bad = ~(np.isfinite(dev) & (dev < BLOWUP))
    for mbr in np.flatnonzero(bad.any(axis=1)):
        blow[mbr] = t[np.argmax(bad[mbr])]
    for mbr in np.flatnonzero(np.isfinite(blow)):  # nothing after a member diverged
        logs[mbr, t > blow[mbr]] = np.nan
    if not trace:
        empty = np.full((nm, 0, 3), np.nan)
        return ManipulatorBatch(
            t=t,
            dr_s=empty,
            deviation=logs[..., 0],
            torque=peak[:, None, :],
            v=empty,
            k=empty,
            Kp=empty,
            Kv=empty,
            hand=empty,
            q=empty,
            dq=empty,
            blowup_time=blow,
        )
    L = logs
    Q = logs[..., 22:25]
    return ManipulatorBatch(
        dq=logs[..., 25:28],
        t=t,
        dr_s=L[..., 0:3],
        deviation=L[..., 3],
        torque=L[..., 4:7],
        v=L[..., 7:10],
        k=L[..., 10:13],
        Kp=L[..., 13:16],
        Kv=L[..., 16:19],
        hand=L[..., 19:22],
        q=Q,
        blowup_time=blow,
    )
