"""The experiments a controller runs (Sec. 6): their phases, as a schedule in inner steps.

``move``: one commanded move, feedforward plus feedback from the start. ``four-phase``
(Sec. 6.2.3, Fig. 17; the general scheme only): 1 open loop with the nominal
feedforward while the payload is estimated, 2 tuned feedback back to the start, 3 the
tuned feedforward, 4 tuned feedback at the goal. A scenario's ``experiment`` names
one of :data:`EXPERIMENTS` (validated when the file is read).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MOVE", "FOUR_PHASE", "IDENTIFICATION", "Schedule", "Experiment", "EXPERIMENTS", "identification_schedule"]

#: The experiments' numbers in the compiled engine (this file is one of its sources). IDENTIFICATION:
#: the outer loop open, θ_mr the excitation (:mod:`workbench.sim.excitation`; not a closed-loop scenario).
MOVE, FOUR_PHASE, IDENTIFICATION = 0, 1, 2


@dataclass(frozen=True)
class Schedule:
    """When each phase of an experiment starts, in inner steps.

    Attributes
    ----------
    experiment
        Its name; ``code`` its number in the compiled engine.
    k_est
        The step whose payload estimate tunes the controller (Sec. 5.2).
    k2, k3
        The starts of phases 3 and 4 of the four-phase experiment (−1 for a move).
    k_eval
        The step from which the tip's figures are taken (the evaluated move's start).
    phases
        (label, start step) of each phase.
    """

    experiment: str
    code: int
    k_est: int
    k2: int
    k3: int
    k_eval: int
    phases: tuple[tuple[str, int], ...]

    def tip_reference(self, ref_tip: np.ndarray, N: int, distance: float) -> np.ndarray:
        """The tip's reference over N steps from the profile filtered once (``ref_tip``)."""
        if self.code != FOUR_PHASE:
            return ref_tip[:N]
        ks = np.arange(N)
        tip_ref = np.where(ks < self.k_est, ref_tip[:N], 0.0)
        tip_ref = np.where((ks >= self.k2) & (ks < self.k3), ref_tip[np.clip(ks - self.k2, 0, None)], tip_ref)
        return np.where(ks >= self.k3, distance, tip_ref)


@dataclass(frozen=True)
class Experiment:
    """An experiment: ``schedule(scenario, Ti, move_duration)`` gives its phases."""

    name: str
    code: int
    general_scheme_only: bool

    def schedule(self, sc, Ti: float, move_duration: float) -> Schedule:
        k_est = int(round(sc.estimation_time / Ti))
        if self.code == FOUR_PHASE:
            k2 = k_est + int(round(sc.return_time / Ti))
            k3 = k2 + int(round(move_duration / Ti))
            phases = (
                ("1: open loop, estimating", 0),
                ("2: tuned feedback, return", k_est),
                ("3: tuned feedforward", k2),
                ("4: tuned feedback", k3),
            )
            return Schedule(self.name, self.code, k_est, k2, k3, k2, phases)
        return Schedule(self.name, self.code, k_est, -1, -1, 0, (("move", 0),))


#: Every experiment by its name in a design file.
EXPERIMENTS: dict[str, Experiment] = {
    e.name: e for e in (Experiment("move", MOVE, False), Experiment("four-phase", FOUR_PHASE, True))
}


def identification_schedule(N: int) -> Schedule:
    """The identification experiment over N inner steps: one phase, nothing tuned (k_est = N)."""
    return Schedule("identification", IDENTIFICATION, N, -1, -1, 0, (("identification: inner loop closed, outer open", 0),))
