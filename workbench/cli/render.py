"""Rich rendering of results (the JSON-form dicts the library returns)."""

from __future__ import annotations

import contextlib
import os
import re
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

__all__ = ["progress", "design_tables", "fmt"]


def captured(console: Console, draw) -> str:
    """What ``draw(console)`` would print, as text with the console's width and colours (printed later:
    a failure while drawing happens before anything is committed)."""
    import io

    buf = io.StringIO()
    c = Console(
        file=buf, width=console.width, color_system=console.color_system, force_terminal=console.is_terminal,
        no_color=console.no_color, highlight=False,
    )  # fmt: skip
    draw(c)
    return buf.getvalue()


def _or_dash(x, spec: str) -> str:
    """``spec`` of a number; "—" for a figure that is not one (null: not finite)."""
    return spec.format(x) if isinstance(x, int | float) and np.isfinite(x) else "—"


def fmt(x: Any, digits: int = 6) -> str:
    """A number, a [re, im] pair, or a list of them, compactly."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int | float):
        return f"{x:.{digits}g}"
    if isinstance(x, list) and x and all(_is_pair(v) for v in x):
        return cpx_list(x, digits)
    if isinstance(x, list):
        return "[" + ", ".join(fmt(v, digits) for v in x) + "]"
    return str(x)


def _is_pair(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(isinstance(a, int | float) for a in v)


def cpx(pair: list, digits: int = 6) -> str:
    re, im = pair
    if not im:
        return f"{re:.{digits}g}"
    return f"{re:.{digits}g}{'+' if im >= 0 else '−'}{abs(im):.{digits}g}j"


def cpx_list(pairs: list, digits: int = 6) -> str:
    return ", ".join(cpx(p, digits) for p in pairs) if pairs else "none"


def poles_text(pairs: list, digits: int = 5) -> str:
    """s-plane poles as a control engineer reads them: a conjugate pair once, "a ± bj" with its damping ζ
    and natural frequency ω_n (rad/s); a real pole with its time constant; "none" for none."""
    import math

    out = []
    for a, b in pairs or []:
        if b < 0 and any(abs(a - a2) < 1e-12 * max(1.0, abs(a)) and abs(b + b2) < 1e-9 * max(1.0, abs(b)) for a2, b2 in pairs):
            continue  # the lower half of a pair already shown
        if b:
            wn = math.hypot(a, b)
            out.append(f"{a:.{digits}g} ± {abs(b):.{digits}g}j (ζ {-a / wn:.3g}, ω_n {wn:.4g} rad/s)")
        else:
            out.append(f"{a:.{digits}g}" + (f" (τ {1 / abs(a):.3g} s)" if a else ""))
    return "; ".join(out) if out else "none"


def frequencies(w: list, digits: int = 4) -> str:
    """Frequencies in rad/s and Hz."""
    import math

    if not w:
        return "none"
    return ", ".join(f"{x:.{digits}g}" for x in w) + " rad/s (" + ", ".join(f"{x / (2 * math.pi):.{digits}g}" for x in w) + " Hz)"


def poly(c: list, digits: int = 6) -> str:
    """Coefficients (descending) as a polynomial in s."""
    n = len(c) - 1
    terms = []
    for k, a in enumerate(c):
        if a == 0:
            continue
        p = n - k
        coef = "" if a == 1 and p > 0 else "-" if a == -1 and p > 0 else f"{a:.{digits}g} "
        s = f"{a:.{digits}g}" if p == 0 else coef + ("s" if p == 1 else f"s^{p}")
        terms.append(s)
    return " + ".join(terms).replace("+ -", "− ") if terms else "0"


@contextlib.contextmanager
def progress(console: Console, enabled: bool = True) -> Iterator[Any]:
    """A rich progress bar for long steps; a no-op when not on a terminal.

    With ``WORKBENCH_PROGRESS=lines`` the stages are plain lines on stderr instead
    (``progress: STAGE 40%``, at each tenth; also with --json and when piped), for CI
    logs and for tests that wait for a stage.
    """
    if os.environ.get("WORKBENCH_PROGRESS") == "lines":
        yield _progress_lines()
        return
    if not enabled or not console.is_terminal:
        yield None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(), console=console, transient=True) as p:
        tasks: dict[str, Any] = {}

        def update(stage: str, fraction: float) -> None:
            if stage not in tasks:
                tasks[stage] = p.add_task(stage, total=1.0)
            p.update(tasks[stage], completed=fraction)

        yield update


def _progress_lines():
    last: dict[str, int] = {}

    def update(stage: str, fraction: float) -> None:
        tenth = int(10 * min(max(fraction, 0.0), 1.0))
        if last.get(stage) != tenth:
            last[stage] = tenth
            sys.stderr.write(f"progress: {stage} {10 * tenth}%\n")
            sys.stderr.flush()

    return update


def _x(text) -> str:
    """A design file's own text in a table: printed as written (rich markup escaped)."""
    from rich.markup import escape

    return escape(str(text))


