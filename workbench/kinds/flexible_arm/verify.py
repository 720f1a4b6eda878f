"""Verify a flexible arm (Feliu et al. 1989): the design, every scenario closed in simulation, the whole
sampled loop at each scenario's payload, the identification experiments, the default checks, the
checks."""

from __future__ import annotations

import numpy as np

from workbench.checks import default_checks, limit_cycle_bound, validate_quantities
from workbench.control.registries import CONTROLLERS
from workbench.control.retune import RETUNE_METHODS, pole_map
from workbench.figures import ARM_RUN_FIGURES
from workbench.quantities import clean
from workbench.sim.closed_loop import engine_name, engine_ready, warm
from workbench.sim.scenario import ScenarioRun, run_scenario
from workbench.spec.schema import DesignSpec
from workbench.stages.design import design
from workbench.stages.verify import VerifyResult, verify_result

__all__ = ["verify_flexible_arm", "retune_warnings"]


def _scenario_loop(res, sc, run: ScenarioRun) -> dict:
    """The whole sampled loop the scenario ran after its estimate: the true payload and EI,
    the controller's tuned Λ (and m̂ of the gain block): Coulomb friction out, the limit inactive."""
    from workbench.analysis.period_map import sampled_loop

    gain, m_hat = run.tuned
    c = run.controller
    L = sampled_loop(
        res.spec, c.inner, c.outer, tip_mass=sc.payload, stiffness_scale=sc.stiffness_scale, gain=gain[0], assumed_mass=m_hat[0],
        observer=c.observer,
    )  # fmt: skip
    return {
        "spectral_radius": L.spectral_radius,
        "stable": L.stable,
        "slowest_time_constant": L.slowest_time_constant,
        "period": L.period,
        "poles": L.poles,
        "gain": gain[0],
        "assumed_mass": m_hat[0],
    }


#: An identification record whose motor loop alone grows by more than this over the run is warned of.
OPEN_LOOP_GROWTH = 2.0


def _open_loop_warnings(spec, res) -> list[str]:
    """The identification experiments run the motor loop with the tip loop open: when that loop is
    unstable (the compensation (4) one computation delay late pumps a beam mode) and grows more
    than :data:`OPEN_LOOP_GROWTH`-fold over a record, the record is of a growing oscillation."""
    if not spec.excitations or res.loop is None:
        return []
    import numpy as np

    from workbench.analysis.loop import describe_mode
    from workbench.analysis.period_map import sampled_loop
    from workbench.control.arm_controller import inner_loop, outer_controller
    from workbench.control.outer import OuterLQR

    ol = outer_controller(res)  # its period and delay; the tip loop open (a minimum-phase loop's G_c too)
    open_tip = OuterLQR(period=ol.period, delay=ol.delay, gain=(0.0,) * (2 * spec.arm.n), tip_mass=ol.tip_mass)
    L = sampled_loop(spec, inner_loop(spec), open_tip)
    if L.stable:
        return []
    out = []
    for sc in spec.excitations:
        growth = float(np.exp(np.log(L.spectral_radius) * sc.duration / L.period))
        if growth > OPEN_LOOP_GROWTH:
            out.append(
                f"identification {sc.name}: the motor loop alone (the tip loop open) is unstable, |z|max "
                f"{L.spectral_radius:.6g}, ×{growth:.3g} over the record: "
                + describe_mode(L.unstable_mode())
                + " (a smaller inner.coupling_gain damps it)"
            )
    return out


