"""The HTML page of a flexible arm's design (Feliu et al. 1989): checks first, model, paper vs
computed, the whole sampled loop, scenarios, figures (poles and zeros, Bode, the loop, the inner loop,
the feedforward, every scenario's traces), the identification experiments."""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np

from workbench.control.inner import inner_label
from workbench.control.registries import CONTROLLERS
from workbench.quantities import gain_margins
from workbench.report.page_parts import esc, export_section, figure, html_table, num, page_head, paper_section, thin, trace
from workbench.spec.units import declared_units

__all__ = ["design_page"]


def _pz_figure(c) -> str:
    ol, cl, z = c.open_loop_poles, c.closed_loop_poles, c.tip_zeros
    tr = [
        {
            "type": "scatter",
            "mode": "markers",
            "x": ol.real,
            "y": ol.imag,
            "name": "open-loop poles (14)",
            "marker": {"symbol": "x", "size": 10},
        },
        {
            "type": "scatter",
            "mode": "markers",
            "x": cl.real,
            "y": cl.imag,
            "name": "LQR closed-loop poles (34)",
            "marker": {"symbol": "x", "size": 10},
        },
    ]
    if z.size:
        tr.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": z.real,
                "y": z.imag,
                "name": "tip zeros of g_n (NMP: Re > 0)",
                "marker": {"symbol": "circle-open", "size": 12},
            }
        )
    return figure("pz", "Pole-zero map: open and closed loop", tr, "Re s (1/s)", "Im s (rad/s)")


def _bode_figure(c) -> str:
    w, gn, L, F = c.w, c.tip_response, c.loop_response, c.filter_response
    mag = lambda h: 20 * np.log10(np.maximum(np.abs(h), 1e-300))  # noqa: E731
    tr = [
        trace(w, mag(gn), "|g_n(jω)| (6)"),
        trace(w, mag(L), "|Λ(jωI − A)⁻¹B| (loop at θ_m)"),
        trace(w, mag(F), "|g_n·ĝ_n| (12)"),
    ]
    out = figure(
        "bode-mag", "Bode magnitude: g_n(s), the LQR loop, the feedforward filter", tr, "ω (rad/s)", "magnitude (dB)", log_x=True
    )
    ph = lambda h: np.degrees(np.unwrap(np.angle(h)))  # noqa: E731
    tr = [trace(w, ph(gn), "∠g_n(jω)"), trace(w, ph(L), "∠loop"), trace(w, ph(F), "∠g_n·ĝ_n")]
    return out + figure(
        "bode-phase", "Bode phase: g_n(s), the LQR loop, the feedforward filter", tr, "ω (rad/s)", "phase (deg)", log_x=True
    )


