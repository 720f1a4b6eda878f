"""A flexible arm's design as the named quantities of the JSON contract (docs/reference/json.md)."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.quantities import clean, cplx, meta_dict, rational
from workbench.synthesis.pipeline import DesignResult

__all__ = ["arm_quantities"]


def arm_quantities(result: DesignResult) -> dict:
    """A flexible arm's design quantities (the JSON contract's design object, without ``paper``)."""
    p, o, f = result.plant, result.outer, result.feedforward
    d: dict[str, Any] = {
        "design": meta_dict(result.spec),
        "plant": {
            "n": p.n,
            "masses": result.spec.arm.masses,
            "natural_frequencies": p.natural_frequencies,
            "open_loop_poles": cplx(np.linalg.eigvals(p.A)),
            "tip_zeros": cplx(p.tip_zeros),
            "minimum_phase": p.minimum_phase,
            "transfer_functions": [
                {
                    "mass": g.mass,
                    "num": g.num,
                    "den": g.den,
                    "gain": g.gain,
                    "zeros_s2": cplx(g.zeros_s2) if np.iscomplexobj(g.zeros_s2) else g.zeros_s2,
                    "zeros": cplx(g.zeros),
                    "dc_gain": g.dc_gain,
                }
                for g in p.transfer_functions
            ],
            "state_space": {"A": p.A, "B": p.B},
            "characteristic_polynomial": p.d,
            "characteristic_split": {"d_prime": p.d_prime, "d_second": p.d_second},
        },
        "outer": {
            "period": result.spec.outer.period,
            "R1": o.R1,
            "R2": o.R2,
            "gain": o.gain,
            "closed_loop_poles": cplx(o.closed_loop_poles),
            "riccati_residual": o.riccati_residual,
            "method": result.spec.outer.method,
        },
        "feedforward": {
            "nmp_zeros": f.nmp_zeros if np.isrealobj(f.nmp_zeros) else cplx(f.nmp_zeros),
            "mp_zeros": f.mp_zeros if np.isrealobj(f.mp_zeros) else cplx(f.mp_zeros),
            "alpha": f.alpha,
            "q": f.q,
            "filter": rational(f.filter),
            "g_hat": rational(f.g_hat),
            "g_hat_prime": rational(f.g_hat_prime),
            "g_hat_second": rational(f.g_hat_second),
            "reference": [rational(r) for r in f.reference],
            "reference_prime": [rational(r) for r in f.reference_prime],
            "reference_second": [rational(r) for r in f.reference_second],
            "cost": f.cost,
            "low_order_residual": f.low_order_residual,
            "paper_form": {
                "gain": f.paper_gain,
                "q": f.paper_q,
                "denominator_roots": cplx(f.denominator_roots),
                "d_prime": p.d_prime,
                "d_second": p.d_second,
            },
        },
    }
    if getattr(result, "tune", None) is not None:  # design --tune: the goals reached and the values to put in the file
        d["tune"] = result.tune.to_dict()
    if o.sampled is not None:  # the sampled design: its cost and the continuous start (13) beside it
        d["outer"]["sampled"] = o.sampled
    if result.qp is not None:
        f_ = result.spec.feedforward
        d["feedforward"]["qp"] = {
            "method": f_.method,
            "motor_max": f_.motor_max,
            "rate_max": f_.rate_max,
            "effort_weight": f_.effort_weight,
            **result.qp.to_dict(),
        }
    if result.inner is not None:
        d["inner"] = result.inner.to_dict()
    if result.pd is not None:
        d["outer"]["pd"] = result.pd.to_dict()
    if result.loop is not None:
        d["loop"] = result.loop.to_dict()
    if getattr(result, "observer", None) is not None:
        d["observer"] = result.observer.to_dict()
    d["warnings"] = list(result.warnings)
    return clean(d)
