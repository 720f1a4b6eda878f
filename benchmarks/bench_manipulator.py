"""Benchmark: the manipulator engine (Hwang 1985) in one run.

    python3 benchmarks/bench_manipulator.py        # about a minute on 2 cores

The shipped scenario ``free-simplified`` of designs/hwang-3dof.toml (9 s: one
revolution in 8 s and 1 s at rest, 9,001 controller periods of 1 ms, two RK4
steps of the arm per period, the law (47)):

(a) the engine, its step in SIMD lanes (workbench/sim/lanes.py: four members a vector with AVX2),
    at batch sizes 1, 10, 100 and 1,000 (loads varied), without the traces (as ``sweep`` runs it);
(b) the same engine on casadi's compiled step (``WORKBENCH_NO_LANES=1``: its generated C, cc -O1, one
    member a call), batch 1, 10, 100;
(c) the same engine with the step in casadi's virtual machine (``WORKBENCH_NO_COMPILE=1``),
    batch 1 and 10;
(d) python-control: a discrete ``nlsys`` at the controller period whose update is
    the same step for one member (casadi's virtual machine), driven by
    ``input_output_response`` (the same work per period, one member at a time).

Prints per-simulation times, per member and period, and their ratios.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from workbench.cli import one_blas_thread  # noqa: E402

one_blas_thread()  # as every command runs (the library calls here and their CLI twins alike)

import numpy as np  # noqa: E402


def engine(res, B: int) -> float:
    from workbench.sim.manipulator import simulate_manipulator

    loads = np.linspace(0.0, 3.0, B)
    t0 = time.perf_counter()
    simulate_manipulator(res, loads=loads, units=["cm"] * B, laws=["simplified"] * B, trace=False)
    return (time.perf_counter() - t0) / B


def python_control(res) -> float:
    import control as ct

    from workbench.sim.manipulator import controller_references

    step, init = res.step_function()
    ref = res.reference
    refs = controller_references(res, False)  # what the engine feeds the step, period by period
    par = np.array([0.0, 0.01, 1.0, 0.0, 0.0, 0.0])
    x0 = np.r_[res.path.q[0], np.zeros(3)]
    z0 = np.asarray(init(x0, refs[0])).ravel() / 0.01
    X0 = np.r_[x0, np.zeros(21), z0]

    def upd(t, x, u, params):
        xn, an, zn, _ = step(x[:6], x[6:27], x[27:], u, par)
        return np.r_[np.asarray(xn).ravel(), np.asarray(an).ravel(), np.asarray(zn).ravel()]

    sys_ = ct.nlsys(upd, None, inputs=refs.shape[1], states=X0.size, outputs=X0.size, dt=res.spec.controller.period)
    t0 = time.perf_counter()
    ct.input_output_response(sys_, ref.t, refs.T, X0)
    return time.perf_counter() - t0


def main() -> None:
    import workbench

    spec = workbench.load_design(ROOT / "designs" / "hwang-3dof.toml")
    res = workbench.design(spec)
    res.step_function()  # compile (cached under ~/.cache/workbench) before timing
    print(f"scenario free-simplified: {res.reference.t.size} periods of {1e3 * spec.controller.period:g} ms")
    rows = []
    for B in (1, 10, 100, 1000):
        how = "SIMD lanes" if type(res.step_function()[0]).__name__ == "LaneStep" else "casadi (no lanes here)"
        rows.append((f"engine, step in {how}, batch {B}", engine(res, B)))
    os.environ["WORKBENCH_NO_LANES"] = "1"
    cc = workbench.design(spec)
    for B in (1, 10, 100):
        rows.append((f"engine, casadi's compiled step, batch {B}", engine(cc, B)))
    os.environ["WORKBENCH_NO_COMPILE"] = "1"
    vm = workbench.design(spec)
    for B in (1, 10):
        rows.append((f"engine, casadi virtual machine, batch {B}", engine(vm, B)))
    pc = python_control(vm)
    rows.append(("python-control nlsys + input_output_response (same step, one member)", pc))
    n = res.reference.t.size
    for name, t in rows:
        print(
            f"{name:72s} {1e3 * t:9.2f} ms per simulation ({1e9 * t / n:6.0f} ns a period)"
            f"   python-control / this: {pc / t:7.1f}x"
        )


if __name__ == "__main__":
    main()
