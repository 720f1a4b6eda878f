"""Benchmark: the batched engine against a python-control loop, in one run.

    python3 benchmarks/bench_engine.py            # about a minute on 2 cores

(a) the workbench engine on the two-mass adaptive scenario (four-phase experiment:
    friction with stiction events, current saturation, 3 ms inner and 6 ms outer
    loops, the (18) estimator) at batch sizes 1, 100, 1,000 and 10,000 (payload and
    Coulomb friction varied, the same members in every batch), and where a batch's time goes;
(b) the same per-sample plant work written with python-control: a discrete
    ``nlsys`` at the inner period whose update runs the inner loop of Fig. 3, the
    compensation (4), the amplifier's limit and the same exact friction step,
    driven by ``input_output_response`` with the outer loop's θ_mr replayed
    from (a) (so (b) does slightly *less* work per sample than (a)).

(c) ``workbench sweep``'s wall time for 10,000 samples of that scenario: the library
    call in this (warm) process with one and two worker processes, and the command in a
    fresh process (its ``wall_s`` from ``--json`` and the whole command), its base design read
    from the disk cache as a second sweep of the file reads it, and designed (a file's first sweep).

(d) ``workbench sweep designs/hwang-3dof.toml`` over 1,000 loads in a fresh process (the manipulator's
    engine: 9,001 periods a sample).

(e) a fresh command's floor: the interpreter's start and a worker's start of the engine (the closed
    loop's modules imported and its cached library loaded; numba only where the numba loop runs), which no schedule of the command can avoid; set against
    the library call they bound the fresh sweep's ratio from below.

Also: ``workbench --help`` and ``workbench design designs/feliu-two-mass.toml``
against ``python -c "import control"``. Every fresh process runs on the package's bytecode, compiled first
(``compileall``) as an installed package has it; what compiling the package from source would add to each
(this machine sets ``PYTHONDONTWRITEBYTECODE=1``) is printed beside them. Prints per-simulation times and ratios, then issue 28's targets,
each against its bound, met or not.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from workbench.cli import one_blas_thread  # noqa: E402

one_blas_thread()  # as every command runs (the library calls here and their CLI twins alike)

import numpy as np  # noqa: E402


def _members(B: int) -> dict:
    """The first B of one draw of 10,000 members (payload and Coulomb friction): every batch runs the same ones."""
    rng = np.random.default_rng(0)
    p, c = rng.uniform(0.07, 0.35, 10_000), rng.uniform(0.1, 0.4, 10_000)
    return {"payload": p[:B], "coulomb": c[:B]} if B > 1 else {}


def engine(res, sc, B: int, repeats: int = 1) -> float:
    """Seconds per simulation of a batch of B (the best of ``repeats`` runs)."""
    from workbench.sim.scenario import run_scenario

    kw = _members(B)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_scenario(res, sc, trace=False, **kw)
        best = min(best, time.perf_counter() - t0)
    return best / B


def split(res, sc, B: int) -> dict:
    """Where one batch's time goes: the compiled loop, the figures, the members' arms (their flow tables)."""
    import workbench.sim.scenario as S

    spent = dict.fromkeys(("loop", "figures", "arms"), 0.0)
    originals = {name: getattr(S, name) for name in ("advance", "_figures", "arm_batch")}

    def timed(key, fn):
        def run(*a, **k):
            t0 = time.perf_counter()
            out = fn(*a, **k)
            spent[key] += time.perf_counter() - t0
            return out

        return run

    S.advance, S._figures, S.arm_batch = (timed(k, originals[n]) for k, n in
                                           (("loop", "advance"), ("figures", "_figures"), ("arms", "arm_batch")))  # fmt: skip
    try:
        t0 = time.perf_counter()
        S.run_scenario(res, sc, trace=False, **_members(B))
        spent["whole"] = time.perf_counter() - t0
    finally:
        for name, fn in originals.items():
            setattr(S, name, fn)
    return spent


def python_control_loop(res, sc) -> tuple[float, float]:
    """python-control's ``nlsys`` + ``input_output_response`` running the same closed inner loop: the
    inner controller of Fig. 3 with the compensation (4), the amplifier's limit, and the true arm's step
    with its friction events, replaying the engine's θ_mr. Returns (seconds, max |θ_m − the engine's θ_m|).

    The update is frozen here, in plain numpy and Python floats: it calls nothing of workbench's but the
    compiled arm step (the physics, :func:`workbench.sim.kernels.step_kernel`, on flow tables built
    before the clock starts). Before the fourteenth session it called workbench's own Python wrappers
    (``ArmBatch.step``, ``fig3_step``, the records they build), 70 % of its time under the profiler, so
    "python-control's time" moved whenever they were refactored (docs/explanation/performance.md).
    """
    import control as ct

    from workbench.sim.arm import arm_batch
    from workbench.sim.kernels import step_kernel
    from workbench.sim.scenario import run_scenario

    spec = res.spec
    arm, motor, inner = spec.arm, spec.motor, spec.inner
    run = run_scenario(res, sc, trace=True)
    ref, motor_trace = run.trace["motor_ref"][0], run.trace["motor"][0]  # the outer loop's θ_mr, replayed
    masses = np.array(arm.masses)[None, :].copy()
    masses[0, -1] = sc.payload
    plant = arm_batch(
        masses,
        arm.stiffness,
        arm.input,
        arm.coupling,
        motor.inertia,
        motor.viscous,
        motor.torque_constant,
        np.array([sc.coulomb]),
        np.array([1.0]),
        inner.period,
    )
    (a0, a1), (b0, b1) = (float(c) for c in inner.A), (float(c) for c in inner.B)
    H, h = np.asarray(arm.coupling[:-1], dtype=float), float(arm.coupling[-1])
    d, n, nd = plant.d, arm.n, inner.delay
    flows, coulomb = plant.flows, np.ascontiguousarray(plant.coulomb)
    Ti, K, CF, imax = float(inner.period), float(motor.torque_constant), float(motor.coulomb), float(motor.current_limit)
    delayed = inner.compensation_timing == "delayed"  # (4) waits the computation delay with v (Sec. 6.1.1)

    def update(t, x, u, params):
        # x = [z (d), mode, θ_m(k−1), e(k−1), the delay line (nd), θ_m(k−1) for ω̂]
        z, mode = np.ascontiguousarray(x[None, :d]), x[d : d + 1].copy()
        th_m = float(x[0])
        e = float(u[0]) - (b0 * th_m + b1 * float(x[d + 1]))  # Fig. 3: e = θ_mr − B(z)θ_m
        w_hat = (th_m - float(x[-1])) / Ti
        ic = (float(x[2 : 2 + n] @ H) + h * th_m + CF * float(np.sign(w_hat))) / K  # (4)
        v_new = a0 * e + a1 * float(x[d + 2]) + (ic if delayed else 0.0)  # v = A(z)e (+ i_c, waiting with it)
        line = x[d + 3 : d + 3 + nd]
        v, line_next = (float(line[0]), [*line[1:], v_new]) if nd else (v_new, [])
        i = min(max(v + (0.0 if delayed else ic), -imax), imax)
        zn, mn, _ = step_kernel(z, mode, np.array([i]), coulomb, flows)
        return np.concatenate([zn[0], mn, [th_m, e], line_next, [th_m]])

    nx = d + 3 + nd + 1
    loop = ct.nlsys(update, None, inputs=1, outputs=nx, states=nx, dt=inner.period, name="arm_loop")
    T = np.arange(len(ref)) * inner.period
    t0 = time.perf_counter()
    out = ct.input_output_response(loop, T, ref[None, :], np.zeros(nx))
    took = time.perf_counter() - t0
    return took, float(np.max(np.abs(np.asarray(out.outputs)[0] - motor_trace)))


def cli_times() -> dict:
    def wall(cmd, reps=5):
        best = np.inf
        for _ in range(reps):
            t0 = time.perf_counter()
            subprocess.run(cmd, cwd=ROOT, capture_output=True, check=False)
            best = min(best, time.perf_counter() - t0)
        return best

    exe = [sys.executable, "-m", "workbench"]
    return {
        "workbench --help": wall([*exe, "--help"]),
        "workbench design --help": wall([*exe, "design", "--help"]),
        'python -c "import control"': wall([sys.executable, "-c", "import control"]),
        "workbench design feliu-two-mass": wall([*exe, "design", "designs/feliu-two-mass.toml", "--out", "/tmp/wb-bench"]),
    }


def _sweep_wall() -> dict:
    """``workbench sweep``'s own wall time (design + samples) for 10,000 samples, 1 and 2 workers."""
    import workbench
    import workbench.stages.sweep as S

    spent = {}
    orig = S._run_local

    def timed(*a, **k):
        t0 = time.perf_counter()
        out = orig(*a, **k)
        spent["samples"] = time.perf_counter() - t0
        return out

    S._run_local = timed
    spec = workbench.load_design(ROOT / "designs/feliu-two-mass.toml")
    v = [S.parse_vary("payload=0.07:0.35"), S.parse_vary("coulomb=0.1:0.4")]
    out = {}
    for jobs in (1, 2):
        r = S.sweep(spec, "adaptive-54g", v, 10_000, jobs=jobs)
        out[jobs] = (r.wall_s, spent["samples"])
    S._run_local = orig
    return out


