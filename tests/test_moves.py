"""Moves commanded at run time (issue 30, item 2): the online generator of the profile and the feedforward
filters (11)/(12)/(21) equals the tables it replaces, holds a goal exactly for ever, and runs the same in
the engine (a scenario's ``moves``) and in the exported C (``<prefix>_move``): a held-out three-mass arm
(the ``new`` template, not shipped) runs three moves commanded at run time, replay-equal to its scenario,
and closed around the engine's plant through ctypes gives verify's figures."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess

import numpy as np
import pytest
from conftest import DESIGNS

import workbench
from workbench.control.moves import Move, move_generator, move_references
from workbench.control.profiles import filter_profile, make_profile

HELD_OUT_MOVES = """[[scenario]]
name = "three-moves"
payload = 0.055
controller = "nominal"
moves = [[0.0, 0.2, 2.79], [4.0, -0.1, 3.0], [8.5, 0.1, 2.79]]
duration = 16.0

"""


@pytest.fixture(scope="module")
def designed():
    """The two shipped general-scheme arms, designed: name → (spec, result)."""
    out = {}
    for name in ("feliu-two-mass", "three-mass-arm"):
        spec = workbench.load_design(DESIGNS / f"{name}.toml")
        out[name] = (spec, workbench.design(spec, optimise=False))
    return out


@pytest.mark.parametrize("name", ["feliu-two-mass", "three-mass-arm"])
def test_the_generator_is_the_tables_it_replaces(designed, name):
    # One move: every filter's output from the online recursion equals filter_profile's G(s)/s^r through a
    # ZOH at every tick. Tolerance 1e-10 of the output's peak: the profile's Taylor chain carries the move's
    # 1/tr² snap through four integrations (measured 1.7e-11 rad on P_p, 1e-11 on the filters, both arms).
    spec, res = designed[name]
    ff, Ti, To = res.feedforward, spec.inner.period, spec.outer.period
    gen = move_generator(ff, "quasi-parabolic", 0.2, Ti, To)
    L = 1500
    refs = move_references(gen, [Move(0, 0.3, 0.6)], L)
    prof = make_profile("quasi-parabolic", 0.3, 0.6, To, 0.2)
    t = np.arange(L) * Ti
    pairs = [("ref_p", ff.g_hat_prime), ("ref_s", ff.g_hat_second), ("tip", ff.filter)]
    pairs += [(("Th_p", j), g) for j, g in enumerate(ff.reference_prime)]
    pairs += [(("Th_s", j), g) for j, g in enumerate(ff.reference_second)]
    for key, g in pairs:
        ours = refs[key] if isinstance(key, str) else refs[key[0]][:, key[1]]
        table = filter_profile(g.num, g.den, prof, t)
        assert np.max(np.abs(ours - table)) <= 1e-10 * max(np.max(np.abs(table)), 1e-3), key
    np.testing.assert_allclose(refs["p0"], prof.derivatives(t)[0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(refs["p2"], prof.derivatives(t)[2], rtol=0, atol=1e-10 * np.max(np.abs(prof.derivatives(t)[2])))


def test_a_goal_is_held_exactly_for_ever(designed):
    # After a move the profile is set to (goal, 0, …) exactly: P_p is the goal to the last bit, and each
    # filter settles to G(0)·goal (its Taylor weight g_0 of P_p) — 100,000 ticks (5 min) later unchanged.
    spec, res = designed["three-mass-arm"]
    gen = move_generator(res.feedforward, "quasi-parabolic", 0.2, spec.inner.period, spec.outer.period)
    refs = move_references(gen, [Move(0, 0.2, 0.8), Move(400, -0.1, 0.5)], 100_000)
    assert np.all(refs["p0"][700:] == -0.1) and np.all(refs["p2"][700:] == 0.0)
    for name in ("ref_p", "ref_s"):
        f = gen.filters[name][0]
        assert abs(refs[name][-1] - f.g[0] * -0.1) <= 1e-14 and refs[name][-1] == refs[name][-50_000], name
    np.testing.assert_allclose(refs["Th_p"][-1], -0.1, rtol=1e-12)


@pytest.mark.parametrize(
    "name, overrides, scenario",
    [("three-mass-arm", {}, "move"), ("three-mass-arm", {"outer.delay": 1}, "move"), ("feliu-single-mass", {}, "nominal-54g")],
)
def test_a_run_time_move_is_the_table_move_commanded_later(name, overrides, scenario):
    # A scenario's move commanded at t = 0 at run time, on the general scheme (the three-mass arm, without and
    # with one outer period of computation delay) and on the minimum-phase loop (7)/(27) (the single-mass arm,
    # one period of delay). A table is advanced by the outer delay's lead, as a controller that knows its
    # move beforehand would be (sim/scenario.py's module doc); a command at run time cannot be anticipated:
    # its references are the table's, lead ticks later, to round-off, until the second move is commanded.
    # Without a delay the two runs are the same run.
    import dataclasses

    from workbench.sim.scenario import run_scenario

    spec = workbench.load_design(DESIGNS / f"{name}.toml", overrides)
    res = workbench.design(spec, optimise=False)
    table = next(sc for sc in spec.scenarios if sc.name == scenario)
    T, D = table.move_time, table.distance
    online = dataclasses.replace(table, name="moves", moves=((0.0, D, T), (T + 0.3, 0.0, T)))
    a, b = run_scenario(res, online), run_scenario(res, table)
    lead = a.loop[0].lead
    second = int(round((T + 0.3) / spec.inner.period))
    assert a.online[1] == ((0, D, T), (second, 0.0, T)) and lead == spec.outer.delay * a.loop[0].ko
    for field in ("ref_p", "ref_s", "Th_p", "Th_s", "p0", "p2"):
        ours, theirs = getattr(a.loop[1], field), getattr(b.loop[1], field)
        np.testing.assert_array_equal(ours[:lead], 0.0 * ours[:lead])
        scale = max(float(np.max(np.abs(theirs))), 1e-3)
        np.testing.assert_allclose(ours[lead : second + lead], theirs[:second], rtol=0, atol=1e-10 * scale, err_msg=field)
    if lead == 0:
        np.testing.assert_allclose(a.trace["tip"][0, :second], b.trace["tip"][0, :second], rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "moves, extra, line",
    [
        ("[[0.0, 0.2, 0.6], [0.5, 0.0, 0.6]]", "", "moves[1]: starts at 0.5 s, before the move before it ends (0.6 s)"),
        ("[[0.0, 0.2, 0.6], [1.0, 0.2, 0.6]]", "", "moves[1]: goes nowhere"),
        ("[[0.0, 0.2]]", "", "moves: has rows of 2 numbers"),
        ("[[0.0, 0.2, 0.6]]", "distance = 0.2\n", "distance: is given with moves"),
        ("[[0.5, 0.2, 2.5]]", "", "moves: the last move ends at 3 s, not before duration = 3 s"),
        ("[[0.0, 0.2, 0.6]]", 'experiment = "four-phase"\n', "moves: is given with experiment = 'four-phase'"),
        ("[[-1.0, 0.2, 0.6]]", "", "moves[0]: is [-1, 0.2, 0.6]"),
        ("[[0.0, 0.2, 0.0]]", "", "moves[0]: is [0, 0.2, 0]"),
    ],
)
def test_bad_moves_are_one_line(cli, tmp_path, moves, extra, line):
    text = (DESIGNS / "two-mass-observer.toml").read_text()
    start = text.index('name = "run-time-moves"')
    end = text.index("[[check]]", start)
    block = f'name = "run-time-moves"\npayload = 0.119050\ncontroller = "nominal"\nmoves = {moves}\nduration = 3.0\n{extra}\n'
    f = tmp_path / "bad.toml"
    f.write_text(text[:start] + block + text[end:])
    r = cli("verify", str(f), "--out", str(tmp_path / "out"))
    assert r.code == 2 and len(r.err.strip().splitlines()) == 1 and line in r.err, r.err
    assert "scenario.run-time-moves" in r.err and not (tmp_path / "out").exists()


#: The move API's answers: busy, bad goals and times, after a fault, on a table scenario; a hold.
API = r"""
#include <math.h>
#include <stdio.h>
#include "PREFIX.h"
int main(void) {
    static PREFIX_state s;
    PREFIX_inputs in = {0};
    PREFIX_outputs out;
    long k;
    PREFIX_init(&s, PREFIX_scenario("three-moves"), NULL);
    printf("%d", PREFIX_move(&s, 0.2, 2.0));
    printf(" %d", PREFIX_move(&s, 0.1, 1.0));                     /* busy: one at a time */
    for (k = 0; k < 300; k++) PREFIX_step(&s, &in, &out);
    PREFIX_hold(&s);
    double held = s.ring[(s.k + s.p->lead) % UPPER_RING][2 + 2 * UPPER_N];
    for (k = 0; k < 3000; k++) PREFIX_step(&s, &in, &out);
    printf(" %d %.17g %.17g", PREFIX_moving(&s), held, s.ring[(s.k + s.p->lead) % UPPER_RING][2 + 2 * UPPER_N]);
    printf(" %d %d %d %d", PREFIX_move(&s, NAN, 1.0), PREFIX_move(&s, 0.1, -1.0), PREFIX_move(&s, 0.1, 1e9),
           PREFIX_move(&s, 1e3, 1.0));
    in.theta_m = NAN;
    PREFIX_step(&s, &in, &out);
    printf(" %d", PREFIX_move(&s, 0.1, 1.0));                     /* faulted */
    PREFIX_init(&s, PREFIX_scenario("move"), NULL);
    printf(" %d\n", PREFIX_move(&s, 0.1, 1.0));                   /* a scenario of tables */
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc (on every machine here and in CI)")
def test_a_held_out_arm_runs_three_moves_commanded_at_run_time(cli, tmp_path):
    import ctypes

    from test_export import shim_library

    from workbench.metrics import overshoot, settling_time
    from workbench.sim.arm import arm_batch

    r = cli("new", "flexible-arm", "--masses", "3")
    assert r.code == 0
    i = r.out.index("[[scenario]]                     # the arm driven")
    f = tmp_path / "held-out.toml"
    f.write_text(r.out[:i] + HELD_OUT_MOVES + r.out[i:])
    r = cli("export", str(f), "--out", str(tmp_path / "c"), "--reports", str(tmp_path / "reports"), "--no-measure", "--json")
    assert r.code == 0, r.err
    m = json.loads(r.out)
    assert "three-moves" in m["scenarios"]
    folder, prefix = tmp_path / "c" / m["design"], m["prefix"]
    records = tmp_path / "reports" / m["design"]
    # replayed: the C's online generator is the engine's, to round-off (the flexible arm's rule, 1e-9)
    p = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", f"{prefix}.c", f"{prefix}_data.c", f"{prefix}_replay.c",
                        "-lm", "-o", "replay"], cwd=folder, capture_output=True, text=True)  # fmt: skip
    assert p.returncode == 0 and p.stderr == "", p.stderr
    out = subprocess.run([str(folder / "replay"), "three-moves"], stdin=open(records / "scenario-three-moves.csv"),
                         capture_output=True, text=True, check=True)  # fmt: skip
    rows = list(csv.DictReader(out.stdout.splitlines()))
    a = np.array([float(x["current"]) for x in rows])
    b = np.array([float(x["current_replay"]) for x in rows])
    assert len(rows) > 5000 and np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(a))
    np.testing.assert_allclose(
        [float(x["theta_mr_replay"]) for x in rows], [float(x["motor_ref"]) for x in rows], rtol=0, atol=1e-12
    )
    # the API: 0 started, 1 busy; after a hold nothing moves and the profile stays where it stopped;
    # bad goal or time 2; faulted 3; a table scenario 4
    P = prefix.upper()
    (folder / "api.c").write_text(API.replace("UPPER", P).replace("PREFIX", prefix))
    subprocess.run(["gcc", "-std=c99", "-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all", f"{prefix}.c", f"{prefix}_data.c",
                    "api.c", "-lm", "-o", "api"], cwd=folder, check=True)  # fmt: skip
    api = subprocess.run([str(folder / "api")], capture_output=True, text=True, check=True)
    assert api.stderr == ""
    started, busy, moving, held, later, nan, negative, long_, far, faulted, tables = api.stdout.split()
    assert (started, busy, moving) == ("0", "1", "0") and held == later and 0 < float(held) < 0.2
    assert (nan, negative, long_, far, faulted, tables) == ("2", "2", "2", "2", "3", "4")
    # closed around the engine's arm through ctypes: the tip is verify's at every tick, and so are its figures
    so = shim_library(folder, prefix)
    spec = workbench.load_design(f)
    arm, motor, n = spec.arm, spec.motor, spec.arm.n
    sc = next(s for s in spec.scenarios if s.name == "three-moves")
    masses = np.array([arm.masses], dtype=float)
    masses[0, -1] = sc.payload
    plant = arm_batch(masses, arm.stiffness, arm.input, arm.coupling, motor.inertia, motor.viscous, motor.torque_constant,
                      np.array([sc.coulomb]), np.array([sc.stiffness_scale]), spec.inner.period)  # fmt: skip
    st, ctl = plant.initial(), ctypes.c_void_p(so.shim_new(b"three-moves"))
    tip = np.empty(len(rows))
    for k in range(len(rows)):
        z = st.z[0]
        tip[k] = z[1 + n]
        current = so.shim_tick(ctl, z[0], (ctypes.c_double * n)(*z[2 : 2 + n]))
        assert current < 1e300, k
        st = plant.step(st, np.array([current]))
    np.testing.assert_allclose(tip, [float(x["tip"]) for x in rows], rtol=0, atol=1e-9)
    fig = next(s for s in json.loads((records / "verify.json").read_text())["scenarios"] if s["name"] == "three-moves")
    assert [mv["goal"] for mv in fig["moves"]] == [0.2, -0.1, 0.1] and fig["stable"] is True
    k0 = int(round(8.5 / spec.inner.period))  # settling and overshoot are the last move's, from its command
    t = np.arange(len(rows))[k0:] * spec.inner.period
    tip_ref = np.array([float(x["tip_ref"]) for x in rows])
    assert float(np.max(np.abs(tip - tip_ref))) == pytest.approx(fig["max_tip_error"], rel=1e-6)
    assert float(overshoot(tip[None, k0:], np.array([0.1]), np.array([-0.1]))[0]) == pytest.approx(fig["tip_overshoot"], abs=1e-9)
    ts = float(settling_time(t - t[0], tip[None, k0:], np.array([0.1]), y0=np.array([-0.1]), band=0.01)[0])
    assert (fig["tip_settling_time"] is None and not np.isfinite(ts)) or ts == pytest.approx(fig["tip_settling_time"], rel=1e-6)


def test_moves_at_run_time_run_on_the_one_compiled_loop(tmp_path):
    # numba compiles the closed loop once per layout of its arguments. The references of moves commanded at
    # run time are columns of one array; passed strided, they made a second compile of the whole loop
    # (~12 s from an empty cache: a cold verify of the three-mass arm and the observer design took 31.3 s,
    # now 16.6 s). A fresh process runs a scenario of each kind (run-time moves, a planned move, the
    # four-phase experiment, a Kalman filter) and ends with one compiled signature.
    import sys

    probe = (
        "import workbench\n"
        "from workbench.sim.kernels import run_members\n"
        "for name in ('three-mass-arm', 'two-mass-observer'):\n"
        f"    workbench.verify(workbench.load_design({str(DESIGNS)!r} + '/' + name + '.toml'))\n"
        "print(len(run_members.signatures))\n"
    )
    # (the numba loop: where this machine compiles C, the loop in lanes runs them, and numba compiles nothing)
    env = {**os.environ, "WORKBENCH_ENGINE": "numba"}
    p = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split()[-1] == "1", p.stdout
