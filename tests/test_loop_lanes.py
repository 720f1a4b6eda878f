"""The closed loop in SIMD lanes (``workbench/sim/loop_lanes.c``) against the numba loop it ports
(``workbench/sim/kernels.py``'s ``run_members``), on every scenario of the shipped flexible-arm designs.

The lanes do not fuse a multiply and an add (``-ffp-contract=off``); numba's loop does where its CPU has
FMA. Where numba compiles for a CPU without FMA (``NUMBA_CPU_NAME=generic``, as ``.ci/run``'s second pass
runs this file), the two are the same IEEE operations in the same order: every trace, figure and blow-up
time is held equal, bit for bit. With FMA, they are held to the golden rule for simulated figures
(tests/test_golden.py: 1e-7 of the run's scale); a design whose encoder counts (a discontinuous loop)
only until the first reading across a count, and its Kalman-filter loop amplifies a last-bit difference
about 1.09× a step (measured: 1e-16 at step 16, 3e-4 A at step 192), so only its first 64 steps.
"""

from __future__ import annotations

import dataclasses as dc
import platform

import numba
import numpy as np
import pytest
from conftest import DESIGNS

import workbench
import workbench.sim.scenario as S
from workbench.native import cpu_flags
from workbench.sim import closed_loop
from workbench.sim.kernels import run_members, work_array
from workbench.sim.loop_lanes import lanes_and_flags, lanes_state

pytestmark = pytest.mark.skipif(lanes_state() == "off", reason="no C compiler: the numba loop is the only one")

FLEXIBLE = ["feliu-single-mass", "feliu-two-mass", "three-mass-arm", "two-mass-observer"]
TRACES = ("tip", "motor", "motor_ref", "current", "estimate", "masses", "measured")


