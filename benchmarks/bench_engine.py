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
    fresh process (its ``wall_s`` from ``--json``, which includes python-control's first
    import inside the design, and the whole command).

(d) ``workbench sweep designs/hwang-3dof.toml`` over 1,000 loads in a fresh process (the manipulator's
    engine: 9,001 periods a sample).

Also: ``workbench --help`` and ``workbench design designs/feliu-two-mass.toml``
against ``python -c "import control"``. Prints per-simulation times and ratios, then issue 28's targets,
each against its bound, met or not.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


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
    originals = {name: getattr(S, name) for name in ("run_members", "_figures", "arm_batch")}

    def timed(key, fn):
        def run(*a, **k):
            t0 = time.perf_counter()
            out = fn(*a, **k)
            spent[key] += time.perf_counter() - t0
            return out

        return run

    S.run_members, S._figures, S.arm_batch = (timed(k, originals[n]) for k, n in
                                               (("loop", "run_members"), ("figures", "_figures"), ("arms", "arm_batch")))  # fmt: skip
    try:
        t0 = time.perf_counter()
        S.run_scenario(res, sc, trace=False, **_members(B))
        spent["whole"] = time.perf_counter() - t0
    finally:
        for name, fn in originals.items():
            setattr(S, name, fn)
    return spent


def python_control_loop(res, sc) -> float:
    import control as ct

    from workbench.sim.arm import ArmState, arm_batch
    from workbench.sim.motor_loop import InnerControllerState, inner_controller_step
    from workbench.sim.scenario import run_scenario

    spec = res.spec
    arm, motor, inner = spec.arm, spec.motor, spec.inner
    ref = run_scenario(res, sc, trace=True).trace["motor_ref"][0]  # the outer loop's θ_mr, replayed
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
    A_in, B_in = np.array(inner.A), np.array(inner.B)
    H, h = np.asarray(arm.coupling[:-1]), float(arm.coupling[-1])
    d, n, nd = plant.d, arm.n, inner.delay

    def update(t, x, u, params):
        z, mode = x[:d][None, :], x[d : d + 1]
        ctl = InnerControllerState(theta_m_prev=x[d + 1 : d + 2], e_prev=x[d + 2 : d + 3], line=x[d + 3 : d + 3 + nd][None, :])
        th_m = z[:, 0]
        ctl, v = inner_controller_step(ctl, np.array([u[0]]), th_m, A_in, B_in)
        w_hat = (th_m - x[-1]) / inner.period
        ic = (z[:, 2 : 2 + n] @ H + h * th_m + motor.coulomb * np.sign(w_hat)) / motor.torque_constant
        i = np.clip(v + ic, -motor.current_limit, motor.current_limit)
        st = plant.step(ArmState(z=z, mode=mode), i)
        return np.concatenate([st.z[0], st.mode, ctl.theta_m_prev, ctl.e_prev, ctl.line[0], th_m])

    nx = d + 3 + nd + 1
    loop = ct.nlsys(update, None, inputs=1, outputs=nx, states=nx, dt=inner.period, name="arm_loop")
    T = np.arange(len(ref)) * inner.period
    t0 = time.perf_counter()
    ct.input_output_response(loop, T, ref[None, :], np.zeros(nx))
    return time.perf_counter() - t0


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


def _sweep_cli() -> tuple[float, float]:
    """``workbench sweep … --samples 10000 --json`` in a fresh process: (its wall_s, the whole command)."""
    import json

    cmd = [sys.executable, "-m", "workbench", "sweep", "designs/feliu-two-mass.toml", "--scenario", "adaptive-54g"]
    cmd += ["--vary", "payload=0.07:0.35", "--vary", "coulomb=0.1:0.4", "--samples", "10000", "--json", "--out", "/tmp/wb-bench"]
    best = (np.inf, np.inf)
    for _ in range(3):
        t0 = time.perf_counter()
        out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True).stdout
        total = time.perf_counter() - t0
        best = min(best, (json.loads(out)["wall_s"], total))
    return best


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
    first = engine(res, sc, 1)  # loads the compiled arm kernel (numba's on-disk cache; compiles it the first time)
    print(f"  first simulation of the process (loads the compiled kernel): {first * 1e3:9.1f} ms")
    per = {B: engine(res, sc, B, repeats=2 if B == 10_000 else 5) for B in (1, 100, 1_000, 10_000)}
    parts = {B: split(res, sc, B) for B in (1_000, 10_000)}
    pc = python_control_loop(res, sc)
    sweep_wall = _sweep_wall()
    for B, t in per.items():
        print(f"  workbench engine, batch {B:>6}: {t * 1e3:9.3f} ms per simulation ({t * B:7.2f} s wall)")
    for B, sp in parts.items():
        print(
            f"  batch {B:>6} per simulation: the compiled loop {sp['loop'] / B * 1e3:.3f} ms, the figures "
            f"{sp['figures'] / B * 1e3:.3f} ms, the arms' flow tables {sp['arms'] / B * 1e3:.3f} ms, "
            f"the rest {(sp['whole'] - sp['loop'] - sp['figures'] - sp['arms']) / B * 1e3:.3f} ms"
        )
    print(f"  python-control nlsys + input_output_response: {pc * 1e3:9.3f} ms per simulation")
    for B, t in per.items():
        print(f"  ratio python-control / engine at batch {B:>6}: {pc / t:8.1f}x")
    for jobs, (total, samples) in sweep_wall.items():
        print(
            f"  10,000-sample sweep, --jobs {jobs}: {total:6.2f} s (samples {samples:.2f} s, design and checks {total - samples:.2f} s)"
        )
    wall, command = _sweep_cli()
    print(f"  workbench sweep --samples 10000 in a fresh process (best of 3): wall_s {wall:.2f} s, whole command {command:.2f} s")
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
