"""A real-time software-in-the-loop run: the exported C controller as its own process, on the clock,
against the engine's plant in this one (``workbench sil``).

The controller process (``workbench/export/c/wb_sil.c``) wakes every T_i on an absolute monotonic
deadline, reads the sensors from a pipe, steps, and writes the current back with its timings. This
process is the arm: the engine's own plant (:meth:`~workbench.sim.arm.ArmBatch.step`, friction events
and all) with the scenario's true payload, friction and stiffness, read by the design's sensors as the
engine reads them (the encoder's counts, Θ's noise or the Kalman filter's gauge and accelerometer with
the scenario's noise streams).

The amplifier's rule decides what a late tick does: tick k's current applies over [k, k+1) only if it
was written before deadline k+1 (the engine's timing, its computation delays inside ``step``); a tick
that finishes later is a **missed deadline**, and over that period the amplifier holds the current
before. With no miss the run is the engine's, and the tip equals verify's trace (to 1e-9 rad); with
misses, it shows what they cost. Except with a counting encoder (``[sensors] encoder_resolution``): the C's
arithmetic is the engine's to the last bits only (gcc does not contract to fused multiply-adds as numba
does, 1e-14 A on the current), and a last-bit difference at a count's edge flips the count: the loop is
discontinuous, and the runs part some time in (the golden outputs' exception for such designs, for the
same reason). ``equal_to_verify`` is then not expected; ``quantised`` says so.

The figures are this machine's, with its load beside them: a shared 2-core machine is not a real-time
target (without ``SCHED_FIFO`` any other process can take the core for a whole period).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import OptionError

__all__ = ["SilResult", "run_sil"]


@dataclass(frozen=True)
class SilResult:
    """What a software-in-the-loop run measured (times in µs, from each tick's deadline)."""

    design: str
    scenario: str
    ticks: int
    period_s: float
    wake: dict  # the wake-up latency: median, p99, max
    sensors: dict  # when the plant's sensors were there
    done: dict  # when the current was written
    step: dict  # the controller's own work (done − sensors)
    missed: int  # ticks whose current was written after the next deadline
    missed_ticks: tuple  # the first 20
    stall_tick: int | None  # the tick --stall forced late, if any
    stall_missed: bool | None  # whether that tick's current came after the next deadline
    faults: int
    tip_deviation: float  # max |tip − verify's tip|, rad
    equal_to_verify: bool  # the deviation ≤ 1e-9 rad
    quantised: bool  # the encoder counts (module doc): the C's last bits may flip a count, and the runs part
    scheduling: str
    memory_locked: bool
    load_before: tuple
    load_after: tuple
    cpus: int
    plant_us: dict  # the plant's step in this process, per tick

    def as_dict(self) -> dict:
        import dataclasses

        return dataclasses.asdict(self) | {"missed_ticks": list(self.missed_ticks)}


def _stats(x: np.ndarray) -> dict:
    x = np.asarray(x, dtype=float) / 1e3
    return {"median": float(np.median(x)), "p99": float(np.percentile(x, 99)), "max": float(np.max(x))}


def run_sil(vr, scenario: str, *, stall: int = -1, progress=None, build: Path | None = None) -> SilResult:
    """Run ``scenario`` of a verified flexible arm ``vr`` in real time (module doc).

    Parameters
    ----------
    vr
        The verify result (its checks must pass: the export's rule).
    scenario
        A scenario the export writes.
    stall
        A tick at which the controller busy-waits two periods (a test of the miss path; −1: none).
    build
        Where the library and the driver are compiled (default: a temporary folder).
    """
    from workbench.export import fixed_source
    from workbench.export.c_arm import input_fields
    from workbench.sim.arm import arm_batch
    from workbench.stages.export import export

    gcc = shutil.which("gcc")
    if gcc is None:
        raise OptionError("needs gcc on this machine", key="sil", expected="gcc (the library and its driver are compiled)")
    spec = vr.design.spec
    run = next((r for r in vr.runs if r.name == scenario), None)
    names = [r.name for r in vr.runs]
    if run is None or run.trace is None:
        raise OptionError(f"no closed-loop scenario '{scenario}'", key="--scenario", expected="one of " + ", ".join(names))
    lib = export(vr)
    if scenario not in lib.scenarios:
        raise OptionError(
            f"scenario '{scenario}' is not exported", key="--scenario", expected="one of " + ", ".join(lib.scenarios)
        )
    p = lib.prefix
    sensors = input_fields(run.controller.observer)
    with tempfile.TemporaryDirectory(prefix="workbench-sil-") as tmp:
        d = Path(build) if build is not None else Path(tmp)
        d.mkdir(parents=True, exist_ok=True)
        for name, text in lib.files.items():
            (d / name).write_text(text)
        (d / "sil.c").write_text(fixed_source("arm/wb_sil.c", p))
        c = subprocess.run(
            [gcc, "-std=c99", "-O2", f"{p}.c", f"{p}_data.c", "sil.c", "-lm", "-o", "sil"], cwd=d, capture_output=True, text=True
        )
        if c.returncode != 0:
            raise OptionError(f"the driver does not compile: {c.stderr.strip()[:200]}", key="sil")
        return _run(vr, run, spec, d / "sil", sensors, stall, progress, arm_batch)


def _run(vr, run, spec, exe: Path, sensors, stall, progress, arm_batch) -> SilResult:
    arm, motor, sens = spec.arm, spec.motor, spec.sensors
    sc = next(s for s in spec.scenarios if s.name == run.name)
    n, Ti = arm.n, spec.inner.period
    N = run.trace["tip"].shape[1]
    masses = np.array([arm.masses], dtype=float)
    masses[0, -1] = sc.payload
    plant = arm_batch(masses, arm.stiffness, arm.input, arm.coupling, motor.inertia, motor.viscous, motor.torque_constant,
                      np.array([sc.coulomb]), np.array([sc.stiffness_scale]), Ti)  # fmt: skip
    observer = run.controller.observer is not None
    # the engine's noise streams (sim/scenario.py): Θ's (seed, member 0), the filter's sensors' (seed, 0, 2)
    draws = np.random.default_rng([sc.seed, 0]).standard_normal((N, n)) if sc.noise > 0 and not observer else None
    sdraws = None
    if observer and (sens.strain_noise > 0 or sens.acceleration_noise > 0):
        sdraws = np.random.default_rng([sc.seed, 0, 2]).standard_normal((N, 2))
    q = sens.encoder_resolution
    row = plant.coupling_row[0]
    d = plant.d
    rr = 1 + 2 * n

    def read(st, k, i_prev) -> np.ndarray:
        z = st.z[0]
        out = [q * np.floor(z[0] / q + 0.5) if q > 0 else z[0]]
        for name in sensors[1:]:
            if name == "Theta":
                out += list(z[2 : 2 + n] + (sc.noise * draws[k] if draws is not None else 0.0))
            elif name == "root_strain":
                out.append(row @ z + (sens.strain_noise * sdraws[k, 0] if sdraws is not None else 0.0))
            else:  # Θ̈_n of the friction mode the arm is in (kernels._observe)
                CF = plant.coulomb[0]
                if st.mode[0] == 0.0 and CF > 0.0:
                    M = plant.M_stuck[0]
                    y = M[rr, d] * i_prev + M[rr, :d] @ z
                else:
                    M = plant.M_move[0]
                    y = M[rr, d] * i_prev + M[rr, d + 1] * st.mode[0] * CF + M[rr, :d] @ z
                out.append(y + (sens.acceleration_noise * sdraws[k, 1] if sdraws is not None else 0.0))
        return np.asarray(out, dtype=np.float64)

    warm = plant.initial()  # the plant's kernels compiled and its first calls made before the clock starts
    for i_warm in (0.0, 0.1):
        warm = plant.step(warm, np.array([i_warm]))
        read(warm, 0, i_warm)
    load_before = os.getloadavg()
    proc = subprocess.Popen([str(exe), run.name, str(N), str(stall)], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        head = np.frombuffer(_read(proc.stdout, 16), dtype=np.float64)
        st, applied = plant.initial(), 0.0
        tip = np.empty(N)
        rows = np.empty((N, 5))
        plant_ns = np.empty(N)
        proc.stdin.write(read(st, 0, 0.0).tobytes())
        proc.stdin.flush()
        for k in range(N):
            tip[k] = st.z[0, 1 + n]
            rows[k] = np.frombuffer(_read(proc.stdout, 40), dtype=np.float64)
            a = time.perf_counter_ns()
            if rows[k, 3] <= Ti * 1e9:  # written before the next deadline: it drives this period
                applied = float(rows[k, 0])
            st = plant.step(st, np.array([applied]))
            if k + 1 < N:
                proc.stdin.write(read(st, k + 1, applied).tobytes())
                proc.stdin.flush()
            plant_ns[k] = time.perf_counter_ns() - a
            if progress and k % 100 == 0:
                progress(f"sil {run.name}", k / N)
        proc.stdin.close()
        if proc.wait(timeout=10) != 0:
            raise OptionError(f"the controller process ended with {proc.returncode}", key="sil")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    load_after = os.getloadavg()
    late = rows[:, 3] > Ti * 1e9
    dev = float(np.max(np.abs(tip - run.trace["tip"][0])))
    return SilResult(
        design=spec.meta.name, scenario=run.name, ticks=N, period_s=Ti, wake=_stats(rows[:, 1]), sensors=_stats(rows[:, 2]),
        done=_stats(rows[:, 3]), step=_stats(rows[:, 3] - rows[:, 2]), missed=int(late.sum()),
        missed_ticks=tuple(int(k) for k in np.flatnonzero(late)[:20]),
        stall_tick=stall if 0 <= stall < N else None, stall_missed=bool(late[stall]) if 0 <= stall < N else None, faults=int(np.sum(rows[:, 4] != 0)),
        tip_deviation=dev, equal_to_verify=bool(dev <= 1e-9), quantised=bool(sens.encoder_resolution > 0),
        scheduling="SCHED_FIFO 80" if head[0] else "SCHED_OTHER (SCHED_FIFO not permitted here)",
        memory_locked=bool(head[1]), load_before=tuple(load_before), load_after=tuple(load_after), cpus=os.cpu_count() or 0,
        plant_us=_stats(plant_ns),
    )  # fmt: skip


def _read(stream, size: int) -> bytes:
    data = stream.read(size)
    if data is None or len(data) != size:
        raise OptionError("the controller process stopped answering", key="sil", expected="a tick's answer from the driver")
    return data
