"""What the workbench keeps on disk between runs: the folder, the keys, atomic pickles.

The folder is ``$XDG_CACHE_HOME/workbench`` (default ``~/.cache/workbench``). It holds the compiled C
(:mod:`workbench.native`), the inner loop's optimum (:mod:`workbench.synthesis.inner_optimise`) and a
sweep's base design (:func:`workbench.kinds.flexible_arm.FlexibleArm.sweep_plan`). ``WORKBENCH_NO_CACHE=1``
turns the last two off: every run then computes them anew. A file that cannot be read is recomputed; a
folder that cannot be written is no cache. Files are written to a temporary name and renamed, so
concurrent runs are safe.

A leaf of the package: it imports no other ``workbench`` module, so every layer may use it.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

__all__ = ["code_digest", "folder", "libraries_digest", "load", "results_cached", "store"]


def folder(*sub: str) -> Path | None:
    """The cache folder (``sub`` below it), or None without a home folder (not created here)."""
    import os

    try:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "workbench"
    except (RuntimeError, KeyError):  # no home folder: no cache
        return None
    return base.joinpath(*sub)


def results_cached() -> bool:
    """False with ``WORKBENCH_NO_CACHE`` set: computed results (not compiled code) are then not kept."""
    import os

    return not os.environ.get("WORKBENCH_NO_CACHE")


@cache
def code_digest() -> str:
    """SHA-256 of every Python and C source of the package (their paths and bytes): any change to the code
    is a new key (~6 ms, once a process)."""
    import hashlib

    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.suffix in (".py", ".c", ".h") and "__pycache__" not in p.parts:
            h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def libraries_digest(names: tuple[str, ...]) -> str:
    """What identifies the installed libraries ``names`` without importing them: each one's location and
    its ``__init__``'s size and modification time (an upgrade or a reinstall rewrites it; reading each
    version from its metadata costs ~35 ms of imports)."""
    import importlib.util
    import os

    parts = []
    for name in names:
        spec = importlib.util.find_spec(name)
        origin = spec.origin if spec is not None else None
        if origin is None:
            parts.append(f"{name}: absent")
            continue
        st = os.stat(origin)
        parts.append(f"{name}: {origin} {st.st_size} {st.st_mtime_ns}")
    return "; ".join(parts)


def load(path: Path | None, kind: type | tuple[type, ...] = object):
    """The object pickled at ``path`` if it is there, can be read and is a ``kind``; None otherwise (a torn
    or foreign file is recomputed)."""
    import pickle

    if path is None or not path.is_file():
        return None
    try:
        with open(path, "rb") as fh:
            hit = pickle.load(fh)  # our own cache folder, written by store()
    except Exception:  # noqa: BLE001 - a torn or foreign file: recompute
        return None
    return hit if isinstance(hit, kind) else None


def store(path: Path | None, obj, keep: int | None = None) -> None:
    """Pickle ``obj`` to ``path`` atomically (a temporary file renamed: concurrent runs are safe); a cache
    that cannot be written is no cache. ``keep``: then only the ``keep`` newest files of the folder with
    ``path``'s suffix are kept (every change to the code is a new key: the old ones are never read again)."""
    import os
    import pickle
    import tempfile

    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                pickle.dump(obj, fh, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
        if keep is not None:
            _prune(path, keep)
    except (OSError, pickle.PicklingError, TypeError, AttributeError):
        pass


def _prune(path: Path, keep: int) -> None:
    """Remove all but ``path`` and the ``keep`` − 1 most recently written other files of its folder with its
    suffix (one that another run removes first is skipped)."""
    import os

    dated = []
    for p in path.parent.glob(f"*{path.suffix}"):
        try:
            if p != path:
                dated.append((p.stat().st_mtime_ns, p))
        except OSError:
            continue
    for _, p in sorted(dated, reverse=True)[max(keep - 1, 0) :]:
        try:
            os.unlink(p)
        except OSError:
            pass
