"""An identification's JSON (the design contract's keys, with ``standard_errors`` in the same shape) and
its HTML page: measured vs model, residuals and their autocorrelation, the empirical frequency
response against the model's, the validation on the held-out record. The page draws what
:func:`workbench.identification.identify` computed."""

from __future__ import annotations

from datetime import datetime

import numpy as np

from workbench.quantities import clean
from workbench.report.page_parts import ASSET, CSS, esc, figure, html_table, num, thin, trace
from workbench.spec.units import declared_units

__all__ = ["identify_to_dict", "identify_page"]


#: What the frequency-response figure compares, said on it: the model is the arm alone, friction out; the
#: record's own current also carries the Coulomb friction the closed inner loop fights, so its peaks differ.
FRF_NOTE = (
    "the model: the arm from the current with Coulomb friction taken out (σ·CF/K removed from the recorded current, "
    "as the fit does); grey: the current as recorded, friction in it, which moves and flattens the peaks: not a bad fit"
)


def _unit(kind: str, torque: str = "the file's torque unit") -> str:
    """A fitted output's unit: rad for the angles, the design's declared torque unit for the root moment."""
    return torque if kind == "moment" else "rad"


def identify_to_dict(ident) -> dict:
    rec, fit = ident.record, ident.fit
    names = list(ident.names)
    est = {k: v.tolist() if isinstance(v, np.ndarray) else float(v) for k, v in ident.estimates.items()}
    se = {k: v.tolist() if isinstance(v, np.ndarray) else float(v) for k, v in ident.standard_errors.items()}
    nested = lambda flat: {  # noqa: E731
        head: {k.split(".", 1)[1]: v for k, v in flat.items() if k.startswith(head + ".")} for head in ("arm", "motor", "plant")
    }
    return clean(
        {
            "data": {
                "file": rec.file, "samples": int(rec.t.size), "period": rec.period, "duration": float(rec.t[-1] - rec.t[0]),
                "outputs": list(rec.kinds), "columns": list(rec.columns), "resampled": rec.resampled,
                "stuck_steps": int(np.sum(rec.modes[0] == 0)),
            },
            "design": {"file": ident.design.path, "name": ident.design.meta.name},
            "structure": {
                "stiffness": ident.structure.stiffness, "estimated": names,
                "known": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in ident.spec.known.items()},
                "torque_constant": fit.physical.torque_constant, "levers": ident.start.rho.tolist(),
                "validation": ident.spec.validation, "segment": ident.spec.segment,
            },
            **nested(est),
            "standard_errors": nested(se),
            "standard_errors_white": nested(
                {k: v.tolist() if isinstance(v, np.ndarray) else float(v) for k, v in ident.standard_errors_white.items()}
            ),
            "design_values": nested({k: v.tolist() if isinstance(v, np.ndarray) else float(v) for k, v in ident.design_values.items()}),
            "correlation": {"parameters": names, "matrix": ident.correlation().tolist()},
            "start": {"from": ident.start_from, "masses": ident.start.masses.tolist(), "inertia": ident.start.inertia},
            "solver": {
                "method": "scipy.optimize.least_squares (trf), segmented prediction error", "converged": fit.converged,
                "status": fit.status, "message": fit.message, "evaluations": fit.nfev, "residual_variance": fit.sigma2,
                "degrees_of_freedom": fit.dof,
            },
            "excitation": [
                {"mode": m.kind, "index": m.index, "frequency": m.frequency, "relative_power": m.relative_power,
                 "coherence": m.coherence, "excited": m.excited}
                for m in ident.modes
            ],
            "fit": ident.figures,
            "warnings": list(ident.warnings),
        }
    )  # fmt: skip


def _pm(v, s) -> str:
    v, s = np.ravel(v), np.ravel(s)
    return ", ".join(f"{a:.6g} ± {b:.2g}" for a, b in zip(v, s, strict=True))


