"""Checks declared in design files (``[[check]]``), evaluated on the verify result.

Pole regions follow MATLAB's ``TuningGoal.Poles``: ``min_decay`` α requires
Re s ≤ −α, ``min_damping`` ζ requires Re s ≤ −ζ·|s|, ``max_frequency`` ω requires
|s| ≤ ω. Discrete-time poles (the inner loop's, the sampled P.D. loop's) are
mapped to s = ln(z)/T first. A NaN or a missing figure fails its check (a
diverged simulation is a failed check, never a number).
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np

from workbench.errors import DesignFileError
from workbench.polynomials import match_roots
from workbench.quantities import lookup as _lookup
from workbench.spec.load import NAMED_LISTS, criterion_fits_figure
from workbench.spec.reader import Table, element_path
from workbench.spec.schema import CheckSpec

__all__ = [
    "CheckResult",
    "evaluate_checks",
    "ignored_criteria",
    "passes",
    "DISCRETE_POLES",
    "default_checks",
    "limit_cycle_bound",
]

#: Pole lists that are z-domain, with the key of their sampling period in the result.
DISCRETE_POLES = {
    "inner.closed_loop_poles": "inner.period",
    "inner.optimised.closed_loop_poles": "inner.period",
    "outer.pd.loop_poles": "outer.pd.period",
    "loop.poles": "loop.period",
}


#: Where a default check comes from (its ``where``).
DEFAULT_WHERE = (
    'default check (docs/reference/design-files.md, "Verdicts"); [default_checks] adjusts or turns it off, with a reason'
)


def limit_cycle_bound(spec) -> float:
    """rad: the most θ_m may swing at the end of a run (``[default_checks] limit_cycle``, else the
    encoder's count, else 1 mrad with an exact encoder)."""
    from workbench.control.arm_controller import EXACT_ENCODER_COUNT

    return spec.default_checks.limit_cycle or spec.sensors.encoder_resolution or EXACT_ENCODER_COUNT


def default_checks(spec) -> tuple[CheckSpec, ...]:
    """The verdicts every flexible arm with an ``[inner]`` gets (``[default_checks]``, README
    "Verdicts"), as ordinary checks after the file's:

    * ``margins``: the whole sampled loop's gain margin ≥ ×g both ways (the gain may rise by g and
      fall by 1/g) and phase margin ≥ φ, at θ_mr and at the current (the file's or ×2, 30°);
    * ``saturation``: in each scenario expected to stay stable, the commanded current beyond the
      limit for at most the stated share of the run (default 5 %): the analysis assumes the linear loop;
    * ``limit_cycle``: in each such scenario, θ_m's peak-to-peak swing over the last window at most
      the stated bound (default: the encoder's count, 1 mrad with an exact encoder).

    A scenario the file checks with ``stable`` expected false is left out of the last two."""
    if getattr(spec, "inner", None) is None:  # a manipulator, or an arm without its motor loop
        return ()
    dc = spec.default_checks
    off = dict(dc.off)
    out: list[CheckSpec] = []
    if "margins" not in off:
        g, p = dc.gain_margin, dc.phase_margin
        for at, label in (("reference", "θ_mr"), ("current", "the current")):
            q = f"loop.margins.{at}"
            out += [
                CheckSpec(name=f"default: gain margin ≥ ×{g:g} at {label}", quantity=f"{q}.gain_margin", min=g, where=DEFAULT_WHERE),
                CheckSpec(name=f"default: gain reduction margin ≤ ×{1 / g:.3g} at {label}", quantity=f"{q}.gain_margin_low", max=1 / g, where=DEFAULT_WHERE),
                CheckSpec(name=f"default: phase margin ≥ {p:g}° at {label}", quantity=f"{q}.phase_margin", min=p, where=DEFAULT_WHERE),
            ]  # fmt: skip
    diverging = {c.quantity.split(".")[1] for c in spec.checks if c.quantity.endswith(".stable") and c.expect is False}
    bound = limit_cycle_bound(spec)
    for sc in spec.scenarios:
        if sc.name in diverging:
            continue
        if "saturation" not in off:
            out.append(
                CheckSpec(
                    name=f"default: {sc.name} saturated ≤ {dc.saturation_share * 100:.3g} % of the run",
                    quantity=f"scenarios.{sc.name}.saturation_time",
                    max=dc.saturation_share * sc.duration,
                    where=DEFAULT_WHERE,
                )  # fmt: skip
            )
        if "limit_cycle" not in off:
            out.append(
                CheckSpec(
                    name=f"default: {sc.name} θ_m limit cycle ≤ {bound * 1e3:.3g} mrad",
                    quantity=f"scenarios.{sc.name}.residual_motor_pp",
                    max=bound,
                    where=DEFAULT_WHERE,
                )  # fmt: skip
            )
    return tuple(out)


@dataclass(frozen=True)
class CheckResult:
    name: str
    quantity: str
    passed: bool
    value: object
    limit: str
    where: str = ""

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "quantity": self.quantity,
            "passed": self.passed,
            "value": self.value,
            "limit": self.limit,
            "where": self.where,
        }


