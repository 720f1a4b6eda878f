"""Workbench's own exceptions.

Library code raises these and never prints or exits; the CLI turns them into
one line on stderr (``error: FILE: KEY: what is wrong (what was expected)``)
and exit code 2.
"""

from __future__ import annotations

__all__ = ["WorkbenchError", "DesignFileError", "DesignError", "OptionError", "SolverError", "DataError", "collected_warnings"]

import contextlib
import warnings as _warnings


class WorkbenchError(Exception):
    """Base class: an error the user can fix, reported in one line.

    Parameters
    ----------
    message
        What is wrong.
    file
        The design file (or other input) it concerns, if any.
    key
        The dotted key inside that file (``arm.masses[1]``), if any.
    expected
        What was expected instead, if that helps.
    """

    exit_code = 2

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        key: str | None = None,
        expected: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.key = key
        self.expected = expected

    def with_file(self, file: str) -> WorkbenchError:
        """Return the same error attributed to ``file`` (when it names none yet)."""
        if self.file is None:
            self.file = file
        return self

    def line(self) -> str:
        """The one-line form: ``FILE: KEY: message (expected ...)``."""
        parts = [p for p in (self.file, self.key) if p]
        text = self.message
        if self.expected and self.expected.startswith(("did you mean", "found ")):
            text += f": {self.expected}"  # a suggestion, not an expectation
        elif self.expected:
            text += f" (expected {self.expected})"
        return ": ".join([*parts, text])

    def __str__(self) -> str:
        return self.line()


class DesignFileError(WorkbenchError):
    """The design file is not valid TOML or does not fit the schema."""


class DesignError(WorkbenchError):
    """The design file is well formed but describes something that cannot be designed
    (an unstabilisable pair, a singular mass matrix, an infeasible specification)."""


class OptionError(WorkbenchError):
    """A command-line option is invalid."""


class DataError(WorkbenchError):
    """A data file (a recorded experiment) cannot be used: a missing or non-numeric column,
    irregular time, too short a record, too little excitation; ``key`` names the column."""


class SolverError(WorkbenchError):
    """A numerical solver failed to converge; no result is reported as optimal (exit 4)."""

    exit_code = 4


@contextlib.contextmanager
def collected_warnings():
    """Collect the Python warnings (numpy's and scipy's floating-point and conditioning
    warnings among them) raised inside the block into the yielded list of one-line texts,
    instead of letting them reach stderr: a stage adds them to its result's ``warnings``."""
    out: list[str] = []
    with _warnings.catch_warnings(record=True) as caught:
        _warnings.simplefilter("always")
        try:
            yield out
        finally:
            seen = dict.fromkeys(
                f"{w.category.__name__}: {w.message} ({w.filename.rsplit('/', 1)[-1]}:{w.lineno})" for w in caught
            )
            out.extend(seen)
