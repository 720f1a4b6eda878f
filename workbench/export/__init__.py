"""``workbench export``: the designed controllers as C99 for the real-time target.

Owns: the C of the controllers and of the replay harness — fixed source files in ``c/`` (a kind's
folder: ``arm/``, ``manipulator/``; written with the prefix ``wb``, copied by :func:`fixed_source`) —
and the generators of each design's data (:mod:`workbench.export.c_arm`,
:mod:`workbench.export.c_manipulator`: the ``_config.h`` and ``_data.c``). It reads
the numbers the engine ran (a scenario run's ``controller`` and ``loop``), so the C
controller is the simulated one, not a copy typed by hand. May import: numpy,
``workbench.control``, ``workbench.errors``; it runs no design and no simulation itself.
"""

from __future__ import annotations

import keyword
import re
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ExportResult", "check_prefix", "PRECISIONS", "c_comment", "C_SOURCES", "fixed_source"]

PRECISIONS = ("double", "float")
_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long register "
    "restrict return short signed sizeof static struct switch typedef union unsigned void volatile while _Bool _Complex "
    "_Imaginary main".split()
)


def check_prefix(prefix: str) -> None:
    """A prefix names C functions and types: an identifier, not a keyword, ≤ 31 characters."""
    from workbench.errors import OptionError

    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,30}", prefix) or prefix in _C_KEYWORDS or keyword.iskeyword(prefix):
        raise OptionError(
            f"{prefix!r} is not a C identifier for the library",
            key="--prefix",
            expected="letters, digits and _, not starting with a digit, at most 31 characters, not a C keyword",
        )


@dataclass(frozen=True)
class ExportResult:
    """The C library of one design: ``files`` by name, the scenarios exported and those left out."""

    design: str
    prefix: str
    precision: str
    files: dict
    scenarios: tuple[str, ...]
    skipped: dict


def c_comment(text: str) -> str:
    """``text`` (a file's path) fit for a C comment: no ``*/`` to end it, no control character to break
    its line, at most 200 characters."""
    safe = "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text)).replace("*/", "*\\/")
    return safe if len(safe) <= 200 else safe[:197] + "..."


#: The folder of the fixed C sources (``wb.h``, ``wb.c``, ``wb_replay.c``, ``wb_timing.h``), written with the prefix ``wb``.
C_SOURCES = Path(__file__).parent / "c"


def fixed_source(name: str, prefix: str) -> str:
    """The fixed C source ``name`` of :data:`C_SOURCES` for the library ``prefix``: its one substitution,
    the prefix ``wb`` of every name (``wb_``, ``WB_``, the files ``wb.h``, ``wb_config.h``, …) replaced by
    ``prefix`` (``PREFIX`` in capitals). Nothing else of the file changes: the design's numbers are in the
    generated ``<prefix>_config.h`` and ``<prefix>_data.c``, the options behind their ``#if``."""
    text = (C_SOURCES / name).read_text()
    text = re.sub(r"\bwb(?=[_.])", prefix, text)
    return re.sub(r"\bWB(?=_)", prefix.upper(), text)
