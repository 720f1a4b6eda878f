"""Regenerate the golden outputs: ``python3 tests/golden/make_golden.py`` (an explicit step, never a test).

For every shipped design, ``workbench design --json`` and ``workbench verify --json
--no-report`` are stored here as ``<name>.design.json`` and ``<name>.verify.json``, with
what made them in ``PROVENANCE.json`` (the commit, the versions). ``tests/test_golden.py``
compares the current outputs with them to the tolerances its module docstring states (from
each number's conditioning, never from one machine's last bits): a refactoring must leave every
number the workbench prints unchanged. Regenerate only when a number is meant to change,
and say why in the commit.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent


def main() -> None:
    import casadi
    import control
    import numba
    import numpy
    import osqp
    import scipy

    for path in sorted((ROOT / "designs").glob("*.toml")):
        for cmd, extra in (("design", []), ("verify", ["--no-report"])):
            p = subprocess.run(
                [sys.executable, "-m", "workbench", cmd, str(path.relative_to(ROOT)), "--json", "--out", "/tmp/golden-out", *extra],
                cwd=ROOT, capture_output=True, text=True, check=False,
            )  # fmt: skip
            if p.returncode not in (0, 1):
                sys.exit(f"{cmd} {path.name}: exit {p.returncode}: {p.stderr}")
            (HERE / f"{path.stem}.{cmd}.json").write_text(json.dumps(json.loads(p.stdout), indent=1, sort_keys=True) + "\n")
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    versions = {m.__name__: m.__version__ for m in (numpy, scipy, control, casadi, numba, osqp)}
    (HERE / "PROVENANCE.json").write_text(
        json.dumps({"commit": commit, "versions": versions, "machine": machine()}, indent=1) + "\n"
    )


def machine() -> dict:
    """The processor and the kernels that made the numbers: the CPU's name, the OpenBLAS core type
    numpy's OpenBLAS chose (``OPENBLAS_CORETYPE`` overrides it) and the CPU numba compiled for."""
    import ctypes
    import glob
    import os
    import platform

    import llvmlite.binding as llvm
    import numba
    import numpy

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    core = "unknown"
    for lib in glob.glob(os.path.join(os.path.dirname(numpy.__file__), "..", "numpy.libs", "*openblas*")):
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename"):
            f = getattr(ctypes.CDLL(lib), name, None)
            if f is not None:
                f.restype = ctypes.c_char_p
                core = f().decode()
                break
    return {
        "cpu": cpu,
        "openblas_core": core,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "numba_cpu": numba.config.CPU_NAME or llvm.get_host_cpu_name(),
    }


if __name__ == "__main__":
    main()
