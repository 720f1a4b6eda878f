"""The HTML page of a manipulator design (Hwang 1985): the same layout as a flexible
arm's page (checks first, model, paper vs computed, scenarios, figures), with the
paper's figures: target and actual trajectories (Fig. 6), the deviation over time
(Figs. 5, 9), v and k (Fig. 7), the torques (Fig. 8), and the study of the maximum
deviation against the speed along C and the controller's length unit.
"""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np

from workbench.control.registries import ADAPTATION_LAWS
from workbench.kinds.manipulator.quantities import speed_text
from workbench.paths import in_the_paper
from workbench.report.page_parts import esc, export_section, figure, html_table, num, page_head, paper_section, thin, trace

__all__ = ["manipulator_page"]

_AXES = ("tangent", "normal", "binormal")


def _thin(t, *ys):
    """At most 600 points a trace (a run logs every controller period: ≈ 10,000)."""
    return thin(t, *ys, n=600)


def _deviation_figures(runs, d: dict) -> str:
    sc = {s["name"]: s for s in d["scenarios"]}
    free = [r for r in runs if not sc[r.name]["load"]]
    loaded = [r for r in runs if sc[r.name]["load"]]
    loads = sorted({sc[r.name]["load"] for r in loaded})
    kind = d["trajectory"].get("kind", "circle")
    where = in_the_paper(kind).symbol or f"the {kind}"
    out = []

    def traces(rs):
        tr = []
        for r in rs:
            t, dev = _thin(r.t, r.deviation)
            s = sc[r.name]
            tr.append(trace(t, 1e3 * dev, f"{r.name} ({s['law']}, {s['length_unit']})"))
        return tr

    if free:
        out.append(
            figure(
                "dev-free",
                f"Deviation |r − r_d| along {where}, free arm: laws (38), (47) and fixed gains (Fig. 5)",
                traces(free),
                "t (s)",
                "|r − r_d| (mm)",
            )
        )
    if loaded:
        base = [r for r in free if r.name in {sc[x.name]["baseline"] for x in loaded}]
        out.append(
            figure(
                "dev-load",
                f"Deviation |r − r_d|, free and with the {'/'.join(f'{x:g}' for x in loads)} kg load (Fig. 9)",
                traces(base + loaded),
                "t (s)",
                "|r − r_d| (mm)",
            )
        )
    return "".join(out)


#: How many moving frames the 3-D figure draws along the path, and their arrows' length
#: (a share of the path's largest extent).
FRAMES_DRAWN = 12
ARROW = 0.08
_ARROW_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")


def _frame_arrows(design) -> list[dict]:
    """J_s's rows drawn as arrows (cm) at FRAMES_DRAWN points evenly spaced in s over the move."""
    ref = design.reference
    moving = np.flatnonzero(ref.ds > 0)
    if not moving.size:
        return []
    s_at = np.linspace(ref.s[moving[0]], ref.s[moving[-1]], FRAMES_DRAWN)
    k = np.clip(np.searchsorted(ref.s, s_at), 0, ref.s.size - 1)
    span = float(np.max(np.ptp(ref.r, axis=0)))
    size = ARROW * span
    out = []
    for row, (name, colour) in enumerate(zip(_AXES, _ARROW_COLOURS, strict=True)):
        xs, ys, zs = [], [], []
        for i in k:
            a, b = ref.r[i], ref.r[i] + size * ref.Js[i, row]
            xs += [100 * a[0], 100 * b[0], None]
            ys += [100 * a[1], 100 * b[1], None]
            zs += [100 * a[2], 100 * b[2], None]
        out.append(
            {
                "type": "scatter3d",
                "mode": "lines",
                "x": xs,
                "y": ys,
                "z": zs,
                "name": f"J_s {name}",
                "line": {"color": colour, "width": 5},
            }
        )
    return out