#: What a sweep command imports of the package before its first sample (its bytecode's cost is measured).
_COMMAND_MODULES = (
    "workbench.cli, workbench.stages.sweep, workbench.stages.load, workbench.stages.publish, "
    "workbench.sim.scenario, workbench.synthesis.pipeline, workbench.analysis.loop"
)


def _bytecode() -> float:
    """Compile the package's bytecode (``compileall``, into its ``__pycache__`` folders) as an installed
    package has it, and return what a fresh command pays without it (best of 5): the package's modules
    imported from source against from bytecode, after numpy, typer and rich (their own bytecode either way).
    This machine sets ``PYTHONDONTWRITEBYTECODE=1``, so without this step every command of the benchmark
    compiled the package's modules anew, a cost a user's install does not have."""
    import compileall
    import os
    import tempfile

    compileall.compile_dir(str(ROOT / "workbench"), quiet=1)
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    best = {}
    with tempfile.TemporaryDirectory() as empty:
        for mode, prefix in (("source", f"sys.pycache_prefix = {empty!r}"), ("bytecode", "pass")):
            probe = (
                "import sys, time, numpy, typer, rich.console, rich.table, multiprocessing.pool; "
                f"{prefix}; t = time.perf_counter(); import {_COMMAND_MODULES}; print(time.perf_counter() - t)"
            )
            runs = [float(subprocess.run([sys.executable, "-c", probe], cwd=ROOT, env=env, capture_output=True, text=True,
                                         check=True).stdout) for _ in range(5)]  # fmt: skip
            best[mode] = min(runs)
    return best["source"] - best["bytecode"]


