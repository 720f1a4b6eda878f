"""Benchmark: the arm's exact-flow product one member at a time against members in lockstep lanes.

    python3 benchmarks/bench_lanes.py        # about 10 s

Issue 28's item 2 suggests running the members in lockstep in SIMD lanes. Before rewriting the closed loop
that way (``workbench/sim/kernels.py``), this measures what the lanes give on the part of a step that is
pure arithmetic: the exact flow of the held current, z ← E·(z, i, 0), a 6 × 8 product per member and step
(a two-mass arm), for 1,024 members over 1,000 steps.

(a) one member at a time through all its steps, as the engine runs them: the member's state and its table
    stay in the cache, each step's product waits on the last;
(b) eight members in lockstep, the member index innermost (``E[group, r, c, lane]``), so that each
    multiply-add is one vector operation over eight members.

Both sum each row in the same order, so they give the same bits (checked). The tables are random: the
product's cost does not depend on its values. The script also counts the vector and scalar multiply-adds in
the lanes' machine code. Measured on 2026-12-24 (AVX-512 EPYC): the lanes were 0.76× the time of one member
at a time, but their code held no vector operation. With the lane count a compile-time constant LLVM
unrolls the lane loops, yet it cannot prove that the scratch arrays do not alias the tables, so it does not
vectorise them. Lanes in numba need the lanes' values in registers, not in arrays. The manipulator's lanes
(``workbench/sim/lanes.py``) got there by writing C on GCC's vector types. Read the result beside
``bench_roofline.py``'s step, which also includes the controllers, the estimator and the friction events.
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from workbench.cli import one_blas_thread  # noqa: E402

one_blas_thread()

import numba  # noqa: E402
import numpy as np  # noqa: E402

MEMBERS, STATES, LANES, STEPS = 1024, 6, 8, 1000


@numba.njit(fastmath={"contract"}, cache=False)
def one_at_a_time(z, E, i, steps):
    B, d = z.shape
    D = E.shape[2]
    zu = np.empty(D)
    z1 = np.empty(d)
    for b in range(B):
        for _ in range(steps):
            for c in range(d):
                zu[c] = z[b, c]
            zu[d] = i[b]
            zu[d + 1] = 0.0
            for r in range(d):
                acc = 0.0
                for c in range(D):
                    acc += E[b, r, c] * zu[c]
                z1[r] = acc
            for r in range(d):
                z[b, r] = z1[r]
    return z


@numba.njit(fastmath={"contract"}, cache=False)
def in_lanes(z, E, i, steps):
    G, d, _ = z.shape
    D = E.shape[2]
    L = LANES  # a global: a constant to numba, so each lane loop is one vector operation
    zu = np.empty((D, L))
    z1 = np.empty((d, L))
    for g in range(G):
        for _ in range(steps):
            for c in range(d):
                for lane in range(L):
                    zu[c, lane] = z[g, c, lane]
            for lane in range(L):
                zu[d, lane] = i[g, lane]
                zu[d + 1, lane] = 0.0
            for r in range(d):
                for lane in range(L):
                    z1[r, lane] = 0.0
                for c in range(D):
                    for lane in range(L):
                        z1[r, lane] += E[g, r, c, lane] * zu[c, lane]
            for r in range(d):
                for lane in range(L):
                    z[g, r, lane] = z1[r, lane]
    return z


def best(fn, *args, reps=5) -> float:
    fn(*(a.copy() if isinstance(a, np.ndarray) else a for a in args[:-1]), 2)
    times = []
    for _ in range(reps):
        fresh = [a.copy() for a in args[:-1]]
        t0 = time.perf_counter()
        fn(*fresh, args[-1])
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    B, d, L = MEMBERS, STATES, LANES
    D = d + 2
    rng = np.random.default_rng(0)
    E = rng.standard_normal((B, d, D)) * 0.1 + np.eye(d, D)[None] * 0.5
    z0 = rng.standard_normal((B, d))
    cur = rng.standard_normal(B)
    E_l = np.ascontiguousarray(E.reshape(B // L, L, d, D).transpose(0, 2, 3, 1))
    z_l = np.ascontiguousarray(z0.reshape(B // L, L, d).transpose(0, 2, 1))
    i_l = np.ascontiguousarray(cur.reshape(B // L, L))
    t_one = best(one_at_a_time, z0, E, cur, STEPS)
    t_lanes = best(in_lanes, z_l, E_l, i_l, STEPS)
    same = np.array_equal(
        one_at_a_time(z0.copy(), E, cur, STEPS),
        in_lanes(z_l.copy(), E_l, i_l, STEPS).transpose(0, 2, 1).reshape(B, d),
    )
    per = B * STEPS
    print(f"The exact flow's {d} x {D} product, {B:,} members x {STEPS:,} steps (best of 5):")
    print(f"  one member at a time, all its steps      {t_one / per * 1e9:7.1f} ns a member and step")
    print(f"  {L} members in lockstep lanes              {t_lanes / per * 1e9:7.1f} ns a member and step")
    print(f"  lanes / one at a time                    {t_lanes / t_one:7.2f} x   (the same bits: {same})")
    asm = in_lanes.inspect_asm(in_lanes.signatures[0])
    vector = len(re.findall(r"vfn?m(?:add|sub)\w*p[sd]\s", asm))
    scalar = len(re.findall(r"vfn?m(?:add|sub)\w*s[sd]\s", asm))
    print(f"  the lanes' machine code: {vector} vector and {scalar} scalar multiply-adds", end="")
    print(" (LLVM did not vectorise the lane loops)" if vector == 0 else "")


if __name__ == "__main__":
    main()
