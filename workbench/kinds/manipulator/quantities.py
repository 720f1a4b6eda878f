"""A manipulator's design as the named quantities of the JSON contract (docs/reference/json.md)."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.quantities import clean, cplx, meta_dict

__all__ = ["manipulator_quantities", "speed_text"]


def manipulator_quantities(res) -> dict:
    """A manipulator design (Hwang 1985) as the JSON object of the contract."""
    sp = res.spec
    rm = res.reference_model
    tr = sp.trajectory
    ref, path = res.reference, res.path
    q0 = path.q[0]
    F = res.functions
    acc = np.linalg.norm(ref.ddr, axis=1)
    d: dict[str, Any] = {
        "design": meta_dict(sp),
        "arm": {
            "dof": 3,
            "a": sp.arm.a,
            "s": sp.arm.s,
            "alpha_deg": np.degrees(sp.arm.alpha),
            "offset_deg": np.degrees(sp.arm.offset),
            "masses": sp.arm.masses,
            "com": sp.arm.com,
            "gyration": sp.arm.gyration,
            "hand": sp.arm.hand,
        },
        "dynamics": {
            "check_48": res.check_48,
            "inertia_at_start": np.asarray(F["I"](q0)),
            "gravity_at_start": np.asarray(F["g"](q0)).ravel(),
        },
        "trajectory": {
            "kind": tr.kind,
            "summary": tr.path.summary(),
            **tr.path.describe(),
            "length": tr.length,
            "profile": tr.profile,
            "max_curvature": float(np.max(tr.path.curvature(ref.s))),
            "max_acceleration": tr.max_acceleration,
            "duration": tr.duration,
            "ramp": tr.ramp,
            "hold": tr.hold,
            "cruise_speed": ref.speed,
            "peak_acceleration": float(np.max(acc)),
            "frame_at_start": ref.Js[0],
            "elbow": tr.elbow,
            "start_joint_angles_deg": np.degrees(q0),
            "max_condition_number": float(np.max(path.condition)),
            "peak_joint_rates": np.max(np.abs(path.dq), axis=0),
        },
        "mrac": {
            "A1": rm.lam1,
            "A2": rm.lam2,
            "Gamma1": rm.gam1,
            "Gamma2": rm.gam2,
            "A_M": rm.A_M,
            "P": rm.P,
            "P_lyapunov": rm.P_lyapunov,
            "lyapunov_residual": rm.residual_42,
            "time_constants": rm.time_constants,
            "eigenvalues": cplx(rm.eigenvalues),
            "gains": {
                "G_p": sp.adaptation.G_p,
                "G_i": sp.adaptation.G_i,
                "gamma_p": sp.adaptation.gamma_p,
                "gamma_v": sp.adaptation.gamma_v,
                "gamma_k": sp.adaptation.gamma_k,
            },
            "length_unit": sp.adaptation.length_unit,
            "controller_period": sp.controller.period,
        },
        "warnings": list(res.warnings),
    }
    return clean(d)


def speed_text(tr: dict) -> str:
    """The speed along a manipulator's path in words (its trajectory JSON)."""
    from workbench.paths.timing import SPEED_PROFILES

    ramps = f", {tr['ramp']:.4g} s ramps" if SPEED_PROFILES[tr["profile"]].ramps else ""
    return f"{tr['profile']} profile over {tr['length']:.4g} m in {tr['duration']:.4g} s{ramps}, top speed {tr['cruise_speed']:.4g} m/s"
