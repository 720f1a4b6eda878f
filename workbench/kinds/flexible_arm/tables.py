"""A flexible arm's terminal tables: the design (plant, inner loop, outer loop, the whole sampled loop,
feedforward, observer, retuning) and its scenarios."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from workbench.report.terminal import (
    cpx_list,
    escaped,
    fmt,
    frequencies,
    grid,
    kv_table,
    mass_unit,
    paper_table,
    poles_text,
    poly,
)

__all__ = ["flexible_arm_design_tables", "flexible_arm_scenarios"]


def flexible_arm_design_tables(console: Console, d: dict) -> None:
    """A flexible arm's tables (Feliu et al. 1989): plant, outer loop, feedforward, inner loop, paper."""
    p = d["plant"]
    rows = [
        ("natural frequencies", frequencies(p["natural_frequencies"]), "(1), (6)"),
        ("tip zeros (1/s)", cpx_list(p["tip_zeros"]), "(6)"),
        ("minimum phase", fmt(p["minimum_phase"]), "Sec. 4"),
    ]
    for g in p["transfer_functions"]:
        rows.append((f"θ{g['mass']}/θm", f"({poly(g['num'])}) / ({poly(g['den'])})", "(6)"))
    console.print(kv_table("Plant: lumped-mass beam (1), (14)", rows))

    o = d["outer"]
    rows = [
        ("Λ", fmt(o["gain"], 4), "(13), (34)"),
        ("closed-loop poles (1/s)", poles_text(o["closed_loop_poles"]), "(34)"),
        ("Riccati residual", fmt(o["riccati_residual"], 3), "(13)"),
    ]
    if "sampled" in o:  # Λ designed on the whole sampled loop: what the continuous (13) would have given
        s = o["sampled"]
        rows[0] = ("Λ (on the sampled loop)", fmt(o["gain"], 4), "J on the loop")
        rows[1] = ("poles of (14) with this Λ (1/s)", poles_text(o["closed_loop_poles"]), "(14)")
        rows[2] = ("Riccati residual of (13)", fmt(o["riccati_residual"], 3), "(13)")
        rows += [
            ("Λ of (13), continuous", fmt(s["continuous_gain"], 4), "(13)"),
            ("cost on the sampled loop", f"{fmt(s['cost'], 5)} (continuous Λ: {fmt(s['cost_continuous'], 5)})", "J"),
            ("|z|max", f"{fmt(s['spectral_radius'], 6)} (continuous Λ: {fmt(s['spectral_radius_continuous'], 6)})", "ρ"),
            (
                "solve",
                f"BFGS, {s['iterations']} iterations from the {s['start']} Λ, relative gradient {fmt(s['gradient_norm'], 2)}",
                "",
            ),
        ]
    if "pd" in o:
        pd = o["pd"]
        rows.append(("G_c(z)", f"{pd['gain']:.6g}·(1 − {pd['zero']:.4g} z⁻¹)/(1 − {pd['pole']:.4g} z⁻¹)", "(27)"))
        rows.append(("  from", pd["description"], "(27)"))
    console.print(kv_table("Outer loop", rows))

    f = d["feedforward"]
    rows = [
        ("NMP zeros b_j", fmt(f["nmp_zeros"]) if f["nmp_zeros"] else "none (minimum phase)", "(11)"),
        ("α0, α1, α2", fmt(f["alpha"]), "(11), docs/papers.md"),
        ("g_n·ĝ_n", f"({poly(f['filter']['num'])}) / ({poly(f['filter']['den'])})", "(12)"),
        ("1 − g_n·ĝ_n, s⁰..s² coeff. (rel.)", fmt(f["low_order_residual"], 2), "triple zero"),
        ("cost J at the optimum (P_p = 2/s³)", fmt(f["cost"], 4), "(10)"),
    ]
    if "qp" in f:
        q = f["qp"]
        rows.append(
            ("QP feedforward (OSQP): cost Σe²·Δt", f"{q['cost']:.4g} (analytic filter sampled: {q['cost_analytic']:.4g})", "(10)")
        )
        rows.append(
            (
                "  peak |θ_m|, |θ̇_m|: QP",
                f"{q['peak_motor']:.4g} rad, {q['peak_rate']:.4g} rad/s (bounds {q['motor_max']:g}, {q['rate_max']:g})",
                "",
            )
        )
        rows.append(
            (
                "  peak |θ_m|, |θ̇_m|: analytic",
                f"{q['peak_motor_analytic']:.4g} rad, {q['peak_rate_analytic']:.4g} rad/s"
                + (" — violates the bounds" if q["analytic_violates_bounds"] else ""),
                "",
            )
        )
    console.print(kv_table("Feedforward (11)/(12)", rows))

    if "inner" in d:
        _inner_tables(console, d["inner"])
    if "observer" in d:
        observer_table(console, d["observer"])
    if "loop" in d:
        loop_tables(console, d["loop"])

    paper_table(console, d)


