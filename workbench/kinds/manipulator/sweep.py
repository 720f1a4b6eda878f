"""A chunk of a manipulator's sweep: the scenario's variables per member of one batch, or the path's
(each sample designed anew on the base design's compiled step)."""

from __future__ import annotations

import numpy as np

__all__ = ["run_manipulator_chunk"]


def _manipulator_members(sc, n: int, kw: dict) -> dict:
    return {
        "loads": kw.get("load", np.full(n, sc.load)),
        "units": [sc.length_unit] * n,
        "laws": [sc.law] * n,
        "load_times": kw.get("load_time", np.full(n, sc.load_time)),
        "load_known": np.full(n, float(sc.load_in_gravity)),
        "initial_offsets": np.tile(sc.initial_offset, (n, 1)),
    }


def run_manipulator_chunk(res, sc, varies, part: np.ndarray, start: int, base_max: float | None = None, base_sc=None) -> dict:
    """One batch of manipulator samples (also what a Dask worker runs).

    The scenario's variables (load, load time) vary per member of one batch. A path variable (speed,
    blend) changes the path: each sample is then designed anew (its joint path and references) on the
    base design's compiled step, and run with its baseline scenario on the same path (the comparison
    is at the sample's own speed or blend)."""
    from workbench.kinds.manipulator import PATH_VARIABLES
    from workbench.metrics import baseline_comparison, tracking_figures
    from workbench.sim.manipulator import simulate_manipulator

    kw = {var: part[:, j] for j, (var, _, _) in enumerate(varies)}
    path_kw = {k: kw.pop(k) for k in PATH_VARIABLES if k in kw}
    if not path_kw:
        b = simulate_manipulator(res, trace=False, **_manipulator_members(sc, len(part), kw))
        f = tracking_figures(b.t, b.deviation, b.torque, b.blowup_time)
        if base_max is not None:
            f.update(baseline_comparison(f["max_error_mm"], base_max))
        return f
    rows = []
    for i in range(len(part)):
        d = res.varied({k: float(v[i]) for k, v in path_kw.items()})
        members = _manipulator_members(sc, 1, {k: v[i : i + 1] for k, v in kw.items()})
        if base_sc is not None:
            other = _manipulator_members(base_sc, 1, {})
            members = {k: np.concatenate([np.asarray(members[k]), np.asarray(other[k])]) for k in members}
        b = simulate_manipulator(d, trace=False, **members)
        f = tracking_figures(b.t, b.deviation, b.torque, b.blowup_time)
        one = {k: np.asarray(v)[:1] for k, v in f.items()}
        if base_sc is not None:
            one.update(baseline_comparison(one["max_error_mm"], float(f["max_error_mm"][1])))
        rows.append(one)
    return {k: np.concatenate([r[k] for r in rows]) for k in rows[0]}
