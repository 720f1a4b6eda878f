"""The parts every HTML page is made of: the head (title, verdict, checks, the file's tuning goals), the
paper comparison, the export section, plotly figures and their traces, tables, numbers, escaping.

Each kind's page (``workbench/kinds/<kind>/page.py``), the sweep and index pages (:mod:`.html`) and the
identification page (:mod:`.identify`) are built from these. Every text that comes from a design file
goes through :func:`esc`; figure data goes into the page as JSON with ``</`` escaped, so it cannot close
the script element.
"""

from __future__ import annotations

import html
import json
from datetime import datetime

import numpy as np

__all__ = ["ASSET", "CSS", "esc", "export_section", "figure", "html_table", "num", "page_head", "paper_section",
           "plotly_js", "thin", "trace", "tune_section"]  # fmt: skip


ASSET = "assets/plotly.min.js"


def plotly_js() -> str:
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


def esc(x) -> str:
    return html.escape(str(x), quote=True)


def thin(t: np.ndarray, *ys, n: int = 1500):
    """Keep at most n points (figures stay light)."""
    step = max(1, len(t) // n)
    return [np.asarray(a)[::step] for a in (t, *ys)]


def figure(
    fid: str, title: str, traces: list[dict], xlabel: str, ylabel: str, log_x: bool = False, extra: dict | None = None
) -> str:
    """One plotly figure. Every axis sizes its margin to its tick labels and title (``automargin``:
    nothing is clipped), the title sits at the left and the toolbar, vertical, at the right (they do
    not overlap), and the title is the figure's only caption."""
    layout = {
        "title": {"text": esc(title), "x": 0.01, "xanchor": "left", "font": {"size": 14}},
        "xaxis": {"title": {"text": esc(xlabel)}, "automargin": True, **({"type": "log"} if log_x else {})},
        "yaxis": {"title": {"text": esc(ylabel)}, "automargin": True},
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
    if isinstance(x, np.ndarray):  # floats, a value that is not finite null: whole-array passes, not one per element
        a = x.astype(float).ravel()
        out = a.tolist()
        for i in np.flatnonzero(~np.isfinite(a)).tolist():
            out[i] = None
        return out
    if isinstance(x, np.floating | np.integer):
        return float(x)
    raise TypeError(type(x))


def trace(x, y, name, **kw) -> dict:
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return {"type": "scatter", "mode": "lines", "x": x, "y": np.where(np.isfinite(y), y, np.nan), "name": name, **kw}


def html_table(headers, rows) -> str:
    h = "".join(f"<th>{esc(x)}</th>" for x in headers)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    # a wide table scrolls inside its own box (the page never scrolls sideways), its header row with it
    return f'<div class="tbl"><table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table></div>'


def num(x) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float | int):
        return f"{x:.6g}"
    if isinstance(x, list):
        return "[" + ", ".join(num(v) for v in x) + "]"
    if isinstance(x, dict):
        return ", ".join(f"{esc(k)} {num(v)}" for k, v in x.items())
    return esc(x)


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
            esc(c["name"]),
            esc(c["quantity"]),
            num(c["value"]),
            esc(c["limit"]),
            esc(c.get("where", "")),
        )
        for c in checks
    ]
    warn = "".join(f'<p class="warn">warning: {esc(w)}</p>' for w in d.get("warnings", []))
    dc = d.get("default_checks") or {}
    warn += "".join(f'<p class="warn">default check {esc(k)} turned off: {esc(v)}</p>' for k, v in (dc.get("off") or {}).items())
    if dc.get("reason"):
        warn += f'<p class="warn">default checks loosened: {esc(dc["reason"])}</p>'
    sets = meta.get("overrides") or {}
    if sets:
        warn = (
            '<p class="warn">run with values over the file\'s: '
            + ", ".join(f"<code>--set {esc(k)}={esc(json.dumps(v))}</code>" for k, v in sets.items())
            + "</p>"
            + warn
        )
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>{esc(meta["title"])} — workbench report</title><style>{CSS}</style>
<script src="{asset_prefix}{ASSET}"></script></head><body>
<h1>{esc(meta["title"])} {status}</h1>
<p class="meta">design <code>{esc(meta["name"])}</code> from <code>{esc(meta["file"])}</code> · source: {esc(meta["source"])} · units: {esc(meta["units"])}<br>
run {when.strftime("%Y-%m-%d %H:%M:%S UTC")} · workbench {esc(version)}</p>
{warn}
<h2>Checks ({sum(c["passed"] for c in checks)}/{len(checks)} pass)</h2>
{html_table(["result", "check", "quantity", "value", "limit", "where"], crow) if crow else "<p>No checks declared.</p>"}{tune_section(d)}"""


def tune_section(d: dict) -> str:
    """The file's [tune] goals as the design stands: reached, the achievement (≥ 1 met), the binding one."""
    t = d.get("tune_goals")
    if not t:
        return ""
    rows = [
        ('<span class="pass">met</span>' if a is None or a >= 1 else '<span class="fail">missed</span>',
         esc(k) + (" (binds)" if k == t["binding"] else ""), num(t["achieved"].get(k)), "∞" if a is None else num(a))
        for k, a in t["achievement"].items()
    ]  # fmt: skip
    head = "every goal met" if t["met"] else f"goal {esc(t['binding'])} missed"
    return f"\n<h2>Tuning goals ([tune], as the design stands: {head})</h2>\n" + html_table(
        ["", "goal", "reached", "achievement"], rows
    )


