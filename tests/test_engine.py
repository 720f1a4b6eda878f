"""The batched engine (Sec. 6 simulations): exactness, friction events, batching."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import DESIGNS
from scipy.integrate import solve_ivp

from workbench.sim.arm import arm_batch, tables_state

J, V, K = 0.005529, 0.01216, 2.184  # Sec. 6.1
EA = np.array([[-176.6032, 110.377], [27.59425, -22.0754]])  # (29)
EB = np.array([66.2262, -5.51885])
H = np.array([-6.159, 2.053, 4.106])  # (28)
M2 = np.array([0.12136, 0.12136])


def test_uncoupled_motor_matches_closed_form():
    # No coupling, no friction, constant current: θ_m = (K i/V)(t − (J/V)(1 − e^{−Vt/J})). Tolerance 1e-12 relative.
    b = arm_batch(M2[None, :], EA, EB, np.zeros(3), J, V, K, np.array([0.0]), np.array([1.0]), 0.003)
    st = b.initial()
    i = 0.7
    for _ in range(100):
        st = b.step(st, np.array([i]))
    t = 0.3
    exact = K * i / V * (t - J / V * (1 - np.exp(-V * t / J)))
    assert st.z[0, 0] == pytest.approx(exact, rel=1e-12)
    assert st.z[0, 1] == pytest.approx(K * i / V * (1 - np.exp(-V * t / J)), rel=1e-12)


def _reference(z0, current_seq, h, CF):
    """Tight-tolerance reference: DOP853 (rtol 1e-12) with events at every friction mode change."""

    def rhs(mode, i):
        def f(t, z):
            th_m, w = z[0], z[1]
            Th, Thd = z[2:4], z[4:6]
            Ct = H[:2] @ Th + H[2] * th_m
            if mode == 0:
                dw, dth = 0.0, 0.0
            else:
                dw, dth = (K * i - V * w - Ct - mode * CF) / J, w
            return np.concatenate([[dth, dw], Thd, (EA @ Th + EB * th_m) / M2])

        return f

    z = np.array(z0, dtype=float)
    mode = 0.0
    for i in current_seq:
        t0 = 0.0
        guard = 0
        while t0 < h - 1e-15:
            guard += 1
            assert guard < 100, "reference integration did not progress"
            Ct = H[:2] @ z[2:4] + H[2] * z[0]
            net = K * i - Ct
            if mode == 0 and abs(net) > CF:
                mode = np.sign(net)
            if mode != 0 and z[1] == 0.0:
                z[1] = mode * 1e-12  # scipy counts an event function starting at exactly 0 as a crossing
            if mode != 0:
                ev = lambda t, zz: zz[1]  # noqa: E731
                ev.direction = -mode  # ω crossing zero against its sign
            else:
                ev = lambda t, zz, i=i: abs(K * i - (H[:2] @ zz[2:4] + H[2] * zz[0])) - CF  # noqa: E731
                ev.direction = 1.0  # the net torque rising past the static friction
            ev.terminal = True
            sol = solve_ivp(rhs(mode, i), (t0, h), z, method="DOP853", rtol=1e-12, atol=1e-14, events=ev)
            z = sol.y[:, -1].copy()
            if sol.status == 1 and sol.t[-1] - t0 < 1e-12:  # a zero-length event (|net| ≈ CF): step past it stuck
                nudge = solve_ivp(rhs(0.0, i), (t0, min(t0 + 1e-9, h)), z, method="DOP853", rtol=1e-12, atol=1e-14)
                z, t0 = nudge.y[:, -1].copy(), nudge.t[-1]
                z[1] = 0.0
                mode = 0.0
                continue
            if sol.status == 1 and sol.t[-1] < h - 1e-15:
                t0 = sol.t[-1]
                if mode != 0:
                    z[1] = 0.0
                    net = K * i - (H[:2] @ z[2:4] + H[2] * z[0])
                    mode = np.sign(net) if abs(net) > CF else 0.0
                else:  # breakaway: run 1e-10 s more stuck so that |net| > CF, then decide again
                    nudge = solve_ivp(rhs(0.0, i), (t0, min(t0 + 1e-10, h)), z, method="DOP853", rtol=1e-12, atol=1e-14)
                    z, t0 = nudge.y[:, -1].copy(), nudge.t[-1]
            else:
                t0 = h
    return z


@pytest.mark.parametrize(("steps", "atol"), [(49, 1e-8), (90, 1e-4)])
def test_friction_events_match_tight_reference(steps, atol):
    # Coupled two-mass arm, Coulomb friction 0.2883 lb·in, a current that drives, reverses, lets the
    # motor stop, stick, break away and restart: the engine (exact flow + located events) against
    # DOP853 at rtol 1e-12 with event location. Through the reversal (49 steps) they agree to 1e-8 rad.
    # Step 50 holds a chattering point (|K·i − C_t| ≈ CF as the motor stops): both resolve it as a
    # stick within nanoseconds, in slightly different ways, and agree to 1e-4 rad afterwards.
    CF = 0.2883
    seq = ([0.5] * 20 + [-0.4] * 20 + [0.05] * 30 + [0.2] * 20)[:steps]
    b = arm_batch(M2[None, :], EA, EB, H, J, V, K, np.array([CF]), np.array([1.0]), 0.003)
    st = b.initial()
    modes = []
    for i in seq:
        st = b.step(st, np.array([i]))
        modes.append(st.mode[0])
    if steps > 49:
        assert 0.0 in modes and 1.0 in modes and -1.0 in modes  # it really sticks and reverses
    ref = _reference(np.zeros(6), seq, 0.003, CF)
    np.testing.assert_allclose(st.z[0], ref, rtol=0, atol=atol)


def test_batch_equals_batch_of_one(two_mass):
    # Issue 7: the batched engine gives the same figures as a batch of one, sample by sample (1e-12).
    import workbench
    from workbench.sim.scenario import run_scenario

    res = workbench.design(workbench.load_design(DESIGNS / "feliu-two-mass.toml"), optimise=False)
    sc = next(s for s in res.spec.scenarios if s.name == "adaptive-54g")
    sc = dataclasses.replace(sc, duration=1.2)
    pay = np.array([0.10, 0.119050, 0.25])
    cf = np.array([0.2883, 0.1, 0.4])
    batch = run_scenario(res, sc, payload=pay, coulomb=cf, trace=True)
    for j in range(3):
        one = run_scenario(res, sc, payload=pay[j : j + 1], coulomb=cf[j : j + 1], trace=True)
        np.testing.assert_allclose(batch.trace["tip"][j], one.trace["tip"][0], rtol=0, atol=1e-12)
        for k in ("max_tip_error", "estimated_payload"):
            np.testing.assert_allclose(batch.figures[k][j], one.figures[k][0], rtol=1e-12)


def test_divergence_is_a_failed_figure_not_a_crash():
    import workbench
    from workbench.sim.scenario import run_scenario

    res = workbench.design(workbench.load_design(DESIGNS / "feliu-single-mass.toml"), optimise=False)
    sc = next(s for s in res.spec.scenarios if s.name == "nominal-15g")
    run = run_scenario(res, sc, payload=np.array([54.0, 15.73]))
    assert list(run.figures["stable"]) == [True, False]


def test_batched_expm_matches_scipy():
    # The engine's batched expm (scaling, Taylor 18, squaring) against scipy's, on the arm's generators
    # over a range of payloads and stiffness scales: 1e-13 relative.
    from scipy import linalg

    from workbench.sim.arm import _expm_batch

    m = np.tile(M2, (4, 1))
    m[:, -1] = [0.02, 0.12, 0.3, 1.0]
    b = arm_batch(m, EA, EB, H, J, V, K, np.full(4, 0.2), np.array([0.5, 1.0, 1.5, 3.0]), 0.003)
    for G in (b.M_move, b.M_stuck):
        got = _expm_batch(G * 0.003)
        for k in range(4):
            ref = linalg.expm(G[k] * 0.003)
            assert np.max(np.abs(got[k] - ref)) <= 1e-13 * np.max(np.abs(ref))


def _generators(n_members=40):
    from workbench.plants.arm import arm_generator

    rng = np.random.default_rng(3)
    m = np.tile(M2, (n_members, 1))
    m[:, -1] = rng.uniform(0.02, 1.0, n_members)
    M = arm_generator(m, EA, EB, H, J, V, K, rng.uniform(0.3, 3.0, n_members))
    Ms = M.copy()
    Ms[:, 0:2, :] = 0.0
    return M, Ms


@pytest.mark.skipif(tables_state() == "off", reason="no C compiler: numpy computes the tables")
def test_the_compiled_flow_tables_are_numpys_to_the_rounding_squarings_amplify():
    # arm_tables.c runs arm.py's algorithm member by member. Its products sum in another order than
    # OpenBLAS's, so the two differ by rounding, which the squarings amplify: 2^LEVELS of them for the
    # binary powers, 2^s for expm(M·h) (s ≤ 7 here). The tolerances are those factors times 1e-15 of the
    # table's scale; measured 1e-13 and 7e-15. expm(M·h) is also scipy's to 1e-13 (the numpy test above).
    from scipy import linalg

    from workbench.sim.arm import LEVELS, _expm_batch, _powers, _squarings, _tables

    h = 0.003
    M, Ms = _generators()
    pm, ps, em, es = _tables(M, Ms, h)
    s = _squarings(np.abs(M * h).sum(axis=-1).max(axis=-1))
    assert s.max() <= 7
    for got, ref, factor in ((pm, _powers(M, h), 2.0**LEVELS), (ps, _powers(Ms, h), 2.0**LEVELS),
                             (em, _expm_batch(M * h), 2.0 ** s.max()), (es, _expm_batch(Ms * h), 2.0 ** s.max())):  # fmt: skip
        assert np.max(np.abs(got - ref)) <= factor * 1e-15 * np.max(np.abs(ref))
    for k in range(len(M)):
        ref = linalg.expm(M[k] * h)
        assert np.max(np.abs(em[k] - ref)) <= 1e-13 * np.max(np.abs(ref))


@pytest.mark.skipif(tables_state() == "off", reason="no C compiler: numpy computes the tables")
def test_a_members_tables_do_not_depend_on_its_batch_nor_on_the_vector_width():
    # A member's tables are its own: the same bits alone as in any batch (each member's expm is scaled by
    # its own norm: a sweep's figures do not depend on its chunks), in the compiled tables and in numpy's.
    # And the compiled tables are the same bits built for this CPU's vectors as for the baseline x86-64 or
    # arm64 (no fused multiply-add either way): they do not depend on the machine.
    import ctypes
    from pathlib import Path

    import workbench.sim.arm as arm_mod
    from workbench.native import compiled_library

    h = 0.003
    M, Ms = _generators()
    whole = arm_mod._tables(M, Ms, h)
    for k in (0, 17, 39):
        alone = arm_mod._tables(M[k : k + 1], Ms[k : k + 1], h)
        assert all(np.array_equal(a[0], b[k]) for a, b in zip(alone, whole, strict=True))
        assert np.array_equal(arm_mod._expm_batch(M[k : k + 1] * h)[0], arm_mod._expm_batch(M * h)[k])
    src = Path(arm_mod.__file__).with_name("arm_tables.c").read_bytes()
    lib = compiled_library(src, ("-O3", "-ffp-contract=off"), "armtables", "arm-tables-1")
    fn = ctypes.CDLL(str(lib)).wb_arm_tables
    fn.argtypes = [ctypes.c_int64, ctypes.c_int64, ctypes.c_int64, ctypes.c_double, *(ctypes.c_void_p,) * 6]
    B, m = M.shape[0], M.shape[1]
    out = [np.empty((B, arm_mod.LEVELS + 1, m, m)), np.empty((B, arm_mod.LEVELS + 1, m, m)), np.empty((B, m, m)),
           np.empty((B, m, m))]  # fmt: skip
    fn(B, m, arm_mod.LEVELS, h, M.ctypes.data, Ms.ctypes.data, *(a.ctypes.data for a in out))
    assert all(np.array_equal(a, b) for a, b in zip(out, whole, strict=True))


def _traced_two_mass(timing="delayed", **changes):
    import workbench
    from workbench.sim.scenario import run_scenario

    spec = workbench.load_design(DESIGNS / "feliu-two-mass.toml")
    spec = dataclasses.replace(spec, inner=dataclasses.replace(spec.inner, compensation_timing=timing))
    res = workbench.design(spec, optimise=False)
    sc = next(s for s in res.spec.scenarios if s.name == "adaptive-54g")
    sc = dataclasses.replace(sc, duration=1.2, **changes)
    pay, cf = np.array([0.10, 0.25]), np.array([0.2883, 0.4])
    return res, sc, pay, cf, run_scenario(res, sc, payload=pay, coulomb=cf, trace=True)


def test_compiled_loop_drives_the_arm_with_the_current_it_reports():
    # The closed loop's arm (kernels.run_members) is ArmBatch.step: the traced current, replayed
    # through ArmBatch.step, gives the traced motor angle and masses (1e-12), friction events included.
    res, sc, pay, cf, run = _traced_two_mass()
    spec = res.spec
    arm, motor = spec.arm, spec.motor
    m = np.tile(np.asarray(arm.masses, dtype=float), (2, 1))
    m[:, -1] = pay
    plant = arm_batch(
        m,
        arm.stiffness,
        arm.input,
        arm.coupling,
        motor.inertia,
        motor.viscous,
        motor.torque_constant,
        cf,
        np.ones(2),
        spec.inner.period,
    )
    st, tr = plant.initial(), run.trace
    modes = set()
    for k in range(tr["t"].size):
        np.testing.assert_allclose(st.z[:, 0], tr["motor"][:, k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(st.z[:, 2 : 2 + arm.n], tr["masses"][:, k], rtol=0, atol=1e-12)
        st = plant.step(st, tr["current"][:, k])
        modes |= set(st.mode)
    assert modes == {-1.0, 0.0, 1.0}  # it sticks and moves both ways


@pytest.mark.parametrize("timing", ["delayed", "immediate"])
def test_compiled_loop_runs_the_controller_objects_inner_loop(timing):
    # The engine runs the scenario's controller object: its inner loop (Fig. 3, the compensation (4),
    # the amplifier's limit), stepped in numpy on the traced θ_mr, θ_m and Θ, gives the traced current
    # (1e-12), saturation included; and the inner-loop design's own step (motor_loop) gives the same
    # command with (4) written out by hand, through the computation delay or after it.
    from workbench.sim.motor_loop import inner_controller_init, inner_controller_step

    res, sc, pay, cf, run = _traced_two_mass(timing)
    spec, tr, ctrl = res.spec, run.trace, run.controller
    assert ctrl.inner.A == tuple(spec.inner.A) and ctrl.inner.compensation.coulomb == spec.motor.coulomb
    arm, motor, n = spec.arm, spec.motor, spec.arm.n
    st = ctrl.inner.initial_state(2)
    design_st = inner_controller_init(2, spec.inner.delay)
    prev = np.zeros(2)
    for k in range(tr["t"].size):
        ref, th_m = tr["motor_ref"][:, k], tr["motor"][:, k]
        st, command, current = ctrl.inner.step(st, ref, th_m, tr["masses"][:, k])
        np.testing.assert_allclose(tr["current"][:, k], current, rtol=0, atol=1e-12)
        w_hat = (th_m - prev) / spec.inner.period
        prev = th_m
        ic = (
            tr["masses"][:, k] @ arm.coupling[:n] + arm.coupling[n] * th_m + motor.coulomb * np.sign(w_hat)
        ) / motor.torque_constant
        AB = np.array(spec.inner.A), np.array(spec.inner.B)
        if timing == "delayed":  # i(k) = (v + i_c)(k − d), Sec. 6.1.1
            design_st, hand = inner_controller_step(design_st, ref, th_m, *AB, delayed=ic)
        else:  # i(k) = v(k − d) + i_c(k)
            design_st, v = inner_controller_step(design_st, ref, th_m, *AB)
            hand = v + ic
        np.testing.assert_allclose(command, hand, rtol=0, atol=1e-12)
    assert np.any(np.abs(tr["current"]) >= spec.motor.current_limit)  # the amplifier's limit was reached


@pytest.mark.parametrize("kind", ["acceleration", "velocity", "double-integral"])
def test_compiled_loop_estimates_as_estimator_update_does(kind):
    # The compiled loop's estimator (Sec. 5.1) against estimators.estimator_update fed with the traced
    # tip and the force f of (1)'s tip row (no low-pass, no noise: the signals the loop saw), 1e-12.
    from workbench.sim.estimators import estimate, estimator_init, estimator_update

    res, sc, pay, cf, run = _traced_two_mass(estimator=kind, lowpass=0.0)
    arm, tr = res.spec.arm, run.trace
    st = estimator_init(kind, 2, res.spec.inner.period, sc.fit)
    for k in range(tr["t"].size):
        force = tr["masses"][:, k] @ np.asarray(arm.stiffness[-1]) + float(arm.input[-1]) * tr["motor"][:, k]
        st = estimator_update(st, tr["masses"][:, k, -1], force)
        np.testing.assert_allclose(tr["estimate"][:, k], estimate(st), rtol=1e-12, atol=0)
    assert np.all(np.isfinite(tr["estimate"][:, -1]))


def test_the_engines_cache_key_covers_every_source(tmp_path):
    # numba's cache of the engine is keyed by the hash of every file the compiled loop is built
    # from (kernels.py, control/laws.py, control/experiment.py): a change to any one of them is
    # a new key; a file outside them is not the engine's.
    from numba.core import caching

    from workbench.sim import kernels

    assert kernels._CACHE  # numba's caching interface is the one expected: the disk cache is on
    names = {p.rsplit("/", 2)[-2] + "/" + p.rsplit("/", 1)[-1] for p in kernels.ENGINE_SOURCES}
    assert names == {"sim/kernels.py", "control/laws.py", "control/experiment.py"}
    copies = []
    for p in kernels.ENGINE_SOURCES:
        c = tmp_path / p.rsplit("/", 1)[-1]
        c.write_bytes(open(p, "rb").read())
        copies.append(str(c))
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    saved = list(impl._locator_classes)
    try:

        def locate(file):  # as numba does: the first locator that takes the file
            return next((loc for c in impl._locator_classes if (loc := c.from_function(kernels.run_members.py_func, file))), None)

        def stamp():
            kernels._key_the_cache_by_every_source(tuple(copies))
            loc = locate(copies[0])
            assert type(loc).__name__.startswith("Engine")
            return loc.get_source_stamp()

        first = stamp()
        assert stamp() == first  # deterministic
        with open(copies[1], "a") as fh:
            fh.write("# a change to the laws\n")
        assert stamp() != first  # the laws' file is part of the key
        assert not type(locate(__file__)).__name__.startswith("Engine")  # not an engine file: numba's own key
    finally:
        impl._locator_classes[:] = saved


def _hostile_tips(rng, B: int, N: int, D: float, y0: float) -> np.ndarray:
    """Tip traces of every kind the figures meet: steps that settle, ring, overshoot, never rise, end
    outside the band, sit exactly on the target; a blown-up member's NaN row; NaN, inf and -inf samples."""
    t = np.linspace(0.0, 1.0, N)
    rise = 1.0 - np.exp(-rng.uniform(2.0, 20.0, (B, 1)) * t) * np.cos(rng.uniform(0.0, 30.0, (B, 1)) * t)
    tip = y0 + (D - y0) * rise + rng.normal(0.0, 1e-3, (B, N)) * rng.uniform(0.0, 1.0, (B, 1))
    tip[0] = np.nan  # blown up
    tip[1] = D  # on the target throughout
    tip[2] = y0  # never rises
    tip[3, -5:] = D + 10.0 * abs(D - y0) + 1.0  # ends outside the band
    tip[4, rng.integers(0, N, 7)] = np.nan
    tip[5, rng.integers(0, N, 3)] = np.inf
    tip[6, rng.integers(0, N, 3)] = -np.inf
    tip[7, : N // 2] = np.nan  # NaN before the step's start, numbers after
    tip[8] = np.where(rng.random(N) < 0.5, D, y0)  # a chatter at the levels' crossings
    return tip


@pytest.mark.skipif(tables_state() == "off", reason="no C compiler: numpy computes the figures")
@pytest.mark.parametrize("D, y0", [(0.5, 0.0), (-0.3, 0.2), (0.4, 0.4)])
@pytest.mark.parametrize("W", [0, 17, 100])
def test_the_compiled_figures_are_numpys_bit_for_bit(D, y0, W):
    # figures.c computes scenario.py's figures with numpy's operations in numpy's order and numpy's NaN rules
    # (nanmax skips NaN, ptp and clip propagate it, metrics.py reads a non-finite sample as outside the band,
    # +inf, never above a level). So the figures are the same bits, NaN for NaN, including the degenerate step
    # D = y0 (inf and NaN fractions) and an empty residual window (W = 0).
    from workbench.sim.scenario import TIP_FIGURES, _tip_figures

    rng = np.random.default_rng(7)
    N = 200
    tip, ref = _hostile_tips(rng, 24, N, D, y0), D + rng.normal(0.0, 1e-3, N)
    for k_eval, k_step in ((0, 0), (30, 30), (30, 75), (N - 5, N - 1)):
        kw = dict(Ti=0.003, D=D, y0=y0, W=W, k_eval=k_eval, k_step=k_step)
        got, ref_ = _tip_figures(tip, ref, **kw), _tip_figures(tip, ref, compiled=False, **kw)
        assert set(got) == set(ref_) == set(TIP_FIGURES)
        for k in TIP_FIGURES:
            np.testing.assert_array_equal(got[k], ref_[k], err_msg=f"{k} at k_eval={k_eval}, k_step={k_step}")