def _scenario_dict(sc, run: ScenarioRun, loop: dict | None = None) -> dict:
    f = {k: v[0] for k, v in run.figures.items()}
    return clean(
        {
            "name": sc.name,
            "payload": sc.payload,
            "controller": sc.controller,
            "experiment": sc.experiment,
            "estimator": sc.estimator if CONTROLLERS[sc.controller].adaptive else None,
            "retune": sc.retune if CONTROLLERS[sc.controller].adaptive else None,
            "residual_window": sc.residual_window,
            # the run's figures, as workbench.figures declares them (flags as booleans)
            **{x.name: (bool(f[x.name]) if x.flag else f[x.name]) for x in ARM_RUN_FIGURES if x.name in f},
            "phases": [{"name": nm, "start": t0} for nm, t0 in run.phases],
            # run-time moves: each as commanded (the figures of settling, overshoot and rise are the last one's)
            **({"moves": [{"start": t, "goal": g, "move_time": T} for t, g, T in sc.moves]} if sc.moves else {}),
            **({"loop": loop} if loop is not None else {}),
        }
    )


def _excitation_dict(sc, ex) -> dict:
    p = ex.plan
    return clean(
        {
            "name": sc.name,
            "experiment": "identification",
            "signal": p.signal,
            "amplitude": p.amplitude,
            "band": list(p.band),
            "duration": p.duration,
            "derived": list(p.derived),
            "modes": {"clamped": list(p.clamped), "free": list(p.free)},
            "payload": sc.payload,
            "coulomb": sc.coulomb,
            "stiffness_scale": sc.stiffness_scale,
            "noise": sc.noise,
            "strain_noise": sc.strain_noise,
            "csv": f"scenario-{sc.name}.csv",
            **ex.figures,
        }
    )


def retune_warnings(spec: DesignSpec, res) -> list[str]:
    """A scenario retuned by pole placement on a sampled design: the retune re-places the poles of (14)
    with Λ, which are not the loop's when Λ was designed on the whole sampled loop."""
    if res.outer.sampled is None:
        return []
    return [
        f"scenario {sc.name}: retune '{sc.retune}' re-places the poles of (14) with Λ, but Λ was designed on the whole "
        'sampled loop (outer.method = "sampled"), whose poles those are not'
        for sc in spec.scenarios
        if RETUNE_METHODS[sc.retune].places_poles
    ]


#: The progress stage while the first scenario compiles the engine (an empty cache: a fresh install), by engine.
COMPILING = {
    "lanes": "compiling the engine (C, once per cache: about 6 s)",
    "numba": "compiling the engine (numba, once per cache: 20-40 s)",
}


