"""The index page of ``workbench verify``'s reports and the sweep page (each design's own page is its
kind's ``page.py``, made of :mod:`.page_parts`).

Figures are plotly (interactive: zoom, hover values). Its script is written once
to ``reports/assets/plotly.min.js`` and referenced relatively, so pages need no
network (no CDN, no remote fonts) and stay small (the data only). Every text that
comes from a design file is HTML-escaped; figure data goes into the page as JSON
with ``</`` escaped, so it cannot close the script element.
"""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np

from workbench.report.page_parts import ASSET, CSS, esc, figure, html_table, num

__all__ = ["index_page", "sweep_page"]


def index_page(entries: list[dict]) -> str:
    """``reports/index.html``: every design's latest result."""
    rows = [
        (
            f'<a href="{esc(e["name"])}/index.html">{esc(e["name"])}</a>',
            esc(e["title"]),
            '<span class="pass">PASS</span>' if e["passed"] else '<span class="fail">FAIL</span>',
            f"{e['checks_passed']}/{e['checks']}",
            str(e.get("warnings", 0)),
            f'<span class="warn">{esc(e["worst_warning"])}</span>' if e.get("worst_warning") else "",
            esc(e["time"]),
        )
        for e in sorted(entries, key=lambda e: e["name"])
    ]
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>workbench reports</title><style>{CSS}</style></head><body>
<h1>workbench reports</h1>
{html_table(["design", "title", "result", "checks", "warnings", "worst warning", "run"], rows)}
</body></html>
"""


#: The unit of each --vary variable on a sweep's axes.
SWEEP_UNITS = {
    "payload": "the file's mass unit",
    "coulomb": "the file's torque unit",
    "motor.coulomb": "the file's torque unit",
    "stiffness_scale": "× EI",
    "arm.stiffness_scale": "× EI",
    "noise": "rad",
    "sensors.noise": "rad",
    "load": "kg",
    "load_time": "s",
}


#: The most samples a sweep page's scatter plots draw (a million points would make a page of ~100 MB that no
#: browser draws; the region map bins them all).
PAGE_POINTS = 20_000


def sweep_page(sw, summary: dict, version: str, when: datetime | None = None) -> str:
    """``reports/<name>/sweep-<scenario>.html``: figures of a sweep.

    Per varied quantity: the max tip error and the payload-estimate error of every
    sample against it (pass/fail coloured); with two varied quantities, the
    pass/fail region over them.
    """
    when = when or datetime.now(UTC)
    N = len(sw.passed)
    every = -(-N // PAGE_POINTS)  # the scatter plots draw every `every`-th sample: at most PAGE_POINTS
    shown = np.arange(0, N, every)
    ok = np.asarray(sw.passed, dtype=bool)[shown]
    figs = []

    def split(x, y, name_ok="passes every check", name_bad="fails a check"):
        x, y = np.asarray(x)[shown], np.asarray(y)[shown]
        return [
            {
                "type": "scattergl",
                "mode": "markers",
                "x": np.asarray(x)[ok],
                "y": np.asarray(y)[ok],
                "name": name_ok,
                "marker": {"size": 5, "color": "#1a7f37"},
            },
            {
                "type": "scattergl",
                "mode": "markers",
                "x": np.asarray(x)[~ok],
                "y": np.asarray(y)[~ok],
                "name": name_bad,
                "marker": {"size": 5, "color": "#c62828"},
            },
        ]

    label = {
        "max_tip_error": ("Max tip error", "max tip error (rad)"),
        "max_error_mm": ("Max deviation from C", "max |r − r_d| (mm)"),
    }
    title, unit = label.get(sw.worst_key, (sw.worst_key, sw.worst_key))
    axis = {k: f"{k} ({u})" for k, u in SWEEP_UNITS.items()}
    for j, name in enumerate(sw.names):
        x = sw.params[:, j]
        figs.append(
            figure(f"sw-err-{j}", f"{title} against {name}", split(x, sw.figures[sw.worst_key]), axis.get(name, name), unit)
        )
        pe = sw.figures.get("payload_error")
        if pe is not None and np.any(np.isfinite(pe)):
            figs.append(
                figure(f"sw-est-{j}", f"Payload-estimate error against {name}", split(x, pe), axis.get(name, name),
                     "estimate error |m̂ − m|/m (fraction)")
            )  # fmt: skip
    region = summary.get("region")
    if region is not None:  # two axes: the pass and stability maps with their boundaries
        ax = [axis.get(n, n) for n in region["axes"]]
        for key, edge, what in (("passed", "boundary", "passes every check"), ("stable", "stability_boundary", "stable")):
            z = np.array([[np.nan if v is None else v for v in row] for row in region[key]], dtype=float)
            e = np.asarray(region[edge], dtype=float).reshape(-1, 2)
            tr = [
                {"type": "heatmap", "x": region["x"], "y": region["y"], "zmin": 0, "zmax": 1,
                 "z": [[None if not np.isfinite(v) else float(v) for v in row] for row in z],  # 2-D: rows are y
                 "colorscale": [[0, "#c62828"], [1, "#2e7d32"]], "colorbar": {"title": {"text": f"fraction {what}"}},
                 "name": what},
                {"type": "scatter", "mode": "markers", "x": e[:, 0], "y": e[:, 1], "name": "boundary",
                 "marker": {"symbol": "x", "size": 7, "color": "#000"}},
            ]  # fmt: skip
            figs.append(
                figure(
                    f"sw-map-{key}",
                    f"Where the scenario {what}, over {region['axes'][0]} and {region['axes'][1]}",
                    tr,
                    ax[0],
                    ax[1],
                )
            )
    w = summary["worst"]
    rows = [(esc(k), f"{v} / {summary['samples']}") for k, v in summary["checks"].items()]
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>sweep {esc(sw.scenario)} — {esc(sw.design)}</title><style>{CSS}</style>
<script src="../{ASSET}"></script></head><body>
<h1>Sweep of scenario {esc(sw.scenario)} ({esc(sw.design)})</h1>
<p class="meta">{summary["samples"]} samples, {summary["stable"]} stable, {summary["passed"]} pass every check · {summary["wall_s"]:.2f} s ·
run {when.strftime("%Y-%m-%d %H:%M:%S UTC")} · workbench {esc(version)} · <a href="index.html">design report</a> · <a href="sweep-{esc(sw.scenario)}.csv">CSV</a></p>
{html_table(["check", "samples passing"], rows) if rows else ""}
{f'<p class="meta">The scatter plots draw {shown.size:,} of the {N:,} samples (every {every}th, in sample order: for random samples a uniform subset); the counts, the worst sample and the maps are of all of them.</p>' if every > 1 else ""}
<p>Worst sample (largest {esc(title.lower())}): #{w["index"]}: {num(w["parameters"])}: {num(w["figures"])}</p>
{"".join(figs)}
</body></html>
"""
