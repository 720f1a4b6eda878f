"""``design`` for a rigid manipulator (Hwang 1985): the arm, C, the joint path, the
reference model (21)/(39)–(45) and the adaptation gains (51), as one result."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from workbench.plants.manipulator import (
    ArmExpressions,
    ManipulatorParams,
    dynamics_48,
    inverse_dynamics,
    manipulator_expressions,
    manipulator_functions,
)
from workbench.synthesis.mrac import ReferenceModel, reference_model
from workbench.synthesis.trajectory import JointPath, Reference, joint_path, reference

__all__ = ["ManipulatorDesign", "manipulator_design", "arm_params"]


def arm_params(arm) -> ManipulatorParams:
    """The ``[arm]`` table of a manipulator design as :class:`ManipulatorParams` (SI)."""
    return ManipulatorParams(
        a=arm.a,
        s=arm.s,
        alpha=arm.alpha,
        offset=arm.offset,
        masses=arm.masses,
        com=arm.com,
        gyration=arm.gyration,
        gravity=arm.gravity,
        hand=arm.hand,
    )


@dataclass(frozen=True, eq=False)
class ManipulatorDesign:
    """Everything ``workbench design`` computes for a manipulator design file.

    Attributes
    ----------
    spec
        The validated design file.
    params
        Table 1 as :class:`ManipulatorParams`.
    expressions, functions
        The dynamics (1) symbolically and as casadi functions (with the load at the hand).
    reference_model
        A_M, P of (40) beside the Lyapunov solution, (42)'s residual, τ of (45).
    reference, path
        The desired motion along C and the joint motion q_d(t) that realises it.
    check_48
        max |Lagrangian − (48)| over sample states (I, c, g), the cross-check of (48).
    """

    spec: object
    params: ManipulatorParams
    expressions: ArmExpressions
    functions: dict
    reference_model: ReferenceModel
    reference: Reference
    path: JointPath
    check_48: dict
    rnea: tuple  # (q, q̇, q̈, m_L, τ) of :func:`workbench.plants.manipulator.inverse_dynamics`
    warnings: tuple[str, ...] = field(default_factory=tuple)
    paper: tuple = ()  # the paper comparison (workbench.paper.PaperRow), attached by design()
    quantities: dict | None = None  # the named quantities (the JSON contract), built once by the design stage

    @cached_property
    def ap(self) -> np.ndarray:
        """A_p1, A_p2 of (17) along the desired motion (for the full law (38))."""
        from workbench.control.hwang import ap_along_path

        return ap_along_path(self, self.path, self.reference)

    def step_function(self):
        """The engine's step for this design and its ``init`` (built once: :func:`workbench.sim.manipulator.engine_step`)."""
        if "_step" not in self.__dict__:
            from workbench.sim.manipulator import engine_step

            self.__dict__["_step"] = engine_step(self)
        return self.__dict__["_step"]

    def varied(self, values: dict) -> ManipulatorDesign:
        """The design with the path's sweep variables (``speed``, ``blend``) at ``values``, on this design's
        compiled step (unchecked: the sweep checked the range's ends)."""
        tr = self.spec.trajectory
        if "blend" in values:
            tr = tr.with_blend(values["blend"], self.spec.path)
        if "speed" in values:
            tr = tr.at_speed(values["speed"])
        new = manipulator_design(replace(self.spec, trajectory=tr), check=False, arm=self)
        new.__dict__["_step"] = self.step_function()  # built once, on this design (a sweep's worker: its first sample)
        return new

    def retimed(self, duration: float) -> ManipulatorDesign:
        """The same design with the move taking ``duration`` s (ramps scaled alike).

        The engine's step reads the path as samples, so it depends on the arm, the gains and
        the period only: the retimed design shares it (compiled once).
        """
        spec = replace(self.spec, trajectory=self.spec.trajectory.retimed(duration))
        new = manipulator_design(spec, check=False, arm=self)
        new.__dict__["_step"] = self.step_function()
        return new


def _check_48(p: ManipulatorParams, F: dict) -> dict:
    """The derived dynamics against (48) as printed (with its c_1 reading), at fixed states."""
    rng = np.random.default_rng(1985)
    worst = {"I": 0.0, "c": 0.0, "g": 0.0}
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 3)
        dq = rng.normal(scale=2.0, size=3)
        I4, c4, g4 = dynamics_48(q, dq, p)
        worst["I"] = max(worst["I"], float(np.max(np.abs(np.asarray(F["I"](q)) - I4))))
        worst["c"] = max(worst["c"], float(np.max(np.abs(np.asarray(F["c"](q, dq)).ravel() - c4))))
        worst["g"] = max(worst["g"], float(np.max(np.abs(np.asarray(F["g"](q)).ravel() - g4))))
    return worst


def manipulator_design(spec, *, progress=None, check: bool = True, arm: ManipulatorDesign | None = None) -> ManipulatorDesign:
    """Compute the arm, C and its joint path, and the reference model of a manipulator design.

    ``arm``: a design of the same arm (``spec.arm``) whose parameters, casadi functions, expressions and
    Newton–Euler dynamics are taken as they are (a varied or retimed design: only the path changes).

    Raises
    ------
    DesignError
        C leaves the reachable workspace or passes a singular pose (where on C).
    """
    p = arm_params(spec.arm) if arm is None else arm.params
    F = manipulator_functions(p) if arm is None else arm.functions
    if progress:
        progress("dynamics and trajectory", 0.3)
    m = spec.model
    rm = reference_model(m.lam1, m.lam2, m.gam1, m.gam2)
    ctl = spec.controller
    tr = spec.trajectory
    n = int(round((tr.duration + tr.hold) / ctl.period)) + 1
    t = np.arange(n) * ctl.period
    ref = reference(tr, t)
    path = joint_path(F, ref, tr.elbow, tr.max_condition, file=spec.path)
    if progress:
        progress("dynamics and trajectory", 1.0)
    return ManipulatorDesign(
        spec=spec,
        params=p,
        expressions=manipulator_expressions(p) if arm is None else arm.expressions,
        functions=F,
        reference_model=rm,
        reference=ref,
        path=path,
        check_48=_check_48(p, F) if check else {},
        rnea=inverse_dynamics(p) if arm is None else arm.rnea,
    )
