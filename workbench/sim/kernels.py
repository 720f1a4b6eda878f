"""The compiled engine: every numba function of the flexible-arm simulation.

numba's on-disk cache keeps a compiled function until *its own file* changes, so a
loop that inlines code from another file would keep the old code after that file
changed. :func:`_key_the_cache_by_every_source` makes the key of every function
compiled here the hash of *all* the files the compiled loop is built from
(:data:`ENGINE_SOURCES`: this file, the controllers' laws in
:mod:`workbench.control.laws` and the experiments' numbers in :mod:`workbench.control.experiment`), so a change to any of them recompiles the engine.
Where numba's cache interface is not the one this expects, the engine compiles
without a disk cache (the same results; each process compiles once).

Sections: the arm (beam (1) + motor (2) + coupling (3), exact flows and friction events),
the estimators of Sec. 5.1, the closed loop of Sec. 6 (its controllers' difference
equations from :mod:`workbench.control.laws`).
"""

from __future__ import annotations

import hashlib
import os
from typing import NamedTuple

import numba
import numba.core.cpu
import numpy as np

from workbench.control import experiment, laws

#: Every file the compiled loop is built from: the cache key covers all of them.
ENGINE_SOURCES = tuple(os.path.abspath(m) for m in (__file__, laws.__file__, experiment.__file__))


def _key_the_cache_by_every_source(sources: tuple[str, ...]) -> bool:
    """Make numba's cache key of a function from one of ``sources`` the hash of all of them.

    numba finds a function's cache through "locator" classes whose source stamp is the
    function's own file (its mtime and size). Locators put first here handle only the
    engine's files and give them one stamp, the SHA-256 of every source. Returns False
    (and the engine compiles without a disk cache) when numba's caching module does not
    have the interface this relies on (``CacheImpl._locator_classes``, numba 0.59–0.68).
    """
    try:
        from numba.core import caching

        impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
        bases = [caching.UserProvidedCacheLocator, caching.InTreeCacheLocator, caching.UserWideCacheLocator]
        classes = impl._locator_classes
    except AttributeError:
        return False
    digest = hashlib.sha256()
    for path in sources:
        with open(path, "rb") as fh:
            digest.update(os.path.basename(path).encode() + b"\0" + fh.read())
    stamp = ("workbench-engine", digest.hexdigest())
    real = {os.path.realpath(p) for p in sources}

    def keyed(base):
        class EngineLocator(base):
            @classmethod
            def from_function(cls, py_func, py_file):
                if os.path.realpath(py_file) not in real:
                    return None
                return super().from_function(py_func, py_file)

            def get_source_stamp(self):
                return stamp

        EngineLocator.__name__ = EngineLocator.__qualname__ = f"Engine{base.__name__}"
        return EngineLocator

    classes[:] = [c for c in classes if not c.__name__.startswith("Engine")]
    classes[:0] = [keyed(b) for b in bases]
    return True


_CACHE = _key_the_cache_by_every_source(ENGINE_SOURCES)

__all__ = [
    "hot",
    "hot_inline",
    "WORK_ROWS",
    "Z1",
    "arm_member_step",
    "step_kernel",
    "F1",
    "F2",
    "F_PREV",
    "NUM",
    "DEN",
    "update_batch",
    "EstimatorParams",
    "EstimatorRings",
    "estimator_member_update",
    "member_estimate",
    "MOVE",
    "FOUR_PHASE",
    "IDENTIFICATION",
    "run_members",
    "work_array",
    "warm",
    "engine_ready",
]

# ---- the arm ---------------------------------------------------------------------------

#: Compiled without numba's reference counting: these run once per member and step, where
#: counting the references of their array arguments (two atomic operations each) costs more
#: than their arithmetic (measured: 80 ns against 2.5 ns per call for five arrays). They
#: allocate nothing: every temporary lives in the caller's ``work`` array (:data:`WORK_ROWS`).
#: ``_nrt`` is outside numba's documented options; without it they compile with counting
#: (the same results, several times slower). Fused multiply-adds allowed, nothing else.
_NO_REFCOUNT = {"_nrt": False} if hasattr(numba.core.cpu.CPUTargetOptions, "_nrt") else {}
hot = numba.njit(cache=_CACHE, fastmath={"contract"}, **_NO_REFCOUNT)
#: The same, inlined into the caller by numba: the per-step functions, and the small ones of the
#: friction events. A call of a compiled function passes each array as its ten-odd fields, most of them
#: on the stack, and a record of arrays (:class:`~workbench.sim.closed_loop.ArmFlows`) as all of theirs:
#: the event path's calls cost more than the 8 × 8 products they made (seventeenth session,
#: docs/explanation/performance.md). The three largest (:func:`_events`, :func:`_event_time`,
#: :func:`_flow_t`) stay calls, and are passed the arrays they use: inlined too, the loop's first
#: compile takes three times as long.
hot_inline = numba.njit(cache=_CACHE, inline="always", fastmath={"contract"}, **_NO_REFCOUNT)

