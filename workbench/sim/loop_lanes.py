"""The closed loop with members in lockstep in SIMD lanes: ``loop_lanes.c``, compiled with the system's C
compiler, beside the compiled loop of :mod:`workbench.sim.kernels`.

:func:`run_lanes` takes the very arguments of :func:`~workbench.sim.kernels.run_members` (the named tuples
of :mod:`workbench.sim.closed_loop`) and advances members ``b0..b1`` over steps ``k0..k1`` the same way,
W members at a time (W = 8 with AVX-512, 4 with AVX2, else 2): the step-only branches once for the group,
the member-dependent ones as arithmetic on every lane, a lane's friction events by the scalar code of
kernels.py, ported line for line. The batch's arrays are read and written in place, as
:func:`run_members` does.

What is the same and what is not:

- the operations and their order are kernels.py's, one for one;
- ``-ffp-contract=off``: no multiply and add fused into one rounding, so every lane's numbers are the same
  bits on every CPU and at every vector width (a lane's IEEE operations do not depend on its neighbours).
  numba's loop fuses them where the CPU has FMA (``fastmath={"contract"}``), so the two differ in the
  last bits of a step; ``tests/test_loop_lanes.py`` holds them together to the tolerances of the golden
  figures, on every shipped scenario;
- no compiler (or ``WORKBENCH_NO_COMPILE=1``, or ``WORKBENCH_ENGINE=numba``): :func:`lane_loop` is None and the caller
  runs :func:`run_members`.
"""

from __future__ import annotations

import ctypes
import os
from functools import cache
from pathlib import Path

import numpy as np

__all__ = ["lane_loop", "lanes_state", "run_lanes", "lanes_and_flags"]

_SOURCE = Path(__file__).with_name("loop_lanes.c")

_INTS = (
    "n ko lead k_est k2 k3 experiment minphase est_kind comp_delayed k_window window "
    "p fit nd_outer nd_inner N T Ts L3 Nd Ns levels max_events law"
).split()
_FLOATS = "D Ti To a_lp current_limit blowup encoder strain_noise acceleration_noise K h".split()
_CFG_ROWS = "pd theta_gains w2 w1 f_row A_in B_in compensation obs_code obs_A obs_b obs_C obs_D obs_L".split()
_REFS = "ref_p ref_s Th_p Th_s cmd1 p0 p2".split()
_MEMBERS = "use_m gain qp3 noise draws sensor_draws CF".split()
_ARM = "row Em Es Pm Ps Mm Ms".split()
_STATE = (
    "z mode Th_e th_e tip_hist force_hist sums Th_prev th_m_prev outer_line theta_mr ctl inner_line pd "
    "blow_t est_at peak_cmd saturated residual xh i_prev est_err"
).split()
_OUT = "tip motor motor_ref current estimate masses estimated sensed".split()


class _Loop(ctypes.Structure):
    _fields_ = (
        [(f, ctypes.c_int64) for f in _INTS]
        + [(f, ctypes.c_double) for f in _FLOATS]
        + [(f"c_{f}", ctypes.c_void_p) for f in _CFG_ROWS + _REFS + _MEMBERS + _ARM]
        + [(f"s_{f}", ctypes.c_void_p) for f in _STATE]
        + [("s_blown", ctypes.c_void_p)]
        + [(f"o_{f}", ctypes.c_void_p) for f in _OUT]
    )


def lanes_and_flags() -> tuple[int, tuple[str, ...]]:
    """Members per vector and the compiler flags for this CPU: 8 with AVX-512 (``-mavx512f``), 4 with AVX2
    (``-mavx2``), else 2 (SSE2 on x86-64, NEON on arm64). None of them lets the compiler fuse a multiply and
    an add (``-ffp-contract=off``)."""
    from workbench.native import cpu_flags

    flags = cpu_flags()
    if "avx512f" in flags:
        return 8, ("-mavx512f",)
    if "avx2" in flags:
        return 4, ("-mavx2",)
    return 2, ()


def _build() -> tuple | None:
    """What :func:`workbench.native.compiled_library` builds the loop from (source, flags, stem, version),
    or None where the numba loop runs instead (``WORKBENCH_ENGINE=numba``)."""
    if os.environ.get("WORKBENCH_ENGINE", "").lower() == "numba":
        return None
    W, flags = lanes_and_flags()
    return _SOURCE.read_bytes(), ("-O3", "-ffp-contract=off", f"-DW={W}", *flags), "loop", "loop-lanes-1"


