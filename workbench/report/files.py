"""Writing results so that nothing is ever half-written.

A command writes every file of its run through one :class:`Transaction`: each
file goes at once to a temporary name beside its target (``.NAME.PID.XXXX.tmp``),
and only when the whole run has succeeded are they all renamed into place
(``os.replace`` is atomic on POSIX). Ctrl-C is held back while the renames run,
so an interrupt, an error or a bad second design file leaves the previous
results untouched; a kill leaves at worst some temporary files, which the next
run removes (their process is gone).
"""

from __future__ import annotations

import os
import re
import signal
import tempfile
import threading
from pathlib import Path

__all__ = ["Transaction", "folder_problem", "file_problem"]

_TMP = re.compile(r"^\..+\.(\d+)\.[^.]+\.tmp$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(folder: Path) -> None:
    """Remove the temporary files that a killed run left in ``folder`` (their process is gone)."""
    try:
        names = os.listdir(folder)
    except OSError:
        return
    for name in names:
        m = _TMP.match(name)
        if m and int(m.group(1)) != os.getpid() and not _alive(int(m.group(1))):
            Path(folder, name).unlink(missing_ok=True)


class Transaction:
    """The files of one run: staged under temporary names, renamed into place together.

    Use as a context manager: the files are committed when the block ends normally and
    removed when it raises (an error, a bad input, ``KeyboardInterrupt``).

    Attributes
    ----------
    committed
        True once every staged file is in place.
    """

    def __init__(self, lock: Path | None = None) -> None:
        """``lock``: the output folder whose commits are serialised (more may be added by :meth:`also_lock`)."""
        self._staged: dict[Path, Path] = {}
        self._texts: dict[Path, str] = {}
        self._made: list[Path] = []
        self._cleaned: set[Path] = set()
        self._owned: list[tuple[Path, str]] = []
        self._locks: list[Path] = [Path(lock)] if lock is not None else []
        self._hooks: dict = {}
        self.committed = False

    def __enter__(self) -> Transaction:
        return self

    def __exit__(self, kind, exc, tb) -> None:
        if kind is None:
            self.commit()
        else:
            self.rollback()

    def _mkdir(self, folder: Path) -> None:
        missing = []
        f = folder
        while not f.exists():
            missing.append(f)
            f = f.parent
        folder.mkdir(parents=True, exist_ok=True)
        self._made.extend(reversed(missing))

    def _temporary(self, path: Path) -> tuple[int, Path]:
        """A new temporary file beside ``path`` (its folder made, stale temporaries there removed once):
        (its descriptor, its path), readable by everyone (mkstemp makes 0600; results are for all)."""
        self._mkdir(path.parent)
        if path.parent not in self._cleaned:
            remove_stale_temporaries(path.parent)
            self._cleaned.add(path.parent)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent)
        os.chmod(tmp, 0o644)
        return fd, Path(tmp)

    def _stage(self, path: Path, tmp: Path, text: str | None) -> None:
        """``tmp`` is what this transaction writes at ``path`` (replacing what it staged there before)."""
        old = self._staged.pop(path, None)
        if old is not None:
            old.unlink(missing_ok=True)
        self._staged[path] = tmp
        if text is None:
            self._texts.pop(path, None)
        else:
            self._texts[path] = text

    def write_text(self, path: Path, text: str) -> None:
        """Stage ``text`` for ``path`` (replacing what this transaction staged there before)."""
        path = Path(path)
        fd, tmp = self._temporary(path)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        self._stage(path, tmp, text)

    def stream(self, path: Path):
        """A text file staged for ``path`` and written piece by piece (a sweep's CSV, chunk by chunk, never
        held whole): the caller writes to it and closes it (flushed and synced) before the commit."""
        path = Path(path)
        fd, tmp = self._temporary(path)
        self._stage(path, tmp, None)
        return _SyncedText(os.fdopen(fd, "w", encoding="utf-8"))

    def keep_as(self, path: Path, target: Path) -> Path:
        """Rename what is staged for ``path`` to ``target`` at once, outside this transaction (its rollback
        then leaves it): what an interrupted run keeps, under a name that says so."""
        tmp = self._staged.pop(Path(path))
        self._texts.pop(Path(path), None)
        os.replace(tmp, target)
        return Path(target)

    def staged_text(self, path: Path) -> str | None:
        """What this transaction will write at ``path``, or None."""
        return self._texts.get(Path(path))

    def staged(self) -> tuple[Path, ...]:
        """The target paths staged so far."""
        return tuple(self._staged)

    def owns(self, folder: Path, pattern: str) -> None:
        """At commit, files in ``folder`` matching ``pattern`` that this run did not write are
        removed: the run's files replace the previous run's whole (a renamed scenario leaves no
        stale CSV)."""
        self._owned.append((Path(folder), pattern))

    def also_lock(self, folder: Path) -> None:
        """Serialise this run's commit with the other runs committing into ``folder`` too (a run that
        writes into two output folders holds both locks, taken in one order, while it renames)."""
        if Path(folder) not in self._locks:
            self._locks.append(Path(folder))

    def before_commit(self, key, fn) -> None:
        """Call ``fn(self)`` at commit, under the folder's lock, before the renames (once per ``key``): what
        it stages is renamed with the rest. The index of a reports folder is made there, from the folder
        as it is then, so that two runs committing one after the other both appear in it."""
        self._hooks.setdefault(key, fn)

    def commit(self) -> None:
        """Rename every staged file into place, with Ctrl-C held back until all are."""
        blocked = threading.current_thread() is threading.main_thread()
        if blocked:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        locks = []
        try:
            if self._staged:
                # one commit at a time into an output folder: two runs on it leave one run's files
                import fcntl

                for folder in sorted({f.resolve() for f in self._locks}):  # one order: no two runs wait on each other
                    folder.mkdir(parents=True, exist_ok=True)
                    locks.append(open(folder / ".workbench.lock", "w"))  # noqa: SIM115 - held until the renames end
                    fcntl.flock(locks[-1], fcntl.LOCK_EX)
            try:
                for fn in list(self._hooks.values()):
                    fn(self)
            except BaseException:
                self.rollback()
                raise
            for path, tmp in self._staged.items():
                os.replace(tmp, path)
            for folder, pattern in self._owned:
                for old in folder.glob(pattern):
                    if old not in self._staged:
                        old.unlink(missing_ok=True)
            self.committed = True
            self._staged.clear()
        finally:
            for lock in locks:
                lock.close()  # releases the lock
            if blocked:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})

    def rollback(self) -> None:
        """Remove every staged file and the folders this transaction made."""
        for tmp in self._staged.values():
            tmp.unlink(missing_ok=True)
        self._staged.clear()
        for folder in reversed(self._made):
            try:
                folder.rmdir()
            except OSError:
                pass  # not empty: something else wrote there meanwhile


