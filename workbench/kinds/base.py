"""What a kind of design provides: the interface every command talks to."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

__all__ = ["DesignKind", "SweepPlan"]


@dataclass(frozen=True)
class SweepPlan:
    """How a kind runs one scenario over many samples (``workbench sweep``).

    Attributes
    ----------
    design
        The design result the chunks run on.
    runner
        ``runner(design, scenario, varies, samples, start, *extra) -> {figure: array}``.
    extra
        Further positional arguments of ``runner``.
    """

    design: Any
    runner: Callable[..., dict]
    extra: tuple = ()


class DesignKind(Protocol):
    """One kind of design (a flexible arm, a manipulator, …).

    Attributes
    ----------
    name
        The ``[design] kind`` of its files.
    top_level
        The tables its files may have.
    sweep_variables
        What ``--vary`` may name on it: the command-line key → the engine's variable.
    sweep_chunk
        Samples per batch of a sweep.
    sweep_distributable
        Whether its chunks can run on a Dask cluster (they must pickle).
    sweep_prestart_workers
        Whether local workers start before the design (their work is sent to them)
        or are forked after it (and inherit it).
    worst_figure
        The figure whose largest value is a sweep's worst sample.
    key_figures
        What ``workbench compare`` puts side by side: (label with unit, dotted key of the design JSON).
    behaviour_figures
        What ``workbench compare --verify`` puts side by side for each scenario both files have: (label
        with unit, the scenario figure's key).
    """

    name: str
    top_level: tuple[str, ...]
    sweep_variables: dict[str, str]
    sweep_chunk: int
    sweep_distributable: bool
    sweep_prestart_workers: bool
    worst_figure: str
    key_figures: tuple[tuple[str, str], ...]
    behaviour_figures: tuple[tuple[str, str], ...]

    def simulate(self, spec, scenario: str, optimise=False):
        """One scenario's time series as python-control ``TimeResponseData`` (:func:`workbench.simulate`)."""

    def parse(self, root, meta, file: str):
        """The validated spec from the file's tables (``root``: a reader Table; ``meta``: [design])."""

    def design(self, spec, *, optimise: bool | None = None, progress=None):
        """The design result (models, gains, controllers)."""

    def quantities(self, result) -> dict:
        """The design's named quantities (:mod:`workbench.quantities`): the JSON contract's
        design object without the paper comparison."""

    def verify(self, spec, *, progress=None, optimise: bool | None = None):
        """Design, every scenario, every check: a :class:`workbench.stages.verify.VerifyResult`."""

    def sweep_bytes_per_sample(self, spec, scenario) -> int:
        """The memory one sample of a sweep of ``scenario`` holds while its chunk runs (bytes)."""

    def sweep_plan(self, spec, scenario) -> SweepPlan:
        """Design for a sweep of ``scenario`` and name its chunk runner."""

    def base_period(self, spec) -> float:
        """The period (s) an exported controller's ``step`` is called at: what its measured cost is set against."""

    def export_refusal(self, spec) -> str | None:
        """Why this design's controllers cannot be exported at all (checked before verifying), or None."""

    def export_sources(self, vr, prefix: str, precision: str, version: str):
        """The controllers of a verified design as C: (files by name, scenarios exported, scenarios
        left out with the reason); :class:`~workbench.errors.OptionError` where the kind cannot be."""

    def page(self, vr, d: dict, version: str, when, sweep_files: tuple[str, ...]) -> str:
        """The design's HTML page (``d``: the verify JSON, ``vr``: its runs and curves)."""
