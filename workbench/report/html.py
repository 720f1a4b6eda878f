"""Self-contained HTML reports of ``workbench verify`` (one page per design + an index).

Figures are plotly (interactive: zoom, hover values). Its script is written once
to ``reports/assets/plotly.min.js`` and referenced relatively, so pages need no
network (no CDN, no remote fonts) and stay small (the data only). Every text that
comes from a design file is HTML-escaped; figure data goes into the page as JSON
with ``</`` escaped, so it cannot close the script element.
"""

from __future__ import annotations

import html
import json
from datetime import UTC, datetime

import numpy as np

__all__ = ["index_page", "sweep_page", "plotly_js", "export_section", "ASSET"]

ASSET = "assets/plotly.min.js"


def plotly_js() -> str:
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _thin(t: np.ndarray, *ys, n: int = 1500):
    """Keep at most n points (figures stay light)."""
    step = max(1, len(t) // n)
    return [np.asarray(a)[::step] for a in (t, *ys)]


def _fig(
    fid: str, title: str, traces: list[dict], xlabel: str, ylabel: str, log_x: bool = False, extra: dict | None = None
) -> str:
    """One plotly figure. Every axis sizes its margin to its tick labels and title (``automargin``:
    nothing is clipped), the title sits at the left and the toolbar, vertical, at the right (they do
    not overlap), and the title is the figure's only caption."""
    layout = {
        "title": {"text": _e(title), "x": 0.01, "xanchor": "left", "font": {"size": 14}},
        "xaxis": {"title": {"text": _e(xlabel)}, "automargin": True, **({"type": "log"} if log_x else {})},
        "yaxis": {"title": {"text": _e(ylabel)}, "automargin": True},
        "margin": {"l": 70, "r": 40, "t": 60, "b": 55},
        "height": 380,
        "legend": {"orientation": "h", "y": -0.25},
        "modebar": {"orientation": "v"},
    }
    for k, v in (extra or {}).items():  # an axis given in extra keeps its automargin
        if isinstance(v, dict) and isinstance(layout.get(k), dict):
            layout[k] = {**layout[k], **v}
        else:
            layout[k] = v
        if (k.startswith("xaxis") or k.startswith("yaxis")) and isinstance(layout[k], dict):
            layout[k].setdefault("automargin", True)
    payload = json.dumps({"data": traces, "layout": layout}, allow_nan=False, default=_jsonable).replace("</", "<\\/")
    return (
        f'<figure class="fig" id="{fid}"><div class="plot" id="{fid}-plot"></div>'
        f"<script>(function(){{var f={payload};Plotly.newPlot('{fid}-plot',f.data,f.layout,{{responsive:true,displaylogo:false}});}})();</script>"
        "</figure>"
    )


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return [None if not np.isfinite(v) else float(v) for v in x.ravel()]
    if isinstance(x, np.floating | np.integer):
        return float(x)
    raise TypeError(type(x))


def _line(x, y, name, **kw) -> dict:
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return {"type": "scatter", "mode": "lines", "x": x, "y": np.where(np.isfinite(y), y, np.nan), "name": name, **kw}


def _table(headers, rows) -> str:
    h = "".join(f"<th>{_e(x)}</th>" for x in headers)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    # a wide table scrolls inside its own box (the page never scrolls sideways), its header row with it
    return f'<div class="tbl"><table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table></div>'


def _num(x) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float | int):
        return f"{x:.6g}"
    if isinstance(x, list):
        return "[" + ", ".join(_num(v) for v in x) + "]"
    if isinstance(x, dict):
        return ", ".join(f"{_e(k)} {_num(v)}" for k, v in x.items())
    return _e(x)


CSS = """body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em auto;max-width:1100px;color:#222;padding:0 1em}
h1{font-size:1.5em}h2{margin-top:2em;border-bottom:1px solid #ccc}table{border-collapse:collapse;margin:1em 0;font-size:.9em}
td,th{border:1px solid #ccc;padding:.3em .6em;text-align:left;vertical-align:top}th{background:#f3f3f3}
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}.fig{margin:1em 0}figcaption{font-size:.85em;color:#555}
.meta{color:#555;font-size:.9em}.warn{background:#fff4e5;padding:.5em;border-left:4px solid #f0a020}
.tbl{overflow-x:auto;max-width:100%}.tbl table{margin:0}.tbl{margin:1em 0}"""