class _SyncedText:
    """A staged text file whose ``close`` flushes and syncs it to disk (what ``write_text`` does at once)."""

    def __init__(self, fh) -> None:
        self._fh = fh

    def write(self, text: str) -> int:
        return self._fh.write(text)

    def flush(self) -> None:
        self._fh.flush()

    def tell(self) -> int:
        return self._fh.tell()

    def truncate(self, size: int) -> None:
        self._fh.flush()
        self._fh.truncate(size)

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()


_NOT_FOR_RESULTS = ("/proc", "/sys", "/dev")


def folder_problem(path: Path) -> str | None:
    """Why results cannot be written into folder ``path`` (made if missing), or None. Checked
    before any work, so that a run never computes for minutes and then fails to write."""
    path = Path(path)
    real = os.path.realpath(path)
    for root in _NOT_FOR_RESULTS:
        if real == root or real.startswith(root + os.sep):
            return f"is under {root}, which is not a place for results"
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        return "is a file" if probe == path else f"cannot be made: {probe} is a file"
    if not os.access(probe, os.W_OK | os.X_OK):
        return "is not writable" if probe == path else f"cannot be made: {probe} is not writable"
    return None


def file_problem(path: Path) -> str | None:
    """Why a file cannot be written at ``path``, or None (see :func:`folder_problem`)."""
    path = Path(path)
    if path.is_dir():
        return "is a folder"
    if path.exists() and not os.access(path, os.W_OK):
        return "is not writable"
    problem = folder_problem(path.parent if str(path.parent) else Path("."))
    return None if problem is None else f"is in a folder that {problem}"
