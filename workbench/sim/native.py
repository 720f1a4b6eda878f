"""C compiled with the system's compiler into a shared library, cached on disk.

Used for the manipulator's step (casadi's generated C, :func:`workbench.sim.manipulator.compiled`, and
the step in SIMD lanes, :mod:`workbench.sim.lanes`). The cache is ``$XDG_CACHE_HOME/workbench``
(default ``~/.cache/workbench``), keyed by the hash of the source, the flags and casadi's version, so
a design compiles once per machine. ``WORKBENCH_NO_COMPILE=1`` (or no compiler) turns it off: casadi's
virtual machine then runs the same function.
"""

from __future__ import annotations

__all__ = ["compiled_library"]


def compiled_library(src: bytes, flags: tuple[str, ...], stem: str):
    """The shared library of the C ``src`` compiled with ``flags``, cached on disk by the hash of both
    (and casadi's version): its path, or None without a compiler or a home folder (``WORKBENCH_NO_COMPILE``
    set), or when the build fails. Concurrent runs are safe (an atomic rename)."""
    import hashlib
    import os
    import shutil
    import subprocess
    import tempfile
    from pathlib import Path

    import casadi as ca

    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if os.environ.get("WORKBENCH_NO_COMPILE") or cc is None:
        return None
    try:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "workbench"
    except (RuntimeError, KeyError):  # no home folder: no cache, the virtual machine runs it
        return None
    key = hashlib.sha256(src + " ".join(flags).encode() + ca.__version__.encode()).hexdigest()[:20]
    lib = base / f"{stem}-{key}.so"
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