def lanes_state() -> str:
    """``"ready"`` (the library is built, in this process or in the cache), ``"to build"`` (the first run
    compiles it, about 2 s) or ``"off"`` (no compiler, ``WORKBENCH_NO_COMPILE``, ``WORKBENCH_ENGINE=numba``:
    the numba loop runs)."""
    from workbench.native import library_path

    if lane_loop.cache_info().currsize:  # tried in this process already (None: the build failed, numba runs)
        return "ready" if lane_loop() is not None else "off"
    build = _build()
    where = None if build is None else library_path(*build)
    if where is None:
        return "off"
    return "ready" if where[0].is_file() else "to build"


@cache
def lane_loop():
    """The compiled ``wb_run`` of ``loop_lanes.c`` (built once per machine and cached,
    :func:`workbench.native.compiled_library`), or None: no compiler, ``WORKBENCH_NO_COMPILE=1``, or
    ``WORKBENCH_ENGINE=numba`` (the numba loop for everything)."""
    from workbench.native import loaded_library

    build = _build()
    dll = None if build is None else loaded_library(*build)  # None: the numba loop runs
    if dll is None:
        return None
    dll.wb_loop_size.restype = ctypes.c_int64
    if dll.wb_loop_size() != ctypes.sizeof(_Loop):  # the C record and this one were edited apart
        raise RuntimeError(f"loop_lanes.c's record is {dll.wb_loop_size()} bytes, loop_lanes.py's {ctypes.sizeof(_Loop)}")
    fn = dll.wb_run
    fn.argtypes = [ctypes.POINTER(_Loop), *(ctypes.c_int64,) * 4, ctypes.c_int, ctypes.c_int]
    fn.restype = ctypes.c_int
    fn._keep = dll
    return fn


def _in(a, keep: list) -> int:
    """The address of ``a`` as contiguous float64 (a copy kept alive in ``keep`` if it is not already)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    keep.append(a)
    return a.ctypes.data


def _inout(a, dtype=np.float64) -> int:
    """The address of an array the loop writes in place (it must be contiguous of ``dtype`` already)."""
    if a.dtype != dtype or not a.flags.c_contiguous or not a.flags.writeable:
        raise ValueError("the lanes loop writes its state in place: contiguous float64 arrays expected")
    return a.ctypes.data


def run_lanes(b0, b1, k0, k1, pre_first, pre_end, cfg, refs, mem, s, out) -> None:
    """:func:`~workbench.sim.kernels.run_members`'s step, W members at a time (module doc). Call only where
    :func:`lane_loop` is not None."""
    fn = lane_loop()
    arm = mem.arm
    keep: list = []
    c = _Loop()
    ints = {
        "n": cfg.n, "ko": cfg.ko, "lead": cfg.lead, "k_est": cfg.k_est, "k2": cfg.k2, "k3": cfg.k3,
        "experiment": cfg.experiment, "minphase": int(cfg.minphase), "est_kind": cfg.est_kind,
        "comp_delayed": int(cfg.comp_delayed), "k_window": cfg.k_window, "window": cfg.window,
        "p": cfg.obs_C.shape[0], "fit": s.tip_hist.shape[1], "nd_outer": s.outer_line.shape[1],
        "nd_inner": s.inner_line.shape[1], "N": out.tip.shape[1], "T": out.motor.shape[1], "Ts": out.sensed.shape[1],
        "L3": mem.qp3.shape[1], "Nd": mem.draws.shape[1], "Ns": mem.sensor_draws.shape[1],
        "levels": arm.Pm.shape[1] - 1, "max_events": arm.max_events, "law": int(cfg.compensation[cfg.n + 3]),
    }  # fmt: skip
    for f, v in ints.items():
        setattr(c, f, int(v))
    floats = {
        "D": cfg.D, "Ti": cfg.Ti, "To": cfg.To, "a_lp": cfg.a_lp, "current_limit": cfg.current_limit,
        "blowup": cfg.blowup, "encoder": cfg.encoder, "strain_noise": cfg.strain_noise,
        "acceleration_noise": cfg.acceleration_noise, "K": arm.K, "h": arm.h,
    }  # fmt: skip
    for f, v in floats.items():
        setattr(c, f, float(v))
    for f in _CFG_ROWS:
        setattr(c, f"c_{f}", _in(getattr(cfg, f), keep))
    for f in _REFS:
        setattr(c, f"c_{f}", _in(getattr(refs, f), keep))
    for f in _MEMBERS:
        setattr(c, f"c_{f}", _in(getattr(mem, f), keep))
    for f in _ARM:
        setattr(c, f"c_{f}", _in(getattr(arm, f), keep))
    for f in _STATE:
        setattr(c, f"s_{f}", _inout(getattr(s, f)))
    c.s_blown = _inout(s.blown, np.bool_)
    for f in _OUT:
        setattr(c, f"o_{f}", _inout(getattr(out, f)))
    if fn(ctypes.byref(c), b0, b1, k0, k1, int(bool(pre_first)), int(bool(pre_end))):
        raise MemoryError("the lanes loop could not allocate its members' tables")
