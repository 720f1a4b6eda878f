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
- :data:`OUTER_METHODS` — ``[outer] method``: ``continuous`` (the LQR (13) on the arm's model (14), the
  paper's) or ``sampled`` (the same cost minimised on the whole sampled loop that runs).
- :data:`ADAPTATION_LAWS` — a manipulator scenario's ``law`` (Hwang 1985): ``full`` (38),
  ``simplified`` (47), ``fixed`` gains (32); :data:`LENGTH_UNITS` its controller's length unit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "ControllerKind", "FeedforwardKind", "CONTROLLERS", "FEEDFORWARDS", "FEEDFORWARD_METHODS", "OuterMethod", "OUTER_METHODS",
    "AdaptationLaw", "ADAPTATION_LAWS",
    "LAWS", "LENGTH_UNITS", "FIXED_GAINS", "law_flags",
]  # fmt: skip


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


@dataclass(frozen=True)
class OuterMethod:
    """How ``[outer]``'s Λ is designed."""

    name: str
    on_the_loop: bool  # Λ minimises (13)'s cost on the whole sampled loop (workbench.synthesis.sampled_lqr)


#: What ``[outer] method`` designs Λ by.
OUTER_METHODS = {m.name: m for m in (OuterMethod("continuous", on_the_loop=False), OuterMethod("sampled", on_the_loop=True))}


@dataclass(frozen=True)
class AdaptationLaw:
    """One of the controller's laws: whether the gains adapt (38)/(47) and whether (38)'s I_e, A_p enter."""

    name: str
    equation: str
    adapts: bool
    full: bool


#: The registry of the laws a scenario names (``law = …``): the engine, the export and the tables read it.
ADAPTATION_LAWS = {
    law.name: law
    for law in (
        AdaptationLaw("full", "(38)", adapts=True, full=True),
        AdaptationLaw("simplified", "(47)", adapts=True, full=False),
        AdaptationLaw("fixed", "(32): K_p = A_1, K_v = A_2, k = 0", adapts=False, full=False),
    )
}
#: The baseline every study and comparison runs beside the adaptive laws.
FIXED_GAINS = "fixed"
#: A manipulator scenario's laws, in the registry's order.
LAWS = tuple(ADAPTATION_LAWS)
#: The length units a manipulator's controller may express δr_s, δṙ_s and v in, with their size in m.
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def law_flags(laws) -> tuple[np.ndarray, np.ndarray]:
    """The engine's per-member (adapt, full) flags of the laws named (registry :data:`ADAPTATION_LAWS`)."""
    return (
        np.array([1.0 if ADAPTATION_LAWS[x].adapts else 0.0 for x in laws]),
        np.array([1.0 if ADAPTATION_LAWS[x].full else 0.0 for x in laws]),
    )
