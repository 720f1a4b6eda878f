"""Issue 28, item 5: the manipulator's step in SIMD lanes (workbench/sim/lanes.py) is casadi's step,
bit for bit: every operation it writes against casadi's own C, at each vector width, on
ordinary and hostile values; the whole engine against casadi's compiled step on a batch of members
that fills no group of lanes evenly; an operation it does not write falls back to casadi's C."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import DESIGNS

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None, reason="needs a C compiler")


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal to the last bit (the sign of a zero too); NaN where the other is NaN."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    nan = np.isnan(a)
    return bool(np.array_equal(nan, np.isnan(b)) and np.array_equal(a[~nan].view(np.int64), b[~nan].view(np.int64)))


def _every_operation():
    """An SX step with every operation the lanes write: states (3), a shared row (2), a member's
    parameters (2) → the states after the period and a log of one entry per operation."""
    import casadi as ca

    x, r, p = ca.SX.sym("x", 3), ca.SX.sym("r", 2), ca.SX.sym("p", 2)
    u, v, w = x[0], x[1], r[0] + p[0]
    log = [
        u + v, u - v, u * v, u / v, -u, 2 * u, u**2, 1 / u,
        ca.sin(u), ca.cos(u), ca.tan(v), ca.exp(v), ca.log(u), ca.sqrt(v), ca.fabs(u), ca.asin(u),
        ca.acos(v), ca.atan(u), ca.sinh(u), ca.cosh(v), ca.tanh(u), ca.floor(u), ca.ceil(v), ca.erf(u),
        ca.logic_not(u), ca.sign(u),
        u**v, u**1.5, ca.fmin(u, v), ca.fmax(u, w), ca.atan2(u, v), ca.fmod(u, v), ca.copysign(u, v),
        u < v, u <= v, u == v, u != v, ca.logic_and(u, v), ca.logic_or(u, w), ca.if_else(u < w, v, u),
        ca.sin(x[2]) * ca.cos(x[2]),  # a sin/cos pair: one sincos
    ]  # fmt: skip
    nxt = ca.vertcat(ca.sin(u) * p[1] + r[1], ca.cos(v) + w * 0.5, x[2] + 0.1 * ca.fmin(u, 1.0))
    return ca.Function("every", [x, r, p], [nxt, ca.vertcat(*log)])


def _casadi_run(fn, x, r, p):
    """casadi's own C (its code generator, compiled), member by member and period by period: the
    reference, which the engine ran before the lanes. (casadi's virtual machine differs from its C in
    one place: fmin and fmax of +0 and −0 give +0, C's fmin gives −0.)"""
    from workbench.sim.manipulator import compiled

    fn = compiled(fn)
    assert fn.class_name() == "External"
    nm, steps = x.shape[0], r.shape[0]
    log = np.empty((nm, steps, fn.numel_out(1)))
    x = x.copy()
    for m in range(nm):
        for k in range(steps):
            nxt, lg = fn(x[m], r[k], p[m])
            x[m], log[m, k] = np.asarray(nxt).ravel(), np.asarray(lg).ravel()
    return x, log


@pytest.mark.parametrize("lanes", [None, 2, 4])
def test_every_operation_in_lanes_is_casadis(lanes, tmp_path, monkeypatch):
    import casadi as ca

    from workbench.sim.lanes import _ops, lane_step

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    fn = _every_operation()
    vector, unary, binary = _ops()
    present = {fn.instruction_id(k) for k in range(fn.n_instructions())}
    assert set(vector) - {ca.OP_ASSIGN} | set(unary) | set(binary) <= present  # the test covers every table entry
    step = lane_step(fn, shared=(1,), log_output=1, lanes=lanes)
    assert step is not None and (lanes is None or step.lanes == lanes)
    rng = np.random.default_rng(28)
    nm, steps = 7, 4  # 7 members: the last group of lanes is not full
    x = rng.uniform(-1.5, 1.5, (nm, 3))
    x[1] = [0.0, -0.0, 0.5]  # zeros of both signs
    x[2] = [np.nan, 1.0, 0.2]
    x[3] = [np.inf, -np.inf, 0.3]
    x[4] = [-0.7, -2.0, 0.0]  # the square root and the logarithm of negatives, asin out of range
    r, p = rng.uniform(-1, 1, (steps, 2)), rng.uniform(-1, 1, (nm, 2))
    want_x, want_log = _casadi_run(fn, x, r, p)
    got_x, got_log = x.copy(), np.empty((nm, steps, fn.numel_out(1)))
    with np.errstate(all="ignore"):
        step.run([got_x], r, p, got_log, 0)
    assert _same_bits(got_log, want_log) and _same_bits(got_x, want_x)
    part = np.empty((nm, steps, 5))  # a window of the log's rows, as a sweep keeps them
    step.run([x.copy()], r, p, part, 8)
    assert _same_bits(part, want_log[..., 8:13])


def test_the_engine_in_lanes_is_casadis_compiled_step(monkeypatch):
    # The whole 9,001-period run of designs/hwang-3dof.toml for 7 members that differ in everything a
    # member carries (load, when it comes, whether the controller knows it, the length unit, the law):
    # the traces of the lanes and of casadi's compiled step are the same to the last bit.
    import workbench
    from workbench.sim.lanes import LaneStep
    from workbench.sim.manipulator import LAWS, UNITS, engine_step, simulate_manipulator

    d = workbench.design(workbench.load_design(DESIGNS / "hwang-3dof.toml"))
    lanes = engine_step(d)
    monkeypatch.setenv("WORKBENCH_NO_LANES", "1")
    casadi_c = engine_step(d)
    assert isinstance(lanes[0], LaneStep) and not isinstance(casadi_c[0], LaneStep)
    nm = 7
    kw = dict(
        loads=np.linspace(0.0, 5.0, nm), units=[list(UNITS)[i % 3] for i in range(nm)], laws=[LAWS[i % 3] for i in range(nm)],
        load_times=np.linspace(0.0, 3.0, nm), load_known=(np.arange(nm) % 2).astype(float),
    )  # fmt: skip
    runs = {}
    for name, step in (("lanes", lanes), ("casadi", casadi_c)):
        d.__dict__["_step"] = step
        runs[name] = (simulate_manipulator(d, trace=True, **kw), simulate_manipulator(d, trace=False, **kw))
    for a, b in zip(runs["lanes"], runs["casadi"], strict=True):
        for key in ("deviation", "torque", "q", "dq", "v", "k", "Kp", "Kv", "hand", "dr_s", "blowup_time"):
            assert _same_bits(getattr(a, key), getattr(b, key)), key


def test_an_operation_the_lanes_do_not_write_runs_casadis_c(monkeypatch):
    import casadi as ca

    import workbench
    from workbench.sim import lanes as L
    from workbench.sim.manipulator import engine_step

    x, r, p = ca.SX.sym("x"), ca.SX.sym("r"), ca.SX.sym("p")
    with pytest.raises(L.NotLaned, match="OP_HYPOT"):
        L.lane_source(ca.Function("f", [x, r, p], [ca.hypot(x, p), x]), 4, (1,), 1)

    def refuse(fn, *args, **kw):
        raise L.NotLaned("operation OP_HYPOT is not written in lanes")

    monkeypatch.setattr(L, "lane_step", refuse)
    step, _ = engine_step(workbench.design(workbench.load_design(DESIGNS / "hwang-3dof.toml")))
    assert isinstance(step, ca.Function)
