"""The engine's compiled helpers around its loop, one shared library: the arm's flow tables
(``arm_tables.c``, :func:`workbench.sim.arm.arm_batch`) and a batch's figures from its tip traces
(``figures.c``, :mod:`workbench.sim.scenario`).

Both compute what numpy's code computes, member by member, without numpy's per-matrix calls or its
passes over (members, steps) temporaries; neither fuses a multiply and an add, so their bits are the
same on every x86-64 CPU, whichever closed loop runs (``WORKBENCH_ENGINE``). Built by the system's C
compiler once per machine (about 2.5 s) and cached (:func:`workbench.native.compiled_library`); without
a compiler, or with ``WORKBENCH_NO_COMPILE=1``, numpy computes both.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

__all__ = ["helpers", "helpers_state"]

#: The C files of the library, in the order they are joined (each compiles on its own, too).
SOURCES = ("arm_tables.c", "figures.c")


def _build() -> tuple:
    """What :func:`workbench.native.compiled_library` builds the library from: (source, flags, stem,
    version); the vector width of this CPU (no fused multiply-add: the same bits on every CPU)."""
    from workbench.sim.loop_lanes import lanes_and_flags

    here = Path(__file__).parent
    src = b"\n".join((here / name).read_bytes() for name in SOURCES)
    return src, ("-O3", "-ffp-contract=off", *lanes_and_flags()[1]), "helpers", "engine-helpers-1"


def helpers_state() -> str:
    """``"ready"`` (built, in this process or in the cache), ``"to build"`` (the first run compiles it,
    about 2.5 s) or ``"off"`` (no compiler, ``WORKBENCH_NO_COMPILE``: numpy computes the tables and the
    figures)."""
    from workbench.native import library_path

    if helpers.cache_info().currsize:
        return "ready" if helpers() is not None else "off"
    where = library_path(*_build())
    if where is None:
        return "off"
    return "ready" if where[0].is_file() else "to build"


@cache
def helpers():
    """The library's functions, typed (``.tables``: ``wb_arm_tables``, ``.figures``: ``wb_figures``), or
    None: no compiler, ``WORKBENCH_NO_COMPILE=1``, or a library the loader refuses (a cache on a noexec
    mount)."""
    import ctypes
    from types import SimpleNamespace

    from workbench.native import loaded_library

    dll = loaded_library(*_build())
    if dll is None:
        return None
    p, i64, f64 = ctypes.c_void_p, ctypes.c_int64, ctypes.c_double
    tables, figures = dll.wb_arm_tables, dll.wb_figures
    tables.argtypes = [i64, i64, i64, f64, p, p, p, p, p, p]
    figures.argtypes = [i64, i64, p, p, i64, i64, f64, f64, f64, i64, p]
    tables.restype = figures.restype = ctypes.c_int
    return SimpleNamespace(tables=tables, figures=figures, dll=dll)
