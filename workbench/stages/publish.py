"""Writing the outputs of ``verify`` and ``sweep``: JSON, time series, the HTML pages and the index.

Every file is staged in the run's :class:`~workbench.report.files.Transaction`
(temporary files renamed into place together when the whole run has succeeded),
so a crash, a kill, Ctrl-C or a concurrent run never leaves a half-written page
over a good one, nor one design's new files beside another's old ones.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path

from workbench import kinds
from workbench.report.files import Transaction
from workbench.report.jsonout import dumps, verify_to_dict
from workbench.report.traces import excitation_csv, trace_csv

__all__ = ["publish_verify", "publish_sweep", "publish_identify", "rebuild_index"]


def publish_verify(tx: Transaction, out: Path, vr, version: str, report: bool = True, export: dict | None = None) -> dict:
    """Write OUT/<name>/verify.json, scenario CSVs and (with ``report``) the HTML page.

    Returns the JSON object written (its ``report`` key names the page, or is null).
    Nothing is written into ``vr``: the JSON is :func:`verify_to_dict` of it, with ``export`` (the
    manifest of ``workbench export``, when this run made one) under its key ``export``.
    """
    from workbench.report import page_parts

    out = Path(out)
    name = vr.name
    folder = out / name
    page = folder / "index.html" if report else None
    d = verify_to_dict(vr, report=str(page) if page else None)
    if export is not None:
        d["export"] = export
    tx.owns(folder, "scenario-*.csv")  # the CSVs of this run's scenarios, no other
    for run in vr.runs:
        tx.write_text(folder / f"scenario-{run.name}.csv", trace_csv(run))
    from workbench.spec.units import declared_units

    torque = declared_units(getattr(vr.design.spec.meta, "units", "")).torque or "torque"
    for run in vr.excitations:  # identification experiments: the record identify reads
        tx.write_text(folder / f"scenario-{run.name}.csv", excitation_csv(run, torque))
    tx.write_text(folder / "verify.json", dumps(d))
    if report:
        asset = out / page_parts.ASSET
        js = page_parts.plotly_js()
        if tx.staged_text(asset) is None and (not asset.is_file() or asset.stat().st_size != len(js.encode())):
            tx.write_text(asset, js)
        when = datetime.now(UTC)
        sweeps = tuple(sorted(f.name for f in folder.glob("sweep-*.html"))) if folder.is_dir() else ()
        tx.write_text(page, kinds.of(vr).page(vr, d, version, when, sweeps))
        checks = d["checks"]
        run = {
            "name": name,
            "title": d["design"]["title"],
            "passed": d["passed"],
            "checks": len(checks),
            "checks_passed": sum(c["passed"] for c in checks),
            "warnings": len(d.get("warnings", [])),
            "worst_warning": worst_warning(d.get("warnings", [])),
            "time": when.strftime("%Y-%m-%d %H:%M:%S UTC"),
            "version": version,
        }
        tx.write_text(folder / "run.json", json.dumps(run, indent=2) + "\n")
        tx.before_commit(("index", out), lambda t, out=out: rebuild_index(t, out))
    return d


#: What makes a warning worse than another, worst first: the loop analysed is not the loop that ran, or
#: is not stable; then numerical trouble; the rest in their order.
WARNING_SEVERITY = ("unstable", "exceeds", "saturat", "ill-conditioned", "inaccurate")


def worst_warning(warnings) -> str | None:
    """The warning the index shows beside PASS/FAIL (None: none)."""
    ws = list(warnings)
    if not ws:
        return None
    rank = lambda w: next((i for i, k in enumerate(WARNING_SEVERITY) if k in w), len(WARNING_SEVERITY))  # noqa: E731
    return min(ws, key=rank)


def rebuild_index(tx: Transaction, out: Path) -> None:
    """reports/index.html from every reports/*/run.json (those this run stages included)."""
    from workbench.report import html

    found = set(Path(out).glob("*/run.json")) | {p for p in tx.staged() if p.name == "run.json" and p.parent.parent == Path(out)}
    entries = []
    for f in sorted(found):
        try:
            text = tx.staged_text(f)
            entries.append(json.loads(text if text is not None else f.read_text()))
        except (OSError, ValueError):
            continue
    tx.write_text(Path(out) / "index.html", html.index_page(entries))


def sweep_csv_path(out: Path, design: str, scenario: str) -> Path:
    """Where ``workbench sweep`` writes a scenario's samples: OUT/<name>/sweep-<scenario>.csv."""
    return Path(out) / design / f"sweep-{scenario}.csv"


