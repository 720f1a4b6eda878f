"""The names a design file uses for the flexible arm's controllers and feedforwards, declared once,
with what each one means to the code that runs it (issue 32: no method name is compared outside a
registry). The file's rules take their choices from here; the design, the engine, the checks and the
pages read the flags.

- :data:`CONTROLLERS` — a scenario's ``controller``: ``nominal`` (the design's gains throughout) or
  ``adaptive`` (the payload estimate retunes the outer loop, Sec. 5).
- :data:`FEEDFORWARDS` — a scenario's ``feedforward``: ``analytic`` (the filter of (11)/(12)) or
  ``qp`` (the constraint-aware feedforward, re-solved when the estimate retunes).
- :data:`FEEDFORWARD_METHODS` — ``[feedforward] method``: what the design computes (``analytic``,
  ``qp``, ``both``).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ControllerKind", "FeedforwardKind", "CONTROLLERS", "FEEDFORWARDS", "FEEDFORWARD_METHODS"]


@dataclass(frozen=True)
class ControllerKind:
    name: str
    adaptive: bool  # the payload estimate retunes the outer loop (Sec. 5.2)


@dataclass(frozen=True)
class FeedforwardKind:
    name: str
    qp: bool  # the constraint-aware QP feedforward (workbench.control.qp_feedforward)
    analytic: bool = False  # the filter of (11)/(12) (workbench.synthesis.feedforward)


CONTROLLERS = {c.name: c for c in (ControllerKind("nominal", adaptive=False), ControllerKind("adaptive", adaptive=True))}
#: A scenario's feedforward source.
FEEDFORWARDS = {f.name: f for f in (FeedforwardKind("analytic", qp=False, analytic=True), FeedforwardKind("qp", qp=True))}
#: What ``[feedforward] method`` makes the design compute.
FEEDFORWARD_METHODS = {
    f.name: f
    for f in (
        FeedforwardKind("analytic", qp=False, analytic=True),
        FeedforwardKind("qp", qp=True),
        FeedforwardKind("both", qp=True, analytic=True),
    )
}