def _path_figures(runs, design) -> str:
    """The speed profile ṡ(t), the deviation along s, and the joint angles of the joint path (3)."""
    ref, path = design.reference, design.path
    kind = design.spec.trajectory.kind
    t, v = _thin(ref.t, ref.ds)
    out = [
        figure(
            "path-speed",
            f"Speed along the path ṡ(t): {design.spec.trajectory.profile} profile over {ref.s[-1]:.3g} m (Fig. 4 is missing)",
            [trace(t, v, "ṡ")],
            "t (s)",
            "ṡ (m/s)",
        )
    ]
    loads = {s.name: s.load for s in design.spec.scenarios}
    free = [r for r in runs if not loads.get(r.name)]
    if free:
        traces = []
        for r in free:
            sr, dev = _thin(ref.s, r.deviation)
            traces.append(trace(sr, 1e3 * dev, r.name))
        out.append(
            figure(
                "dev-along-s", f"Deviation |r − r_d| along the {kind} (arc length s), free arm", traces, "s (m)", "|r − r_d| (mm)"
            )
        )
    tq, q = _thin(ref.t, path.q)
    out.append(
        figure(
            "joint-path",
            "Joint angles of the joint path q_d(t) that puts the hand on the path (3)",
            [trace(tq, np.degrees(q[:, j]), f"θ_{j + 1}") for j in range(3)],
            "t (s)",
            "θ (°)",
        )
    )
    return "".join(out)


def _trajectory_figures(runs, d: dict, design=None) -> str:
    if not runs:
        return ""
    out = []
    r0 = runs[0]
    _, tgt = _thin(r0.t, r0.target)
    kind = d["trajectory"].get("kind", "circle")
    tr3 = [
        {
            "type": "scatter3d",
            "mode": "lines",
            "x": 100 * tgt[:, 0],
            "y": 100 * tgt[:, 1],
            "z": 100 * tgt[:, 2],
            "name": f"target {in_the_paper(kind).symbol or kind}",
            "line": {"dash": "dash", "width": 4},
        }
    ]
    if design is not None:
        tr3 += _frame_arrows(design)
    for r in runs:
        _, h = _thin(r.t, r.hand)
        tr3.append(
            {"type": "scatter3d", "mode": "lines", "x": 100 * h[:, 0], "y": 100 * h[:, 1], "z": 100 * h[:, 2], "name": r.name}
        )
    scene = {
        "scene": {
            "xaxis": {"title": {"text": "x (cm)"}},
            "yaxis": {"title": {"text": "y (cm)"}},
            "zaxis": {"title": {"text": "z (cm)"}},
            "aspectmode": "data",
            "camera": {"eye": {"x": 1.9, "y": 1.9, "z": 1.5}},
        },
        "height": 560,
        "margin": {"l": 10, "r": 10, "t": 60, "b": 10},
    }
    out.append(
        figure(
            "traj3d",
            "Target and actual trajectories (Fig. 6), the moving frame J_s drawn along the path",
            tr3,
            "",
            "",
            extra=scene,
        )
    )
    t, dr = _thin(r0.t, r0.dr_s)
    out.append(
        figure(
            "traj-frame",
            f"Scenario {r0.name}: deviation in the moving frame δr_s = J_s(r − r_d) (49)",
            [trace(t, 1e3 * dr[:, i], f"δr_s {_AXES[i]}") for i in range(3)],
            "t (s)",
            "δr_s (mm)",
        )
    )
    return "".join(out)


