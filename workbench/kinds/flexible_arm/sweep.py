"""A chunk of a flexible arm's sweep (also what a Dask worker runs)."""

from __future__ import annotations

import numpy as np

from workbench.sim.scenario import run_scenario

__all__ = ["run_flexible_arm_chunk"]


def run_flexible_arm_chunk(res, sc, varies, part: np.ndarray, start: int) -> dict:
    """One batch of samples (also what a Dask worker runs)."""
    kw = {var: part[:, j] for j, (var, _, _) in enumerate(varies)}
    if not kw:
        kw = {"payload": np.full(len(part), sc.payload)}
    return run_scenario(res, sc, trace=False, first_member=start, **kw).figures