def identify_page(ident, d: dict, version: str, when: datetime, asset_prefix: str = "../") -> str:
    rec = ident.record
    e, s, dv = ident.estimates, ident.standard_errors, ident.design_values
    torque = declared_units(getattr(ident.design.meta, "units", "")).torque_label()
    rows = []
    for key in e:
        held = key.startswith("motor.") and key.split(".")[1] in ident.spec.known
        rows.append(
            (esc(key), _pm(e[key], s[key]) if not held else num(float(e[key])) + " (held)", num(np.ravel(dv[key]).tolist()))
        )
    est_table = html_table(["quantity", "identified ± 1σ", "the design's"], rows)
    fig_rows = []
    for lab, f in ident.figures.items():
        for kind, v in f["outputs"].items():
            fig_rows.append(
                (
                    esc(lab),
                    esc(kind),
                    f"{v['fit_percent']:.2f}",
                    f"{v['residual_rms']:.3g} {esc(_unit(kind, torque))}",
                    f"{v['whiteness_outside']:.0%}",
                )
            )
    fit_table = html_table(["part", "output", "fit (%)", "residual rms", "autocorrelation lags outside ±1.96/√N"], fig_rows)
    mode_rows = [
        (esc(m.kind), str(m.index), f"{m.frequency:.4g} rad/s ({m.frequency / (2 * np.pi):.3g} Hz)", f"{m.relative_power:.2g}",
         f"{m.coherence:.2f}", "yes" if m.excited else "no")
        for m in ident.modes
    ]  # fmt: skip
    corr = ident.correlation()
    corr_rows = [(esc(a), *(f"{c:+.2f}" for c in row)) for a, row in zip(ident.names, corr, strict=True)]
    figs = []
    fr = ident.curves["frequency"]
    zeros = e["plant.tip_zeros"]
    wn = e["plant.natural_frequencies"]
    for j, kind in enumerate(rec.kinds):
        f = fr["freq"]
        tr = [
            trace(f, 20 * np.log10(np.abs(fr["net"][j])), "empirical (Welch), current less σ·CF/K"),
            trace(f, 20 * np.log10(np.abs(fr["model"][j])), "identified model (friction out)"),
            trace(f, 20 * np.log10(np.abs(fr["measured"][j])), "empirical, the current as recorded", line={"color": "#bbb"}),
        ]
        shapes = [
            {"type": "line", "xref": "x", "yref": "paper", "x0": w / (2 * np.pi), "x1": w / (2 * np.pi), "y0": 0, "y1": 1,
             "line": {"dash": "dot", "color": "#888"}}
            for w in wn
        ]  # fmt: skip
        figs.append(
            figure(
                f"frf-{j}", f"current → {kind}: |G| (dotted: identified natural frequencies {', '.join(f'{w:.4g}' for w in wn)} rad/s)",
                tr, "frequency (Hz)", f"|G| (dB, {_unit(kind, torque)}/A)", log_x=True,
                extra={"shapes": shapes, "margin": {"l": 70, "r": 40, "t": 80, "b": 55}, "title": {"text": esc(
                    f"current → {kind}: |G| (dotted: identified natural frequencies {', '.join(f'{w:.4g}' for w in wn)} rad/s)"
                ) + "<br><sub>" + esc(FRF_NOTE) + "</sub>"}},
            )
        )  # fmt: skip
    tp = ident.curves.get("tip")
    if tp is not None:  # (6): the tip's response to θ_m, its zeros marked (a NMP arm's b_j of (11))
        f = tp["freq"]
        zs = [z for z in zeros if abs(z[1]) < 1e-9 * max(1.0, abs(z[0])) and z[0] > 0] or [z for z in zeros if z[0] >= 0]
        shapes = [
            {"type": "line", "xref": "x", "yref": "paper", "x0": abs(complex(*z)) / (2 * np.pi), "x1": abs(complex(*z)) / (2 * np.pi),
             "y0": 0, "y1": 1, "line": {"dash": "dash", "color": "#c62828"}}
            for z in zs
        ]  # fmt: skip
        figs.append(
            figure(
                "tip-tf", f"θ_n/θ_m (6): empirical and identified (dashed: |tip zero| {', '.join(f'{abs(complex(*z)):.5g}' for z in zs)} 1/s)",
                [trace(f, 20 * np.log10(np.abs(tp["measured"])), "empirical (Welch, θ_m as input)"),
                 trace(f, 20 * np.log10(np.abs(tp["model"])), "identified g_n(s)")],
                "frequency (Hz)", "|θ_n/θ_m| (dB, rad/rad)", log_x=True, extra={"shapes": shapes},
            )
        )  # fmt: skip
    val = ident.curves.get("validation")
    if val is not None:
        for j, kind in enumerate(rec.kinds):
            t, y, p = thin(val["t"], val["measured"][:, j], val["predicted"][:, j], n=3000)
            figs.append(
                figure(
                    f"val-{j}", f"validation (held-out blocks): {kind}, measured and predicted per segment",
                    [trace(t, y, "measured"), trace(t, p, "model (each segment from its fitted initial state)"),
                     trace(t, y - p, "residual")],
                    "time (s)", f"{kind} ({_unit(kind, torque)})",
                )
            )  # fmt: skip
    ac = ident.curves.get("autocorrelation", {})
    if ac:
        N = max(1, int(ident.figures.get("estimation", {}).get("samples", 1)))
        band = 1.96 / np.sqrt(N)
        tr = [trace(np.arange(v.size), v, k) for k, v in ac.items()]
        tr.append(trace([0, 40], [band, band], "±1.96/√N", line={"dash": "dash", "color": "#888"}, legendgroup="band"))
        tr.append(
            trace(
                [0, 40], [-band, -band], "−1.96/√N", line={"dash": "dash", "color": "#888"}, legendgroup="band", showlegend=False
            )
        )
        figs.append(figure("acf", "residual autocorrelation", tr, "lag (samples)", "autocorrelation (1)"))
    warn = "".join(f'<p class="warn">warning: {esc(w)}</p>' for w in ident.warnings)
    sol = d["solver"]
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>Identification of {esc(ident.design.meta.name)} — workbench</title><style>{CSS}</style>
<script src="{asset_prefix}{ASSET}"></script></head><body>
<h1>Identification: {esc(ident.design.meta.name)}</h1>
<p class="meta">data <code>{esc(rec.file)}</code>: {rec.t.size} samples at {rec.period:g} s, outputs {esc(", ".join(rec.kinds))} ·
design completed <code>{esc(ident.design.path)}</code> · run {when.strftime("%Y-%m-%d %H:%M:%S UTC")} · workbench {esc(version)}</p>
{warn}
<p>Structure: stiffness <code>{esc(ident.structure.stiffness)}</code>, estimated {esc(", ".join(ident.names))}; the start from {esc(ident.start_from)};
{esc(sol["method"])}: {"converged" if sol["converged"] else "NOT converged"} ({esc(sol["message"])}, {sol["evaluations"]} evaluations),
residual variance {sol["residual_variance"]:.3g} on {sol["degrees_of_freedom"]} degrees of freedom. Standard errors: cluster-robust by segment
(they hold when the residuals inside a segment are correlated); the white-residual ones are in the JSON (<code>standard_errors_white</code>).</p>
<h2>Estimates</h2>
{est_table}
<p>Tip zeros (1/s): {esc(", ".join(f"{a:.6g}{b:+.3g}j" for a, b in zeros))}.</p>
<h2>Fit and validation</h2>
{fit_table}
<h2>Excitation of the modes</h2>
{html_table(["mode", "#", "frequency", "current density / peak", "coherence", "excited"], mode_rows)}
<h2>Correlation of the estimates</h2>
{html_table(["", *ident.names], corr_rows)}
<h2>Figures</h2>
<p class="note">The empirical responses (Welch, the whole record) are of a loop with friction: where the motor sticks
({d["data"]["stuck_steps"]} of {rec.t.size} steps here) the current does not reach θ_m, and near the free resonances the closed
inner loop leaves little current, so they depart from the linear model there even when the model is right; the fit
and the validation on held-out blocks (below) are the test of the model, these curves show where its modes lie.</p>
{"".join(figs)}
</body></html>
"""
