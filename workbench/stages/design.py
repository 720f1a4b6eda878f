"""The design stage: a design file's models, gains, filters and controllers, of whatever kind, with
the warnings raised on the way and the comparison with the paper's numbers (``workbench design``)."""

from __future__ import annotations

from workbench.spec.schema import DesignSpec
from workbench.synthesis.pipeline import DesignResult

__all__ = ["design"]


def design(spec: DesignSpec, *, optimise: bool | None = None, progress=None, tune: bool = False) -> DesignResult:
    """Compute the models, gains, filters and controllers of a design, of whatever kind.

    A flexible arm gives a :class:`DesignResult` (:func:`design_flexible_arm`); a
    manipulator a :class:`workbench.synthesis.manipulator.ManipulatorDesign`. The
    design's kind (:mod:`workbench.kinds`) decides.

    Parameters
    ----------
    spec
        A validated design (:func:`workbench.load_design`).
    optimise
        Run the inner-loop optimisation (Sec. 6.1.1); default: as the file says
        (``[inner] optimise``).
    progress
        Optional callable ``progress(stage: str, fraction: float)`` for long steps.
    tune
        Meet the file's ``[tune]`` goals first (:func:`workbench.synthesis.tuning.tune`) and design
        with the tuned values (``result.tune`` says what they are: the file keeps its own).

    Returns
    -------
    DesignResult
    """
    from dataclasses import replace

    from workbench import kinds
    from workbench.errors import collected_warnings
    from workbench.paper import compare_with_paper

    tuned = None
    if tune:
        from workbench.synthesis.tuning import tune as run_tune

        spec, tuned = run_tune(spec, progress)
    kind = kinds.of(spec)
    with collected_warnings() as caught:
        res = kind.design(spec, optimise=optimise, progress=progress)
    res = replace(res, warnings=tuple(res.warnings) + tuple(caught), **({"tune": tuned} if tuned is not None else {}))
    q = kind.quantities(res)  # built once per run, carried by the record (the JSON, the checks, the pages read it)
    return replace(res, paper=compare_with_paper(q, spec.paper), quantities=q)