def _numba_fuses() -> bool:
    """Whether numba's loop here may fuse multiply-adds: off x86-64 always (arm64's baseline has FMA), on
    x86-64 where it compiles for this CPU (not ``generic``) and the CPU has FMA."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return True
    return (numba.config.CPU_NAME or "host") != "generic" and "fma" in cpu_flags()


def _numba(*args):
    run_members(*args, work_array(args[9].z.shape[1]))  # closed_loop.advance's arguments, and numba's scratch


@pytest.fixture(scope="module")
def designs():
    return {name: (spec, workbench.design(spec, optimise=False)) for name in FLEXIBLE
            for spec in [workbench.load_design(DESIGNS / f"{name}.toml")]}  # fmt: skip


def _both(monkeypatch, res, sc, **kw):
    runs = []
    for engine in (_numba, closed_loop.advance):
        monkeypatch.setattr(S, "advance", engine)
        runs.append(S.run_scenario(res, sc, trace=True, **kw))
    return runs


def _members(B: int) -> dict:
    """B members (not a multiple of the lanes: the last group has idle lanes), payload and friction varied."""
    rng = np.random.default_rng(7)
    return {"payload": rng.uniform(0.05, 0.4, B), "coulomb": rng.uniform(0.0, 0.4, B)}


def _compare(a, b, quantised: bool, fused: bool):
    for key in TRACES:
        x, y = np.asarray(a.trace[key]), np.asarray(b.trace[key])
        if not fused:
            assert np.array_equal(x, y, equal_nan=True), key
            continue
        if quantised:
            x, y = x[:, :64], y[:, :64]
        assert np.array_equal(np.isnan(x), np.isnan(y)), key
        scale = float(np.nanmax(np.abs(x))) if np.isfinite(x).any() else 0.0
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-7 * scale + 1e-10, equal_nan=True, err_msg=key)
    if not fused or not quantised:
        for k, v in a.figures.items():
            va, vb = np.asarray(v, dtype=float), np.asarray(b.figures[k], dtype=float)
            if fused:
                np.testing.assert_allclose(vb, va, rtol=1e-7, atol=1e-10, equal_nan=True, err_msg=k)
            else:
                assert np.array_equal(va, vb, equal_nan=True), k


@pytest.mark.parametrize("name", FLEXIBLE)
def test_lanes_run_every_scenario_as_the_numba_loop(designs, monkeypatch, name):
    spec, res = designs[name]
    quantised = spec.sensors.encoder_resolution > 0
    W = lanes_and_flags()[0]
    for sc in spec.scenarios:
        a, b = _both(monkeypatch, res, sc, **_members(W + 3))
        _compare(a, b, quantised, _numba_fuses())


def test_members_that_blow_up_stop_where_the_numba_loop_stops_them(monkeypatch):
    # The single-mass arm's nominal loop at 15 g (Fig. 14: unstable below 15.73 g) with a 100 A amplifier:
    # members of one group of lanes blow up at different steps (measured: 0.07-0.57 s), others do not.
    spec = workbench.load_design(DESIGNS / "feliu-single-mass.toml")
    spec = dc.replace(spec, motor=dc.replace(spec.motor, current_limit=100.0))
    res = workbench.design(spec, optimise=False)
    sc = next(s for s in spec.scenarios if s.name == "nominal-15g")
    payload = np.resize([0.005, 0.010, 0.015, 0.02, 0.03, 0.05, 0.1], 2 * lanes_and_flags()[0] + 1)
    a, b = _both(monkeypatch, res, sc, payload=payload)
    blown = np.isfinite(np.asarray(a.figures["blowup_time"], dtype=float))
    assert blown.any() and not blown.all()  # the case this test is for: both kinds in one group of lanes
    ta, tb = (np.asarray(r.figures["blowup_time"], dtype=float) for r in (a, b))
    if _numba_fuses():  # a growing loop amplifies the last bits (7 % of its samples differ by 1e-6): the
        # same members blow up, within two steps of each other (the growth's time is logarithmic in them)
        assert np.array_equal(np.isnan(ta), np.isnan(tb))
        np.testing.assert_allclose(tb, ta, rtol=0, atol=2 * spec.inner.period + 1e-12)
    else:
        _compare(a, b, False, False)


def test_a_noisy_scenario_reads_each_members_own_draws(designs, monkeypatch):
    spec, res = designs["feliu-two-mass"]
    sc = spec.scenarios[0]
    B = lanes_and_flags()[0] + 1
    a, b = _both(monkeypatch, res, sc, noise=np.linspace(0.0, 2e-3, B), **_members(B))
    assert not np.array_equal(a.trace["measured"][1], a.trace["masses"][1])  # the noise is on
    _compare(a, b, False, _numba_fuses())


@pytest.mark.parametrize("name", ["feliu-single-mass", "feliu-two-mass", "three-mass-arm"])
def test_every_vector_width_gives_the_same_bits(designs, monkeypatch, name):
    # A lane's IEEE operations do not depend on its neighbours: the loop built for two lanes (the baseline
    # SSE2 of x86-64, no flags) gives this CPU's lanes' numbers bit for bit. The events' products run in
    # registers of eight doubles for one and two masses (D = 6, 8) and of sixteen for three (D = 10).
    import workbench.sim.loop_lanes as LL

    spec, res = designs[name]
    sc = spec.scenarios[0]
    kw = _members(11)
    monkeypatch.setattr(S, "advance", closed_loop.advance)
    here = S.run_scenario(res, sc, trace=True, **kw)
    build = LL._build()
    monkeypatch.setattr(LL, "_build", lambda: (build[0], (*build[1][:2], "-DW=2"), "loop-w2", build[3]))
    LL.lane_loop.cache_clear()
    try:
        assert LL.lane_loop() is not None
        two = S.run_scenario(res, sc, trace=True, **kw)
    finally:
        monkeypatch.undo()
        LL.lane_loop.cache_clear()
    for key in TRACES:
        assert np.array_equal(here.trace[key], two.trace[key], equal_nan=True), key


def test_the_c_loop_numbers_the_experiments_and_sums_as_python_does():
    # loop_lanes.c writes the experiment codes and the estimator sums' columns as literals
    import re

    from workbench.control import experiment
    from workbench.sim import kernels
    from workbench.sim.loop_lanes import _SOURCE

    src = _SOURCE.read_text()
    codes = dict(re.findall(r"(MOVE|FOUR_PHASE|IDENTIFICATION) = (\d+)", src))
    assert {k: int(v) for k, v in codes.items()} == {
        "MOVE": experiment.MOVE, "FOUR_PHASE": experiment.FOUR_PHASE, "IDENTIFICATION": experiment.IDENTIFICATION,
    }  # fmt: skip
    assert "enum { F1, F2, F_PREV, NUM, DEN };" in src
    assert (kernels.F1, kernels.F2, kernels.F_PREV, kernels.NUM, kernels.DEN) == (0, 1, 2, 3, 4)


@pytest.mark.parametrize("law", ["sign", "deadband", "smooth", "error"])
def test_every_friction_law_of_the_compensation(monkeypatch, law):
    # the shipped designs do not use every law of (4) (workbench.control.laws.FRICTION_LAWS)
    spec = workbench.load_design(DESIGNS / "feliu-two-mass.toml")
    spec = dc.replace(spec, inner=dc.replace(spec.inner, compensation=law))
    res = workbench.design(spec, optimise=False)
    a, b = _both(monkeypatch, res, spec.scenarios[0], **_members(lanes_and_flags()[0] + 1))
    _compare(a, b, False, _numba_fuses())


@pytest.mark.parametrize(
    "variant",
    ["velocity-estimator", "immediate-compensation", "no-inner-delay", "two-inner-delays", "outer-delay"],
)
def test_the_loops_options_the_shipped_designs_leave_alone(monkeypatch, variant):
    # the estimator of Θ̇ (Sec. 5.1), (4) added after the computation delay, the delay lines' lengths
    spec = workbench.load_design(DESIGNS / "feliu-two-mass.toml")
    sc = spec.scenarios[0]
    if variant == "velocity-estimator":
        sc = dc.replace(sc, estimator="velocity")
    elif variant == "immediate-compensation":
        spec = dc.replace(spec, inner=dc.replace(spec.inner, compensation_timing="immediate"))
    elif variant == "outer-delay":
        spec = dc.replace(spec, outer=dc.replace(spec.outer, delay=1))
    else:
        spec = dc.replace(spec, inner=dc.replace(spec.inner, delay=0 if variant == "no-inner-delay" else 2))
    res = workbench.design(spec, optimise=False)
    a, b = _both(monkeypatch, res, sc, **_members(lanes_and_flags()[0] + 1))
    _compare(a, b, False, _numba_fuses())


def test_the_loop_stays_inside_its_buffers_under_address_sanitizer(designs, tmp_path):
    # The events' products read a column of a lane's tables as a whole vector of 8 or 16 doubles, past the
    # column's end (the lanes past D are never used); the tables' buffer is padded for the last column of
    # the last lane. Built with -fsanitize=address and run on one to three masses, in batches that leave
    # lanes idle, the loop must read and write nothing outside what it allocated or was given. (The designs
    # go to the sanitized process pickled: designing under the sanitizer's allocator takes a minute.)
    import os
    import pickle
    import shutil
    import subprocess
    import sys

    gcc = shutil.which("gcc")
    libasan = subprocess.run([gcc, "-print-file-name=libasan.so"], capture_output=True, text=True).stdout.strip() if gcc else ""
    if not libasan or not os.path.isabs(libasan):
        pytest.skip("no gcc with AddressSanitizer")
    cases = tmp_path / "cases.pickle"
    cases.write_bytes(
        pickle.dumps(
            [(designs[n][1], designs[n][0].scenarios[0]) for n in ("feliu-single-mass", "feliu-two-mass", "three-mass-arm")]
        )
    )
    script = tmp_path / "asan_loop.py"
    script.write_text(
        "import pickle, sys\n"
        "import numpy as np\n"
        "import workbench.sim.loop_lanes as LL\n"
        "from workbench.sim.scenario import run_scenario\n"
        "src, flags, stem, ver = LL._build()\n"
        "LL._build = lambda: (src, (*flags, '-fsanitize=address', '-fno-omit-frame-pointer'), 'loop-asan', ver + '-asan')\n"
        "assert LL.lane_loop() is not None\n"
        "for res, sc in pickle.loads(open(sys.argv[1], 'rb').read()):\n"
        "    rng = np.random.default_rng(0)\n"
        "    for B in (1, 11):\n"
        "        run_scenario(res, sc, payload=rng.uniform(0.5, 2.0, B) * float(res.spec.arm.masses[-1]),\n"
        "                     coulomb=rng.uniform(0.1, 0.4, B), trace=False)\n"
        "print('clean')\n"
    )
    env = {**os.environ, "LD_PRELOAD": libasan, "ASAN_OPTIONS": "detect_leaks=0"}
    p = subprocess.run([sys.executable, str(script), str(cases)], capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0 and p.stdout.strip().endswith("clean"), (p.stdout + p.stderr)[-3000:]
