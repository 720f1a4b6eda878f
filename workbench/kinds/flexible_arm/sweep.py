"""A chunk of a flexible arm's sweep (also what a Dask worker runs)."""

from __future__ import annotations

import numpy as np

__all__ = ["run_flexible_arm_chunk"]


def run_flexible_arm_chunk(res, sc, varies, part: np.ndarray, start: int) -> dict:
    """One batch of samples (also what a Dask worker runs). The engine is imported here, in the worker:
    the parent of a sweep, which only names this function, does not import numba."""
    from workbench.sim.scenario import run_scenario

    kw = {var: part[:, j] for j, (var, _, _) in enumerate(varies)}
    if not kw:
        kw = {"payload": np.full(len(part), sc.payload)}
    return run_scenario(res, sc, trace=False, first_member=start, **kw).figures
