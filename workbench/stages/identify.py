"""The identify stage: a recorded experiment → the identified model → a design file that ``workbench
design`` accepts (``workbench identify``). The fit itself is :func:`workbench.identification.identify`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.identification import Identification, identify
from workbench.identification.design_file import design_text, identified_name

__all__ = ["identify_file", "physical_design_text"]


def identify_file(
    data, *, spec=None, design=None, masses: int | None = None, resample: bool = False, progress=None
) -> Identification:
    """``workbench identify`` as a function: the record ``data`` (a CSV path) identified.

    Parameters
    ----------
    data
        The CSV of the experiment.
    spec
        An identification file (``ID.toml``, :mod:`workbench.spec.identification`); without it the CSV
        must be one that ``verify`` wrote (its header names its columns, units and design).
    design, masses
        Without ``spec``: the design it completes (default: the one the CSV names) and the model's
        number of masses (it must be the design's).
    resample
        Interpolate a non-uniform time column onto its median step.

    Returns
    -------
    Identification
    """
    from pathlib import Path

    from workbench.errors import OptionError
    from workbench.identification.data import read_table, record
    from workbench.spec.identification import from_verify_csv, load_identification
    from workbench.stages.load import load_design

    if spec is not None and (design is not None or masses is not None):
        raise OptionError(
            "--design and --masses are for a CSV without --spec", key="--spec", expected="the design and structure in ID.toml"
        )
    tab = read_table(data)
    if spec is not None:
        ident = load_identification(spec, resample=resample or None)
    else:
        ident = from_verify_csv(tab, masses=masses, design=str(Path(design)) if design else None, resample=resample)
    base = load_design(ident.design)
    if getattr(base, "arm", None) is None or getattr(base.arm, "stiffness", None) is None:
        raise OptionError(
            f"design '{base.meta.name}' is not a flexible arm", key="--design", expected="a flexible-arm design file"
        )
    if masses is not None and masses != base.arm.n:
        raise OptionError(f"{masses}: the design has {base.arm.n} masses", key="--masses", expected=f"{base.arm.n}")
    K = float(ident.known.get("torque_constant", base.motor.torque_constant)) if base.motor is not None else 1.0
    rec = record(tab, ident.columns, resample=ident.resample, stuck_tolerance=ident.stuck_tolerance, torque_constant=K)
    from dataclasses import replace

    result = identify(rec, base, ident, progress=progress)
    return replace(result, design_text=physical_design_text(result))  # checked physical before anything is written


def physical_design_text(ident) -> str:
    """The identified design file (:func:`design_text`), checked before anything is written: every fit
    figure a number, and the design one ``workbench design`` accepts (parsed by the design files' rules
    and designed); else :class:`~workbench.errors.SolverError` (exit 4) "the fit is not physical"."""
    from workbench.errors import SolverError, WorkbenchError, collected_warnings
    from workbench.stages.design import design
    from workbench.stages.load import parse_design

    unfit = [
        f"{part} {kind}" for part, f in ident.figures.items() for kind, v in f["outputs"].items()
        if not np.isfinite(v.get("fit_percent", np.nan))
    ]  # fmt: skip
    if unfit:
        raise SolverError(
            f"the fit is not physical: the model's fit of {', '.join(unfit)} is not a number", file=ident.record.file,
            expected="a record in the units its header states",
        )  # fmt: skip
    text = design_text(ident, Path(ident.design.path).read_text(encoding="utf-8"))
    where = f"{identified_name(ident)}.toml"
    try:
        with collected_warnings():
            design(parse_design(text, where), optimise=False)
    except WorkbenchError as exc:
        raise SolverError(
            f"the fit is not physical: {exc.message}", file=where, expected="a record that excites the arm, in its units"
        ) from None
    return text