def _longest_word(cell: str) -> int:
    from rich.text import Text

    plain = Text.from_markup(cell).plain if "[" in cell else cell
    return max((len(w) for w in plain.replace("\n", " ").split(" ")), default=0)


def grid(console: Console, title: str, headers, rows, *, styles=None) -> None:
    """Print a table that never cuts a name or a number (issue 20): every column at least as wide as
    its longest word (text wraps only at spaces); when the columns cannot all fit the console's width,
    each row becomes a block of "header  value" lines under its first cell (a stacked layout).
    ``rows``: lists of strings (rich markup allowed); ``styles``: a style per row (or None)."""
    headers = list(headers)
    mins = [max([_longest_word(h) for h in [headers[j]]] + [_longest_word(r[j]) for r in rows]) for j in range(len(headers))]
    need = sum(mins) + 3 * len(headers) + 1
    styles = styles or [None] * len(rows)
    if need <= console.width:
        t = Table(title=title, title_justify="left", header_style="bold")
        for h, w in zip(headers, _widths(headers, rows, mins, console.width), strict=True):
            t.add_column(h, width=w, overflow="fold")
        for r, st in zip(rows, styles, strict=True):
            t.add_row(*r, style=st)
        console.print(t)
        return
    key_w = max(len(h) for h in headers[1:]) + 2 if len(headers) > 1 else 4
    key_w = min(max(key_w, max(_longest_word(r[0]) for r in rows)), max(12, console.width // 3))
    value_w = max([_longest_word(v) for r in rows for v in r[1:]] + [1])
    t = Table(title=title, title_justify="left", header_style="bold", show_header=False, expand=True)
    t.add_column("", min_width=key_w, max_width=key_w, overflow="fold")  # a row's name wraps here, at spaces
    t.add_column("", min_width=value_w, overflow="fold")
    for r, st in zip(rows, styles, strict=True):
        t.add_row(f"[bold]{r[0]}[/bold]", "", style=st)
        for j, (h, v) in enumerate(zip(headers[1:], r[1:], strict=True)):
            t.add_row(f"  {h}", v, style=st, end_section=j == len(headers) - 2)
    console.print(t)


def _longest_line(cell: str) -> int:
    from rich.text import Text

    plain = Text.from_markup(cell).plain if "[" in cell else cell
    return max((len(x) for x in plain.split("\n")), default=0)


def _widths(headers, rows, mins: list[int], width: int) -> list[int]:
    """Each column's width, decided here rather than by rich (whose shrinking can leave a table wider than
    the console, and the console then crops its last columns: the verdict): every column its longest word,
    then the room left shared out toward each column's longest line, the narrowest needs first."""
    natural = [max([_longest_line(headers[j])] + [_longest_line(r[j]) for r in rows]) for j in range(len(headers))]
    room = width - (sum(mins) + 3 * len(headers) + 1)
    out = list(mins)
    for j in sorted(range(len(out)), key=lambda j: natural[j] - mins[j]):
        give = min(natural[j] - out[j], room)
        out[j] += max(give, 0)
        room -= max(give, 0)
    return out


def _kv(title: str, rows: list[tuple[str, str, str]]) -> Table:
    t = Table(title=title, title_justify="left", show_header=True, header_style="bold")
    t.add_column("quantity")
    t.add_column("value")
    t.add_column("eq.", style="dim")
    for r in rows:
        t.add_row(*r)
    return t


def _mass_unit(d: dict) -> str:
    """The file's mass unit as its [design] units string declares it (:mod:`workbench.spec.units`)."""
    from workbench.spec.units import declared_units

    return declared_units(d.get("design", {}).get("units")).mass_label()


def _overrides_line(console: Console, meta: dict) -> None:
    if meta.get("overrides"):
        import json

        from rich.markup import escape

        sets = ", ".join(f"--set {k}={json.dumps(v)}" for k, v in meta["overrides"].items())
        console.print(f"[yellow]with values over the file's:[/yellow] {escape(sets)}", markup=True, highlight=False)


def design_tables(console: Console, d: dict) -> None:
    """Print the design result as tables, the paper's values beside the computed ones."""
    meta = d["design"]
    console.print(f"[bold]{meta['title']}[/bold]  [dim]({meta['file']})[/dim]", markup=True)
    _overrides_line(console, meta)
    TABLES[meta["kind"]][0](console, d)
    if "tune" in d:
        _tune_tables(console, d["tune"])


def _tune_tables(console: Console, t: dict) -> None:
    """What ``design --tune`` reached: the goals (achieved, and the achievement a ≥ 1), the values to put in the file."""
    rows = [
        (goal, fmt(t["achieved"][goal], 5) + ("°" if goal.endswith("phase_margin") else ""), fmt(a, 3), "binds" if goal == t["binding"] else "")
        for goal, a in t["achievement"].items()
    ]  # fmt: skip
    console.print(
        _kv(f"Tuning goals: all met ({t['evaluations']} loops analysed)", [(g, v, f"a = {a} {b}".strip()) for g, v, a, b in rows])
    )
    vals = [(k, fmt(v, 6), f"file: {fmt(t['start'][k], 6)}") for k, v in t["values"].items()]
    console.print(_kv("Tuned values (the design above uses them; put them in the file to keep them)", vals))


def manipulator_design_tables(console: Console, d: dict) -> None:
    """A manipulator design's tables (Hwang 1985)."""
    _manipulator_tables(console, d)
    _paper_table(console, d)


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
    console.print(_kv("Plant: lumped-mass beam (1), (14)", rows))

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
    console.print(_kv("Outer loop", rows))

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
    console.print(_kv("Feedforward (11)/(12)", rows))

    if "inner" in d:
        _inner_tables(console, d["inner"])
    if "observer" in d:
        observer_table(console, d["observer"])
    if "loop" in d:
        loop_tables(console, d["loop"])

    _paper_table(console, d)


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
    console.print(_kv(f"Kalman filter: Θ, Θ̇ estimated every {fmt(obs['period'] * 1e3, 3)} ms", rows))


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
        _kv(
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


def _manipulator_tables(console: Console, d: dict) -> None:
    from workbench.kinds.manipulator.quantities import speed_text

    a, dy, tr, m = d["arm"], d["dynamics"], d["trajectory"], d["mrac"]
    rows = [
        ("masses (kg)", fmt(a["masses"]), "Table 1"),
        ("hand point in frame 3 (m)", fmt(a["hand"]), "assumed (Fig. 2 missing)"),
        (
            "derived dynamics − (48): max |ΔI|, |Δc|, |Δg|",
            f"{dy['check_48']['I']:.1e}, {dy['check_48']['c']:.1e}, {dy['check_48']['g']:.1e}",
            "(48)",
        ),
        ("g(q) at the start (N·m)", fmt(dy["gravity_at_start"], 5), "(1), (48)"),
    ]
    console.print(_kv("Arm: Table 1, dynamics (1)/(48)", rows))
    rows = [
        ("path", tr["summary"], "Fig. 3" if tr["kind"] == "circle" else "design file"),
        ("speed along it", speed_text(tr), "Fig. 4 (assumed)"),
        (
            "peak hand acceleration; its bound (m/s²)",
            f"{fmt(tr['peak_acceleration'], 4)}; {fmt(tr['max_acceleration'], 4)}",
            "max_acceleration",
        ),
        ("start joint angles (°), elbow " + tr["elbow"], fmt(tr["start_joint_angles_deg"], 5), "(3)"),
        (
            "max κ(J) on the path; peak |q̇_i| (rad/s)",
            f"{tr['max_condition_number']:.4g}; {fmt(tr['peak_joint_rates'], 4)}",
            "(4)",
        ),
        ("J_s at the start", fmt(tr["frame_at_start"], 4), "(49)" if tr["kind"] == "circle" else "rotation-minimising"),
    ]
    console.print(_kv("Trajectory and its moving frame", rows))
    g = m["gains"]
    rows = [
        ("A_1, A_2, Γ_1, Γ_2 (diagonals)", f"{fmt(m['A1'])}, {fmt(m['A2'])}, {fmt(m['Gamma1'])}, {fmt(m['Gamma2'])}", "(50)"),
        ("reference-model eigenvalues (1/s)", poles_text(m["eigenvalues"]), "(50)"),
        ("P", fmt(m["P"], 5), "(40)"),
        ("‖A_MᵀP + PA_M + 2 diag(Γ_1, Γ_2)‖/‖P‖", fmt(m["lyapunov_residual"], 3), "(42)"),
        ("decay time constants on v = 0 (s)", fmt(m["time_constants"], 5), "(45)"),
        (
            "G_p, G_i, γ_p, γ_v, γ_k",
            f"{g['G_p']:g}, {g['G_i']:g}, {g['gamma_p']:g}, {g['gamma_v']:g}, {g['gamma_k']:g}",
            "(51)",
        ),
        ("controller length unit; period", f"{m['length_unit']}; {1e3 * m['controller_period']:g} ms", "assumed"),
    ]
    console.print(_kv("Model-reference adaptive controller (19), (38), (47)", rows))


def _paper_table(console: Console, d: dict) -> None:
    if d["paper"]:
        rows, styles = [], []
        notes = []
        for r in d["paper"]:
            rel = r.get("rel_diff")
            rel_s = "—" if rel is None else f"{rel:.1e}"
            note = r.get("note") or r.get("error", "")
            if note:
                notes.append(note)
                rel_s += f" \\[{len(notes)}]"
            styles.append("" if rel is not None and rel < 1e-3 else "yellow")
            rows.append([_x(r["key"]), _x(r["where"]), fmt(r["paper"], 6), fmt(r["computed"], 6), rel_s])
        grid(console, "Paper vs computed", ["quantity", "eq.", "paper", "computed", "rel. diff"], rows, styles=styles)
        for i, note in enumerate(notes, 1):
            console.print(f"  [{i}] {note}", markup=False)
    for w in d.get("warnings", []):
        console.print(f"[yellow]warning:[/yellow] {w}")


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


def verify_tables(console: Console, d: dict) -> None:
    """Scenario figures and check results of one design."""
    meta = d["design"]
    status = "[green]PASS[/green]" if d["passed"] else "[red]FAIL[/red]"
    console.print(f"{status} [bold]{meta['title']}[/bold]  [dim]({meta['file']})[/dim]")
    _overrides_line(console, meta)
    TABLES[meta["kind"]][1](console, d)
    _check_table(console, d)
    for w in d.get("warnings", []):
        console.print(f"[yellow]warning:[/yellow] {w}", highlight=False)


def flexible_arm_scenarios(console: Console, d: dict) -> None:
    """A flexible arm's scenario figures (payloads in the file's mass unit)."""
    if d["scenarios"]:
        unit = _mass_unit(d)
        rows = [
            [
                _x(s["name"]),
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
                    _x(s["name"]),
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
            [_x(x["name"]), x["signal"], fmt(x["amplitude"], 4), f"{fmt(x['band'][0], 3)}-{fmt(x['band'][1], 3)}", fmt(x["duration"], 4),
             fmt(x["peak_current"], 4) + (" [yellow]saturated[/yellow]" if x.get("saturation_time") else ""), _x(x["csv"])]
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


def _beside(v: Any, limit: str) -> str:
    """A check's value to 5 digits, or to as many more as it takes for the printed value to stand on the
    same side of each printed bound ("≤ X", "≥ X") as the value does: never a 1.00004 printed "1" beside
    "≤ 1" and a FAIL."""

    if isinstance(v, bool) or not isinstance(v, int | float):
        return fmt(v, 5)
    bounds = [(op, float(x)) for op, x in re.findall(r"([≤≥]) ([-+0-9.eE]+)", limit)]
    side = lambda a, op, b: (a <= b) if op == "≤" else (a >= b)  # noqa: E731
    for digits in range(5, 18):
        text = fmt(v, digits)
        if all(side(float(text), op, b) == side(v, op, b) for op, b in bounds):
            return text
    return repr(v)


def _check_table(console: Console, d: dict) -> None:
    if d["checks"]:
        rows = []
        for c in sorted(d["checks"], key=lambda c: c["passed"]):
            v = c["value"]
            vs = ", ".join(f"{k} {fmt(x, 4)}" for k, x in v.items()) if isinstance(v, dict) else _beside(v, c["limit"])
            rows.append(
                [
                    _x(c["name"]),
                    _x(c["quantity"]),
                    _x(vs),
                    _x(c["limit"]),
                    "[green]pass[/green]" if c["passed"] else "[red]FAIL[/red]",
                ]
            )
        grid(console, "Checks", ["check", "quantity", "value", "limit", "result"], rows)


def manipulator_scenarios(console: Console, d: dict) -> None:
    if d["scenarios"]:
        rows = []
        for s in d["scenarios"]:
            load = fmt(s["load"], 3) + (" (in g)" if s["load"] and s["load_in_gravity"] else "")
            vs = "—" if s["max_error_ratio"] is None else f"×{s['max_error_ratio']:.3g} of {_x(s['baseline'])}"
            rows.append(
                [_x(s["name"]), s["law"], load, s["length_unit"], "yes" if s["stable"] else "[red]no[/red]", fmt(s["max_error_mm"], 4),
                 fmt(s["rms_error_mm"], 4), vs, fmt(s["peak_torque"], 4)]
            )  # fmt: skip
        heads = ["scenario", "law", "load (kg)", "unit", "stable", "max dev (mm)", "rms (mm)", "vs baseline", "peak |T| (N·m)"]
        grid(console, "Scenarios along C", heads, rows)
    if d.get("study"):
        from workbench.control.hwang import ADAPTATION_LAWS

        st = d["study"]
        laws = st.get("laws", [st["law"]])
        cols = [(law, u) for law in laws for u in st["length_units"]]
        t = Table(
            title=f"Maximum deviation (mm), free arm, law {', '.join(laws)}: speed × length unit",
            title_justify="left",
            header_style="bold",
        )
        t.add_column("move (s)")
        t.add_column("top speed (m/s)")
        for law, u in cols:
            t.add_column(f"unit {u}" if len(laws) == 1 else f"{law}, {u}")
        t.add_column("fixed gains")
        for dur in st["durations"]:
            rows = [r for r in st["runs"] if r["duration"] == dur]
            cells = {(r["law"], r["length_unit"]) if ADAPTATION_LAWS[r["law"]].adapts else "fixed": r for r in rows}
            t.add_row(
                fmt(dur, 4),
                fmt(rows[0]["cruise_speed"], 3),
                *(fmt(cells[c]["max_error_mm"], 4) for c in cols),
                fmt(cells["fixed"]["max_error_mm"], 4),
            )
        console.print(t)


def sweep_summary(console: Console, s: dict) -> None:
    """The sweep's counts and its worst sample."""
    console.print(
        f"[bold]{s['design']} / {s['scenario']}[/bold]: {s['samples']} samples in {s['wall_s']:.2f} s — "
        f"{s['stable']} stable, {s['passed']} pass every check"
    )
    t = Table(title="Checks over the samples", title_justify="left", header_style="bold")
    t.add_column("check")
    t.add_column("samples passing")
    for k, v in s["checks"].items():
        t.add_row(k, f"{v} / {s['samples']}")
    for k in s.get("checks_not_evaluated", []):
        t.add_row(k, "not evaluated: the sampled-loop analysis runs in verify, not per sample")
    console.print(t)
    u = s.get("unstable") or {"count": 0, "samples": []}
    if u["count"]:
        listed = "; ".join(
            f"#{x['index']}: " + ", ".join(f"{k} = {v:.5g}" for k, v in x["parameters"].items()) for x in u["samples"]
        )
        more = f" (the first {len(u['samples'])}; all in the CSV)" if u["count"] > len(u["samples"]) else ""
        console.print(f"[bold red]unstable samples: {u['count']}[/bold red]{more}: {listed}")
    w = s["worst"]
    params = ", ".join(f"{k} = {v:.5g}" for k, v in w["parameters"].items())
    figs = ", ".join(
        f"{k} {fmt(v, 4)}"
        for k, v in w["figures"].items()
        if k
        in ("stable", "max_tip_error", "final_tip_error", "estimated_payload", "max_error_mm", "rms_error_mm", "max_error_ratio")
    )
    what = "max deviation" if s.get("worst_key") == "max_error_mm" else "max tip error"
    among = " among the stable ones" if u["count"] else ""
    console.print(f"worst sample{among} (largest {what}): #{w['index']}: {params}: {figs}")
    console.print(f"[dim]wrote {s['csv']} and {s['report']}[/dim]")


def comparison(console: Console, d: dict, overrides=()) -> None:
    """Two designs' key figures side by side (``workbench compare``)."""
    import json

    b = d["b"] + (" with " + ", ".join(f"--set {k}={json.dumps(v)}" for k, v in overrides) if overrides else "")
    t = Table(title="Key figures: A and B", title_justify="left", header_style="bold")
    t.add_column("quantity", overflow="fold")
    t.add_column("A", overflow="fold")
    t.add_column("B", overflow="fold")
    t.add_column("change", overflow="fold")
    for r in d["rows"]:
        show = lambda v: cpx_list(v, 5) if isinstance(v, list) and v and _is_pair(v[0]) else fmt(v, 5)  # noqa: E731
        ch = r["relative_change"]
        t.add_row(r["label"], show(r["a"]), show(r["b"]), "—" if ch is None else ("same" if ch == 0 else f"{100 * ch:.3g} %"))
    console.print(f"A: {d['a']}", highlight=False, markup=False)
    console.print(f"B: {b}", highlight=False, markup=False)
    console.print(t)
    if d.get("behaviour") is not None:
        rows = [
            [_x(r["scenario"]), r["label"], fmt(r["a"], 5), fmt(r["b"], 5),
             "—" if r["relative_change"] is None else ("same" if r["relative_change"] == 0 else f"{100 * r['relative_change']:.3g} %")]
            for r in d["behaviour"]
        ]  # fmt: skip
        if rows:
            grid(console, "Behaviour (verify): the scenarios both files have", ["scenario", "figure", "A", "B", "change"], rows)
        else:
            console.print("Behaviour (verify): the two files share no scenario name")


def identify_tables(console: Console, d: dict) -> None:
    """What ``workbench identify`` found: the estimates ± 1σ beside the design's, the fit, the files."""
    from rich.markup import escape

    se, dv = d["standard_errors"], d["design_values"]
    rows = []
    for head in ("arm", "motor", "plant"):
        for k, v in d[head].items():
            s = se[head][k]
            flat = np.ravel(np.asarray(v, dtype=float))
            sf = np.ravel(np.asarray(s, dtype=float))
            rows.append(
                (f"{head}.{k}", ", ".join(f"{_or_dash(a, '{:.6g}')} ± {_or_dash(b, '{:.2g}')}" for a, b in zip(flat, sf, strict=True)),
                 ", ".join(f"{x:.6g}" for x in np.ravel(np.asarray(dv[head][k], dtype=float))))
            )  # fmt: skip
    grid(console, "identified (± 1σ) beside the design's", ["quantity", "identified", "the design's"], rows)
    frows = [
        (
            part,
            kind,
            _or_dash(v["fit_percent"], "{:.2f} %"),
            _or_dash(v["residual_rms"], "{:.3g}"),
            _or_dash(v["whiteness_outside"], "{:.0%}"),
        )  # fmt: skip
        for part, f in d["fit"].items()
        for kind, v in f["outputs"].items()
    ]
    grid(console, "fit", ["part", "output", "fit", "residual rms", "lags outside ±1.96/√N"], frows)
    sol = d["solver"]
    console.print(f"solver: {'converged' if sol['converged'] else '[red]NOT converged[/red]'} ({escape(sol['message'])})")
    for w in d["warnings"]:
        console.print(f"[yellow]warning[/yellow]: {escape(w)}")
    f = d["files"]
    console.print(f"wrote {escape(f['design'])} (verify it), {escape(f['fragment'])}, {escape(f['page'])}")


def sil_table(console: Console, d: dict) -> None:
    """A software-in-the-loop run: the tick's timings from each deadline, the misses, the load, the tip."""
    from rich.markup import escape
    from rich.table import Table

    t = Table(
        title=f"{escape(d['design'])}: {escape(d['scenario'])} in real time, {d['ticks']} ticks of {d['period_s'] * 1e3:g} ms"
    )
    t.add_column("from each deadline (µs)")
    for c in ("median", "p99", "max"):
        t.add_column(c, justify="right")
    for key, label in (("wake", "woken"), ("sensors", "sensors there"), ("done", "current written"), ("step", "the step's work"),
                       ("plant_us", "the plant's tick (this process)")):  # fmt: skip
        t.add_row(label, *(f"{d[key][c]:.1f}" for c in ("median", "p99", "max")))
    console.print(t)
    missed = d["missed"]
    console.print(
        f"deadlines missed: {missed} of {d['ticks']}"
        + (
            f" (first at ticks {', '.join(map(str, d['missed_ticks'][:5]))}: the amplifier held the current before)"
            if missed
            else ""
        )
    )
    console.print(
        f"scheduling: {escape(d['scheduling'])}; memory {'locked' if d['memory_locked'] else 'not locked'}; "
        f"load {d['load_before'][0]:.2f} before, {d['load_after'][0]:.2f} after, on {d['cpus']} CPUs"
    )
    same = "equal to verify's" if d["equal_to_verify"] else "differs from verify's"
    if not d["equal_to_verify"] and d.get("quantised") and not d["missed"]:
        same += " (the encoder counts: the C's last bits flip a count, and the runs part)"
    console.print(f"tip: {same} (max {d['tip_deviation']:.3g} rad)" + (f"; faults: {d['faults']} ticks" if d["faults"] else ""))


#: Each design kind's terminal tables: (design, scenarios), by the kind's name (the JSON's design.kind).
TABLES = {
    "flexible-arm": (flexible_arm_design_tables, flexible_arm_scenarios),
    "manipulator": (manipulator_design_tables, manipulator_scenarios),
}