def _adaptation_figures(runs, d: dict) -> str:
    out = []
    sc = {s["name"]: s for s in d["scenarios"]}
    for k, r in enumerate(runs):
        s = sc[r.name]
        t, v, kk, T, Kp = _thin(r.t, r.v, r.k, r.torque, r.Kp)
        if ADAPTATION_LAWS[s["law"]].adapts:
            out.append(
                figure(
                    f"m{k}-v",
                    f"Scenario {r.name}: v of (25)/(43) ({s['length_unit']}) (Fig. 7)",
                    [trace(t, v[:, i], f"v {_AXES[i]}") for i in range(3)],
                    "t (s)",
                    f"v ({s['length_unit']})",
                )
            )
            out.append(
                figure(
                    f"m{k}-k",
                    f"Scenario {r.name}: k of (19) (Fig. 7) and diag K_p",
                    [trace(t, kk[:, i], f"k {_AXES[i]} (N)") for i in range(3)]
                    + [trace(t, Kp[:, i], f"K_p,{i + 1}{i + 1} (kg/s²)", yaxis="y2", line={"dash": "dot"}) for i in range(3)],
                    "t (s)",
                    "k (N)",
                    extra={"yaxis2": {"title": {"text": "K_p (kg/s²)"}, "overlaying": "y", "side": "right"}, "margin": {"r": 90}},
                )
            )
        out.append(
            figure(
                f"m{k}-T",
                f"Scenario {r.name}: joint torques (Fig. 8)",
                [trace(t, T[:, i], f"T_{i + 1}") for i in range(3)],
                "t (s)",
                "joint torque (N·m)",
            )
        )
    return "".join(out)


def _nan(xs) -> list[float]:
    return [np.nan if x is None else x for x in xs]


def _study_figure(d: dict) -> str:
    st = d.get("study")
    if not st:
        return ""
    tr = []
    for law in st.get("laws", [st["law"]]):
        for u in st["length_units"]:
            rows = [r for r in st["runs"] if r["law"] == law and r["length_unit"] == u]
            tr.append(
                trace(
                    [r["cruise_speed"] for r in rows],
                    _nan(r["max_error_mm"] for r in rows),
                    f"{law} law {'(47)' if law == 'simplified' else '(38)'}, unit {u}",
                    mode="lines+markers",
                )
            )
    rows = [r for r in st["runs"] if not ADAPTATION_LAWS[r["law"]].adapts]
    tr.append(
        trace(
            [r["cruise_speed"] for r in rows],
            _nan(r["max_error_mm"] for r in rows),
            "fixed gains",
            mode="lines+markers",
            line={"dash": "dash"},
        )
    )
    return figure(
        "study",
        "Maximum deviation against the top speed along the path, per law and length unit (free arm)",
        tr,
        "top speed along the path (m/s)",
        "max |r − r_d| (mm)",
        log_x=True,
        extra={"yaxis": {"type": "log", "title": {"text": "max |r − r_d| (mm)"}}},
    )


def _assumptions(spec, d: dict) -> list[str]:
    tr, ad, c = spec.trajectory, spec.adaptation, spec.controller
    paper = in_the_paper(tr.kind)
    return [
        f"Hand point {num(list(spec.arm.hand))} m in frame 3 (Fig. 2, the arm's drawing, is missing).",
        f"The path: {esc(tr.path.summary())}."
        + (f" ({paper.figure}.)" if paper.figure else " (The design file's; Hwang's example is the circle of Fig. 3.)"),
        f"Speed along it: {esc(speed_text(d['trajectory']))} (Fig. 4, the paper's, is missing).",
        f"(51) read as G_jp = {ad.G_p:g}·I, G_ji = {ad.G_i:g}·I (the paper prints only their ratio).",
        f"The controller's length unit: {esc(ad.length_unit)} (the paper does not say; the adaptive parts of (47) scale with its square).",
        f"The controller samples at {1e3 * c.period:g} ms with a zero-order hold; the arm is integrated by RK4, {c.substeps} steps per period.",
        "(19)'s gravity term is −(J_sJ)^{-T}g (printed (J_sJ)^{-1}); the controller's g(q) and I(q) are the free arm's unless a scenario says the load is in g.",
    ]