def page_head(d: dict, version: str, when: datetime, asset_prefix: str = "../") -> str:
    """A design page's start: head, title with PASS/FAIL, run data, warnings, the checks (failures first)."""
    meta = d["design"]
    status = '<span class="pass">PASS</span>' if d["passed"] else '<span class="fail">FAIL</span>'
    checks = sorted(d["checks"], key=lambda c: c["passed"])
    crow = [
        (
            '<span class="pass">pass</span>' if c["passed"] else '<span class="fail">FAIL</span>',
            _e(c["name"]),
            _e(c["quantity"]),
            _num(c["value"]),
            _e(c["limit"]),
            _e(c.get("where", "")),
        )
        for c in checks
    ]
    warn = "".join(f'<p class="warn">warning: {_e(w)}</p>' for w in d.get("warnings", []))
    dc = d.get("default_checks") or {}
    warn += "".join(f'<p class="warn">default check {_e(k)} turned off: {_e(v)}</p>' for k, v in (dc.get("off") or {}).items())
    if dc.get("reason"):
        warn += f'<p class="warn">default checks loosened: {_e(dc["reason"])}</p>'
    sets = meta.get("overrides") or {}
    if sets:
        warn = (
            '<p class="warn">run with values over the file\'s: '
            + ", ".join(f"<code>--set {_e(k)}={_e(json.dumps(v))}</code>" for k, v in sets.items())
            + "</p>"
            + warn
        )
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>{_e(meta["title"])} — workbench report</title><style>{CSS}</style>
<script src="{asset_prefix}{ASSET}"></script></head><body>
<h1>{_e(meta["title"])} {status}</h1>
<p class="meta">design <code>{_e(meta["name"])}</code> from <code>{_e(meta["file"])}</code> · source: {_e(meta["source"])} · units: {_e(meta["units"])}<br>
run {when.strftime("%Y-%m-%d %H:%M:%S UTC")} · workbench {_e(version)}</p>
{warn}
<h2>Checks ({sum(c["passed"] for c in checks)}/{len(checks)} pass)</h2>
{_table(["result", "check", "quantity", "value", "limit", "where"], crow) if crow else "<p>No checks declared.</p>"}{_tune_section(d)}"""


def _tune_section(d: dict) -> str:
    """The file's [tune] goals as the design stands: reached, the achievement (≥ 1 met), the binding one."""
    t = d.get("tune_goals")
    if not t:
        return ""
    rows = [
        ('<span class="pass">met</span>' if a is None or a >= 1 else '<span class="fail">missed</span>',
         _e(k) + (" (binds)" if k == t["binding"] else ""), _num(t["achieved"].get(k)), "∞" if a is None else _num(a))
        for k, a in t["achievement"].items()
    ]  # fmt: skip
    head = "every goal met" if t["met"] else f"goal {_e(t['binding'])} missed"
    return f"\n<h2>Tuning goals ([tune], as the design stands: {head})</h2>\n" + _table(
        ["", "goal", "reached", "achievement"], rows
    )


def paper_section(d: dict) -> str:
    """The paper's numbers beside the computed ones, with the relative difference and notes."""
    prow = [
        (
            _e(r["key"]),
            _e(r["where"]),
            _num(r["paper"]),
            _num(r["computed"]),
            "—" if r.get("rel_diff") is None else f"{r['rel_diff']:.2e}",
            _e(r.get("note", "")),
        )
        for r in d["paper"]
    ]
    table = _table(["quantity", "eq.", "paper", "computed", "rel. diff", "note"], prow)
    return "<h2>Paper vs computed</h2>\n" + (table if prow else "<p>The paper prints no numbers for this design.</p>")


