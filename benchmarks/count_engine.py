"""Benchmark: the engine's step counted in instructions, not seconds (issue 28, item 2).

    python3 benchmarks/count_engine.py                  # about 90 s: valgrind's callgrind, 100 members
    python3 benchmarks/count_engine.py --members 20
    python3 benchmarks/count_engine.py --engine lanes   # the loop in SIMD lanes (loop_lanes.c), W = 4 on AVX2

A shared two-core host moves a timing by ±25 % between runs of the same code, so a change to the
compiled loop worth 10 % cannot be told from the noise by ``bench_engine.py`` alone. callgrind counts the
instructions the loop executes: the same count for the same code and inputs, whatever else the machine
does. This script runs the two-mass adaptive scenario of ``bench_engine.py`` (100 members, 1,333 inner
steps) under callgrind with collection on only inside the compiled loop, and prints the instructions per
member and step: the loop's own code (sensors, the estimator, the controllers, the common step of the
arm) and the functions it calls (the friction events: ``_events``, ``_event_time``, ``_flow_t``).

Instructions are not time (a call's arguments pushed on the stack cost more than their count says), so
read the two side by side. numba compiles for a named CPU here (``haswell``: valgrind does not decode
AVX-512), into a cache folder of its own, so the count does not depend on the host's CPU either.

``--engine lanes`` counts the loop in SIMD lanes instead (``workbench/sim/loop_lanes.c``), built here for
AVX2 with four lanes whatever the host has (valgrind again), into a cache of its own: ``wb_run``'s own code
(the group's step, with what the compiler inlined into it) and the event functions it calls.
Needs valgrind and its header ``valgrind/callgrind.h`` (Debian's valgrind package) and a C compiler.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HASWELL = {
    "NUMBA_CPU_NAME": "haswell",
    "NUMBA_CPU_FEATURES": "+avx,+avx2,+fma,+sse4.2,+popcnt,+cx16,+f16c,+bmi,+bmi2,+lzcnt,+movbe",
}
TOGGLE_C = (
    "#include <valgrind/callgrind.h>\nvoid toggle(void) { CALLGRIND_TOGGLE_COLLECT; }\n"
    "void dump(void) { CALLGRIND_DUMP_STATS; }\n"
)


def child(members: int, toggle_lib: str, engine: str) -> None:
    """Run inside callgrind: one scenario to load the engine, then one with collection on inside the loop."""
    sys.path.insert(0, str(ROOT))
    from workbench.cli import one_blas_thread

    one_blas_thread()
    import ctypes

    import numpy as np

    import workbench
    import workbench.sim.loop_lanes as LL
    import workbench.sim.scenario as S
    from workbench.sim.closed_loop import advance
    from workbench.sim.kernels import run_members, work_array

    if engine == "lanes":  # four lanes on AVX2 (valgrind decodes no AVX-512), whatever this CPU has
        build = LL._build()
        LL._build = lambda: (build[0], (*build[1][:2], "-DW=4", "-mavx2"), "loopcount", build[3])
        LL.lane_loop.cache_clear()
        assert LL.lane_loop() is not None, "no C compiler: nothing to count"
        loop = advance
    else:

        def loop(*a):
            run_members(*a, work_array(a[9].z.shape[1]))

    res = workbench.design(workbench.load_design(ROOT / "designs/feliu-two-mass.toml"), optimise=False)
    sc = next(s for s in res.spec.scenarios if s.name == "adaptive-54g")
    rng = np.random.default_rng(0)
    kw = {"payload": rng.uniform(0.07, 0.35, members), "coulomb": rng.uniform(0.1, 0.4, members)}
    S.advance = loop
    S.run_scenario(res, sc, trace=False, **kw)
    lib = ctypes.CDLL(toggle_lib)

    def counted(*a):
        lib.toggle()
        loop(*a)
        lib.toggle()

    calls: list = []

    def counted_kept(*a):
        calls.append(a)
        counted(*a)

    S.advance = counted_kept
    S.run_scenario(res, sc, trace=False, **kw)
    if engine == "lanes":  # the same calls over no step: what the call from Python costs, counted apart
        lib.dump()
        for a in calls:
            b0, b1, k0 = a[:3]
            counted(b0, b1, k0, k0, False, False, *a[6:])
    if engine == "numba":
        cres = run_members.overloads[run_members.signatures[0]]
        print("LOOP", cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name), flush=True)
    print("STEPS", members * int(round(sc.duration / res.spec.inner.period)), flush=True)


def per_function(path: str) -> Counter:
    """Self instructions per function (callgrind's ``fn=`` blocks; a ``calls=`` line's next line is inclusive)."""
    cost: Counter = Counter()
    names: dict[str, str] = {}
    fn, skip = None, False
    for line in open(path):
        if line.startswith(("fn=", "cfn=")):  # "(id) name" the first time an id is used, "(id)" after
            key, _, name = line.split("=", 1)[1].strip().partition(" ")
            if name:
                names[key] = name
            if line.startswith("fn="):
                fn = key
        elif line.startswith("calls="):
            skip = True
        elif line[:1] in "0123456789+-*" and fn is not None:
            if skip:
                skip = False
                continue
            cost[fn] += int(line.split()[-1])
    return Counter({names.get(k, k): v for k, v in cost.items()})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--members", type=int, default=100)
    ap.add_argument("--engine", choices=("numba", "lanes"), default="numba", help="the loop to count")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args.members, args.child, args.engine)
    with tempfile.TemporaryDirectory() as tmp:
        toggle = Path(tmp, "toggle.so")
        Path(tmp, "toggle.c").write_text(TOGGLE_C)
        subprocess.run(["cc", "-O1", "-shared", "-fPIC", "-o", str(toggle), str(Path(tmp, "toggle.c"))], check=True)
        env = {**os.environ, **HASWELL, "NUMBA_CACHE_DIR": str(Path(tmp, "numba")), "XDG_CACHE_HOME": str(Path(tmp, "xdg"))}
        me = [sys.executable, __file__, "--members", str(args.members), "--engine", args.engine]
        subprocess.run(me + ["--child", str(toggle)], env=env, check=True, stdout=subprocess.DEVNULL)  # compile
        out = Path(tmp, "callgrind.out")
        run = subprocess.run(
            ["valgrind", "--tool=callgrind", "--collect-atstart=no", f"--callgrind-out-file={out}", *me, "--child", str(toggle)],
            env=env, check=True, capture_output=True, text=True,
        )  # fmt: skip
        said = dict(ln.split()[:2] for ln in run.stdout.splitlines() if ln.startswith(("LOOP", "STEPS")))
        steps = int(said["STEPS"])
        if args.engine == "lanes":  # the run, dumped as callgrind.out.1; its calls over no step, at the exit
            cost = per_function(str(out) + ".1")
            caller = sum(per_function(str(out)).values())
        else:
            cost, caller = per_function(str(out)), 0
    total = sum(cost.values()) - caller
    if args.engine == "lanes":
        # callgrind names wb_run, entered through libffi, by its address; the event functions by name
        named = ("flow_t", "event_time", "events", "sw", "mvt", "transpose", "move_lane")
        own = total - sum(v for k, v in cost.items() if k.split(".")[0] in named)
    else:
        own = sum(v for k, v in cost.items() if k == f"0x{int(said['LOOP']):016x}")
    name = "in SIMD lanes (four, AVX2)" if args.engine == "lanes" else "compiled by numba"
    print(f"The loop {name}, two-mass adaptive scenario, {args.members} members x {steps // args.members:,} steps (callgrind):")
    print(f"  instructions per member and step       {total / steps:8.0f}")
    print(f"    the loop's own code                  {own / steps:8.0f}")
    print(f"    the functions it calls               {(total - own) / steps:8.0f}")
    if caller:
        print(f"  (Python's calls of it, ctypes, counted apart and not above: {caller / steps:.0f} a member and step)")


if __name__ == "__main__":
    main()