def manipulator_page(vr, d: dict, version: str, when: datetime | None = None, asset_prefix: str = "../", sweep_files=()) -> str:
    """The page of one manipulator design (``d``: its verify JSON)."""
    spec = vr.design.spec
    when = when or datetime.now(UTC)
    m, tr, dy = d["mrac"], d["trajectory"], d["dynamics"]
    mrow = [
        ("derived dynamics − (48): max |ΔI|, |Δc|, |Δg|", num([dy["check_48"][k] for k in ("I", "c", "g")]), "(48)"),
        ("reference-model eigenvalues", num(m["eigenvalues"]), "(50)"),
        ("P", num(m["P"]), "(40)"),
        ("Lyapunov residual ‖A_MᵀP + PA_M + 2 diag(Γ_1, Γ_2)‖/‖P‖", num(m["lyapunov_residual"]), "(42)"),
        ("decay time constants on v = 0 (s)", num(m["time_constants"]), "(45)"),
        ("path", esc(tr["summary"]), in_the_paper(tr["kind"]).figure or "design file"),
        ("speed along it", esc(speed_text(tr)), "Fig. 4 (assumed)"),
        (
            "peak hand acceleration; its bound (m/s²); largest curvature (1/m)",
            f"{num(tr['peak_acceleration'])}; {num(tr['max_acceleration'])}; {num(tr['max_curvature'])}",
            "max_acceleration",
        ),
        ("max κ(J) on the path", num(tr["max_condition_number"]), "(4)"),
    ]
    srow = [
        (
            esc(s["name"]),
            esc(s["law"]),
            num(s["load"]) + (" (in g)" if s["load"] and s["load_in_gravity"] else ""),
            esc(s["length_unit"]),
            num(s["stable"]),
            num(s["max_error_mm"]),
            num(s["rms_error_mm"]),
            "—" if s["max_error_ratio"] is None else f"×{s['max_error_ratio']:.3g} of {esc(s['baseline'])}",
            num(s["peak_torque"]),
        )
        for s in d["scenarios"]
    ]
    study = ""
    if d.get("study"):
        st = d["study"]
        rows = []
        cols = [(law, u) for law in st.get("laws", [st["law"]]) for u in st["length_units"]]
        for dur in st["durations"]:
            rs = [r for r in st["runs"] if r["duration"] == dur]
            cells = {(r["law"], r["length_unit"]) if ADAPTATION_LAWS[r["law"]].adapts else "fixed": r for r in rs}
            rows.append(
                (
                    num(dur),
                    num(rs[0]["cruise_speed"]),
                    *(num(cells[c]["max_error_mm"]) for c in [*cols, "fixed"]),
                )
            )
        study = "<h2>Study: speed along the path, law and length unit</h2>" + html_table(
            ["move (s)", "top speed (m/s)", *(f"{law}, unit {u} (mm)" for law, u in cols), "fixed gains (mm)"],
            rows,
        )
    assumptions = "".join(f"<li>{a}</li>" for a in _assumptions(spec, d))
    figs = (
        _deviation_figures(vr.runs, d)
        + _trajectory_figures(vr.runs, d, vr.design)
        + _path_figures(vr.runs, vr.design)
        + _study_figure(d)
        + _adaptation_figures(vr.runs, d)
    )
    links = "".join(f'<li><a href="{esc(f)}">{esc(f)}</a></li>' for f in sweep_files)
    sweeps = f"<h2>Sweeps</h2><ul>{links}</ul>" if links else ""
    return f"""{page_head(d, version, when, asset_prefix)}
<h2>What the paper leaves open, and what this design assumes</h2>
<ul>{assumptions}</ul>
<h2>Model and design</h2>
{html_table(["quantity", "value", "eq."], [(a, b, esc(c)) for a, b, c in mrow])}
{paper_section(d)}
<h2>Scenarios</h2>
{html_table(["scenario", "law", "load (kg)", "unit", "stable", "max deviation (mm)", "rms (mm)", "vs baseline", "peak |T| (N·m)"], srow) if srow else "<p>No scenarios declared.</p>"}
{study}
<h2>Figures</h2>
{figs}
{export_section(d)}
{sweeps}
</body></html>
"""