def observer_table(console: Console, obs: dict) -> None:
    """The Kalman filter of ``[sensors] measured``: its sensors, noises and poles."""
    noise = ", ".join(f"{s} {fmt(v, 3)}" for s, v in zip(obs["sensors"], obs["noise"], strict=True))
    rows = [
        ("measured", ", ".join(obs["sensors"]), "[sensors]"),
        ("sensor noise (std, R)", noise, ""),
        ("allowed: current, mass acceleration", f"{fmt(obs['process_noise'], 3)} A, {fmt(obs['beam_noise'], 3)} rad/s²", "Q"),
        ("|z|max at the inner period", fmt(obs["spectral_radius"], 6), ""),
        ("slowest poles, s = ln z / T_i", poles_text(obs["equivalent_s_poles"][:2]), ""),
    ]
    console.print(kv_table(f"Kalman filter: Θ, Θ̇ estimated every {fmt(obs['period'] * 1e3, 3)} ms", rows))


def loop_tables(console: Console, loop: dict) -> None:
    """The whole sampled loop (issue 17): |z|max of the period map, bandwidths, margins per break point."""
    rows = [
        ("|z|max (spectral radius)", fmt(loop["spectral_radius"], 6) + ("" if loop["stable"] else "  [red]unstable[/red]"), ""),
        ("slowest mode's time constant", f"{fmt(loop['slowest_time_constant'], 4)} s", "−T/ln|z|"),
        ("dominant poles, s = ln z / T", poles_text(loop["equivalent_s_poles"][:2]), ""),
        (
            "bandwidths: inner (−3 dB), tip loop",
            f"{frequencies([loop['inner_bandwidth']])}, {frequencies([loop['outer_bandwidth']])}: ratio {fmt(loop['bandwidth_ratio'], 3)}",
            "",
        ),
    ]
    from workbench.quantities import gain_margins

    names = {"reference": "at θ_mr", "current": "at the current"}
    for at, m in loop["margins"].items():
        unit = "outer" if at == "reference" else "inner"
        dm = f"{m['delay_margin']} {unit} sample(s)" + (f", {fmt(m['delay_margin_s'], 3)} s" if m.get("delay_margin_s") else "")
        rows.append(
            (
                f"margins {names[at]}",
                f"{gain_margins(m, fmt)}, phase {fmt(m['phase_margin'], 4)}°, "
                f"delay {dm}; peak |S| {fmt(m['peak_sensitivity'], 4)}, |T| {fmt(m['peak_complementary'], 4)}",
                "",
            )
        )
    console.print(
        kv_table(
            f"Whole sampled loop: period map over {loop['period'] * 1e3:g} ms ({loop['ratio']} inner periods; "
            "Coulomb friction out, current limit inactive)",
            rows,
        )
    )


def retune_table(console: Console, adaptation: dict) -> None:
    """Each retune reading's whole sampled loop over the payload range, and its pole deviation."""
    if "loop" not in adaptation:
        return
    lo, hi = adaptation["payload_range"]
    rows = []
    for k, m in adaptation["loop"]["methods"].items():
        bad = "; ".join(f"{fmt(a, 4)}–{fmt(b, 4)}" for a, b in m["unstable_payloads"]) or "none"
        dev = adaptation["max_deviation"].get(k)
        rows.append(
            [
                k,
                fmt(m["max_spectral_radius"], 5) if m["stable"] else f"[red]{fmt(m['max_spectral_radius'], 5)}[/red]",
                bad,
                "∞ (unstable)" if dev is None else f"{100 * dev:.3g} %",
            ]
        )
    heads = ["retune", "max |z|", "unstable payloads", "max pole deviation (14)"]
    grid(console, f"Retuning over the payload range {lo:g}–{hi:g} (sampled loop, perfect estimate)", heads, rows)


