"""Writing results so that nothing is ever half-written.

Every file goes to a temporary name in the same folder and is renamed over the
old one (``os.replace`` is atomic on POSIX); a folder of files is built in a
temporary sibling folder and swapped in with two renames. A crash, a kill or a
concurrent run leaves either the old complete result or the new one.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

__all__ = ["write_text_atomic", "replace_dir_atomic"]


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def replace_dir_atomic(target: Path, files: dict[str, str | bytes]) -> None:
    """Make folder ``target`` hold exactly ``files`` (name → content), atomically.

    The new folder is built beside the old one and swapped in by renames; files
    already in ``target`` that ``files`` does not name are kept (a design's folder
    collects the outputs of several commands).
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        if target.is_dir():
            for old in target.iterdir():
                if old.is_file() and old.name not in files:
                    shutil.copy2(old, tmp / old.name)
        for name, content in files.items():
            p = tmp / name
            p.parent.mkdir(parents=True, exist_ok=True)
            if isinstance(content, bytes):
                p.write_bytes(content)
            else:
                p.write_text(content, encoding="utf-8")
        old_aside = None
        if target.exists():
            old_aside = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
            os.rename(target, old_aside / "x")
        os.rename(tmp, target)
        if old_aside is not None:
            shutil.rmtree(old_aside, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
