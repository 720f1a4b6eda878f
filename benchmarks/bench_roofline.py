"""Benchmark: this machine's roofline beside the engine's step, in one run (issue 28, item 2).

    python3 benchmarks/bench_roofline.py        # about 20 s

(a) peak arithmetic of one core: numba, fused multiply-adds on an array that stays in the L1 cache
    (``x = x·a + b``, eight independent chains, what LLVM vectorises), in GFLOP/s;
(b) memory bandwidth of one core: the STREAM triad ``a = b + s·c`` over arrays of 160 MB each, in GB/s
    (bytes read and written, write-allocate not counted);
(c) the engine's step (the two-mass adaptive scenario of bench_engine.py, batch 1,000): the time per
    member and inner step, and the arithmetic of its common step counted from the code (below), set
    against (a) and (b).

The common step's arithmetic (``workbench/sim/kernels.py``, a 2-mass arm: d = 6 states, d + 2 = 8 inputs
of the flow): the exact flow of the held current, 6 × 8 multiply-adds (96 flops); the friction test on
the coupling row, 6 multiply-adds and a compare (14); Fig. 3's A(z), B(z) and the clip (10); the
compensation (4) (8); the estimator's sums and, every step, the 9-sample parabola (18 + 10); the outer
loop every other step, Λ·(x_r − x̂) and the references (≈ 24 a step on average). About 180 flops, and
8 bytes written (the tip's sample): a member's state and its arm's 6.6 kB of tables stay in the cache.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from workbench.cli import one_blas_thread  # noqa: E402

one_blas_thread()  # as every command runs (the library calls here and their CLI twins alike)

import numba  # noqa: E402
import numpy as np  # noqa: E402

FLOPS_PER_STEP = 180  # the count in the module's docstring


@numba.njit(fastmath={"contract"}, cache=False)
def _fma_chains(x, a, b, reps):
    for _ in range(reps):
        for i in range(x.size):
            x[i] = x[i] * a + b
    return x[0]


@numba.njit(cache=False)
def _triad(out, b, c, s):
    for i in range(out.size):
        out[i] = b[i] + s * c[i]


def peak_flops() -> float:
    x = np.random.default_rng(0).random(512)  # 4 kB: L1
    reps = 200_000
    _fma_chains(x, 0.999999, 1e-7, 10)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        _fma_chains(x, 0.999999, 1e-7, reps)
        best = min(best, time.perf_counter() - t0)
    return 2 * x.size * reps / best


def bandwidth() -> float:
    n = 20_000_000
    b, c, out = np.ones(n), np.ones(n), np.empty(n)
    _triad(out, b, c, 3.0)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        _triad(out, b, c, 3.0)
        best = min(best, time.perf_counter() - t0)
    return 3 * 8 * n / best


def engine_step(engine: str) -> float:
    """Seconds per member and inner step of the compiled loop alone (batch 1,000): ``engine`` "lanes" (the
    loop in SIMD lanes, C) or "numba" (``run_members``)."""
    import workbench
    import workbench.sim.scenario as S
    from workbench.sim.closed_loop import advance
    from workbench.sim.kernels import run_members, work_array

    orig = advance if engine == "lanes" else (lambda *a: run_members(*a, work_array(a[9].z.shape[1])))

    res = workbench.design(workbench.load_design(ROOT / "designs/feliu-two-mass.toml"), optimise=False)
    sc = next(s for s in res.spec.scenarios if s.name == "adaptive-54g")
    rng = np.random.default_rng(0)
    kw = {"payload": rng.uniform(0.07, 0.35, 1000), "coulomb": rng.uniform(0.1, 0.4, 1000)}
    spent = [0.0]

    def timed(*a):
        t0 = time.perf_counter()
        orig(*a)
        spent[0] += time.perf_counter() - t0

    S.advance = timed
    try:
        S.run_scenario(res, sc, trace=False, **kw)  # loads (or compiles) the engine
        best = np.inf
        for _ in range(5):
            spent[0] = 0.0
            S.run_scenario(res, sc, trace=False, **kw)
            best = min(best, spent[0])
    finally:
        S.advance = advance
    steps = int(round(sc.duration / res.spec.inner.period))
    return best / (1000 * steps)


def main() -> None:
    from workbench.sim.closed_loop import engine_name

    peak, bw = peak_flops(), bandwidth()
    bound = max(FLOPS_PER_STEP / peak, 8 / bw)
    print("This machine, one core:")
    print(f"  peak arithmetic (fused multiply-adds, L1)         {peak / 1e9:8.1f} GFLOP/s")
    print(f"  memory bandwidth (STREAM triad, 480 MB)           {bw / 1e9:8.1f} GB/s")
    print(f"  the common step's ~{FLOPS_PER_STEP} flops and 8 bytes: the roofline's bound {bound * 1e9:8.1f} ns")
    print("The engine's step (two-mass adaptive, batch 1,000, the compiled loop alone, best of 5):")
    for engine in ("lanes", "numba") if engine_name() == "lanes" else ("numba",):
        step = engine_step(engine)
        print(f"  {engine:5s} measured                                    {step * 1e9:8.1f} ns per member and step")
        print(f"  {engine:5s} measured / bound                            {step / bound:8.1f} x  (issue 28's target: <= 3 x)")
        print(f"  {engine:5s} achieved                                    {FLOPS_PER_STEP / step / 1e9:8.2f} GFLOP/s")


if __name__ == "__main__":
    main()
