"""``verify(spec)``: design → every scenario on the engine → every check.

Returns a :class:`VerifyResult`: the design's records, the run's named quantities (the
design's, the pole map, every scenario's figures: the registry checks read), the check
results, the scenario runs (time series) and the page's curves. Each stage builds its
own records from the previous ones; nothing is added to them afterwards. The JSON is
:func:`workbench.report.jsonout.verify_to_dict`. Nothing here prints or writes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from workbench.checks import (
    CheckResult,
    evaluate_checks,
    ignored_criteria,
)
from workbench.errors import collected_warnings
from workbench.spec.schema import DesignSpec
from workbench.synthesis.pipeline import DesignResult

__all__ = ["VerifyResult", "verify", "verify_result"]


@dataclass(frozen=True, eq=False)
class VerifyResult:
    """What ``verify`` found.

    Attributes
    ----------
    design
        The design's records (with the paper comparison, ``design.paper``).
    quantities
        The run's named quantities, read-only: the design's, ``adaptation`` (the pole map),
        ``scenarios`` (each scenario's figures), ``study`` (a manipulator's); dotted keys as
        in the JSON contract.
    checks
        Every ``[[check]]``'s result.
    runs
        The scenarios' time series (for the CSVs and the page).
    excitations
        The identification experiments' records (their CSVs are what ``workbench identify`` reads).
    curves
        What a flexible arm's page draws besides the runs (:class:`workbench.synthesis.curves.ArmCurves`).
    """

    design: DesignResult
    quantities: Mapping
    checks: tuple[CheckResult, ...]
    runs: tuple
    curves: object = None
    excitations: tuple = ()  # identification experiments' records (:class:`workbench.sim.excitation.ExcitationRun`)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def name(self) -> str:
        return self.design.spec.meta.name


def verify_result(spec, res, quantities: dict, runs, curves=None, warnings=(), excitations=(), defaults=()) -> VerifyResult:
    """The checks on the run's quantities, and the result record; ``warnings``: the run's own,
    added to the design's, with every check key the evaluation ignores; ``defaults``: the
    default checks (:func:`workbench.checks.default_checks`), evaluated after the file's."""
    ignored = [f"check '{ck.name}': {k} is ignored" for ck in spec.checks for k in ignored_criteria(ck)]
    quantities = {**quantities, "warnings": [*quantities.get("warnings", []), *warnings, *ignored]}
    checks = tuple(evaluate_checks((*spec.checks, *defaults), quantities))
    return VerifyResult(
        design=res, quantities=MappingProxyType(quantities), checks=checks, runs=tuple(runs), curves=curves,
        excitations=tuple(excitations),
    )  # fmt: skip


def verify(spec: DesignSpec, *, progress=None, optimise: bool | None = None) -> VerifyResult:
    """Design, simulate every ``[[scenario]]``, evaluate every ``[[check]]``, for a design of any kind.

    Parameters
    ----------
    spec
        A validated design (:func:`workbench.load_design`).
    progress
        Optional callable ``progress(stage: str, fraction: float)``.
    optimise
        Run the inner-loop optimisation (flexible arms); default: as the file says.

    Returns
    -------
    VerifyResult
    """
    from dataclasses import replace

    from workbench import kinds

    with collected_warnings() as caught:  # the simulations' numpy/scipy warnings go to the result, not stderr
        vr = kinds.of(spec).verify(spec, progress=progress, optimise=optimise)
    if not caught:
        return vr
    warnings = [*vr.quantities.get("warnings", []), *(w for w in caught if w not in vr.quantities.get("warnings", []))]
    return replace(vr, quantities=MappingProxyType({**vr.quantities, "warnings": warnings}))
