"""The QP feedforward's re-solve at the estimate, in C: what a four-phase scenario with
``feedforward = "qp"`` runs at its tuning tick (``workbench/export/c/wb.c``, its section "The QP
feedforward", compiled in when ``<PREFIX>_QP_N > 0``; this module writes its constants).

The same two steps as the engine (:func:`workbench.control.qp_feedforward.retuned_qp`):
the QP of :func:`~workbench.control.qp_feedforward.qp_problem` posed at the estimated tip
mass (the sampled beam (14) by the exact ZOH — a Taylor series with scaling and squaring
here, scipy's Padé in the engine: both exact to rounding —, the tip's impulse responses at
the four tracking instants of each period, P = 2(GᵀG + w·ΔᵀΔ), q = −2Gᵀr, the rest
conditions), then solved exactly by Goldfarb–Idnani's dual active-set method from the
nominal optimum's active set (:mod:`workbench.control.qp_solver`, step for step: the same
violated constraint, the same ratio test, the state recomputed from the working set after
each full step), and the final KKT solve refined with double-double residuals: the same
loops in the same order as the engine's kernels: on the same data, the same bits; the data (the
estimate, the model at it) carry the last bits of sums that move with the CPU, so the commands
agree with the engine's to the QP's conditioning (tests/test_export.py). Always in double (a
float library's QP too: its KKT system has a condition number near 1e5).

Fixed-size workspace in the state (no malloc): P, its Cholesky factor, P⁻¹ times each
working row, the Schur complement: about 4·QN² doubles (QN the longest horizon).
"""

from __future__ import annotations

import numpy as np

from workbench.control.qp_solver import DEPENDENT, MAX_STEPS_PER_VARIABLE, REFINE, SUBSTEPS, TOL

__all__ = ["qp_defines", "c_real"]


def c_real(x: float) -> str:
    """A C constant for ``x`` (INFINITY for an unbounded bound)."""
    x = float(x)
    if np.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(x)


def qp_defines(P: str) -> str:
    """The QP solver's constants for ``<prefix>_config.h``: the engine's own
    (:mod:`workbench.control.qp_solver`), so the C and the engine cannot drift apart."""
    sub = ", ".join(repr(float(f)) for f in SUBSTEPS)
    return (
        f"#define {P}_QP_TOL {TOL!r}  /* a constraint is violated below its bound by more than this, rad */\n"
        f"#define {P}_QP_DEPENDENT {DEPENDENT!r}  /* n_p in the working rows' span: z'n_p <= this x n_p'P^-1 n_p */\n"
        f"#define {P}_QP_REFINE {REFINE}  /* rounds of refinement of the final KKT solve */\n"
        f"#define {P}_QP_STEPS {MAX_STEPS_PER_VARIABLE}  /* steps per variable before the solve is given up */\n"
        f"#define {P}_QP_SUBSTEPS {sub}  /* the tracking instants within a period, in periods */\n"
    )