def _sweep_cli(cached: bool = True) -> tuple[float, float]:
    """``workbench sweep … --samples 10000 --json`` in a fresh process (best of 3): (its wall_s, the whole
    command). ``cached``: its base design read from the disk cache, as a second sweep of the file reads it
    (the library calls above stored it); else designed (``WORKBENCH_NO_CACHE=1``, a file's first sweep)."""
    import json
    import os

    cmd = [sys.executable, "-m", "workbench", "sweep", "designs/feliu-two-mass.toml", "--scenario", "adaptive-54g"]
    cmd += ["--vary", "payload=0.07:0.35", "--vary", "coulomb=0.1:0.4", "--samples", "10000", "--json", "--out", "/tmp/wb-bench"]
    env = {k: v for k, v in os.environ.items() if k != "WORKBENCH_NO_CACHE"}
    if not cached:
        env["WORKBENCH_NO_CACHE"] = "1"
    if cached:  # a second sweep of the file: the first stores its base (the library calls above loaded the
        # file by another path, which is part of the key: a design's errors name the file they came from)
        subprocess.run(cmd, cwd=ROOT, capture_output=True, check=True, env=env)
    best = (np.inf, np.inf)
    for _ in range(3):
        t0 = time.perf_counter()
        out = json.loads(subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True, env=env).stdout)
        total = time.perf_counter() - t0
        assert out["design_cached"] is cached, out["design_cached"]
        best = min(best, (out["wall_s"], total))
    return best


def _worker_floor() -> tuple[float, float]:
    """What a fresh command cannot avoid before its first sample (best of 5): (the interpreter's start,
    ``python -c pass``; a worker's start of the engine: the closed loop's import (numba's only where its loop
    runs) and the cached engine loaded, timed inside a process that has numpy already, as a forked worker has)."""
    probe = (
        "import time, numpy; t = time.perf_counter(); from workbench.sim.closed_loop import warm; warm(); "
        "print(time.perf_counter() - t)"
    )
    start, floor = np.inf, np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        start = min(start, time.perf_counter() - t0)
        out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        floor = min(floor, float(out))
    return start, floor


def _hwang_sweep() -> float:
    """``workbench sweep designs/hwang-3dof.toml … --samples 1000 --json`` in a fresh process: the whole command (s)."""
    cmd = [sys.executable, "-m", "workbench", "sweep", "designs/hwang-3dof.toml", "--scenario", "loaded-3kg-unknown"]
    cmd += ["--vary", "load=0:6", "--samples", "1000", "--json", "--out", "/tmp/wb-bench"]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0