def _inner_tables(console: Console, inner: dict) -> None:
    title = (
        f"Inner motor loop (Fig. 3): step {inner['step']:g} rad, T = {inner['period'] * 1e3:g} ms, "
        f"delay {inner['delay']}, limit {inner['current_limit']:g} A, {100 * inner['settle_band']:g} % band"
    )
    t = Table(title=title, title_justify="left", header_style="bold")
    for c in ("controller / case", "settling (s)", "overshoot", "peak i (A)", "limit hit"):
        t.add_column(c)

    def figs(label: str, r: dict) -> None:
        ts = "never" if r["settling_time"] is None else fmt(r["settling_time"], 4)
        if r["settling_time"] is None and "final_error" in r:
            ts += f" (stops {r['final_error']:.2g} rad short)"
        t.add_row(label, ts, f"{100 * r['overshoot']:.2f} %", fmt(r["peak_current"], 4), fmt(r["current_limit_hit"]))

    def block(label: str, r: dict) -> None:
        t.add_row(
            f"[bold]{label}[/bold]: A(z) = {r['A'][0]:.5g} {r['A'][1]:+.5g} z⁻¹, B(z) = {r['B'][0]:.5g} {r['B'][1]:+.5g} z⁻¹, "
            f"|z|max = {r['max_pole_radius']:.4f}",
            end_section=False,
        )
        figs("  linear (friction compensated exactly)", r)
        if "friction" in r:
            for timing, f in r.get("friction_by_timing", {}).items():
                when = "through the delay" if timing == "delayed" else "undelayed"
                mark = " (the file's)" if timing == inner.get("compensation_timing", "delayed") else ""
                figs(f"  Coulomb friction, compensated by (4) {when}{mark}", f)
            figs("  Coulomb friction, not compensated", r["friction"])

    from workbench.control.inner import inner_label

    block(inner_label(inner), inner)
    if "optimised" in inner:
        block("optimised (reused from the cache)" if inner.get("optimised_reused") else "optimised", inner["optimised"])
    console.print(t)
    if inner.get("optimised_reused"):
        console.print("the inner-loop optimum was reused: its inputs and code are those of a run stored in the cache")
    if "floor_settling_time" in inner:
        console.print(
            f"fastest settling any current sequence within ±{inner['current_limit']:g} A can reach "
            f"(delay {inner['delay']} sample(s), no overshoot): {inner['floor_settling_time']:.4g} s"
        )
    if "at_paper_ratio" in inner:
        r = inner["at_paper_ratio"]
        o = r["optimised"]
        if o is None:
            console.print(
                f"at the paper's own ratio ({r['current_per_rad']:g} A/rad: ±{r['current_limit']:.4g} A): {r['why_none']}"
            )
            return
        console.print(
            f"at the paper's own ratio ({r['current_per_rad']:g} A/rad of the printed A(z): ±{r['current_limit']:.4g} A on the "
            f"{inner['step']:g} rad step): optimum A(z) = {o['A'][0]:.5g} {o['A'][1]:+.5g} z⁻¹, B(z) = {o['B'][0]:.5g} "
            f"{o['B'][1]:+.5g} z⁻¹ settles in {o['settling_time']:.4g} s; floor {r['floor_settling_time']:.4g} s"
        )


def flexible_arm_scenarios(console: Console, d: dict) -> None:
    """A flexible arm's scenario figures (payloads in the file's mass unit)."""
    if d["scenarios"]:
        unit = mass_unit(d)
        rows = [
            [
                escaped(s["name"]),
                fmt(s["payload"], 5),
                s["controller"] + (f" ({s['retune']})" if s.get("retune") else ""),
                fmt(s["estimated_payload"], 5),
                "yes" if s["stable"] else "[red]no[/red]",
                fmt(s["max_tip_error"], 4),
                fmt(s["final_tip_error"], 3),
                "never" if s["tip_rise_time"] is None else fmt(s["tip_rise_time"], 4),
                "never" if s["tip_settling_time"] is None else fmt(s["tip_settling_time"], 4),
                "—" if s["tip_overshoot"] is None else f"{100 * s['tip_overshoot']:.3g} %",
                fmt(s["peak_current"], 4) + (" [yellow]saturated[/yellow]" if s.get("saturation_time") else ""),
            ]
            for s in d["scenarios"]
        ]
        heads = ["scenario", f"payload ({unit})", "controller", f"estimate ({unit})", "stable", "max tip err (rad)",
                 "final tip err (rad)", "rise 10-90 % (s)", "settling 1 % (s)", "overshoot", "peak i (A)"]  # fmt: skip
        grid(console, "Scenarios", heads, rows)
        rows = []
        for s in d["scenarios"]:
            rho = s.get("loop", {}).get("spectral_radius")
            rows.append(
                [
                    escaped(s["name"]),
                    "—" if rho is None else (fmt(rho, 5) if rho < 1 else f"[red]{fmt(rho, 5)}[/red]"),
                    fmt(s["residual_window"], 3),
                    fmt(s["residual_tip_error"], 3),
                    fmt(s["residual_tip_pp"], 3),
                    fmt(s["residual_motor_pp"], 3),
                    fmt(s["residual_current_pp"], 3),
                    "[yellow]yes[/yellow]" if s["limit_cycle"] else "no",
                    fmt(s["saturation_time"], 3) if s["saturation_time"] else "0",
                ]
            )
        heads = ["scenario", "|z|max", "window (s)", "tip err (rad)", "tip p-p (rad)", "θ_m p-p (rad)", "i p-p (A)",
                 "limit cycle", "saturated (s)"]  # fmt: skip
        grid(console, "Scenarios: the sampled loop they ran (|z|max) and what is left swinging over the last window", heads, rows)
    if d.get("identification"):
        rows = [
            [escaped(x["name"]), x["signal"], fmt(x["amplitude"], 4), f"{fmt(x['band'][0], 3)}-{fmt(x['band'][1], 3)}", fmt(x["duration"], 4),
             fmt(x["peak_current"], 4) + (" [yellow]saturated[/yellow]" if x.get("saturation_time") else ""), escaped(x["csv"])]
            for x in d["identification"]
        ]  # fmt: skip
        heads = ["experiment", "signal", "amplitude (rad)", "band (Hz)", "duration (s)", "peak i (A)", "record"]
        grid(console, "Identification experiments (the records workbench identify reads)", heads, rows)
    if d.get("inner", {}).get("optimised_reused"):
        console.print("inner loop: the optimum of Sec. 6.1.1 was reused from the cache (the same inputs and code)")
    if "loop" in d:
        loop_tables(console, d["loop"])
    if "adaptation" in d:
        retune_table(console, d["adaptation"])
