"""The named quantities of a design and of a verify run, built from the typed records.

Each design kind's records become one nested mapping whose dotted keys are the JSON
contract's (``outer.gain``, ``plant.transfer_functions.1.gain``,
``scenarios.<name>.stable``, docs/reference/json.md, "JSON contract"): the one registry that checks
(:mod:`workbench.checks`) and the paper comparison (:mod:`workbench.paper`) look
quantities up in, and that the report serialises. Nothing here mutates a record, and
no stage adds to a mapping another stage made: each builds its own.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # types only (and a fast start: this module is imported by every command)
    from workbench.spec.schema import DesignSpec
    from workbench.synthesis.feedforward import Rational
    from workbench.synthesis.pipeline import DesignResult

__all__ = ["arm_quantities", "lookup", "clean", "cplx", "gain_margins"]


def clean(x: Any) -> Any:
    """Make ``x`` JSON-ready: arrays → lists, complex → [re, im], non-finite → None."""
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return clean(x.tolist())
    if isinstance(x, complex | np.complexfloating):
        return [clean(float(x.real)), clean(float(x.imag))]
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def cplx(z: np.ndarray) -> list:
    """A list of complex numbers as [re, im] pairs (even when they are real)."""
    return [[float(np.real(v)), float(np.imag(v))] for v in np.atleast_1d(z)]


def rational(r: Rational) -> dict:
    return {"num": r.num, "den": r.den}


def _meta(spec: DesignSpec) -> dict:
    m = spec.meta
    d = {"name": m.name, "title": m.title, "kind": m.kind, "source": m.source, "units": m.units, "file": spec.path}
    if m.overrides:  # --set KEY=VALUE over the file: recorded with the result
        d["overrides"] = {k: v for k, v in m.overrides}
    return d


def arm_quantities(result: DesignResult) -> dict:
    """A flexible arm's design quantities (the JSON contract's design object, without ``paper``)."""
    p, o, f = result.plant, result.outer, result.feedforward
    d: dict[str, Any] = {
        "design": _meta(result.spec),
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


def lookup(d: Any, key: str) -> Any:
    """Follow a dotted path (``plant.transfer_functions.1.gain``) into a JSON object."""
    cur = d
    for part in key.split("."):
        if isinstance(cur, list):
            try:
                i = int(part)
                if i < 0 or not part.isdigit():  # "-1" is not the last element: indices count from 0
                    raise ValueError(part)
                cur = cur[i]
            except (ValueError, IndexError):
                raise KeyError(key) from None
        elif isinstance(cur, dict) and part in cur:
            cur = cur[part]
        else:
            raise KeyError(key)
    return cur


def gain_margins(m: dict, num) -> str:
    """A break point's gain margins said in words: how far the loop gain may rise, and fall (×0: it may
    fall to nothing, the loop stays stable: no lower limit)."""
    low = m["gain_margin_low"]
    down = "no lower limit" if not low else f"down ×{num(low, 3)}"
    return f"gain up ×{num(m['gain_margin'], 4)}, {down}"
