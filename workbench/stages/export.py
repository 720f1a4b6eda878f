"""The export stage: the verified design's controllers as C (:func:`export`, by the design's kind), and the
exported library measured on this machine (:func:`measure_export`).

The library measured on this machine: its code and state size and the cost of ``step``.

``workbench export`` compiles what it wrote with gcc -std=c99 -O2 and runs the replay harness's timing
mode (``workbench/export/c/wb_timing.h``) over every exported scenario's record: every tick's
recorded inputs, WB_TIMING_REPS (200) repetitions, the best repetition's median and worst tick. The headline
figures are the first scenario's; ``scenarios`` has each one's, and ``worst_tick`` the slowest tick of
any (a scenario's tuning tick can be far slower than the rest: the QP feedforward's re-solve). The code size
is ``size``'s text (code and const tables) of the library's objects (the harness not counted), the state ``sizeof`` of the
state struct. This machine is not the target: the figures say what the step costs against its base
period here, and a real-time engineer re-measures on the target with the same ``--time`` mode.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

from workbench.export import PRECISIONS, ExportResult, check_prefix

__all__ = ["measure", "measure_export", "check_exportable", "export"]


def measure(files: dict[str, str], prefix: str, records: dict[str, str], base_period: float) -> dict:
    """Compile ``files`` and time ``step`` over each scenario's record in ``records`` (name → CSV text,
    the first is the headline; module docstring); ``{"measured": false, "why": …}`` when gcc is not here
    or the build fails."""
    gcc, size = shutil.which("gcc"), shutil.which("size")
    if gcc is None:
        return {"measured": False, "why": "no gcc on this machine"}
    srcs = sorted(f for f in files if f.endswith(".c"))
    lib = [f for f in srcs if not f.endswith("_replay.c")]
    with tempfile.TemporaryDirectory(prefix="workbench-export-") as tmp:
        d = Path(tmp)
        for name, text in files.items():
            (d / name).write_text(text)
        for f in srcs:  # each source compiled once: its object is both measured and linked
            p = subprocess.run([gcc, "-std=c99", "-O2", "-c", f, "-o", f + ".o"], cwd=d, capture_output=True, text=True)
            if p.returncode != 0:
                first = next((ln for ln in p.stderr.splitlines() if "error" in ln), p.stderr.strip()[:200] or "failed")
                return {"measured": False, "why": f"gcc: {first}"}
        subprocess.run([gcc, *(f + ".o" for f in srcs), "-lm", "-o", "replay"], cwd=d, check=True, capture_output=True)
        code = data = None
        if size is not None:
            rows = subprocess.run(
                [size, *(f + ".o" for f in lib)], cwd=d, check=True, capture_output=True, text=True
            ).stdout.splitlines()[1:]
            code = sum(int(r.split()[0]) for r in rows)
            data = sum(int(r.split()[1]) + int(r.split()[2]) for r in rows)
        each = {}
        for scenario, csv_text in records.items():
            r = subprocess.run([str(d / "replay"), scenario, "--time"], input=csv_text, cwd=d, capture_output=True, text=True)
            if r.returncode != 0:
                return {"measured": False, "why": f"the timing run failed: {r.stderr.strip()[:200]}"}
            n, med, worst, state, _ = r.stdout.split()
            each[scenario] = {"ticks": int(n), "step_ns_median": float(med), "step_ns_worst": float(worst)}
    scenario = next(iter(records))
    n, med, worst = each[scenario]["ticks"], each[scenario]["step_ns_median"], each[scenario]["step_ns_worst"]
    slowest = max(each, key=lambda k: each[k]["step_ns_worst"])
    return {
        "measured": True,
        "compiler": "gcc -std=c99 -O2 (the machine that exported it, not the target)",
        "scenario": scenario,
        "ticks": int(n),
        "step_ns_median": float(med),
        "step_ns_worst": float(worst),
        "state_bytes": int(state),
        "text_bytes": code,  # code and const tables (the scenarios' references)
        "data_bytes": data,
        "base_period_s": base_period,
        "worst_fraction_of_period": float(worst) * 1e-9 / base_period,
        "scenarios": each,
        "worst_tick": {
            "scenario": slowest,
            "step_ns": each[slowest]["step_ns_worst"],
            "fraction_of_period": each[slowest]["step_ns_worst"] * 1e-9 / base_period,
        },
    }


def measure_export(vr, r) -> dict:
    """:func:`measure` of the export ``r`` (:class:`~workbench.export.ExportResult`) of the verified design ``vr``:
    over the records of its exported scenarios, against the period its ``step`` is called at."""
    from workbench import kinds
    from workbench.report.traces import trace_csv

    runs = {x.name: x for x in vr.runs}
    records = {name: trace_csv(runs[name]) for name in r.scenarios}
    return measure(r.files, r.prefix, records, kinds.of(vr).base_period(vr.design.spec))


def check_exportable(spec) -> None:
    """Refuse, before anything is verified, a design whose controllers cannot be exported."""
    from workbench import kinds
    from workbench.errors import OptionError

    reason = kinds.of(spec).export_refusal(spec)
    if reason:
        raise OptionError(f"design '{spec.meta.name}': {reason}", key="export", expected="a flexible-arm design with scenarios")


def export(vr, *, prefix: str | None = None, precision: str = "double", version: str = "") -> ExportResult:
    """The controllers of a verified design (:func:`workbench.stages.verify`) as C99 sources.

    Parameters
    ----------
    vr
        The verify result: its scenario runs carry the controllers the engine ran.
    prefix
        Names of the C functions and types (default: the design's name, '-' → '_').
    precision
        ``double`` or ``float`` (the type of every real of the library).
    """
    from workbench import kinds
    from workbench.errors import OptionError

    if precision not in PRECISIONS:
        raise OptionError(f"'{precision}' is not a precision", key="--precision", expected="double or float")
    prefix = prefix or vr.name.replace("-", "_")
    check_prefix(prefix)
    if not vr.passed:
        failed = ", ".join(c.name for c in vr.checks if not c.passed)
        raise OptionError(
            f"design '{vr.name}' does not verify (failed: {failed})", key="export", expected="a design whose checks pass"
        )
    files, done, skipped = kinds.of(vr).export_sources(vr, prefix, precision, version)
    return ExportResult(vr.name, prefix, precision, files, done, skipped)