def _known_keys(d, prefix=""):
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            p = f"{prefix}.{k}" if prefix else k
            out.append(p)
            if isinstance(v, dict) and k not in ("scenarios", "identification"):
                out.extend(_known_keys(v, p))
    return out


def _poles_s(value, quantity: str, d: dict) -> np.ndarray:
    z = np.array([complex(a, b) for a, b in value])
    if quantity in DISCRETE_POLES:
        T = _lookup(d, DISCRETE_POLES[quantity])
        z = z[z != 0]  # z = 0 (a pure delay, deadbeat) lies in every region: s = −∞
        with np.errstate(divide="ignore"):
            return np.log(z) / T
    return z


def validate_quantities(checks: tuple[CheckSpec, ...], d: dict, file: str) -> None:
    """Every check's quantity must exist in the result (scenarios are checked at load)."""
    for i, ck in enumerate(checks):
        if ck.quantity.startswith(NAMED_LISTS):
            continue
        try:
            value = _lookup(d, ck.quantity)
        except KeyError:
            near = difflib.get_close_matches(ck.quantity, _known_keys(d), n=1)
            raise DesignFileError(
                f"names an unknown quantity '{ck.quantity}'",
                file=file,
                key=f"{element_path('check', ck.name, i)}.quantity",
                expected=f"did you mean '{near[0]}'?" if near else "a key of the design or scenario results",
            ) from None
        poles = isinstance(value, list) and bool(value) and all(isinstance(v, list) and len(v) == 2 for v in value)
        if isinstance(value, list | dict) and not poles:
            raise DesignFileError(
                f"'{ck.quantity}' is {'a table' if isinstance(value, dict) else 'a list'}, not a value a check can judge",
                file=file,
                key=f"{element_path('check', ck.name, i)}.quantity",
                expected="a number, a flag or a list of poles (an element: e.g. .0)",
            )
        criterion_fits_figure(ck, isinstance(value, bool), Table({}, element_path("check", ck.name, i), file), poles=poles)


def _fmt(x) -> str:
    return f"{x:.6g}" if isinstance(x, float) else str(x)


def ignored_criteria(ck: CheckSpec) -> list[str]:
    """The keys of a check that its evaluation does not read: a pole region or ``values`` comes
    first, then ``expect``, then the bounds; ``tolerance`` only serves ``values``."""
    region = [k for k in ("min_decay", "min_damping", "max_frequency") if getattr(ck, k) is not None]
    out = []
    if region or ck.values is not None:
        out = [k for k in ("expect", "max", "min") if getattr(ck, k) is not None]
        why = "a pole region" if region else "values"
    elif ck.expect is not None:
        out = [k for k in ("max", "min") if getattr(ck, k) is not None]
        why = "expect"
    if ck.tolerance is not None and ck.values is None:
        return ["tolerance (it serves only values)"] + [f"{k} ({why} takes precedence)" for k in out]
    return [f"{k} ({why} takes precedence)" for k in out]


