"""Where a run file goes, and making sure only one run writes it.

Design (docs/validation.md, "Reliability"): the run file is written in place, frame by frame, so
a user can watch it while it grows, and one run at a time holds an exclusive advisory lock
(``fcntl.flock``) on a companion file ``PATH.lock``. The kernel drops that lock when the process
ends however it ends (SIGKILL included), so a dead run never blocks the next one; a second run
that finds the lock held is refused with exit 2 naming the path and the holder's pid. The lock
is taken before anything is created or truncated, so a refused writer cannot damage the file.
(A temporary file renamed into place was the alternative: it protects an old file until the new
run has finished, but nobody can read the run while it is written, and renaming after every
frame batch means copying the whole file each time.)
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
import tempfile
from pathlib import Path

from ..errors import SceneError

KEY = "output.path"


def sanitise_name(name: str) -> str:
    """A scene name as a safe file stem: no directories, no leading dot, never empty.

    Characters outside ``[A-Za-z0-9._-]`` become ``_`` (so ``../x`` -> ``.._x`` -> ``x``)."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", name).lstrip("._-")
    return stem or "scene"


def output_path(scene, override=None) -> Path:
    """``-o`` if given, else ``output.path``, else ``<sanitised scene name>.nc`` in the working
    directory."""
    if override:
        return Path(override)
    if scene.output.path:
        return Path(scene.output.path)
    return Path(f"{sanitise_name(scene.name)}.nc")


def _refuse(path, problem: str) -> SceneError:
    return SceneError(KEY, problem, value=str(path))


def check_output_path(path, *, overwrite: bool = False, must_not_exist: bool = True) -> Path:
    """Refuse (SceneError, exit 2) a path that cannot be written: an empty name, a directory, a
    missing or non-directory parent, a directory where files cannot be created (probed by
    creating and deleting a temporary file there, which is honest for root and read-only file
    systems alike), or an existing file without ``overwrite``. Returns the absolute path."""
    text = str(path)
    if not text.strip():
        raise _refuse(path, "the output path is empty")
    p = Path(text).expanduser()
    p = p if p.is_absolute() else Path.cwd() / p
    if p.is_dir():
        raise _refuse(path, "is a directory; give a file name (e.g. -o DIR/run.nc)")
    parent = p.parent
    if not parent.exists():
        raise _refuse(path, f"the directory {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise _refuse(path, f"{str(parent)!r} is not a directory")
    try:
        with tempfile.TemporaryFile(dir=parent, prefix=".impactdem-probe-"):
            pass
    except OSError as e:
        why = "it is on a read-only file system" if e.errno == errno.EROFS else e.strerror
        raise _refuse(path, f"cannot create files in {str(parent)!r}: {why}") from None
    if p.exists() and not os.access(p, os.W_OK):
        raise _refuse(path, "exists and is not writable")
    if must_not_exist and p.exists() and not overwrite:
        raise _refuse(path, "exists; pass --overwrite to replace it, or choose another file "
                            "with -o")
    return p


class OutputLock:
    """Exclusive advisory lock on ``PATH.lock`` for the lifetime of one run.

    ``acquire`` raises SceneError (exit 2) if another process holds it. ``release`` unlinks the
    lock file; a lock file left by a killed run is unlocked and simply reused."""

    def __init__(self, path):
        self.path = Path(path)
        self.lock_path = self.path.with_name(self.path.name + ".lock")
        self.fd: int | None = None

    def acquire(self) -> OutputLock:
        while True:
            try:
                fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as e:
                raise _refuse(self.path, f"cannot create the lock file "
                                         f"{str(self.lock_path)!r}: {e.strerror}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise _refuse(self.path, f"is being written by another run (pid {holder}; lock "
                                         f"{str(self.lock_path)!r}); wait for it to finish or "
                                         f"choose another file with -o") from None
            # the holder before us may have unlinked the file after we opened it: retry then
            try:
                same = os.stat(self.lock_path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self.fd = fd
        return self

    def holder(self) -> str | None:
        """The pid (as text) of a run that holds the lock now, else None; creates nothing."""
        try:
            fd = os.open(self.lock_path, os.O_RDONLY)
        except OSError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
        finally:
            os.close(fd)  # closing drops our shared lock, if we got it
        return None

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.lock_path)
        except FileNotFoundError:
            pass
        os.close(self.fd)
        self.fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
