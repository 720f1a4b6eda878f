"""What a kind of design provides: the interface every command talks to."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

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
    cached
        The design was read from the disk cache (:mod:`workbench.cache`), not computed by this run.
    """

    design: Any
    runner: Callable[..., dict]
    extra: tuple = ()
    cached: bool = False


class DesignKind:
    """One kind of design (a flexible arm, a manipulator, …): the base every kind derives from.

    A kind must say how its file is read (:meth:`parse`), designed (:meth:`design`), written as named
    quantities (:meth:`quantities`), verified (:meth:`verify`) and drawn (:meth:`page`). What it may
    leave out — a sweep, an export, a python-control response, a template — refuses cleanly by
    default, with one line that names the kind (exit 2), so a new kind opts in hook by hook.

    Attributes
    ----------
    name
        The ``[design] kind`` of its files.
    top_level
        The tables its files may have.
    sweep_variables
        What ``--vary`` may name on it: the command-line key → the engine's variable (none: no sweep).
    path_variables
        Those of ``sweep_variables`` that change the design itself (each sample designed anew).
    sweep_chunk
        Samples per batch of a sweep.
    sweep_distributable
        Whether its chunks can run on a Dask cluster (they must pickle).
    sweep_prestart_workers
        Whether local workers start before the design (their work is sent to them)
        or are forked after it (and inherit it).
    worst_figure
        The figure whose largest value is a sweep's worst sample.
    worst_label
        What that figure is, in words ("max tip error").
    sweep_shown
        The figures the terminal's line on the worst sample shows.
    key_figures
        What ``workbench compare`` puts side by side: (label with unit, dotted key of the design JSON).
    behaviour_figures
        What ``workbench compare --verify`` puts side by side for each scenario both files have: (label
        with unit, the scenario figure's key).
    """

    name: str = ""
    top_level: tuple[str, ...] = ()
    sweep_variables: dict[str, str] = {}  # noqa: RUF012  (a class default; kinds set their own)
    path_variables: tuple[str, ...] = ()
    sweep_chunk: int = 100
    sweep_distributable: bool = False
    sweep_prestart_workers: bool = False
    worst_figure: str = ""
    worst_label: str = ""
    sweep_shown: tuple[str, ...] = ()
    key_figures: tuple[tuple[str, str], ...] = ()
    behaviour_figures: tuple[tuple[str, str], ...] = ()

    def _refuse(self, what: str, key: str):
        from workbench.errors import OptionError

        return OptionError(f"a {self.name} design has no {what}", key=key, expected="a kind of design that has one")

    # -- what every kind provides ----------------------------------------------------------------
    def parse(self, root, meta, file: str):
        """The validated spec from the file's tables (``root``: a reader Table; ``meta``: [design])."""
        raise NotImplementedError(f"{type(self).__name__}.parse")

    def design(self, spec, *, optimise: bool | None = None, progress=None):
        """The design result (models, gains, controllers)."""
        raise NotImplementedError(f"{type(self).__name__}.design")

    def quantities(self, result) -> dict:
        """The design's named quantities: the JSON contract's design object without the paper comparison."""
        raise NotImplementedError(f"{type(self).__name__}.quantities")

    def verify(self, spec, *, progress=None, optimise: bool | None = None):
        """Design, every scenario, every check: a :class:`workbench.stages.verify.VerifyResult`."""
        raise NotImplementedError(f"{type(self).__name__}.verify")

    def page(self, vr, d: dict, version: str, when, sweep_files: tuple[str, ...]) -> str:
        """The design's HTML page (``d``: the verify JSON, ``vr``: its runs and curves)."""
        raise NotImplementedError(f"{type(self).__name__}.page")

    # -- what a kind may leave out (each refuses by default) ---------------------------------------
    def design_tables(self, console, d: dict) -> None:
        """Draw the design (``d``: the design JSON) as tables on ``console``, which the CLI owns."""
        console.print(f"a {self.name} design has no terminal tables: its figures are in --json", markup=False)

    def scenario_tables(self, console, d: dict) -> None:
        """Draw the scenarios' figures (``d``: the verify JSON) as tables on ``console``; the CLI adds the checks."""
        console.print(f"a {self.name} design has no scenario tables: its figures are in --json", markup=False)

    def simulate(self, spec, scenario: str, optimise=False):
        """One scenario's time series as python-control ``TimeResponseData`` (:func:`workbench.simulate`)."""
        raise self._refuse("python-control response", "simulate")

    def template(self, *, masses: int = 2, geometry: bool = False) -> str:
        """The commented design file ``workbench new`` prints."""
        raise self._refuse("template", "KIND")

    def sweep_bytes_per_sample(self, spec, scenario) -> int:
        """The memory one sample of a sweep of ``scenario`` holds while its chunk runs (bytes)."""
        raise self._refuse("sweep", "--scenario")

    def sweep_plan(self, spec, scenario) -> SweepPlan:
        """Design for a sweep of ``scenario`` and name its chunk runner."""
        raise self._refuse("sweep", "--scenario")

    def cached_sweep_plan(self, spec, scenario) -> SweepPlan | None:
        """:meth:`sweep_plan` if an earlier sweep stored its design (read in milliseconds: the workers can
        then be forked after it and inherit it), else None (the default: a kind that stores nothing)."""
        return None

    def base_period(self, spec) -> float:
        """The period (s) an exported controller's ``step`` is called at: what its measured cost is set against."""
        raise self._refuse("export", "export")

    def export_refusal(self, spec) -> str | None:
        """Why this design's controllers cannot be exported at all (checked before verifying), or None."""
        return "this kind of design has no export"

    def sil_refusal(self, spec) -> str | None:
        """Why this design cannot run software-in-the-loop (``workbench sil``), or None."""
        return f"the software-in-the-loop run drives a flexible arm's plant; a {self.name} design has none yet"

    def export_sources(self, vr, prefix: str, precision: str, version: str):
        """The controllers of a verified design as C: (files by name, scenarios exported, scenarios
        left out with the reason); :class:`~workbench.errors.OptionError` where the kind cannot be."""
        raise self._refuse("export", "export")
