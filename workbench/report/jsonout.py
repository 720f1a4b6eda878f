"""The JSON contract of ``workbench design --json`` (see README, "JSON contract").

Complex numbers are ``[re, im]``; polynomials are coefficient lists in descending
powers of s; NaN and inf never appear (they become ``null``). Nothing time- or
machine-dependent goes in, so the same design gives byte-identical output.
"""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # types only: the report serialises records, it runs no design code
    from workbench.spec.schema import DesignSpec, PaperValue
    from workbench.synthesis.feedforward import Rational
    from workbench.synthesis.pipeline import DesignResult

__all__ = ["design_to_dict", "manipulator_to_dict", "dumps", "lookup", "compare_with_paper", "clean"]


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
    return {"name": m.name, "title": m.title, "kind": m.kind, "source": m.source, "units": m.units, "file": spec.path}


def design_to_dict(result: DesignResult) -> dict:
    """The design result as the JSON object of the contract (with paper comparisons)."""
    from workbench import kinds

    return kinds.of(result).design_dict(result)


def flexible_arm_to_dict(result: DesignResult) -> dict:
    """A flexible arm's design result as the JSON object of the contract."""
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
    d["warnings"] = list(result.warnings)
    d = clean(d)
    d["paper"] = compare_with_paper(d, result.spec.paper)
    return d


def manipulator_to_dict(res) -> dict:
    """A manipulator design (Hwang 1985) as the JSON object of the contract."""
    sp = res.spec
    rm = res.reference_model
    tr = sp.trajectory
    ref, path = res.reference, res.path
    q0 = path.q[0]
    F = res.functions
    acc = np.linalg.norm(ref.ddr, axis=1)
    d: dict[str, Any] = {
        "design": _meta(sp),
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
            "radius": tr.radius,
            "center": tr.center,
            "alpha_deg": np.degrees(tr.alpha),
            "beta_deg": np.degrees(tr.beta),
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
    d = clean(d)
    d["paper"] = compare_with_paper(d, sp.paper)
    return d


def lookup(d: Any, key: str) -> Any:
    """Follow a dotted path (``plant.transfer_functions.1.gain``) into a JSON object."""
    cur = d
    for part in key.split("."):
        if isinstance(cur, list):
            try:
                cur = cur[int(part)]
            except (ValueError, IndexError):
                raise KeyError(key) from None
        elif isinstance(cur, dict) and part in cur:
            cur = cur[part]
        else:
            raise KeyError(key)
    return cur


def _sorted_rows(a: np.ndarray) -> np.ndarray:
    if a.ndim == 2 and a.shape[1] == 2:
        return a[np.lexsort((np.round(a[:, 1], 6), np.round(a[:, 0], 6)))]
    return a


def compare_with_paper(d: dict, paper: tuple[PaperValue, ...]) -> list[dict]:
    """Each ``[[paper]]`` value beside the computed one, with the relative difference.

    Lists of [re, im] pairs (poles, zeros) are compared after sorting both sides;
    the relative difference is max |computed − paper| / |paper| over the entries
    (absolute where the paper's entry is 0).
    """
    rows = []
    for pv in paper:
        row: dict[str, Any] = {"key": pv.key, "where": pv.where, "paper": clean(pv.value), "note": pv.note}
        try:
            computed = lookup(d, pv.key)
        except KeyError:
            row.update(computed=None, rel_diff=None, error="no such result")
            rows.append(row)
            continue
        c = np.atleast_1d(np.array(computed, dtype=float))
        ref = np.array(pv.value, dtype=float)
        if ref.ndim == 1 and ref.size == 1 and c.ndim == 1 and c.size == 1:
            ref = ref.reshape(c.shape)
        if c.shape != ref.shape:
            row.update(computed=clean(computed), rel_diff=None, error=f"shape {list(c.shape)} vs paper {list(ref.shape)}")
            rows.append(row)
            continue
        c, ref = _sorted_rows(c), _sorted_rows(ref)
        if c.ndim == 2 and c.shape[1] == 2:
            diff = np.hypot(*(c - ref).T)
            mag = np.hypot(*ref.T)
        else:
            diff = np.abs(c - ref).ravel()
            mag = np.abs(ref).ravel()
        rel = np.where(mag > 0, diff / np.where(mag > 0, mag, 1), diff)
        row.update(computed=clean(c if c.size > 1 else c.ravel()[0]), rel_diff=float(np.max(rel)))
        rows.append(row)
    return rows


def dumps(d: dict) -> str:
    """Serialise deterministically (same object → same bytes)."""
    return json.dumps(d, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
