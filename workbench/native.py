"""C compiled with the system's compiler into a shared library, cached on disk.

Used for the manipulator's step (casadi's generated C, :func:`workbench.sim.manipulator.compiled`, and
the step in SIMD lanes, :mod:`workbench.sim.lanes`) and, through :func:`compiled_function`, for what a
manipulator's design evaluates at every sample of its path: A_p1, A_p2 of Hwang's (17)
(:func:`workbench.control.hwang.ap_along_path`), the kinematics r, J and (dJ/dt)·q̇
(:func:`workbench.plants.manipulator.manipulator_functions`). A leaf of the package: it imports no
``workbench`` module but the leaf :mod:`workbench.cache`, so every layer may use it. The cache is ``$XDG_CACHE_HOME/workbench``
(default ``~/.cache/workbench``), keyed by the hash of the source, the flags and casadi's version, so
a design compiles once per machine. ``WORKBENCH_NO_COMPILE=1`` (or no compiler) turns it off: casadi's
virtual machine then runs the same function.
"""

from __future__ import annotations

__all__ = ["compiled_function", "compiled_library", "cpu_flags", "library_path", "loaded_library"]


def cpu_flags() -> frozenset[str]:
    """This CPU's feature flags as Linux lists them (``/proc/cpuinfo``: ``avx2``, ``avx512f``, …); empty
    where there is no such file."""
    try:
        with open("/proc/cpuinfo") as fh:
            return frozenset(next((ln.split(":", 1)[1].split() for ln in fh if ln.startswith("flags")), []))
    except OSError:
        return frozenset()


def library_path(src: bytes, flags: tuple[str, ...], stem: str, version: str | None = None):
    """Where :func:`compiled_library` keeps the library of ``src`` (built or not yet), with the compiler
    that builds it: ``(path, cc)``, or None without a compiler or a home folder, or with
    ``WORKBENCH_NO_COMPILE`` set."""
    import hashlib
    import os
    import shutil

    from workbench.cache import folder

    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if os.environ.get("WORKBENCH_NO_COMPILE") or cc is None:
        return None
    base = folder()
    if base is None:  # no home folder: no cache, the virtual machine runs it
        return None
    if version is None:
        import casadi as ca

        version = ca.__version__
    key = hashlib.sha256(src + " ".join(flags).encode() + version.encode()).hexdigest()[:20]
    return base / f"{stem}-{key}.so", cc


def compiled_library(src: bytes, flags: tuple[str, ...], stem: str, version: str | None = None):
    """The shared library of the C ``src`` compiled with ``flags``, cached on disk by the hash of both
    and ``version`` (default: casadi's, for casadi's generated C): its path, or None without a compiler or
    a home folder (``WORKBENCH_NO_COMPILE`` set), or when the build fails. Concurrent runs are safe (an
    atomic rename)."""
    import os
    import shutil
    import subprocess
    import tempfile
    from pathlib import Path

    where = library_path(src, flags, stem, version)
    if where is None:
        return None
    lib, cc = where
    base, key = lib.parent, lib.stem.rsplit("-", 1)[1]
    if lib.is_file():
        return lib
    with tempfile.TemporaryDirectory() as tmp:
        src_path, part = Path(tmp) / f"wb{stem}.c", Path(tmp) / f"wb{stem}.so"
        src_path.write_bytes(src)
        try:
            base.mkdir(parents=True, exist_ok=True)
            subprocess.run(
                [cc, *flags, "-shared", "-fPIC", str(src_path), "-o", str(part), "-lm"],
                check=True,
                capture_output=True,
                timeout=600,
            )
            os.replace(shutil.copy(part, base / f".{key}.{os.getpid()}.so"), lib)  # atomic: concurrent runs are safe
        except (OSError, subprocess.SubprocessError):
            return None
    return lib


def loaded_library(src: bytes, flags: tuple[str, ...], stem: str, version: str | None = None):
    """:func:`compiled_library` loaded (``ctypes.CDLL``), or None: no compiler, ``WORKBENCH_NO_COMPILE``, a
    failed build, or a library the loader refuses (a cache on a noexec mount). The caller then runs its
    portable path."""
    import ctypes

    lib = compiled_library(src, flags, stem, version)
    if lib is None:
        return None
    try:
        return ctypes.CDLL(str(lib))
    except OSError:
        return None


def compiled_function(fn, stem: str, flags: tuple[str, ...] = ("-O1", "-ffp-contract=off")):
    """The casadi Function ``fn`` as casadi's generated C, compiled with ``flags`` and cached
    (:func:`compiled_library`), loaded back as a casadi Function of the same name, inputs and outputs;
    ``fn`` itself (casadi's virtual machine) without a compiler or with ``WORKBENCH_NO_COMPILE=1``.

    The C runs the virtual machine's instructions in its order, and ``-ffp-contract=off`` keeps the
    compiler from fusing a multiply and an add into one rounding (where the target has fused
    multiply-adds): its numbers are the virtual machine's (casadi's ``fmin``/``fmax`` of +0 and −0 aside,
    tests/test_lanes.py)."""
    import os
    import tempfile

    import casadi as ca

    if os.environ.get("WORKBENCH_NO_COMPILE"):
        return fn
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"wb{stem}.c", {"with_header": False})
        cg.add(fn)
        cg.generate(tmp + os.sep)
        with open(os.path.join(tmp, f"wb{stem}.c"), "rb") as fh:
            src = fh.read()
    lib = compiled_library(src, flags, stem)
    return fn if lib is None else ca.external(fn.name(), str(lib))
