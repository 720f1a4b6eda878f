"""Tuning goals on the whole sampled loop (``[tune]``, ``workbench design --tune``), in the spirit of
MATLAB's ``systune`` with ``TuningGoal.Margins`` and ``TuningGoal.Poles``.

Goals: the gain margin ≥ g both ways (the loop takes ×g and ×1/g) and the phase margin ≥ φ at θ_mr
and at the current, and |z|max ≤ ρ_max — each as an achievement a_i ≥ 1:

    GM/g,  1/(g·GM_low),  PM/φ,  (1 − ρ)/(1 − ρ_max)

and, when the file asks: every pole's damping ≥ ζ_min (ζ/ζ_min, s = ln z/T_o), the slowest time
constant ≤ τ_max (τ_max/τ), and on a named scenario simulated on the compiled engine its peak current
≤ i_max (the amplifier's limit by default; i_max/peak) and its residual tip error ≤ r_max (r_max/r)
— the simulated goals only on a loop that is stable (an unstable one misses them).

(:func:`workbench.analysis.margins.stability_margins`: exact on the period map, not on a frequency
grid). Tunables (``tunables``): ``R2`` (log), ``inner.A`` (the scale of A(z): its gain, its zero
kept), ``inner.B`` (b0, with B(1) kept), ``inner.coupling_gain`` (κ of (4), in [0, 1.5]), ``R1.<i>``
(R1's diagonal entry i, log), ``outer.period`` (k·T_i, k = 1 … 4: a whole number of inner periods,
searched on the grid; Nelder–Mead moves it in steps of one). With
``[outer] method = "sampled"`` Λ is redesigned on the loop at every point (so R2 is a tunable of
the cost, not a gain). The optimiser maximises the least achievement t = min_i a_i — nonsmooth where
two goals trade, so not by gradients: a deterministic grid over the tunables ranks the starts, then
Nelder–Mead from the best two, stopping at the first point whose every goal is met with 10 % to spare
(t ≥ 1.1: the goals are constraints, as ``systune``'s hard goals, not a cost to push further).
t ≥ 1 meets every goal; otherwise the goal that binds is named with the best value reached, and the
command exits 4 (no point that misses a goal is reported as tuned).
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np

from workbench.control.registries import OUTER_METHODS
from workbench.errors import DesignError, SolverError

__all__ = ["TUNABLES", "TuneResult", "tune"]

from workbench.spec.schema import TUNABLES

_GRID = {
    "R2": (-1.0, 0.0, 1.5),
    "inner.A": (-0.7, -0.35, 0.0),
    "inner.B": (0.45, 1.0),
    "inner.coupling_gain": (0.35, 0.55, 0.75, 1.0),
    "outer.period": (1.0, 2.0, 3.0, 4.0),  # k inner periods
}


@dataclass(frozen=True, eq=False)
class TuneResult:
    """What the tuning reached.

    Attributes
    ----------
    values
        Tunable → the tuned value (``inner.A``, ``inner.B``: the coefficient pairs).
    start
        Tunable → the file's value.
    achieved
        Goal → the value reached (gain margins ×, phase margins °, |z|max).
    achievement
        Goal → a_i (≥ 1: met); ``least``: t, the smallest.
    binding
        The goal whose a_i is t.
    met
        t ≥ 1.
    evaluations
        Loops analysed.
    """

    values: dict
    start: dict
    achieved: dict
    achievement: dict
    binding: str
    met: bool
    evaluations: int

    def to_dict(self) -> dict:
        return {
            "values": self.values, "start": self.start, "achieved": self.achieved, "achievement": self.achievement,
            "binding": self.binding, "met": self.met, "evaluations": self.evaluations,
        }  # fmt: skip


#: The least achievement at which the search stops: every goal met with 10 % to spare (a point on a
#: goal's edge would fail it under the next change of the arm's numbers).
SPARE = 1.1


class _Met(Exception):
    """Every goal met with room to spare: the search stops."""


def _apply(spec, tunables, x):
    """The spec with the tunables at x (the optimiser's coordinates)."""
    inner, outer = spec.inner, spec.outer
    values = {}
    for name, v in zip(tunables, x, strict=True):
        if name.startswith("R1."):  # one entry of R1's diagonal, on a log scale; a zero entry grows from 0
            i = int(name[3:])
            R1 = np.array(outer.R1, dtype=float)
            w = float(np.diag(np.atleast_2d(spec.outer.R1))[i] if np.ndim(spec.outer.R1) == 2 else spec.outer.R1[i])
            new = w * float(np.exp(v)) if w > 0 else max(0.0, 1e-3 * float(np.expm1(v)))
            if R1.ndim == 2:
                R1[i, i] = new
            else:
                R1[i] = new
            outer = dataclasses.replace(outer, R1=R1)
            values[name] = new
        elif name == "outer.period":  # a whole number of inner periods, 1 to 4
            k = int(np.clip(np.rint(v), 1, 4))
            outer = dataclasses.replace(outer, period=float(k * spec.inner.period))
            values[name] = outer.period
        elif name == "R2":
            outer = dataclasses.replace(outer, R2=float(spec.outer.R2 * np.exp(v)))
            values[name] = outer.R2
        elif name == "inner.A":
            A = tuple(float(a * np.exp(v)) for a in spec.inner.A)
            inner = dataclasses.replace(inner, A=A)
            values[name] = list(A)
        elif name == "inner.B":
            b1 = spec.inner.B[0] + spec.inner.B[1]
            b0 = float(spec.inner.B[0] * v)
            inner = dataclasses.replace(inner, B=(b0, b1 - b0))
            values[name] = list(inner.B)
        else:
            kappa = float(np.clip(v, 0.0, 1.5))
            inner = dataclasses.replace(inner, coupling_gain=kappa)
            values[name] = kappa
    return dataclasses.replace(spec, inner=inner, outer=outer), values


def _achievement(spec, goals, observer=None) -> tuple[dict, dict]:
    """(goal → value reached, goal → achievement) of the design ``spec`` (its loop on the nominal arm, with
    the Kalman filter ``observer`` of its sensors, if any: the tunables do not move it; with a scenario's
    goals, that scenario simulated on the compiled engine with the design of these values)."""
    from types import SimpleNamespace

    from workbench.analysis.margins import stability_margins
    from workbench.analysis.period_map import sampled_loop
    from workbench.control.arm_controller import inner_loop, outer_controller
    from workbench.plants.beam import beam_model
    from workbench.synthesis.lqr import outer_lqr
    from workbench.synthesis.pipeline import _sampled_outer

    g, phi, rho_max = goals["gain_margin"], goals["phase_margin"], goals["max_spectral_radius"]
    plant = beam_model(spec.arm)
    outer = outer_lqr(plant, spec.outer.R1, spec.outer.R2, file=spec.path)
    if OUTER_METHODS[spec.outer.method].on_the_loop:
        outer = _sampled_outer(spec, plant, outer)
    # the controllers a design of these values runs (only the tip loop's gain is needed of the design)
    ol = outer_controller(SimpleNamespace(spec=spec, pd=None, outer=outer))
    L = sampled_loop(spec, inner_loop(spec), ol, observer=observer)
    reached = {"spectral_radius": L.spectral_radius}
    ach = {"spectral_radius": (1 - L.spectral_radius) / (1 - rho_max)}
    for at in ("reference", "current"):
        gm, gml, pm = stability_margins(L, at)
        reached |= {f"{at}.gain_margin": gm, f"{at}.gain_margin_low": gml, f"{at}.phase_margin": pm}
        ach |= {
            f"{at}.gain_margin": gm / g,
            f"{at}.gain_margin_low": 1 / (g * gml) if gml > 0 else np.inf,
            f"{at}.phase_margin": pm / phi,
        }
    if goals.get("min_damping"):  # every pole's ζ (s = ln z / T_o; the pure delays at z = 0 have none)
        s = L.equivalent_s_poles
        zeta = float(np.min(-s.real / np.maximum(np.abs(s), 1e-300))) if s.size else 1.0
        reached["min_damping"] = zeta
        ach["min_damping"] = zeta / goals["min_damping"]
    if goals.get("max_time_constant"):
        tau = L.slowest_time_constant
        reached["max_time_constant"] = tau
        ach["max_time_constant"] = goals["max_time_constant"] / tau if tau > 0 else np.inf
    if goals.get("scenario") and min(ach.values()) > 0 and L.stable:  # the simulated goals, on a loop that is stable
        from workbench.sim.scenario import run_scenario
        from workbench.synthesis.pipeline import design_flexible_arm

        res = design_flexible_arm(spec, optimise=False)
        sc = next(x for x in spec.scenarios if x.name == goals["scenario"])
        f = run_scenario(res, sc, trace=False).figures
        peak, resid = float(f["peak_current"][0]), float(f["residual_tip_error"][0])
        if goals.get("max_peak_current"):
            reached["peak_current"] = peak
            ach["peak_current"] = goals["max_peak_current"] / peak if peak > 0 else np.inf
        if goals.get("max_residual"):
            reached["residual"] = resid
            ach["residual"] = (
                goals["max_residual"] / resid if np.isfinite(resid) and resid > 0 else (np.inf if resid == 0 else 0.0)
            )
    elif goals.get("scenario"):
        for k in ("peak_current", "residual"):
            if goals.get("max_peak_current" if k == "peak_current" else "max_residual"):
                reached[k], ach[k] = float("nan"), 0.0  # an unstable loop: its scenario is not simulated, the goal not met
    return reached, ach


def tune(spec, progress=None) -> tuple[object, TuneResult]:
    """Meet ``spec.tune``'s goals by its tunables (module doc). Returns (the tuned spec, the result).

    Raises
    ------
    SolverError
        When no point reaches every goal: the binding goal and the best value reached (exit 4).
    """
    from scipy import optimize

    ts = spec.tune
    tunables = tuple(ts.tunables)
    goals = _goals(spec)
    start = {"R2": 0.0, "inner.A": 0.0, "inner.B": 1.0, "inner.coupling_gain": spec.inner.coupling_gain,
             "outer.period": round(spec.outer.period / spec.inner.period)}  # fmt: skip
    x0 = np.array([0.0 if t.startswith("R1.") else start[t] for t in tunables])
    from workbench.synthesis.observer import arm_observer

    observer = arm_observer(spec)  # the arm's model and its sensors: no tunable moves it, designed once
    count = [0]
    cache: dict = {}
    found: list = []

    def least(x) -> float:
        key = tuple(np.round(x, 12))
        if key not in cache:
            count[0] += 1
            try:
                s, _ = _apply(spec, tunables, x)
                cache[key] = min(_achievement(s, goals, observer)[1].values())
            except (DesignError, SolverError):
                cache[key] = -2.0  # no stabilising Λ, or a design the rules refuse: as bad as it gets
            if cache[key] >= SPARE:  # every goal met with room to spare: the goals are constraints, not a cost
                found.append(np.array(x, dtype=float))
                raise _Met
        return cache[key]

    try:
        grid = [np.array(p) for p in itertools.product(*(_GRID.get(t, (-1.5, 0.0, 1.5)) for t in tunables))]
        starts = sorted([x0, *grid], key=lambda x: -least(x))
        if progress:
            progress("tuning: the grid", 0.3)
        best = starts[0]
        for i, s0 in enumerate(starts[:2]):
            step = np.array([0.3 if t in ("R2", "inner.A") or t.startswith("R1.") else (1.0 if t == "outer.period" else 0.15)
                             for t in tunables])  # fmt: skip
            simplex = np.vstack([s0, s0 + np.diag(step)])
            r = optimize.minimize(
                lambda x: -least(x), s0, method="Nelder-Mead",
                options={"initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-5, "maxfev": 60 * len(tunables)},
            )  # fmt: skip
            if least(r.x) > least(best):
                best = r.x
            if progress:
                progress("tuning: Nelder–Mead", 0.3 + 0.35 * (i + 1))
    except _Met:
        best = found[0]
    tuned, values = _apply(spec, tunables, best)
    reached, ach = _achievement(tuned, goals, observer)
    binding = min(ach, key=ach.get)
    start = _apply(spec, tunables, x0)[1]
    res = TuneResult(values, start, reached, ach, binding, bool(ach[binding] >= 1.0), count[0])
    if not res.met:
        unit = {"peak_current": " A", "residual": " rad", "max_time_constant": " s"}.get(
            binding, "°" if binding.endswith("phase_margin") else ""
        )
        raise SolverError(
            f"the tuning goals cannot all be met by {', '.join(tunables)}: {binding} reaches {reached[binding]:.4g}{unit} at best "
            f"(its goal: {_goal_text(binding, goals)}), after {count[0]} loops",
            key="tune",
            file=spec.path,
        )
    return tuned, res


def _goals(spec) -> dict:
    """The ``[tune]`` goals by name (a zero: no such goal; a scenario without max_peak_current bounds its
    peak current by the amplifier's limit)."""
    ts = spec.tune
    goals = {
        "gain_margin": ts.gain_margin, "phase_margin": ts.phase_margin, "max_spectral_radius": ts.max_spectral_radius,
        "min_damping": ts.min_damping, "max_time_constant": ts.max_time_constant, "scenario": ts.scenario,
        "max_peak_current": ts.max_peak_current, "max_residual": ts.max_residual,
    }  # fmt: skip
    if ts.scenario and not ts.max_peak_current:
        goals["max_peak_current"] = float(spec.motor.current_limit)
    return goals


def _goal_text(name: str, goals) -> str:
    g, phi, rho = goals["gain_margin"], goals["phase_margin"], goals["max_spectral_radius"]
    if name == "min_damping":
        return f"ζ ≥ {goals['min_damping']:g}"
    if name == "max_time_constant":
        return f"≤ {goals['max_time_constant']:g} s"
    if name == "peak_current":
        return f"≤ {goals['max_peak_current']:g} A on scenario {goals['scenario']}"
    if name == "residual":
        return f"≤ {goals['max_residual']:g} rad on scenario {goals['scenario']}"
    if name.endswith("gain_margin_low"):
        return f"≤ ×{1 / g:.3g}"
    if name.endswith("gain_margin"):
        return f"≥ ×{g:g}"
    if name.endswith("phase_margin"):
        return f"≥ {phi:g}°"
    return f"≤ {rho:g}"
