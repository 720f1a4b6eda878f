"""The JSON contract (docs/reference/json.md, "JSON contract"): the records serialised, nothing computed.

``design --json`` is :func:`design_to_dict`, ``verify --json`` :func:`verify_to_dict`;
both only arrange what the stages computed (the named quantities, the paper rows, the
check results) and never run design or simulation code.
"""

from __future__ import annotations

import json

from workbench.quantities import clean

__all__ = ["design_to_dict", "verify_to_dict", "dumps"]


def design_to_dict(result) -> dict:
    """A design result (of any kind) as the JSON object of ``workbench design --json``."""
    return {**result.quantities, "paper": [r.to_dict() for r in result.paper]}


def verify_to_dict(vr, report: str | None = None) -> dict:
    """A :class:`workbench.stages.verify.VerifyResult` as the JSON object of ``workbench verify --json``;
    ``report``: the HTML page's path, when one was written."""
    return {
        **vr.quantities,
        "paper": [r.to_dict() for r in vr.design.paper],
        "checks": [clean(c.to_dict()) for c in vr.checks],
        "passed": vr.passed,
        "report": report,
    }


def dumps(d: dict) -> str:
    """Serialise deterministically (same object → same bytes)."""
    return json.dumps(d, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