def main() -> None:
    import workbench

    res = workbench.design(workbench.load_design(ROOT / "designs/feliu-two-mass.toml"), optimise=False)
    sc = next(s for s in res.spec.scenarios if s.name == "adaptive-54g")
    steps = int(round(sc.duration / res.spec.inner.period))
    print(f"two-mass adaptive scenario (four-phase, {sc.duration:g} s, {steps} inner steps)")
    first = engine(res, sc, 1)  # loads the compiled loop (its on-disk cache; compiles it the first time)
    print(f"  first simulation of the process (loads the compiled kernel): {first * 1e3:9.1f} ms")
    per = {B: engine(res, sc, B, repeats=2 if B == 10_000 else 5) for B in (1, 100, 1_000, 10_000)}
    parts = {B: split(res, sc, B) for B in (1_000, 10_000)}
    pcs = [python_control_loop(res, sc) for _ in range(3)]  # best of three: the machine is shared
    pc, pc_dev = min(t for t, _ in pcs), max(dv for _, dv in pcs)
    sweep_wall = _sweep_wall()
    for B, t in per.items():
        print(f"  workbench engine, batch {B:>6}: {t * 1e3:9.3f} ms per simulation ({t * B:7.2f} s wall)")
    for B, sp in parts.items():
        print(
            f"  batch {B:>6} per simulation: the compiled loop {sp['loop'] / B * 1e3:.3f} ms, the figures "
            f"{sp['figures'] / B * 1e3:.3f} ms, the arms' flow tables {sp['arms'] / B * 1e3:.3f} ms, "
            f"the rest {(sp['whole'] - sp['loop'] - sp['figures'] - sp['arms']) / B * 1e3:.3f} ms"
        )
    print(
        f"  python-control nlsys + input_output_response: {pc * 1e3:9.3f} ms per simulation "
        f"({pc / steps * 1e6:.0f} µs a step; its θ_m within {pc_dev:.1e} rad of the engine's)"
    )
    for B, t in per.items():
        print(f"  ratio python-control / engine at batch {B:>6}: {pc / t:8.1f}x")
    for jobs, (total, samples) in sweep_wall.items():
        print(
            f"  10,000-sample sweep, --jobs {jobs}: {total:6.2f} s (samples {samples:.2f} s, design and checks {total - samples:.2f} s)"
        )
    compile_cost = _bytecode()
    print(
        f"  (fresh processes below run on the package's bytecode, as installed; from source, as this machine's "
        f"PYTHONDONTWRITEBYTECODE=1 left it, each would take {compile_cost:.3f} s more)"
    )
    wall, command = _sweep_cli()
    print(
        f"  workbench sweep --samples 10000 in a fresh process (best of 3), its base design cached: wall_s {wall:.2f} s, "
        f"whole command {command:.2f} s"
    )
    wall0, command0 = _sweep_cli(cached=False)
    print(
        f"  the same, designed (a file's first sweep; WORKBENCH_NO_CACHE=1): wall_s {wall0:.2f} s, whole command {command0:.2f} s"
    )
    start, floor = _worker_floor()
    print(
        f"  a fresh command's least fixed cost: the interpreter {start:.3f} s + a worker's engine start {floor:.3f} s; "
        f"with nothing else it would be {(start + floor + sweep_wall[2][0]) / sweep_wall[2][0]:.2f}x the library call"
    )
    hwang = _hwang_sweep()
    print(f"  workbench sweep designs/hwang-3dof.toml --samples 1000 (load 0–6 kg) in a fresh process: {hwang:.1f} s")
    print("CLI start-up and design (best of 5):")
    cli = cli_times()
    for k, v in cli.items():
        print(f"  {k:40s} {v:6.3f} s")
    lib2 = sweep_wall[2][0]
    control = cli['python -c "import control"']
    targets(
        [
            ("python-control / engine per simulation, batch 10,000", pc / per[10_000], ">=", 1000.0, "x"),
            ("engine per simulation, batch 10,000 / batch 1,000", per[10_000] / per[1_000], "<=", 1.1, "x"),
            ("fresh sweep command / library call (2 workers)", command / lib2, "<=", 1.3, "x"),
            ("fresh sweep command - (import control + library call)", command - (control + lib2), "<=", 0.0, "s"),
            ("the same, designed: - (import control + library call)", command0 - (control + lib2), "<=", 0.0, "s"),
            ("workbench --help", cli["workbench --help"], "<=", 0.3, "s"),
            ("workbench design / import control", cli["workbench design feliu-two-mass"] / control, "<=", 1.5, "x"),
            ("a 1,000-sample Hwang sweep, fresh command", hwang, "<=", 10.0, "s"),
        ]
    )


def targets(rows) -> None:
    """Issue 28's targets, each measured in this run against its bound (the benchmark is the judge; the
    roofline, the million samples and the Hwang sweep are measured elsewhere or not yet: said so)."""
    print("Targets (issue 28), measured in this run:")
    for name, value, op, bound, unit in rows:
        met = value >= bound if op == ">=" else value <= bound
        print(f"  {name:56s} {value:9.3g} {unit}  (target {op} {bound:g} {unit})  {'met' if met else 'NOT met'}")
    for name in ("the engine's step within 3x of the roofline (benchmarks/bench_roofline.py)",
                 "1,000,000 samples (benchmarks/bench_million.py)"):  # fmt: skip
        print(f"  {name:74s} measured by that script")


if __name__ == "__main__":
    main()