class SweepCsv:
    """The sweep CSV written chunk by chunk as the samples finish (:func:`workbench.stages.sweep.sweep`'s
    ``sink``), never held whole: staged in ``tx`` and renamed into place with the rest at the commit.
    Interrupted, :meth:`keep_incomplete` keeps the chunks done, whole rows only, under a name that says so."""

    def __init__(self, tx: Transaction, path: Path, names: list[str]) -> None:
        self.tx, self.path, self.names = tx, Path(path), list(names)
        self._fh = tx.stream(self.path)
        self._mark = (0, 0)  # (bytes, rows) of the whole chunks written: one store, so an interrupt sees both

    @property
    def rows(self) -> int:
        """The samples written so far (whole chunks)."""
        return self._mark[1]

    def write(self, chunk) -> None:
        from workbench.stages.sweep import csv_header, csv_rows

        text = csv_rows(chunk.params, chunk.figures, chunk.checks, chunk.passed)
        if self.rows == 0:
            text = csv_header(self.names, chunk.figures, chunk.checks) + text
        self._fh.write(text)
        self._fh.flush()
        self._mark = (self._fh.tell(), self.rows + len(chunk.passed))

    def close(self) -> None:
        """Flush, sync and close the staged file (a second call does nothing)."""
        self._fh.close()

    def keep_incomplete(self) -> Path | None:
        """After an interrupt: the chunks done, in sample order, as ``sweep-<scenario>.incomplete.csv``
        (the complete CSV of an earlier run, if any, untouched); None when no chunk was done."""
        self._fh.truncate(self._mark[0])  # a chunk being written when the interrupt came: not kept
        self._fh.close()
        if self.rows == 0:
            return None
        return self.tx.keep_as(self.path, self.path.with_name(self.path.stem + ".incomplete.csv"))


def publish_sweep(tx: Transaction, out: Path, sw, summary: dict, version: str, csv_staged: bool = False) -> tuple[Path, Path]:
    """Write OUT/<name>/sweep-<scenario>.csv (unless ``csv_staged``: a :class:`SweepCsv` wrote it) and its
    figures, sweep-<scenario>.html; an earlier interrupted run's ``.incomplete.csv`` of the scenario goes."""
    from workbench.report import html, page_parts

    folder = Path(out) / sw.design
    csv_path = sweep_csv_path(out, sw.design, sw.scenario)
    page = folder / f"sweep-{sw.scenario}.html"
    if not csv_staged:
        tx.write_text(csv_path, sw.csv())
    tx.owns(folder, f"sweep-{sw.scenario}.incomplete.csv")
    asset = Path(out) / page_parts.ASSET
    if not asset.is_file() and tx.staged_text(asset) is None:
        tx.write_text(asset, page_parts.plotly_js())
    tx.write_text(page, html.sweep_page(sw, summary, version))
    return csv_path, page


def publish_identify(tx: Transaction, out: Path, ident, version: str) -> dict:
    """Write OUT/<name>-identified/: the identified design (the text of the design it completes, with
    its [arm] and [motor] replaced), the [arm]/[motor] fragment, identify.json and identify.html.
    Returns the JSON object written (with the paths of the files)."""
    from workbench.identification.design_file import fragment, identified_name
    from workbench.report import page_parts
    from workbench.report.identify import identify_page, identify_to_dict

    name = identified_name(ident)
    folder = Path(out) / name
    d = identify_to_dict(ident)
    d["files"] = {
        "design": str(folder / f"{name}.toml"),
        "fragment": str(folder / "arm-motor.toml"),
        "json": str(folder / "identify.json"),
        "page": str(folder / "identify.html"),
    }
    if not ident.design_text:  # every Identification from identify_file() carries its checked text
        raise ValueError("an Identification without its checked design text (made by identify_file())")
    tx.write_text(folder / f"{name}.toml", ident.design_text)  # checked physical by identify (the library)
    tx.write_text(folder / "arm-motor.toml", fragment(ident))
    from workbench.errors import collected_warnings

    with collected_warnings() as caught:  # numpy's warnings on a degenerate record: into the result, not stderr
        page = identify_page(ident, d, version, datetime.now(UTC))
        if caught:
            d["warnings"] = [*d.get("warnings", []), *caught]
            page = identify_page(ident, d, version, datetime.now(UTC))
    tx.write_text(folder / "identify.json", dumps(d))
    asset = Path(out) / page_parts.ASSET
    if not asset.is_file() and tx.staged_text(asset) is None:
        tx.write_text(asset, page_parts.plotly_js())
    tx.write_text(folder / "identify.html", page)
    return d