def _loop_figures(c, mass_unit: str = "the file's mass unit") -> str:
    """The whole sampled loop: |L|, |S|, |T| at each break point; each retune reading over the payload range."""
    a = getattr(c, "loop", None)
    if a is None:
        return ""
    db = lambda h: 20 * np.log10(np.maximum(np.abs(h), 1e-300))  # noqa: E731
    tr = []
    names = {"reference": "at θ_mr (SISO, T_o)", "current": "at the current (lifted, σ_max)"}
    for at, m in a.margins.items():
        tr.append(trace(m.w, db(m.L), f"|L| {names[at]}"))
        tr.append(trace(m.w, db(m.S), f"|S| {names[at]}"))
        tr.append(trace(m.w, db(m.T), f"|T| {names[at]}"))
    out = figure(
        "loop-sens",
        "The whole sampled loop broken at θ_mr and at the current: |L|, |S|, |T|",
        tr,
        "ω (rad/s)",
        "magnitude (dB)",
        log_x=True,
    )
    m = a.margins.get("reference")
    if m is not None and np.iscomplexobj(m.L):
        out += figure(
            "loop-phase", "Phase of L broken at θ_mr (−180° is the critical line)",
            [trace(m.w, np.degrees(np.unwrap(np.angle(m.L))), "∠L at θ_mr")], "ω (rad/s)", "phase (deg)", log_x=True,
        )  # fmt: skip
    z = a.loop.poles
    th = np.linspace(0, 2 * np.pi, 361)
    tr = [
        trace(np.cos(th), np.sin(th), "|z| = 1", line={"dash": "dot", "width": 1}),
        {
            "type": "scatter",
            "mode": "markers",
            "x": z.real,
            "y": z.imag,
            "name": f"poles of the period map ({a.loop.period * 1e3:g} ms)",
            "marker": {"symbol": "x", "size": 10},
        },
    ]
    sv = getattr(c, "retune", None)
    if sv is not None:
        for k, P in sv.poles.items():
            tr.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "x": P.real.ravel(),
                    "y": P.imag.ravel(),
                    "name": f"{k}: over the payload range",
                    "marker": {"size": 4},
                }
            )
    out += figure(
        "loop-z",
        "Whole sampled loop: z-plane poles (and their migration over the payload range per retune)",
        tr,
        "Re z (dimensionless)",
        "Im z (dimensionless)",
        extra={"yaxis": {"scaleanchor": "x"}},
    )
    if sv is not None:
        tr = [trace(sv.payloads, r, k) for k, r in sv.radius.items()]
        tr.append(trace(sv.payloads[[0, -1]], [1.0, 1.0], "|z| = 1 (stability limit)", line={"dash": "dot"}))
        out += figure(
            "loop-retune",
            "|z|max of the whole sampled loop against the true payload, per retune reading",
            tr,
            f"payload ({mass_unit})",
            "|z|max (dimensionless)",
        )
    return out


def _loop_rows(d: dict) -> list[tuple[str, str, str]]:
    loop = d.get("loop")
    if loop is None:
        return []
    rows = [
        (
            "whole sampled loop: |z|max, slowest τ",
            f"{num(loop['spectral_radius'])} ({'stable' if loop['stable'] else 'UNSTABLE'}), {num(loop['slowest_time_constant'])} s",
            "period map",
        ),
        (
            "bandwidths: inner (−3 dB), tip loop, ratio",
            f"{num(loop['inner_bandwidth'])} rad/s, {num(loop['outer_bandwidth'])} rad/s, {num(loop['bandwidth_ratio'])}",
            "",
        ),
    ]
    for at, m in loop["margins"].items():
        rows.append(
            (
                f"margins broken at {'θ_mr' if at == 'reference' else 'the current'}",
                f"{gain_margins(m, lambda x, _d: num(x))}, phase {num(m['phase_margin'])}°, "
                f"delay {m['delay_margin']} sample(s){'' if m.get('delay_margin_s') is None else ', ' + num(m['delay_margin_s']) + ' s'}, "
                f"peak |S| {num(m['peak_sensitivity'])}, |T| {num(m['peak_complementary'])}",
                "",
            )
        )
    ad = d.get("adaptation", {})
    for k, m in ad.get("loop", {}).get("methods", {}).items():
        bad = "; ".join(f"{num(a)}–{num(b)}" for a, b in m["unstable_payloads"])
        rows.append(
            (
                f"retune '{esc(k)}' over the payload range",
                f"|z|max {num(m['max_spectral_radius'])}" + (f": unstable at payloads {bad}" if bad else ": stable throughout"),
                "Sec. 5.2.2",
            )
        )
    obs = d.get("observer")
    if obs is not None:
        slow = obs["equivalent_s_poles"][0]
        rows.append(
            (
                f"Kalman filter on {esc(', '.join(obs['sensors']))}: |z|max, slowest pole",
                f"{num(obs['spectral_radius'])} at the inner period, s = {num(slow[0])} ± {num(abs(slow[1]))}j",
                "[sensors] measured",
            )
        )
    return rows


