"""A manipulator's terminal tables: the arm, the path and its frame, the controller; its scenarios and study."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from workbench.report.terminal import (
    escaped,
    fmt,
    grid,
    kv_table,
    paper_table,
    poles_text,
)

__all__ = ["manipulator_design_tables", "manipulator_scenarios"]


def manipulator_design_tables(console: Console, d: dict) -> None:
    """A manipulator design's tables (Hwang 1985)."""
    _manipulator_tables(console, d)
    paper_table(console, d)


def _manipulator_tables(console: Console, d: dict) -> None:
    from workbench.kinds.manipulator.quantities import speed_text
    from workbench.paths import in_the_paper

    a, dy, tr, m = d["arm"], d["dynamics"], d["trajectory"], d["mrac"]
    paper = in_the_paper(tr.get("kind", "circle"))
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
    console.print(kv_table("Arm: Table 1, dynamics (1)/(48)", rows))
    rows = [
        ("path", tr["summary"], paper.figure or "design file"),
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
        ("J_s at the start", fmt(tr["frame_at_start"], 4), paper.frame or "rotation-minimising"),
    ]
    console.print(kv_table("Trajectory and its moving frame", rows))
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
    console.print(kv_table("Model-reference adaptive controller (19), (38), (47)", rows))


def manipulator_scenarios(console: Console, d: dict) -> None:
    if d["scenarios"]:
        rows = []
        for s in d["scenarios"]:
            load = fmt(s["load"], 3) + (" (in g)" if s["load"] and s["load_in_gravity"] else "")
            vs = "—" if s["max_error_ratio"] is None else f"×{s['max_error_ratio']:.3g} of {escaped(s['baseline'])}"
            rows.append(
                [escaped(s["name"]), s["law"], load, s["length_unit"], "yes" if s["stable"] else "[red]no[/red]", fmt(s["max_error_mm"], 4),
                 fmt(s["rms_error_mm"], 4), vs, fmt(s["peak_torque"], 4)]
            )  # fmt: skip
        heads = ["scenario", "law", "load (kg)", "unit", "stable", "max dev (mm)", "rms (mm)", "vs baseline", "peak |T| (N·m)"]
        grid(console, "Scenarios along C", heads, rows)
    if d.get("study"):
        from workbench.control.registries import ADAPTATION_LAWS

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