def export_section(d: dict) -> str:
    """The design's export when this run made one (``workbench export``): its interface, its files and what
    the library measured here (``workbench/export/measure.py``)."""
    x = d.get("export")
    if not x:
        return ""
    m = x.get("measured") or {}
    files = ", ".join(f"<code>{_e(f)}</code>" for f in x["files"])
    rows = [
        ("folder", f"<code>{_e(x['folder'])}</code>"),
        ("files", files),
        ("prefix, precision", f"<code>{_e(x['prefix'])}</code>, {_e(x['precision'])}"),
        (
            "interface",
            f"<code>{_e(x['prefix'])}_init(state*, const params*)</code>, <code>{_e(x['prefix'])}_step(state*, const inputs*, outputs*)</code> every base period; one fixed-size state struct, no malloc, no globals",
        ),
        ("scenarios exported", _e(", ".join(x["scenarios"]))),
        ("not exported", _e("; ".join(f"{k}: {v}" for k, v in x.get("not_exported", {}).items()) or "none")),
    ]
    if m.get("measured"):
        rows += [
            ("measured on", _e(f"{m['compiler']}, scenario {m['scenario']} ({m['ticks']} ticks)")),
            (
                "step (ns)",
                f"median {m['step_ns_median']:.0f}, worst {m['step_ns_worst']:.0f} of a {m['base_period_s'] * 1e9:,.0f} ns base period ({m['worst_fraction_of_period']:.2g} of it at the worst tick)",
            ),
            (
                "slowest tick of any scenario (ns)",
                _e(
                    f"{m['worst_tick']['step_ns']:,.0f} in {m['worst_tick']['scenario']} ({m['worst_tick']['fraction_of_period']:.2g} of the base period)"
                ),
            ),
            (
                "sizes (bytes)",
                f"code and const tables {_num(m['text_bytes'])}, data {_num(m['data_bytes'])}, state {m['state_bytes']}",
            ),
        ]
    elif m:
        rows.append(("measured", _e(f"not measured: {m.get('why', '')}")))
    return "<h2>Export (C99)</h2>" + _table(["of the library", "value"], rows)


def index_page(entries: list[dict]) -> str:
    """``reports/index.html``: every design's latest result."""
    rows = [
        (
            f'<a href="{_e(e["name"])}/index.html">{_e(e["name"])}</a>',
            _e(e["title"]),
            '<span class="pass">PASS</span>' if e["passed"] else '<span class="fail">FAIL</span>',
            f"{e['checks_passed']}/{e['checks']}",
            str(e.get("warnings", 0)),
            f'<span class="warn">{_e(e["worst_warning"])}</span>' if e.get("worst_warning") else "",
            _e(e["time"]),
        )
        for e in sorted(entries, key=lambda e: e["name"])
    ]
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>workbench reports</title><style>{CSS}</style></head><body>
<h1>workbench reports</h1>
{_table(["design", "title", "result", "checks", "warnings", "worst warning", "run"], rows)}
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
            _fig(f"sw-err-{j}", f"{title} against {name}", split(x, sw.figures[sw.worst_key]), axis.get(name, name), unit)
        )
        pe = sw.figures.get("payload_error")
        if pe is not None and np.any(np.isfinite(pe)):
            figs.append(
                _fig(f"sw-est-{j}", f"Payload-estimate error against {name}", split(x, pe), axis.get(name, name),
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
                _fig(
                    f"sw-map-{key}",
                    f"Where the scenario {what}, over {region['axes'][0]} and {region['axes'][1]}",
                    tr,
                    ax[0],
                    ax[1],
                )
            )
    w = summary["worst"]
    rows = [(_e(k), f"{v} / {summary['samples']}") for k, v in summary["checks"].items()]
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>sweep {_e(sw.scenario)} — {_e(sw.design)}</title><style>{CSS}</style>
<script src="../{ASSET}"></script></head><body>
<h1>Sweep of scenario {_e(sw.scenario)} ({_e(sw.design)})</h1>
<p class="meta">{summary["samples"]} samples, {summary["stable"]} stable, {summary["passed"]} pass every check · {summary["wall_s"]:.2f} s ·
run {when.strftime("%Y-%m-%d %H:%M:%S UTC")} · workbench {_e(version)} · <a href="index.html">design report</a> · <a href="sweep-{_e(sw.scenario)}.csv">CSV</a></p>
{_table(["check", "samples passing"], rows) if rows else ""}
{f'<p class="meta">The scatter plots draw {shown.size:,} of the {N:,} samples (every {every}th, in sample order: for random samples a uniform subset); the counts, the worst sample and the maps are of all of them.</p>' if every > 1 else ""}
<p>Worst sample (largest {_e(title.lower())}): #{w["index"]}: {_num(w["parameters"])}: {_num(w["figures"])}</p>
{"".join(figs)}
</body></html>
"""