def _inner_figure(r) -> str:
    if r is None:
        return ""
    tr = [trace(r.t, r.theta[k], f"θ_m, {lab}") for k, lab in enumerate(r.labels)]
    tr.append(trace([0, r.t[-1]], [r.step] * 2, "θ_mr (step)", line={"dash": "dot"}))
    out = figure("inner-step", "Inner loop: motor step response (Fig. 3, Sec. 6.1.1)", tr, "t (s)", "θ_m (rad)")
    tr = [
        {
            "type": "scatter",
            "mode": "lines",
            "line": {"shape": "hv"},
            "x": r.t_samples,
            "y": r.current[k],
            "name": f"i, {lab}",
        }
        for k, lab in enumerate(r.labels)
    ]
    tr += _limit_lines([0, r.t[-1]], r.current_limit)
    return out + figure("inner-current", "Inner loop: motor current against the amplifier limit", tr, "t (s)", "i (A)")


#: The amplifier's limit drawn the same way on every page.
LIMIT_LINE = {"dash": "dash", "color": "#7b1fa2", "width": 1}


def _limit_lines(x, limit: float) -> list[dict]:
    """±limit: one colour and one legend entry for both lines."""
    return [
        trace(x, [limit] * 2, f"±{limit:g} A current limit", line=LIMIT_LINE, legendgroup="limit"),
        trace(x, [-limit] * 2, f"±{limit:g} A current limit", line=LIMIT_LINE, legendgroup="limit", showlegend=False),
    ]


def _feedforward_figures(f) -> str:
    if f is None:
        return ""
    out = figure(
        "fig15",
        "Reference θ_nr = g_n·ĝ_n·P_p against P_p (the paper's Fig. 15/16; captions swapped in the text)",
        [trace(f.t, f.profile, "P_p"), trace(f.t, f.tip_reference, "θ_nr (12)")],
        "t (s)",
        "angle (rad)",
    )
    return out + figure(
        "fig16",
        "The two feedforward components (21), (32), (33)",
        [trace(f.t, f.prime, "θ̂'_mr"), trace(f.t, f.second, "θ̂''_mr (per unit tip mass)")],
        "t (s)",
        "rad (θ̂''_mr: rad per mass unit)",
    )


def _scenario_figures(runs, d: dict) -> str:
    out = []
    for k, run in enumerate(runs):
        tr_ = run.trace
        t, tip, ref = thin(tr_["t"], tr_["tip"][0], tr_["tip_ref"])
        _, mot, mref, cur, est = thin(tr_["t"], tr_["motor"][0], tr_["motor_ref"][0], tr_["current"][0], tr_["estimate"][0])
        sd = d["scenarios"][k]
        shapes = [
            {
                "type": "line",
                "x0": p["start"],
                "x1": p["start"],
                "yref": "paper",
                "y0": 0,
                "y1": 1,
                "line": {"dash": "dot", "width": 1},
            }
            for p in sd["phases"][1:]
        ]
        # the four-phase experiment's phases: numbered where they start (a phase may last 0.15 s of a 4 s plot:
        # its name would run into the next one's), named in full in the title
        notes = [
            {"x": p["start"], "y": 1, "yref": "paper", "text": esc(p["name"].split(":")[0]), "hovertext": esc(p["name"]),
             "showarrow": False, "xanchor": "left", "yanchor": "bottom", "font": {"size": 10}}
            for p in sd["phases"]
        ] if len(sd["phases"]) > 1 else []  # fmt: skip
        title = f"Scenario {run.name}: tip against its reference (payload {sd['payload']:g}, {sd['controller']})"
        named = {}
        if notes:  # the phases' names under the title (plotly's markup; each name escaped)
            sub = "; ".join(esc(p["name"]) for p in sd["phases"])
            named = {"title": {"text": f"{esc(title)}<br><sub>{sub}</sub>"}, "margin": {"l": 70, "r": 40, "t": 80, "b": 55}}
        out.append(
            figure(
                f"s{k}-tip",
                title,
                [trace(t, ref, "tip reference"), trace(t, tip, "θ_n (tip)")],
                "t (s)",
                "tip angle (rad)",
                extra={"shapes": shapes, "annotations": notes, **named},
            )
        )
        out.append(
            figure(
                f"s{k}-motor",
                f"Scenario {run.name}: motor reference θ_mr and motor angle θ_m (Fig. 18)",
                [trace(t, mref, "θ_mr"), trace(t, mot, "θ_m")],
                "t (s)",
                "motor angle (rad)",
                extra={"shapes": shapes},
            )
        )
        if CONTROLLERS[sd["controller"]].adaptive:  # a nominal controller uses no estimate (the table shows "—")
            out.append(
                figure(
                    f"s{k}-est",
                    f"Scenario {run.name}: payload estimate over time (Sec. 5.1)",
                    [trace(t, est, "estimate"), trace([t[0], t[-1]], [sd["payload"]] * 2, "true payload", line={"dash": "dash"})],
                    "t (s)",
                    f"tip mass ({declared_units(d['design'].get('units')).mass_label()})",
                    extra={"yaxis": {"range": [0, 2.5 * sd["payload"]]}},
                )
            )
        out.append(
            figure(
                f"s{k}-cur",
                f"Scenario {run.name}: motor current",
                [trace(t, cur, "i (commanded, after the limit)"), *_limit_lines([t[0], t[-1]], _current_limit(d))],
                "t (s)",
                "current (A)",
            )
        )
    return "".join(out)


