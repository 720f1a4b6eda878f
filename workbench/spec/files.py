"""Every file a command reads, checked before it is read: a regular file, below a stated size.

A FIFO would hang the reader, ``/dev/zero`` would fill the memory, a directory or a socket has no
text: each is one line naming the file (exit 2). The bounds are far above any real file of the kind
and far below what the machine can hold.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["DESIGN_BYTES", "IDENTIFY_BYTES", "RECORD_BYTES", "file_problem_before_reading", "read_text_checked"]

#: A design file (a few kB; the largest shipped is 25 kB).
DESIGN_BYTES = 4 << 20
#: An identification file (ID.toml).
IDENTIFY_BYTES = 1 << 20
#: A recorded experiment (CSV): 2 GiB (a million rows of twenty columns is about 400 MB).
RECORD_BYTES = 2 << 30


def file_problem_before_reading(path: str | Path, limit: int) -> str | None:
    """What keeps ``path`` from being read as a file of at most ``limit`` bytes, or None."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "no such file"
    except OSError as exc:
        return f"cannot be read: {exc.strerror or exc}"
    if stat.S_ISDIR(st.st_mode):
        return "is a directory"
    if not stat.S_ISREG(st.st_mode):
        kind = (
            "a FIFO"
            if stat.S_ISFIFO(st.st_mode)
            else "a device"
            if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
            else "a socket"
        )
        return f"is {kind}, not a regular file"
    if st.st_size > limit:
        return f"is {st.st_size:,} bytes, above the {limit:,} a file of this kind may have"
    return None


def read_text_checked(path: str | Path, limit: int, error) -> str:
    """The UTF-8 text of ``path`` (a byte-order mark dropped), or ``error(message, file=...)`` raised
    with one line: not a regular file, larger than ``limit`` bytes (also if it grows while read), not UTF-8."""
    file = str(path)
    problem = file_problem_before_reading(path, limit)
    if problem is not None:
        raise error(problem, file=file)
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"cannot be read: {exc.strerror or exc}", file=file) from None
    if len(data) > limit:
        raise error(f"grew above the {limit:,} bytes a file of this kind may have while it was read", file=file)
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        raise error(f"is not UTF-8 text (byte {exc.start})", file=file) from None
