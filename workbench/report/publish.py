"""Writing the outputs of ``verify``: JSON, time series, the HTML page and the index.

Every file goes through :func:`write_text_atomic` (a temporary file renamed over
the old one), so a crash, a kill or a concurrent run never leaves a half-written
page over a good one.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path

from workbench.report.files import write_text_atomic
from workbench.report.jsonout import dumps
from workbench.report.traces import trace_csv

__all__ = ["publish_verify", "publish_sweep", "rebuild_index"]


def publish_verify(out: Path, vr, version: str, report: bool = True) -> Path | None:
    """Write OUT/<name>/verify.json, scenario CSVs and (with ``report``) the HTML page.

    Returns the page's path (or None). The JSON's ``report`` key names the page.
    """
    from workbench.report import html

    out = Path(out)
    name = vr.result["design"]["name"]
    folder = out / name
    page = folder / "index.html" if report else None
    vr.result["report"] = str(page) if page else None
    for run in vr.runs:
        write_text_atomic(folder / f"scenario-{run.name}.csv", trace_csv(run))
    write_text_atomic(folder / "verify.json", dumps(vr.result))
    if report:
        asset = out / html.ASSET
        js = html.plotly_js()
        if not asset.is_file() or asset.stat().st_size != len(js.encode()):
            write_text_atomic(asset, js)
        when = datetime.now(UTC)
        sweeps = tuple(sorted(f.name for f in folder.glob("sweep-*.html"))) if folder.is_dir() else ()
        if vr.result["design"]["kind"] == "manipulator":
            from workbench.report.html_manipulator import manipulator_page

            write_text_atomic(page, manipulator_page(vr, version, when, sweep_files=sweeps))
        else:
            write_text_atomic(page, html.design_page(vr, version, when, sweep_files=sweeps))
        checks = vr.result["checks"]
        run = {
            "name": name,
            "title": vr.result["design"]["title"],
            "passed": vr.result["passed"],
            "checks": len(checks),
            "checks_passed": sum(c["passed"] for c in checks),
            "time": when.strftime("%Y-%m-%d %H:%M:%S UTC"),
            "version": version,
        }
        write_text_atomic(folder / "run.json", json.dumps(run, indent=2) + "\n")
        rebuild_index(out)
    return page


def rebuild_index(out: Path) -> None:
    """reports/index.html from every reports/*/run.json."""
    from workbench.report import html

    entries = []
    for f in sorted(Path(out).glob("*/run.json")):
        try:
            entries.append(json.loads(f.read_text()))
        except (OSError, ValueError):
            continue
    write_text_atomic(Path(out) / "index.html", html.index_page(entries))


def publish_sweep(out: Path, sw, summary: dict, version: str) -> tuple[Path, Path]:
    """Write OUT/<name>/sweep-<scenario>.csv and its figures, sweep-<scenario>.html."""
    from workbench.report import html

    folder = Path(out) / sw.design
    csv_path = folder / f"sweep-{sw.scenario}.csv"
    page = folder / f"sweep-{sw.scenario}.html"
    write_text_atomic(csv_path, sw.csv())
    asset = Path(out) / html.ASSET
    if not asset.is_file():
        write_text_atomic(asset, html.plotly_js())
    write_text_atomic(page, html.sweep_page(sw, summary, version))
    return csv_path, page