def _current_limit(d: dict) -> float:
    return float(d.get("inner", {}).get("current_limit") or 0.0)


def design_page(
    vr, d: dict, version: str, when: datetime | None = None, asset_prefix: str = "../", sweep_files: tuple[str, ...] = ()
) -> str:
    """The page of one design (``d``: its verify JSON): header, checks (failures first), tables, figures."""
    c = vr.curves
    when = when or datetime.now(UTC)
    p = d["plant"]
    mrow = [
        ("natural frequencies (rad/s)", num(p["natural_frequencies"]), "(1), (6)"),
        ("tip zeros", num(p["tip_zeros"]), "(6)"),
        ("minimum phase", num(p["minimum_phase"]), "Sec. 4"),
        ("Λ", num(d["outer"]["gain"]), "(13), (34)"),
        ("LQR closed-loop poles", num(d["outer"]["closed_loop_poles"]), "(34)"),
        ("NMP zeros b_j", num(d["feedforward"]["nmp_zeros"]), "(11)"),
        ("α0, α1, α2", num(d["feedforward"]["alpha"]), "(11), (12)"),
        ("cost J of the optimum", num(d["feedforward"]["cost"]), "(10)"),
    ]
    if "inner" in d:
        i = d["inner"]
        mrow.append(
            (
                f"inner loop: settling, overshoot, peak i ({esc(inner_label(i))})",
                f"{num(i['settling_time'])} s, {100 * i['overshoot']:.2f} %, {num(i['peak_current'])} A",
                "Sec. 6.1.1",
            )
        )
        if "optimised" in i:
            o = i["optimised"]
            mrow.append(
                (
                    "inner loop: optimised A, B",
                    f"A = {num(o['A'])}, B = {num(o['B'])}: {num(o['settling_time'])} s",
                    "Sec. 6.1.1",
                )
            )
            mrow.append(("inner loop: floor (any current sequence)", f"{num(i['floor_settling_time'])} s", "LP"))
        if "at_paper_ratio" in i and i["at_paper_ratio"]["optimised"] is not None:
            r = i["at_paper_ratio"]
            mrow.append(
                (
                    f"inner loop at the paper's ratio ({num(r['current_per_rad'])} A/rad: ±{num(r['current_limit'])} A)",
                    f"optimised A = {num(r['optimised']['A'])}, B = {num(r['optimised']['B'])}: "
                    f"{num(r['optimised']['settling_time'])} s; floor {num(r['floor_settling_time'])} s",
                    "Sec. 6.1.1",
                )
            )
    if "pd" in d["outer"]:
        pd = d["outer"]["pd"]
        mrow.append(
            (
                "G_c(z)",
                f"{pd['gain']:.6g}·(1 − {pd['zero']:.5g} z⁻¹)/(1 − {pd['pole']:.5g} z⁻¹); {esc(pd['description'])}",
                "(27)",
            )
        )
    mrow += _loop_rows(d)
    srow = [
        (
            esc(s["name"]),
            num(s["payload"]),
            esc(s["controller"]),
            num(s["estimated_payload"]),
            num(s["stable"]),
            num(s.get("loop", {}).get("spectral_radius")),
            num(s["max_tip_error"]),
            num(s["final_tip_error"]),
            num(s["residual_tip_error"]),
            num(s["residual_motor_pp"]),
            "yes" if s["limit_cycle"] else "no",
            num(s["peak_current"]),
            num(s["saturation_time"]),
        )
        for s in d["scenarios"]
    ]
    figs = (
        _pz_figure(c)
        + _bode_figure(c)
        + _loop_figures(c, declared_units(d["design"].get("units")).mass_label())
        + _inner_figure(c.inner)
        + _feedforward_figures(c.feedforward)
        + _scenario_figures(vr.runs, d)
    )
    links = "".join(f'<li><a href="{esc(f)}">{esc(f)}</a></li>' for f in sweep_files)
    sweeps = f"<h2>Sweeps</h2><ul>{links}</ul>" if links else ""
    idents = _identification_section(vr.excitations, d)
    return f"""{page_head(d, version, when, asset_prefix)}
<h2>Model and design</h2>
{html_table(["quantity", "value", "eq."], [(a, b, esc(c)) for a, b, c in mrow])}
{paper_section(d)}
<h2>Scenarios</h2>
{html_table(["scenario", "payload", "controller", "estimate", "stable", "|z|max of the loop it ran", "max tip error (rad)", "final tip error (rad)", "tip error, last window (rad)", "θ_m peak-to-peak, last window (rad)", "limit cycle", "peak i commanded (A)", "time saturated (s)"], srow) if srow else "<p>No scenarios declared.</p>"}
<p class="note">Residual oscillation (docs/explanation/decisions.md, "Residual oscillation"): the window is each scenario's <code>residual_window</code>
(default the last 0.5 s); "limit cycle" means the last window swings at least 80 % of the one before. A limit cycle with a
stable |z|max is not linear: with Coulomb friction the compensation's CF·sgn ω̂_m term (4) acts as a relay through the
computation delay, and the motor hunts (without friction it is gone); a slowly shrinking swing with |z|max near 1 is the
lightly damped sampled mode (its time constant: −T_o/ln|z|max).</p>
<h2>Figures</h2>
{figs}
{idents}
{export_section(d)}
{sweeps}
</body></html>
"""