def paper_section(d: dict) -> str:
    """The paper's numbers beside the computed ones, with the relative difference and notes."""
    prow = [
        (
            esc(r["key"]),
            esc(r["where"]),
            num(r["paper"]),
            num(r["computed"]),
            "—" if r.get("rel_diff") is None else f"{r['rel_diff']:.2e}",
            esc(r.get("note", "")),
        )
        for r in d["paper"]
    ]
    table = html_table(["quantity", "eq.", "paper", "computed", "rel. diff", "note"], prow)
    return "<h2>Paper vs computed</h2>\n" + (table if prow else "<p>The paper prints no numbers for this design.</p>")


def export_section(d: dict) -> str:
    """The design's export when this run made one (``workbench export``): its interface, its files and what
    the library measured here (``workbench/export/measure.py``)."""
    x = d.get("export")
    if not x:
        return ""
    m = x.get("measured") or {}
    files = ", ".join(f"<code>{esc(f)}</code>" for f in x["files"])
    rows = [
        ("folder", f"<code>{esc(x['folder'])}</code>"),
        ("files", files),
        ("prefix, precision", f"<code>{esc(x['prefix'])}</code>, {esc(x['precision'])}"),
        (
            "interface",
            f"<code>{esc(x['prefix'])}_init(state*, const params*)</code>, <code>{esc(x['prefix'])}_step(state*, const inputs*, outputs*)</code> every base period; one fixed-size state struct, no malloc, no globals",
        ),
        ("scenarios exported", esc(", ".join(x["scenarios"]))),
        ("not exported", esc("; ".join(f"{k}: {v}" for k, v in x.get("not_exported", {}).items()) or "none")),
    ]
    if m.get("measured"):
        rows += [
            ("measured on", esc(f"{m['compiler']}, scenario {m['scenario']} ({m['ticks']} ticks)")),
            (
                "step (ns)",
                f"median {m['step_ns_median']:.0f}, worst {m['step_ns_worst']:.0f} of a {m['base_period_s'] * 1e9:,.0f} ns base period ({m['worst_fraction_of_period']:.2g} of it at the worst tick)",
            ),
            (
                "slowest tick of any scenario (ns)",
                esc(
                    f"{m['worst_tick']['step_ns']:,.0f} in {m['worst_tick']['scenario']} ({m['worst_tick']['fraction_of_period']:.2g} of the base period)"
                ),
            ),
            (
                "sizes (bytes)",
                f"code and const tables {num(m['text_bytes'])}, data {num(m['data_bytes'])}, state {m['state_bytes']}",
            ),
        ]
    elif m:
        rows.append(("measured", esc(f"not measured: {m.get('why', '')}")))
    return "<h2>Export (C99)</h2>" + html_table(["of the library", "value"], rows)
