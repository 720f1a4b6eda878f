"""Verify a manipulator (Hwang 1985): every scenario in one batch along the path, the study over the
speed, the laws and the length unit, then the checks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.checks import validate_quantities
from workbench.control.registries import ADAPTATION_LAWS, FIXED_GAINS
from workbench.quantities import clean
from workbench.stages.design import design
from workbench.stages.verify import VerifyResult, verify_result

__all__ = ["ManipulatorRun", "verify_manipulator"]


@dataclass(frozen=True, eq=False)
class ManipulatorRun:
    """One manipulator scenario's time series (SI; ``v`` in the controller's length unit)."""

    name: str
    t: np.ndarray
    target: np.ndarray  # r_d (n, 3)
    hand: np.ndarray  # r (n, 3)
    deviation: np.ndarray  # |r − r_d| (n,)
    dr_s: np.ndarray  # (n, 3) in (tangent, normal, binormal)
    torque: np.ndarray
    v: np.ndarray
    k: np.ndarray
    Kp: np.ndarray
    Kv: np.ndarray
    q: np.ndarray = None  # joint angles (rad) and rates (rad/s): the controller's measurements
    dq: np.ndarray = None


def verify_manipulator(spec, *, progress=None, optimise: bool | None = None) -> VerifyResult:
    """A manipulator (Hwang 1985): every scenario in one batch along C, then the study, then the
    checks. ``optimise`` has no meaning here (no inner-loop optimisation)."""
    from workbench.metrics import baseline_comparison, tracking_figures
    from workbench.sim.manipulator import simulate_manipulator

    res = design(spec, progress=progress)
    validate_quantities(spec.checks, res.quantities, spec.path)
    scs = spec.scenarios
    runs: list[ManipulatorRun] = []
    scen: list[dict] = []
    if scs:
        b = simulate_manipulator(
            res,
            loads=[s.load for s in scs],
            units=[s.length_unit for s in scs],
            laws=[s.law for s in scs],
            load_times=[s.load_time for s in scs],
            load_known=[float(s.load_in_gravity) for s in scs],
            initial_offsets=[s.initial_offset for s in scs],
            progress=(lambda f: progress("scenarios", f)) if progress else None,
        )
        figs = tracking_figures(b.t, b.deviation, b.torque, b.blowup_time)
        for i, s in enumerate(scs):
            runs.append(
                ManipulatorRun(
                    name=s.name,
                    t=b.t,
                    target=res.reference.r,
                    hand=b.hand[i],
                    deviation=b.deviation[i],
                    dr_s=b.dr_s[i],
                    torque=b.torque[i],
                    v=b.v[i],
                    k=b.k[i],
                    Kp=b.Kp[i],
                    Kv=b.Kv[i],
                    q=b.q[i],
                    dq=b.dq[i],
                )
            )
            scen.append(
                {
                    "name": s.name,
                    "law": s.law,
                    "load": s.load,
                    "load_in_gravity": s.load_in_gravity,
                    "load_time": s.load_time,
                    "length_unit": s.length_unit,
                    "baseline": s.baseline,
                    **{k: v[i] for k, v in figs.items()},
                }
            )
        by_name = {x["name"]: x for x in scen}
        for x in scen:
            base = by_name.get(x["baseline"]) if x["baseline"] else None
            if base is not None:
                x.update(baseline_comparison(x["max_error_mm"], base["max_error_mm"]))
            else:
                x["max_error_change_mm"] = None
                x["max_error_ratio"] = None
    study = {"study": clean(_study(res, spec, progress))} if spec.study is not None else {}
    return verify_result(spec, res, {**res.quantities, "scenarios": [clean(x) for x in scen], **study}, runs)


def _study(res, spec, progress=None) -> dict:
    """Maximum deviation of the free arm over the move's durations × laws × length units (and fixed gains)."""
    from workbench.metrics import tracking_figures
    from workbench.sim.manipulator import simulate_manipulator

    st = spec.study
    rows = []
    for j, dur in enumerate(st.durations):
        rd = res.retimed(dur)
        units = [u for _ in st.laws for u in st.length_units] + ["m"]
        laws = [law for law in st.laws for _ in st.length_units] + [FIXED_GAINS]

        def prog(f, j=j):
            if progress:
                progress("study: speed, law and length unit", (j + f) / len(st.durations))

        b = simulate_manipulator(rd, loads=[0.0] * len(units), units=units, laws=laws, progress=prog)
        figs = tracking_figures(b.t, b.deviation, b.torque, b.blowup_time)
        for i, (u, law) in enumerate(zip(units, laws, strict=True)):
            rows.append(
                {
                    "duration": dur,
                    "cruise_speed": rd.reference.speed,
                    "law": law,
                    "length_unit": u if ADAPTATION_LAWS[law].adapts else None,
                    "max_error_mm": figs["max_error_mm"][i],
                    "rms_error_mm": figs["rms_error_mm"][i],
                    "stable": figs["stable"][i],
                }
            )
    out = {"law": st.law, "length_units": list(st.length_units), "durations": list(st.durations), "runs": rows}
    if len(st.laws) > 1:
        out["laws"] = list(st.laws)
    return out
