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

from workbench import kinds
from workbench.report.terminal import cpx_list, escaped, fmt, grid, is_pair, kv_table, or_dash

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
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    columns = (TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=True) as p:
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
    kinds.get(meta["kind"]).design_tables(console, d)
    if "tune" in d:
        _tune_tables(console, d["tune"])


def _tune_tables(console: Console, t: dict) -> None:
    """What ``design --tune`` reached: the goals (achieved, and the achievement a ≥ 1), the values to put in the file."""
    rows = [
        (goal, fmt(t["achieved"][goal], 5) + ("°" if goal.endswith("phase_margin") else ""), fmt(a, 3), "binds" if goal == t["binding"] else "")
        for goal, a in t["achievement"].items()
    ]  # fmt: skip
    console.print(
        kv_table(
            f"Tuning goals: all met ({t['evaluations']} loops analysed)", [(g, v, f"a = {a} {b}".strip()) for g, v, a, b in rows]
        )
    )
    vals = [(k, fmt(v, 6), f"file: {fmt(t['start'][k], 6)}") for k, v in t["values"].items()]
    console.print(kv_table("Tuned values (the design above uses them; put them in the file to keep them)", vals))


def verify_tables(console: Console, d: dict) -> None:
    """Scenario figures and check results of one design."""
    meta = d["design"]
    status = "[green]PASS[/green]" if d["passed"] else "[red]FAIL[/red]"
    console.print(f"{status} [bold]{meta['title']}[/bold]  [dim]({meta['file']})[/dim]")
    _overrides_line(console, meta)
    kinds.get(meta["kind"]).scenario_tables(console, d)
    _check_table(console, d)
    for w in d.get("warnings", []):
        console.print(f"[yellow]warning:[/yellow] {w}", highlight=False)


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
                    escaped(c["name"]),
                    escaped(c["quantity"]),
                    escaped(vs),
                    escaped(c["limit"]),
                    "[green]pass[/green]" if c["passed"] else "[red]FAIL[/red]",
                ]
            )
        grid(console, "Checks", ["check", "quantity", "value", "limit", "result"], rows)


def sweep_summary(console: Console, s: dict, kind) -> None:
    """The sweep's counts and its worst sample (``kind``: the design's, which names what to show of it)."""
    console.print(
        f"[bold]{s['design']} / {s['scenario']}[/bold]: {s['samples']} samples in {s['wall_s']:.2f} s — "
        f"{s['stable']} stable, {s['passed']} pass every check"
        + (" (the base design read from the cache: an earlier sweep's of this file and code)" if s.get("design_cached") else "")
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
    figs = ", ".join(f"{k} {fmt(w['figures'][k], 4)}" for k in kind.sweep_shown if k in w["figures"])
    what = kind.worst_label or s["worst_key"]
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
        show = lambda v: cpx_list(v, 5) if isinstance(v, list) and v and is_pair(v[0]) else fmt(v, 5)  # noqa: E731
        ch = r["relative_change"]
        t.add_row(r["label"], show(r["a"]), show(r["b"]), "—" if ch is None else ("same" if ch == 0 else f"{100 * ch:.3g} %"))
    console.print(f"A: {d['a']}", highlight=False, markup=False)
    console.print(f"B: {b}", highlight=False, markup=False)
    console.print(t)
    if d.get("behaviour") is not None:
        rows = [
            [escaped(r["scenario"]), r["label"], fmt(r["a"], 5), fmt(r["b"], 5),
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
                (f"{head}.{k}", ", ".join(f"{or_dash(a, '{:.6g}')} ± {or_dash(b, '{:.2g}')}" for a, b in zip(flat, sf, strict=True)),
                 ", ".join(f"{x:.6g}" for x in np.ravel(np.asarray(dv[head][k], dtype=float))))
            )  # fmt: skip
    grid(console, "identified (± 1σ) beside the design's", ["quantity", "identified", "the design's"], rows)
    frows = [
        (
            part,
            kind,
            or_dash(v["fit_percent"], "{:.2f} %"),
            or_dash(v["residual_rms"], "{:.3g}"),
            or_dash(v["whiteness_outside"], "{:.0%}"),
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
    if d.get("stall_tick") is not None:
        console.print(f"the stalled tick {d['stall_tick']} {'missed its deadline' if d['stall_missed'] else 'made its deadline'}")
    console.print(
        f"scheduling: {escape(d['scheduling'])}; memory {'locked' if d['memory_locked'] else 'not locked'}; "
        f"load {d['load_before'][0]:.2f} before, {d['load_after'][0]:.2f} after, on {d['cpus']} CPUs"
    )
    same = "equal to verify's" if d["equal_to_verify"] else "differs from verify's"
    if not d["equal_to_verify"] and d.get("quantised") and not d["missed"]:
        same += " (the encoder counts: the C's last bits flip a count, and the runs part)"
    console.print(f"tip: {same} (max {d['tip_deviation']:.3g} rad)" + (f"; faults: {d['faults']} ticks" if d["faults"] else ""))
