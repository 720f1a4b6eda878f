"""The design-file text of an identification: the ``[arm]`` and ``[motor]`` fragment, and the whole
design (the design it completes with those two tables replaced), each number with its standard error."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

__all__ = ["fragment", "design_text", "identified_name"]


def safe_name(name: str) -> str:
    """A file name fit for a comment line: control characters (a newline would end the comment and
    start a TOML line) shown as their escapes, and at most 120 characters."""
    text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(name))
    return text if len(text) <= 120 else text[:117] + "…"


def _num(x: float) -> str:
    return repr(float(f"{float(x):.10g}"))


def _vec(v) -> str:
    return "[" + ", ".join(_num(x) for x in np.ravel(v)) + "]"


def _se(v) -> str:
    items = [f"{float(x):.3g}" for x in np.ravel(v)]
    return items[0] if np.ndim(v) == 0 else "[" + ", ".join(items) + "]"


def identified_name(ident) -> str:
    name = ident.design.meta.name
    return name[: 64 - len("-identified")] + "-identified"


def fragment(ident) -> str:
    """``[arm]`` and ``[motor]`` as TOML: every estimated number with its standard error in a comment."""
    e, s = ident.estimates, ident.standard_errors
    rec, motor = ident.record, ident.design.motor
    held = set(ident.spec.known)
    est = lambda key: "held (known)" if key in held else "± " + _se(s[f"motor.{key}"])  # noqa: E731
    K = ident.fit.physical.torque_constant
    rows = [
        f"# Identified by workbench identify from {safe_name(Path(rec.file).name)} ({rec.t.size} samples at {rec.period:g} s;",
        f"# outputs {', '.join(rec.kinds)}); standard errors (1σ, cluster-robust by segment) in the comments.",
        "[arm]",
        f"masses = {_vec(e['arm.masses'])}      # ± {_se(s['arm.masses'])}",
        "stiffness = ["
        + ",\n             ".join(_vec(r) for r in e["arm.stiffness"])
        + "]"
        + f"   # EI·A, ± {_se(s['arm.stiffness'])}",
        f"input = {_vec(e['arm.input'])}      # EI·B, ± {_se(s['arm.input'])}",
        f"coupling = {_vec(e['arm.coupling'])}      # h_1..h_n+1, ± {_se(s['arm.coupling'])}",
        "",
        "[motor]",
        f"inertia = {_num(e['motor.inertia'])}      # {est('inertia')}",
        f"viscous = {_num(e['motor.viscous'])}      # {est('viscous')}",
        f"torque_constant = {_num(K)}      # held (known)",
        f"coulomb = {_num(e['motor.coulomb'])}      # {est('coulomb')}",
        f"current_limit = {_num(motor.current_limit)}      # the design's (not identified)",
    ]
    return "\n".join(rows) + "\n"


_TABLE = re.compile(r"^\s*\[(?P<name>[^\[\]]+)\]\s*(#.*)?$")


def design_text(ident, source_text: str) -> str:
    """The design it completes (``source_text``) with ``[arm]`` and ``[motor]`` replaced by :func:`fragment`
    and its name made ``<name>-identified``; every other table (controllers, scenarios, checks) kept."""
    lines = source_text.splitlines()
    while lines and (
        lines[0].lstrip().startswith("#") or not lines[0].strip()
    ):  # the original's header speaks of it, not of this
        lines.pop(0)
    out, skip, placed = [], False, False
    for line in lines:
        m = _TABLE.match(line)
        if m or line.lstrip().startswith("[["):
            name = m["name"].strip() if m else ""
            skip = name in ("arm", "motor")
            if skip and not placed:
                out.append(fragment(ident).rstrip("\n"))
                out.append("")
                placed = True
        if not skip:
            out.append(line)
    text = "\n".join(out) + "\n"
    new = identified_name(ident)
    text, k = re.subn(r'(?m)^(\s*name\s*=\s*)"' + re.escape(ident.design.meta.name) + '"', rf'\g<1>"{new}"', text, count=1)
    from datetime import UTC, datetime

    when = datetime.now(UTC).strftime("%Y-%m-%d")
    title = (
        f"{ident.design.meta.title or ident.design.meta.name}, identified from {safe_name(Path(ident.record.file).name)} ({when})"
    )
    title = title.replace("\\", "\\\\").replace('"', '\\"')
    text, _ = re.subn(r'(?m)^(\s*title\s*=\s*)"(?:[^"\\]|\\.)*"', lambda m: f'{m.group(1)}"{title}"', text, count=1)
    head = (
        f"# {new}: the design {safe_name(Path(ident.design.path).name)} with its [arm] and [motor] identified from\n"
        f"# {safe_name(Path(ident.record.file).name)} (workbench identify, {when}). Its controllers are redesigned from the identified\n"
        "# model; every other table is the original's (its comments describe the original's numbers).\n\n"
    )
    return head + text