def _identification_section(runs, d: dict) -> str:
    """The identification experiments: what drove the arm, and its record (the CSV identify reads)."""
    if not runs:
        return ""
    by = {x["name"]: x for x in d.get("identification", [])}
    rows = [
        (
            esc(r.name), esc(r.plan.signal), f"{r.plan.amplitude:.4g}", f"{r.plan.band[0]:.3g}–{r.plan.band[1]:.3g}",
            f"{r.plan.duration:.4g}", esc(", ".join(r.plan.derived) or "none"), num(by[r.name]["peak_current"]),
            num(by[r.name]["saturation_time"]), f'<a href="scenario-{esc(r.name)}.csv">scenario-{esc(r.name)}.csv</a>',
        )
        for r in runs
    ]  # fmt: skip
    figs = []
    for r in runs:
        tr = r.trace
        t, ref, th, i = thin(tr["t"], tr["motor_ref"], tr["motor"], tr["current"], n=4000)
        figs.append(
            figure(f"ident-{r.name}", f"identification {r.name}: θ_mr (the excitation) and θ_m", [trace(t, ref, "θ_mr"), trace(t, th, "θ_m")],
                 "time (s)", "angle (rad)")
        )  # fmt: skip
        figs.append(
            figure(
                f"ident-{r.name}-current",
                f"identification {r.name}: the current delivered",
                [trace(t, i, "i")],
                "time (s)",
                "current (A)",
            )
        )
    heads = ["experiment", "signal", "amplitude (rad)", "band (Hz)", "duration (s)", "from the design", "peak i commanded (A)",
             "time saturated (s)", "record"]  # fmt: skip
    return (
        "<h2>Identification experiments</h2>"
        + html_table(heads, rows)
        + '<p class="note">The inner loop closed, the outer loop open; the record is what <code>workbench identify</code> reads '
        '(docs/how-to/identification.md, "Identification").</p>' + "".join(figs)
    )