def verify_flexible_arm(spec: DesignSpec, *, progress=None, optimise: bool | None = None) -> VerifyResult:
    """A flexible arm (Feliu et al. 1989): design, every scenario on the compiled engine, the
    pole map over ``[adaptation] payload_range``, every check.

    The inner-loop optimisation runs when the file asks for it (``[inner]
    optimise = true``), as with ``design``; the loops simulated use the file's
    A(z), B(z).
    """
    res = design(spec, optimise=optimise, progress=progress)
    adaptation = {}
    survey = None
    if spec.payload_range is not None:
        lo, hi = spec.payload_range
        payloads = np.linspace(lo, hi, 27)
        pm = pole_map(spec.arm, res.outer.gain, res.outer.closed_loop_poles, payloads)
        d = pm.to_dict()
        if res.loop is not None:  # the whole sampled loop of each reading: unstable is an infinite deviation
            from workbench.analysis.loop import retune_survey

            survey = retune_survey(res, payloads)
            d["max_deviation"] = {
                k: (float("inf") if np.any(survey.radius[k] >= 1) else v) for k, v in d["max_deviation"].items()
            }
            d["loop"] = survey.to_dict()
        adaptation = {"adaptation": clean({"payload_range": [lo, hi], **d})}
    validate_quantities(spec.checks, {**res.quantities, **adaptation}, spec.path)
    runs = []
    scen = []
    compiling = bool(spec.scenarios) and progress is not None and not engine_ready()
    stage = COMPILING[engine_name()]
    if compiling:  # said before the first scenario sits at 0 % for the compile
        progress(stage, 0.0)
        if engine_name() == "lanes":  # built now, so that a build that fails is said: numba's loop runs instead
            warm()
            if engine_name() != "lanes":
                progress(stage, 1.0)
                stage = COMPILING["numba"]
                compiling = not engine_ready()
                if compiling:
                    progress(stage, 0.0)
    for i, sc in enumerate(spec.scenarios):

        def prog(frac, i=i, name=sc.name):
            if progress:
                progress(f"scenario {name}", frac)

        prog(0.0)  # before the engine starts (its first run in a process loads or compiles it)
        run = run_scenario(res, sc, progress=prog)
        if compiling and i == 0:
            progress(stage, 1.0)
        if progress:
            progress(f"scenario {sc.name}", 1.0)
        runs.append(run)
        scen.append(_scenario_dict(sc, run, _scenario_loop(res, sc, run) if res.loop is not None else None))
    excitations, idents = [], []
    for sc in spec.excitations:
        from workbench.sim.excitation import run_excitation

        ex = run_excitation(
            res, sc, progress=(lambda f, name=sc.name: progress(f"identification {name}", f)) if progress else None
        )
        excitations.append(ex)
        idents.append(_excitation_dict(sc, ex))
    from workbench.synthesis.curves import arm_curves

    limit = spec.motor.current_limit if spec.motor is not None else None
    warns = [
        f"scenario {x['name']}: the commanded current exceeds the ±{limit:g} A limit for {x['saturation_time']:.3g} s "
        f"(peak {x['peak_current']:.4g} A): the loop ran saturated, not as analysed"
        for x in scen
        if x.get("saturation_time")
    ]
    warns += retune_warnings(spec, res)
    warns += [
        f"identification {x['name']}: the commanded current exceeds the ±{limit:g} A limit for {x['saturation_time']:.3g} s: "
        "the record holds saturated stretches"
        for x in idents
        if x.get("saturation_time")
    ]
    warns += _open_loop_warnings(spec, res)
    dc = spec.default_checks
    verdicts = {
        "default_checks": {
            "gain_margin": dc.gain_margin, "phase_margin": dc.phase_margin, "saturation_share": dc.saturation_share,
            "limit_cycle": limit_cycle_bound(spec), "reason": dc.reason, "off": dict(dc.off),
        }
    } if spec.inner is not None else {}  # fmt: skip
    if spec.tune is not None and spec.inner is not None and res.pd is None:
        verdicts["tune_goals"] = _tune_goals(spec, scen)
    return verify_result(
        spec, res,
        {**res.quantities, **adaptation, "scenarios": scen, **({"identification": idents} if idents else {}), **verdicts},
        runs, arm_curves(res, survey), warns, excitations, default_checks(spec),
    )  # fmt: skip


def _tune_goals(spec, scen: list[dict]) -> dict:
    """The file's ``[tune]`` goals as the design stands (verify does not tune): each goal's value reached,
    its achievement a ≥ 1 (met), and the goal that binds (the smallest a) — the scenario's figures the ones
    this verify simulated."""
    from workbench.synthesis.tuning import _achievement, _goals

    goals = _goals(spec)
    loop_goals = {**goals, "scenario": ""}  # the scenario's figures are the run's, not simulated again
    reached, ach = _achievement(spec, loop_goals)
    if goals["scenario"]:
        f = next(x for x in scen if x["name"] == goals["scenario"])
        if goals.get("max_peak_current"):
            reached["peak_current"] = f["peak_current"]
            ach["peak_current"] = goals["max_peak_current"] / f["peak_current"] if f["peak_current"] else float("inf")
        if goals.get("max_residual"):
            r = f["residual_tip_error"]
            reached["residual"] = r
            ach["residual"] = 0.0 if r is None else (goals["max_residual"] / r if r > 0 else float("inf"))
    binding = min(ach, key=ach.get)
    return clean({"achieved": reached, "achievement": ach, "binding": binding, "met": bool(ach[binding] >= 1.0)})
