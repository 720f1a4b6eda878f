"""Batched closed-loop engine of Hwang 1985: the arm (1)/(48), the task-space
controller (19) in the moving frame of C, and the adaptation laws (38) / (47).

One engine for ``verify`` and ``sweep``: a whole batch of members (load at the hand,
the controller's length unit, the law) advances one controller period per call of
one casadi function mapped over the batch. A batch of one is ``verify``.

Per controller period h (zero-order hold on the torques) the controller (19) of
:mod:`workbench.control.hwang` — the trajectory coordinates in the path's moving frame, the
reference model, the gains of the member's law, the torques (11), the adaptation's integrals —
computes the torques from the measured q, q̇ and the path's samples of the period.

The plant runs with the true load (a point mass at the hand) by RK4 substeps
under the held torque; the controller keeps the nominal (free-arm) g(q) and I(q).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.control.hwang import (
    LAWS,
    LENGTH_UNITS,
    ap_along_path,
    controller_references,
    law_flags,
    law_parts,
)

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


def engine_step(design):
    """The engine's step for ``design`` and its ``init``: the step in SIMD lanes
    (:class:`workbench.sim.lanes.LaneStep`) where a compiler is, else casadi's step compiled
    (:func:`compiled`; ``WORKBENCH_NO_LANES=1``), else casadi's virtual machine (``WORKBENCH_NO_COMPILE=1``).
    The lanes give each member the numbers of casadi's compiled step bit for bit (tests/test_lanes.py)."""
    from workbench.sim.lanes import NotLaned, lane_step

    c = design.spec.controller
    step, init = _step_function(design, c.period, c.substeps, c.torque_limit)
    try:
        lanes = lane_step(step)
    except NotLaned:
        lanes = None
    return (lanes if lanes is not None else compiled(step)), init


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
    """The engine's step (law (19) of :mod:`workbench.control.hwang` closed around the arm, RK4 substeps
    under the held torque with the true load), ``init``, ``law`` and ``plant(x, T, par, ref) → x⁺``."""
    import casadi as ca

    L = law_parts(design, h, torque_limit)
    x, a, zm, ref, par, T, m = (L[k] for k in ("x", "a", "zm", "ref", "par", "T", "m"))
    q, dq = x[:3], x[3:]
    rq, rdq, rddq, rload, tau = design.rnea  # I(q)q̈ + c − g = τ by Newton–Euler (compact)
    I_expr = ca.jacobian(tau, rddq)
    bias = ca.substitute(tau, rddq, ca.DM.zeros(3))  # c − g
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
    fn = ca.Function("step", [x, a, zm, ref, par], [x_next, L["a_next"], L["zm_next"], L["log"]])
    init = ca.Function("init", [x, ref], [L["z0"]])
    law = ca.Function(
        "law", [x, a, zm, ref, par], [T, L["a_next"], L["zm_next"]], ["x", "a", "zm", "ref", "par"], ["T", "a_next", "zm_next"]
    )
    Tin = ca.SX.sym("T", 3)
    plant = ca.Function("plant", [x, Tin, par, ref], [rk4(Tin)])  # the same arm, on a torque input
    return fn, init, law, plant


def compiled(fn, flags: tuple[str, ...] = ("-O1",)):
    """``fn`` as C code compiled with the system's C compiler, cached on disk.

    The casadi virtual machine evaluates the step at ≈ 75 µs per member and period; compiled
    (``cc -O1``: -O2, -O3 and ``-march=native`` measured within 10 % of it) ≈ 5 µs, most of it the
    step's own arithmetic (benchmarks/bench_manipulator.py). The library is
    cached under ``$XDG_CACHE_HOME/workbench`` (default ``~/.cache/workbench``) by the
    hash of its source, so it compiles once per design. Without a compiler (or with
    ``WORKBENCH_NO_COMPILE=1``) the virtual machine runs the same function.
    """
    from workbench.native import compiled_function

    return compiled_function(fn, "step", flags)