def evaluate_checks(checks: tuple[CheckSpec, ...], d: dict) -> list[CheckResult]:
    """Evaluate every check on the verify result ``d`` (its JSON form)."""
    out = []
    for ck in checks:
        if ck.quantity.startswith(NAMED_LISTS):
            head, sname, fig = ck.quantity.split(".", 2)
            sc = next(s for s in d[head] if s["name"] == sname)
            try:
                value = _lookup(sc, fig)
            except KeyError:
                value = None
        else:
            value = _lookup(d, ck.quantity)
        out.append(_evaluate(ck, value, d))
    return out


def _evaluate(ck: CheckSpec, value, d: dict) -> CheckResult:
    region = [k for k in ("min_decay", "min_damping", "max_frequency") if getattr(ck, k) is not None]
    if region or ck.values is not None:
        if not isinstance(value, list) or not value or not all(isinstance(v, list) and len(v) == 2 for v in value):
            return CheckResult(ck.name, ck.quantity, False, value, "a list of poles expected", ck.where)
        s = _poles_s(value, ck.quantity, d)
        ok = bool(np.all(np.isfinite(s)))
        limits = []
        worst = {}
        if ck.min_decay is not None:
            ok &= bool(np.all(s.real <= -ck.min_decay))
            worst["max Re s"] = float(np.max(s.real))
            limits.append(f"Re s ≤ {-ck.min_decay:g}")
        if ck.min_damping is not None:
            ok &= bool(np.all(s.real <= -ck.min_damping * np.abs(s)))
            worst["min damping"] = float(np.min(-s.real / np.abs(s)))
            limits.append(f"ζ ≥ {ck.min_damping:g}")
        if ck.max_frequency is not None:
            ok &= bool(np.all(np.abs(s) <= ck.max_frequency))
            worst["max |s|"] = float(np.max(np.abs(s)))
            limits.append(f"|s| ≤ {ck.max_frequency:g}")
        if ck.values is not None:
            ref = np.array([complex(a, b) for a, b in ck.values])
            if ref.size != s.size:
                return CheckResult(ck.name, ck.quantity, False, f"{s.size} poles", f"{ref.size} poles", ck.where)
            paired = match_roots(ref, s)
            dev = float(np.max(np.abs(paired - ref) / np.maximum(np.abs(ref), 1e-300)))
            ok &= dev <= ck.tolerance
            worst["max relative deviation"] = dev
            limits.append(f"each listed pole within {ck.tolerance:g} (relative)")
        return CheckResult(ck.name, ck.quantity, bool(ok), worst, "; ".join(limits), ck.where)
    if ck.expect is not None:
        ok = value == ck.expect if not isinstance(value, float) else (np.isfinite(value) and value == ck.expect)
        return CheckResult(ck.name, ck.quantity, bool(ok), value, f"= {ck.expect!r}", ck.where)
    limits = []
    ok = isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)
    if ck.max is not None:
        ok = ok and value <= ck.max
        limits.append(f"≤ {ck.max:g}")
    if ck.min is not None:
        ok = ok and value >= ck.min
        limits.append(f"≥ {ck.min:g}")
    return CheckResult(ck.name, ck.quantity, bool(ok), value, " and ".join(limits), ck.where)


def passes(ck: CheckSpec, values: np.ndarray) -> np.ndarray | None:
    """Whether each of many scalar figures (a sweep's samples) passes ``ck``, as :func:`_evaluate`
    decides one: NaN fails, a bound never holds for a flag, an expected value must be equal.
    None when the check is not on a scalar (pole lists, regions): evaluate those one by one."""
    region = [k for k in ("min_decay", "min_damping", "max_frequency") if getattr(ck, k) is not None]
    if region or ck.values is not None:
        return None
    v = np.asarray(values)
    if ck.expect is not None:
        ok = np.asarray(v == ck.expect, dtype=bool)
        return ok & np.isfinite(v) if v.dtype.kind == "f" else ok
    if v.dtype == bool or not np.issubdtype(v.dtype, np.number):
        return np.zeros(v.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(v)
        if ck.max is not None:
            ok &= v <= ck.max
        if ck.min is not None:
            ok &= v >= ck.min
    return ok
