"""``verify(spec)``: design → every scenario on the engine → every check.

Returns the JSON-ready result (the ``workbench verify --json`` contract) and the
scenario runs (time series, for reports). Nothing here prints or writes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.checks import evaluate_checks, validate_quantities
from workbench.report.jsonout import clean, design_to_dict
from workbench.sim.scenario import ScenarioRun, run_scenario
from workbench.spec.schema import DesignSpec
from workbench.synthesis.adaptation import pole_map
from workbench.synthesis.pipeline import DesignResult, design

__all__ = ["VerifyResult", "verify"]


@dataclass(frozen=True, eq=False)
class VerifyResult:
    design: DesignResult
    result: dict
    runs: tuple[ScenarioRun, ...]

    @property
    def passed(self) -> bool:
        return bool(self.result["passed"])


def _scenario_dict(sc, run: ScenarioRun) -> dict:
    f = {k: v[0] for k, v in run.figures.items()}
    return clean(
        {
            "name": sc.name,
            "payload": sc.payload,
            "controller": sc.controller,
            "experiment": sc.experiment,
            "estimator": sc.estimator if sc.controller == "adaptive" else None,
            "retune": sc.retune if sc.controller == "adaptive" else None,
            "estimated_payload": f["estimated_payload"],
            "payload_error": f["payload_error"],
            "stable": bool(f["stable"]),
            "blowup_time": f["blowup_time"],
            "max_tip_error": f["max_tip_error"],
            "final_tip_error": f["final_tip_error"],
            "tip_settling_time": f["tip_settling_time"],
            "tip_overshoot": f["tip_overshoot"],
            "peak_current": f["peak_current"],
            "phases": [{"name": nm, "start": t0} for nm, t0 in run.phases],
        }
    )


def verify(spec: DesignSpec, *, progress=None, optimise: bool | None = None) -> VerifyResult:
    """Design, simulate every ``[[scenario]]``, evaluate every ``[[check]]``.

    The inner-loop optimisation runs when the file asks for it (``[inner]
    optimise = true``), as with ``design``; the loops simulated use the file's
    A(z), B(z).
    """
    res = design(spec, optimise=optimise, progress=progress)
    d = design_to_dict(res)
    if spec.payload_range is not None:
        lo, hi = spec.payload_range
        pm = pole_map(spec.arm, res.outer.gain, res.outer.closed_loop_poles, np.linspace(lo, hi, 27))
        d["adaptation"] = clean({"payload_range": [lo, hi], **pm.to_dict()})
    validate_quantities(spec.checks, d, spec.path)
    runs = []
    scen = []
    for i, sc in enumerate(spec.scenarios):

        def prog(frac, i=i, name=sc.name):
            if progress:
                progress(f"scenario {name}", frac)

        run = run_scenario(res, sc, progress=prog)
        if progress:
            progress(f"scenario {sc.name}", 1.0)
        runs.append(run)
        scen.append(_scenario_dict(sc, run))
    d["scenarios"] = scen
    checks = evaluate_checks(spec.checks, d)
    d["checks"] = [clean(c.to_dict()) for c in checks]
    d["passed"] = all(c.passed for c in checks)
    d["report"] = None
    return VerifyResult(design=res, result=d, runs=tuple(runs))