#: Rows of the scratch array ``work`` (WORK_ROWS, d+2) of :func:`arm_member_step`.
Z1, Z0, ZU, ZE, EV_V, EV_MV, EV_MMV, FL_V, FL_W, FL_MV, FL_OUT = range(11)
WORK_ROWS = 11


@hot_inline
def _mv(A, b, v, out, rows):
    """out[:rows] = A[b, :rows, :]·v."""
    for r in range(rows):
        acc = 0.0
        for c in range(v.shape[0]):
            acc += A[b, r, c] * v[c]
        out[r] = acc


@hot_inline
def _mv4(P, b, k, v, out, rows):
    """out[:rows] = P[b, k, :rows, :]·v."""
    for r in range(rows):
        acc = 0.0
        for c in range(v.shape[0]):
            acc += P[b, k, r, c] * v[c]
        out[r] = acc


@hot_inline
def _sgn(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


@numba.njit(cache=_CACHE)
def step_kernel(z, mode, cur, CF, fl):
    """One held-current step of every member (compiled by numba): :func:`arm_member_step` in a loop."""
    B, d = z.shape
    zo = np.empty((B, d))
    mo = np.empty(B)
    size = np.empty(B)
    work = np.empty((WORK_ROWS, d + 2))
    for b in range(B):
        mo[b], size[b] = arm_member_step(z, b, mode[b], cur[b], CF[b], fl, work)
        for j in range(d):
            zo[b, j] = work[Z1, j]
    return zo, mo, size


@hot_inline
def arm_member_step(z, b, md, i, cf, fl, work):
    """One held-current step of member ``b`` from ``z[b]`` into ``work[Z1, :d]`` (see
    :class:`ArmBatch`); returns (mode after the step, max_j |z_j| after it, or NaN).

    The mode at the start (a stuck motor breaks away when |K·i − C_t| > CF; without
    friction it always moves), the flow over h, then events one after the other on the
    remaining time — a moving motor whose ω changes sign (it sticks if |K·i − C_t| ≤ CF,
    else reverses), a stuck one whose |K·i − C_t| passes CF — each located by bisection
    on the cubic Hermite fit of the switching function and two Newton steps on the exact
    flow, and finally Coulomb friction never reverses a motion (a velocity left against
    its mode is a stop). The batch arrays are passed whole with the member's index; ``fl`` is the
    members' arm: its constants and flow tables (:class:`~workbench.sim.closed_loop.ArmFlows`).
    """
    d = z.shape[1]
    row, K = fl.row, fl.K
    z1, zu = work[Z1, :d], work[ZU]
    net = K * i
    for j in range(d):
        net -= row[b, j] * z[b, j]
    if md == 0.0 and abs(net) > cf:
        md = _sgn(net)
    if not cf > 0.0:
        md = 1.0
    for j in range(d):
        zu[j] = z[b, j]
    zu[d] = i
    zu[d + 1] = md * cf
    if md == 0.0:
        _mv(fl.Es, b, zu, z1, d)
    else:
        _mv(fl.Em, b, zu, z1, d)
    if cf > 0.0:
        net1 = K * i
        for j in range(d):
            net1 -= row[b, j] * z1[j]
        if (md != 0.0 and md * z1[1] < 0.0) or (md == 0.0 and abs(net1) > cf):
            md = _events(z, b, md, i, cf, fl, work)
    big = 0.0
    for j in range(d):
        a = abs(z1[j])
        if a != a:
            return md, np.nan
        if a > big:
            big = a
    return md, big


@hot
def _events(z, b, md, i, cf, fl, work):
    """The friction events of a step whose flow ``work[Z1]`` crossed a switching surface
    (see :func:`arm_member_step`); returns the mode at the step's end, ``work[Z1]`` its state."""
    d = z.shape[1]
    row, K = fl.row, fl.K
    z1, z0, ze = work[Z1, :d], work[Z0, :d], work[ZE, :d]
    for j in range(d):
        z0[j] = z[b, j]
    rem = fl.h
    for _ in range(fl.max_events):
        net1 = K * i
        for j in range(d):
            net1 -= row[b, j] * z1[j]
        crossed = md != 0.0 and md * z1[1] < 0.0
        breakaway = md == 0.0 and abs(net1) > cf
        if not (crossed or breakaway):
            break
        stuck = md == 0.0
        tau = _event_time(
            z0, z1, md, i, cf, fl.Ps if stuck else fl.Pm, fl.Ms if stuck else fl.Mm, fl.row, fl.K, fl.h, b, rem, work
        )
        if md != 0.0:
            ze[1] = 0.0
        net_e = K * i
        for j in range(d):
            net_e -= row[b, j] * ze[j]
        if md != 0.0:
            new = _sgn(net_e) if abs(net_e) > cf else 0.0
        else:  # breakaway: move in the direction of the net torque
            new = _sgn(net_e)
        rem = rem - tau
        for j in range(d):
            z0[j] = ze[j]
        _flow_t(ze, new, i, cf, rem, fl.Ps if new == 0.0 else fl.Pm, fl.Ms if new == 0.0 else fl.Mm, fl.h, b, work, z1)
        md = new
    if md != 0.0 and md * z1[1] < 0.0:  # a chattering point, |net| ≈ CF: a stop
        z1[1] = 0.0
        md = 0.0
    return md


@hot_inline
def _taylor_terms(M, b, v, Mv, MMv):
    """Mv = M·v and MMv = M²·v (the first d rows) for the generator M of the mode: the terms of
    the flow's second-order Taylor expansion at v (the generator's input rows are zero)."""
    D = v.shape[0]
    _mv(M, b, v, Mv, D)
    _mv(M, b, Mv, MMv, D - 2)


@hot_inline
def _taylor_at(v, Mv, MMv, dl, out):
    """out = v + δ·Mv + δ²/2·M²v, the state δ after v (first ``out.size`` components)."""
    for r in range(out.shape[0]):
        out[r] = v[r] + dl * Mv[r] + 0.5 * dl * dl * MMv[r]


@hot
def _flow_t(z, md, i, cf, tau, P, M, h, b, work, out):
    """Flow over τ ∈ [0, h] (h the step) from the binary powers ``P[b, k]`` = expm(M·h/2^k) of the mode
    whose generator is ``M``, into ``out`` (d).

    τ = h·(Σ_k b_k 2^-k) + δ with δ < h/2^LEVELS: the product of the powers with
    b_k = 1, times I + Mδ + (Mδ)²/2 (error ~(‖M‖δ)³/6, below 1e-9 here).
    """
    d = z.shape[0]
    D = d + 2
    levels = P.shape[1] - 1
    v, w, Mv = work[FL_V], work[FL_W], work[FL_MV]
    for j in range(d):
        v[j] = z[j]
    v[d] = i
    v[d + 1] = md * cf
    rest = min(max(tau / h, 0.0), 1.0)
    wk = 1.0
    for k in range(levels + 1):
        if rest >= wk:
            _mv4(P, b, k, v, w, D)
            for r in range(D):
                v[r] = w[r]
            rest -= wk
        wk *= 0.5
    _taylor_terms(M, b, v, Mv, w)
    _taylor_at(v, Mv, w, rest * h, out)


@hot_inline
def _switch(z, md, i, cf, K, row, M, b):
    """Switching function and its time derivative: ω (moving) or |net| − CF (stuck);
    ``M`` the generator of the mode ``md``."""
    d = z.shape[0]
    if md != 0.0:  # moving: ω and its derivative, row 1 of M·(z, i, md·CF) (no other row is needed)
        w1 = M[b, 1, d] * i + M[b, 1, d + 1] * md * cf
        for c in range(d):
            w1 += M[b, 1, c] * z[c]
        return z[1], w1
    net = K * i
    dnet = 0.0
    for r in range(d):
        acc = M[b, r, d] * i + M[b, r, d + 1] * md * cf
        for c in range(d):
            acc += M[b, r, c] * z[c]
        net -= row[b, r] * z[r]
        dnet -= row[b, r] * acc
    return abs(net) - cf, _sgn(net) * dnet


@hot
def _event_time(z0, z1, md, i, cf, P, M, row, K, h, b, hh, work):
    """Root τ of the switching function inside (0, hh), returned, and the state there, written
    to ``work[ZE]``: a cubic Hermite guess refined by bisection, then Newton on the flow. ``P``, ``M``:
    the binary powers and the generator of the mode ``md``; ``row``, ``K``, ``h``: the arm's."""
    g0, d0 = _switch(z0, md, i, cf, K, row, M, b)
    g1, d1 = _switch(z1, md, i, cf, K, row, M, b)
    lo = 0.0
    hi = 1.0
    s0 = _sgn(g0)
    for _ in range(16):  # to hh/65536 (46 ns at 3 ms); Newton then converges quadratically
        u = 0.5 * (lo + hi)
        u2 = u * u
        u3 = u2 * u
        hv = (2 * u3 - 3 * u2 + 1) * g0 + (u3 - 2 * u2 + u) * hh * d0 + (-2 * u3 + 3 * u2) * g1 + (u3 - u2) * hh * d1
        if _sgn(hv) == s0:
            lo = u
        else:
            hi = u
    tau0 = 0.5 * (lo + hi) * hh
    # Newton about the Hermite guess on the exact flow's second-order Taylor expansion there:
    # z(τ0 + δ) = v + δ·Mv + δ²/2·M²v with v = z(τ0) exact; |δ| ≲ hh/65536 leaves an error
    # ~(‖M‖δ)³/6 far below rounding. Should Newton move farther, the exact flow is taken.
    d = z0.shape[0]
    v, Mv, MMv, ze = work[EV_V], work[EV_MV], work[EV_MMV], work[ZE, :d]
    _flow_t(z0, md, i, cf, tau0, P, M, h, b, work, v)
    v[d] = i
    v[d + 1] = md * cf
    _taylor_terms(M, b, v, Mv, MMv)
    dl = 0.0
    for _ in range(2):
        _taylor_at(v, Mv, MMv, dl, ze)
        g, dg = _switch(ze, md, i, cf, K, row, M, b)
        step = g / dg if abs(dg) > 0 else 0.0
        dl = min(max(tau0 + dl - step, 0.0), hh) - tau0
    tau = tau0 + dl
    if abs(dl) > hh * 2.0**-10:
        _flow_t(z0, md, i, cf, tau, P, M, h, b, work, ze)
        return tau
    _taylor_at(v, Mv, MMv, dl, ze)
    return tau


# ---- the payload estimators (Sec. 5.1) ------------------------------------------------

#: Columns of the running sums: ∫f, ∫∫f, the last f, Σ y·x, Σ x².
F1, F2, F_PREV, NUM, DEN = range(5)


class EstimatorParams(NamedTuple):
    """An estimator's constants for the kernels (named as in ``LoopConfig``, which the closed loop passes)."""

    est_kind: int  # 0 acceleration (18), 1 velocity, 2 double integral (19)
    Ti: float  # the sampling period
    w2: np.ndarray  # the parabola's weights for θ̈ and θ̇ at the window's centre (18)
    w1: np.ndarray


class EstimatorRings(NamedTuple):
    """An estimator's state for the kernels (named as in ``LoopState``, which the closed loop passes)."""

    tip_hist: np.ndarray  # (B, fit): the last samples of θ_n, sample k at column k % fit
    force_hist: np.ndarray  # (B, fit): and of f
    sums: np.ndarray  # (B, 5): F1, F2, F_PREV, NUM, DEN


@numba.njit(cache=_CACHE)
def update_batch(p, rings, count, pos, tip, force):
    """One sample (``tip``, ``force``: (B,)) of every member: :func:`estimator_member_update` in a loop."""
    for b in range(tip.shape[0]):
        estimator_member_update(p, rings, b, count, pos, tip[b], force[b])


@hot_inline
def estimator_member_update(p, rings, b, count, pos, tip, force):
    """One sample (θ_n ``tip``, f ``force``) of member ``b``: ``count`` samples seen before this one,
    ``pos`` = count % fit its ring column. ``p``: the estimator's constants (``est_kind``, the period
    ``Ti``, the parabola weights ``w2``, ``w1`` (18): a :class:`~workbench.sim.closed_loop.LoopConfig` or
    an :class:`EstimatorParams`); ``rings``: its state (``tip_hist``, ``force_hist`` (B, fit), the running
    sums ``sums`` (B, 5), updated in place: a ``LoopState`` or an :class:`EstimatorRings`). Trapezoids
    for ∫f and ∫∫f."""
    kind, T, w2, w1 = p.est_kind, p.Ti, p.w2, p.w1
    th, fh, s = rings.tip_hist, rings.force_hist, rings.sums
    fit = th.shape[1]
    th[b, pos] = tip
    fh[b, pos] = force
    if count:
        f1_old = s[b, F1]
        s[b, F1] = f1_old + 0.5 * T * (s[b, F_PREV] + force)
        s[b, F2] = s[b, F2] + 0.5 * T * (f1_old + s[b, F1])
    s[b, F_PREV] = force
    if count + 1 >= fit:
        c = fit // 2
        old = pos + 1 if pos + 1 < fit else 0  # the ring's oldest column
        mid = old + c if old + c < fit else old + c - fit  # its centre
        if kind == 0:  # acceleration (18): the parabola's θ̈_n at the window's centre
            acc = 0.0
            col = old
            for j in range(fit):
                acc += w2[j] * th[b, col]
                col = col + 1 if col + 1 < fit else 0
            fc = fh[b, mid]
            s[b, NUM] += fc * acc
            s[b, DEN] += acc * acc
        elif kind == 1:  # velocity: ∫f aligned with the centre over θ̇_n there
            vel = 0.0
            col = old
            for j in range(fit):
                vel += w1[j] * th[b, col]
                col = col + 1 if col + 1 < fit else 0
            tail = 0.0
            col = mid
            for _ in range(c, fit):
                tail += fh[b, col]
                col = col + 1 if col + 1 < fit else 0
            tail = T * (tail - 0.5 * (fh[b, mid] + fh[b, pos]))
            F1c = s[b, F1] - tail
            s[b, NUM] += F1c * vel
            s[b, DEN] += vel * vel
    if kind == 2:  # double integral (19)
        s[b, NUM] += s[b, F2] * tip
        s[b, DEN] += tip * tip


@hot
def member_estimate(s, b):
    """m̂ of member ``b`` so far (NaN while there is no motion to divide by)."""
    return s[b, NUM] / s[b, DEN] if s[b, DEN] > 0 else np.nan


# ---- the closed loop (Sec. 6) -----------------------------------------------------------

MOVE, FOUR_PHASE, IDENTIFICATION = experiment.MOVE, experiment.FOUR_PHASE, experiment.IDENTIFICATION
_fig3_error = hot_inline(laws.fig3_error)
_fig3_current = hot_inline(laws.fig3_current)
_gc27 = hot_inline(laws.gc27)
_compensation_torque = hot_inline(laws.compensation_torque)
_friction_sign = hot_inline(laws.friction_sign)


@hot_inline
def _measured(z, b, k, n, mem, out):
    """Θ as measured at step k (the true Θ plus the member's noise)."""
    noisy = mem.draws.shape[1] > 0
    for j in range(n):
        out[j] = z[b, 2 + j] + (mem.noise[b] * mem.draws[b, k, j] if noisy else 0.0)


@hot_inline
def _encoder(x, q):
    """θ_m as an encoder of count ``q`` reads it (the nearest whole count; q = 0: exactly)."""
    return q * np.floor(x / q + 0.5) if q > 0.0 else x


@hot_inline
def _observe(b, k, th_m, cfg, mem, s, out, zc, innov):
    """The Kalman filter's estimate ẑ(k) of member ``b``'s arm into ``zc`` (d), from its sensors at step k
    (:mod:`workbench.control.observer`): the encoder, the root moment C_t of the true arm, its tip's
    Θ̈_n (the true generator of the friction mode the arm is in), each with its noise."""
    n = cfg.n
    d = 2 + 2 * n
    z = s.z
    p = cfg.obs_C.shape[0]
    noisy = mem.sensor_draws.shape[1] > 0
    ip = s.i_prev[b]
    for r in range(p):
        code = cfg.obs_code[r]
        if code == 0.0:
            y = th_m
        elif code == 2.0:
            y = 0.0
            for j in range(d):
                y += mem.arm.row[b, j] * z[b, j]
            if noisy:
                y += cfg.strain_noise * mem.sensor_draws[b, k, 0]
        else:
            rr = 1 + 2 * n
            stuck = s.mode[b] == 0.0 and mem.CF[b] > 0.0
            if stuck:
                y = mem.arm.Ms[b, rr, d] * ip
                for j in range(d):
                    y += mem.arm.Ms[b, rr, j] * z[b, j]
            else:
                y = mem.arm.Mm[b, rr, d] * ip + mem.arm.Mm[b, rr, d + 1] * s.mode[b] * mem.CF[b]
                for j in range(d):
                    y += mem.arm.Mm[b, rr, j] * z[b, j]
            if noisy:
                y += cfg.acceleration_noise * mem.sensor_draws[b, k, 1]
        if out.sensed.shape[1]:
            out.sensed[b, k, r] = y
        acc = y - cfg.obs_D[r] * ip
        for j in range(d):
            acc -= cfg.obs_C[r, j] * s.xh[b, j]
        innov[r] = acc
    for j in range(d):
        acc = s.xh[b, j]
        for r in range(p):
            acc += cfg.obs_L[j, r] * innov[r]
        zc[j] = acc


@hot_inline
def _predict(b, u, cfg, s, zc):
    """The filter's prediction x̂(k+1) = A·ẑ(k) + b·u of member ``b`` (u: the current less the
    compensation's friction part: the arm as (4) assumes it)."""
    d = zc.shape[0]
    for r in range(d):
        acc = cfg.obs_b[r] * u
        for c in range(d):
            acc += cfg.obs_A[r, c] * zc[c]
        s.xh[b, r] = acc


@hot_inline
def _pre(b, k, pos, cfg, mem, s, Th_f):
    """Sensors and the estimator at step k. The estimator sees Θ and θ_m through the
    low-pass of Sec. 6.2.3 (both, so that m_n·θ̈_n = f holds for the filtered signals too);
    with a Kalman filter, its prediction of Θ (an estimate biased to the nominal model: no
    adaptive scenario runs on it)."""
    n = cfg.n
    if cfg.obs_C.shape[0]:
        for j in range(n):
            Th_f[j] = s.xh[b, 2 + j]
    else:
        _measured(s.z, b, k, n, mem, Th_f)
    a = cfg.a_lp
    th_m = _encoder(s.z[b, 0], cfg.encoder)
    if a > 0.0 and k > 0:
        for j in range(n):
            s.Th_e[b, j] = a * s.Th_e[b, j] + (1 - a) * Th_f[j]
        s.th_e[b] = a * s.th_e[b] + (1 - a) * th_m
    else:
        for j in range(n):
            s.Th_e[b, j] = Th_f[j]
        s.th_e[b] = th_m
    force = cfg.f_row[n] * s.th_e[b]
    for j in range(n):
        force += cfg.f_row[j] * s.Th_e[b, j]
    estimator_member_update(cfg, s, b, k, pos, s.Th_e[b, n - 1], force)
    if k == cfg.k_est:
        s.est_at[b] = member_estimate(s.sums, b)


@hot_inline
def _outer(b, k, cfg, refs, mem, s, Th_f, vel):
    """The tip controller at an outer sample k: the command θ_mr before the outer delay."""
    n = cfg.n
    kl = k + cfg.lead
    gain = mem.gain
    m = mem.use_m[b]
    if not cfg.obs_C.shape[0]:  # the velocities by (17); the filter's estimates are in ``vel`` already
        for j in range(n):
            vel[j] = (Th_f[j] - s.Th_prev[b, j]) / cfg.To if k > 0 else 0.0
    for j in range(n):
        s.Th_prev[b, j] = Th_f[j]
    if cfg.experiment == IDENTIFICATION:  # the outer loop open: θ_mr is the excitation
        return refs.cmd1[kl]
    if cfg.minphase:  # Fig. 4/10: G_c(z) (27), the gain block m_n, the linearising loop (7)
        K, z0, zp, eta_gain = cfg.pd[0], cfg.pd[1], cfg.pd[2], cfg.pd[3]
        e = refs.p0[k] - Th_f[n - 1]
        y = _gc27(K, z0, zp, e, s.pd[b, 0], s.pd[b, 1]) if k > 0 else K * e
        s.pd[b, 0] = e
        s.pd[b, 1] = y
        cmd = eta_gain * (m * (refs.p2[kl] + y))
        for j in range(n):
            cmd += Th_f[j] * cfg.theta_gains[j]
        return cmd
    if cfg.experiment == FOUR_PHASE:
        if k < cfg.k_est:  # phase 1: open loop, nominal feedforward
            return refs.cmd1[kl]
        if k < cfg.k2:  # phase 2: (tuned) feedback to the initial state
            cmd = 0.0
            for j in range(n):
                cmd -= gain[b, j] * Th_f[j] + gain[b, n + j] * vel[j]
            return cmd
        if k < cfg.k3:  # phase 3: (tuned) feedforward
            i = kl - cfg.k2
            L3 = mem.qp3.shape[1]
            if L3 == 0:
                return refs.ref_p[i] + m * refs.ref_s[i]
            q = i // cfg.ko
            return mem.qp3[b, q] if q < L3 else cfg.D
        cmd = cfg.D  # phase 4: (tuned) feedback at the goal
        for j in range(n):
            cmd += gain[b, j] * (cfg.D - Th_f[j]) - gain[b, n + j] * vel[j]
        return cmd
    # a move: feedforward (21) and Λ(x_r − x̂), the reference's velocities by (17)
    kp = max(kl - cfg.ko, 0)
    cmd = refs.ref_p[kl] + m * refs.ref_s[kl]
    for j in range(n):
        r = refs.Th_p[kl, j] + m * refs.Th_s[kl, j]
        r_prev = refs.Th_p[kp, j] + m * refs.Th_s[kp, j]
        cmd += gain[b, j] * (r - Th_f[j]) + gain[b, n + j] * ((r - r_prev) / cfg.To - vel[j])
    return cmd


@hot_inline
def _extend(r, b, c, x):
    """Widen the range (min, max) in columns c, c+1 of row b to take x."""
    if x < r[b, c]:
        r[b, c] = x
    if x > r[b, c + 1]:
        r[b, c + 1] = x


@hot_inline
def _post(b, k, outer, cfg, refs, mem, s, out, Th_f, vel, work):
    """Controllers, amplifier and arm at step k; returns False when the member blew up."""
    n = cfg.n
    z = s.z
    _measured(z, b, k, n, mem, Th_f)
    th_m = _encoder(z[b, 0], cfg.encoder)
    observer = cfg.obs_C.shape[0] > 0
    zc = work[WORK_ROWS + 2, : 2 + 2 * n]
    if observer:  # Θ, Θ̇ from the Kalman filter
        _observe(b, k, th_m, cfg, mem, s, out, zc, work[WORK_ROWS + 3])
        for j in range(n):
            Th_f[j] = zc[2 + j]
            vel[j] = zc[2 + n + j]
        err = abs(zc[1 + n] - z[b, 1 + n])
        if err > s.est_err[b]:
            s.est_err[b] = err
    if outer:
        cmd = _outer(b, k, cfg, refs, mem, s, Th_f, vel)
        line = s.outer_line
        nd = line.shape[1]
        if nd:
            s.theta_mr[b] = line[b, 0]
            for j in range(nd - 1):
                line[b, j] = line[b, j + 1]
            line[b, nd - 1] = cmd
        else:
            s.theta_mr[b] = cmd
    # the compensation (4) from the nominal model, ω̂_m by the difference (17)
    c = cfg.compensation
    w_hat = (th_m - s.th_m_prev[b]) / cfg.Ti
    s.th_m_prev[b] = th_m
    sg = _friction_sign(w_hat, c[n + 3], c[n + 4], s.theta_mr[b] - th_m, c[n + 5])
    ic = _compensation_torque(c[n], c[n + 1], th_m, sg)
    for j in range(n):
        ic += Th_f[j] * c[j]
    # the inner loop (Fig. 3): e = θ_mr − B(z)θ_m, v = A(z)e, then its computation delay, on
    # v + i_c (timing "delayed", Sec. 6.1.1) or on v alone (i_c added after it, "immediate")
    e = _fig3_error(cfg.B_in[0], cfg.B_in[1], s.theta_mr[b], th_m, s.ctl[b, 0])
    v = _fig3_current(cfg.A_in[0], cfg.A_in[1], e, s.ctl[b, 1])
    s.ctl[b, 0] = th_m
    s.ctl[b, 1] = e
    if cfg.comp_delayed:
        v = v + ic / c[n + 2]
    line = s.inner_line
    nd = line.shape[1]
    if nd:
        vd = line[b, 0]
        for j in range(nd - 1):
            line[b, j] = line[b, j + 1]
        line[b, nd - 1] = v
        v = vd
    i_cmd = v if cfg.comp_delayed else v + ic / c[n + 2]
    if abs(i_cmd) > s.peak_cmd[b]:
        s.peak_cmd[b] = abs(i_cmd)
    if abs(i_cmd) > cfg.current_limit:
        s.saturated[b] += 1
    current = min(max(i_cmd, -cfg.current_limit), cfg.current_limit)
    if observer:
        _predict(b, current - c[n + 1] * sg / c[n + 2], cfg, s, zc)
        s.i_prev[b] = current
    if k >= cfg.k_window:  # the residual's windows: [k_window, k_window + W) and the last W steps
        w = 0 if k < cfg.k_window + cfg.window else 4
        _extend(s.residual, b, w, th_m)
        _extend(s.residual, b, w + 2, current)
    out.tip[b, k] = z[b, 1 + n]
    if out.motor.shape[1]:
        out.motor[b, k] = th_m
        out.motor_ref[b, k] = s.theta_mr[b]
        out.current[b, k] = current
        for j in range(n):
            out.masses[b, k, j] = z[b, 2 + j]
            out.estimated[b, k, j] = Th_f[j]
    md, size = arm_member_step(z, b, s.mode[b], current, mem.CF[b], mem.arm, work)
    if not size <= cfg.blowup:  # NaN or beyond
        s.blown[b] = True
        s.blow_t[b] = (k + 1) * cfg.Ti
        return False
    s.mode[b] = md
    for j in range(z.shape[1]):
        z[b, j] = work[Z1, j]
    return True


def work_array(d: int) -> np.ndarray:
    """The scratch array :func:`run_members` needs for an arm of state size d."""
    return np.empty((WORK_ROWS + 4, d + 2))


@hot
def run_members(b0, b1, k0, k1, pre_first, pre_end, cfg, refs, mem, s, out, work):
    """Advance members b0..b1−1 over steps k0..k1−1 (see the module's docstring).

    ``pre_first``: run step k0's sensors and estimator (False when the previous call
    stopped after them); ``pre_end``: run step k1's too, and stop there. ``work``:
    :func:`work_array` (nothing here allocates).
    """
    n = cfg.n
    Th_f = work[WORK_ROWS, :n]
    vel = work[WORK_ROWS + 1, :n]
    fit = s.tip_hist.shape[1]
    for b in range(b0, b1):
        phase = k0 % cfg.ko  # counters for k % ko and k % fit (an integer division costs more than a step's control)
        pos = k0 % fit
        for k in range(k0, k1 + (1 if pre_end else 0)):
            if s.blown[b]:
                break
            if k > k0 or pre_first:
                _pre(b, k, pos, cfg, mem, s, Th_f)
                if out.estimate.shape[1]:
                    out.estimate[b, k] = member_estimate(s.sums, b)
            if k == k1:
                break
            _post(b, k, phase == 0, cfg, refs, mem, s, out, Th_f, vel, work)
            phase = phase + 1 if phase + 1 < cfg.ko else 0
            pos = pos + 1 if pos + 1 < fit else 0


def engine_ready() -> bool:
    """Whether the closed loop's first call in this process only loads it: compiled here already, or in
    numba's on-disk cache. False: that call compiles it (20–40 s on 2 cores, once per cache). Reads numba's
    cache index through its internals (numba 0.59–0.68); where they differ, True (nothing is said)."""
    if run_members.signatures:
        return True
    try:
        return os.path.exists(run_members._cache._cache_file._index_path)
    except AttributeError:
        return True


def warm() -> None:
    """Load the compiled code into this process (numba's first call in a process starts its
    compiler and reads the on-disk cache, about half a second)."""
    member_estimate(np.zeros((1, 5)), 0)
