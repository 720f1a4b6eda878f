"""A flexible arm's sweep: its base design, cached on disk, and a chunk of samples (also what a Dask
worker runs)."""

from __future__ import annotations

import numpy as np

__all__ = ["cached_sweep_base", "run_flexible_arm_chunk", "sweep_base"]

#: The libraries a design's numbers come from: a new version of any is a new key.
_LIBRARIES = ("numpy", "scipy", "control", "casadi", "osqp")

#: What picks the kernels a design's last bits come from (OpenBLAS's, and numba's for a design's own kernels).
_KERNELS = ("OPENBLAS_CORETYPE", "NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")

#: How many base designs the cache keeps (the newest; ~150 kB each).
KEPT = 64


def _stored(spec, sc):
    """Where the cache keeps the base of a sweep of ``sc`` (see :func:`sweep_base`), or None without a cache."""
    import hashlib
    import os
    import pickle
    import platform

    from workbench.cache import code_digest, folder, libraries_digest, results_cached

    base = folder("designs") if results_cached() else None
    if base is None:
        return None
    h = hashlib.sha256(pickle.dumps((spec, sc.name), protocol=5))
    h.update(code_digest().encode())
    h.update(libraries_digest(_LIBRARIES).encode())
    h.update(f"python {platform.python_version()}".encode())
    for var in _KERNELS:
        h.update(f"; {var}={os.environ.get(var, '')}".encode())
    return base / f"sweep-{h.hexdigest()[:32]}.pickle"


def _read(path) -> tuple | None:
    from workbench.cache import load

    hit = load(path, tuple)
    return hit if hit is not None and len(hit) == 2 else None


def cached_sweep_base(spec, sc) -> tuple | None:
    """``(design result, scenario references)`` as an earlier sweep stored them (:func:`sweep_base`), or None."""
    return _read(_stored(spec, sc))


def sweep_base(spec, sc, design) -> tuple:
    """``(design result, scenario references, cached)`` of a sweep of scenario ``sc``: computed
    (``design()``, then :func:`~workbench.sim.scenario.scenario_references`), or read from what an earlier
    sweep stored, keyed by the whole design spec (the file with its ``--set`` overrides, as parsed), the
    scenario's name, the package's code, the libraries' installations, Python's version and the kernels'
    choice (``OPENBLAS_CORETYPE``, ``NUMBA_CPU_NAME``, ``NUMBA_CPU_FEATURES``: other kernels, other last bits).

    A sweep's samples vary the engine's inputs (payload, friction, stiffness, noise), never the design nor
    the references, so a second sweep of the same file runs on the same objects, read in milliseconds,
    and neither it nor its workers import scipy for them (issue 28, item 3). ``WORKBENCH_NO_CACHE=1``
    computes them every time."""
    from workbench.cache import store
    from workbench.sim.scenario import scenario_references

    path = _stored(spec, sc)  # the key once: the spec pickled and the code hashed
    hit = _read(path)
    if hit is not None:
        return (*hit, True)
    result = design()
    refs = scenario_references(result, sc)
    store(path, (result, refs), keep=KEPT)
    return result, refs, False


def run_flexible_arm_chunk(res, sc, varies, part: np.ndarray, start: int, refs=None) -> dict:
    """One batch of samples (also what a Dask worker runs), on the scenario's references ``refs`` computed
    once for the sweep (None: computed here). The engine is imported here, in the worker: the parent of a
    sweep, which only names this function, does not import numba."""
    from workbench.sim.scenario import run_scenario

    kw = {var: part[:, j] for j, (var, _, _) in enumerate(varies)}
    if not kw:
        kw = {"payload": np.full(len(part), sc.payload)}
    return run_scenario(res, sc, trace=False, first_member=start, references=refs, **kw).figures