class _Chunks:
    """Every member advanced :data:`CHUNK` controller periods per call of one casadi function (``step``'s
    ``mapaccum`` over the periods, ``map`` over the members: Python is out of the inner loop).

    The function returns each member's state after the chunk only, and of the log what the run keeps (all
    of it traced; else the deviation and the torques, 4 of its 28 rows): converting casadi's every-period
    states and whole logs to numpy cost as much as computing them (57 of 122 ms a chunk of 50 members).
    It reads and writes numpy arrays in place through casadi's ``Function.buffer`` (casadi ≥ 3.8; no
    conversion at all), or else is called with the arrays and its results converted.
    """

    def __init__(self, step, nm: int, trace: bool, x, a, zm, par) -> None:
        from workbench.sim.lanes import LaneStep

        # column-major (casadi's order) of (rows, members) is C order of (members, rows)
        self.state = [np.ascontiguousarray(np.asarray(v, dtype=float).T) for v in (x, a, zm)]
        self.par = np.ascontiguousarray(np.asarray(par, dtype=float).T)
        self.lanes = step if isinstance(step, LaneStep) else None
        if self.lanes is not None:  # the members in SIMD lanes, the CHUNK periods in one compiled call
            self.rows, self.row0 = (step.log_rows, 0) if trace else (4, 3)
            self.log = np.empty((nm, CHUNK, self.rows))
            return
        import casadi as ca

        acc = step.mapaccum("acc", CHUNK, [0, 1, 2], [0, 1, 2])
        state = [ca.MX.sym(f"s{j}", step.size1_in(j)) for j in range(3)]
        ref = ca.MX.sym("ref", step.size1_in(3), CHUNK)
        p = ca.MX.sym("par", step.size1_in(4))
        X, A, Z, L = acc(*state, ref, ca.repmat(p, 1, CHUNK))
        kept = L if trace else L[3:7, :]
        # the reference is the same for every member: one copy, not one per member (map's reduce_in)
        fn = ca.Function("chunk", [*state, ref, p], [X[:, -1], A[:, -1], Z[:, -1], kept]).map("chunks", "serial", nm, [3], [])
        self.rows = kept.size1()
        self.log = np.empty((nm, CHUNK, self.rows))
        self.fn = fn
        self.buffer = fn.buffer() if hasattr(fn, "buffer") else None
        if self.buffer is not None:
            self.next = [np.empty_like(v) for v in self.state]
            buf, _ = self.buffer
            buf.set_arg(4, memoryview(self.par.reshape(-1)))
            buf.set_res(3, memoryview(self.log.reshape(-1)))

    def __call__(self, ref: np.ndarray) -> np.ndarray:
        """Advance every member over the CHUNK periods of ``ref`` (CHUNK, reference size); returns the log
        (members, CHUNK, rows), overwritten by the next call."""
        ref = np.ascontiguousarray(ref, dtype=float)
        if self.lanes is not None:
            self.lanes.run(self.state, ref, self.par, self.log, self.row0)
            return self.log
        if self.buffer is None:
            out = self.fn(*(v.T for v in self.state), ref.T, self.par.T)
            self.state = [np.ascontiguousarray(np.asarray(v).T) for v in out[:3]]
            self.log[...] = np.asarray(out[3]).reshape(self.rows, -1, CHUNK).transpose(1, 2, 0)
            return self.log
        buf, run = self.buffer
        for j, (now, nxt) in enumerate(zip(self.state, self.next, strict=True)):
            buf.set_arg(j, memoryview(now.reshape(-1)))
            buf.set_res(j, memoryview(nxt.reshape(-1)))
        buf.set_arg(3, memoryview(ref.reshape(-1)))
        run()
        self.state, self.next = self.next, self.state
        return self.log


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
    adapt, full = law_flags(laws)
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
        from workbench.plants.manipulator import inverse_kinematics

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
    run = _Chunks(step, nm, trace, x, a, zm, par)
    for i0 in range(0, n, CHUNK):
        m = min(CHUNK, n - i0)
        rr = refs[i0 : i0 + m]
        if m < CHUNK:  # pad the last chunk (the padding is discarded)
            rr = np.concatenate([rr, np.repeat(rr[-1:], CHUNK - m, axis=0)])
        lg = run(rr)[:, :m]  # (members, steps, logged)
        if trace:
            logs[:, i0 : i0 + m] = lg
        else:
            logs[:, i0 : i0 + m, 0] = lg[..., 0]
            with np.errstate(invalid="ignore"):
                peak = np.fmax(peak, np.max(np.abs(lg[..., 1:4]), axis=1))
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
