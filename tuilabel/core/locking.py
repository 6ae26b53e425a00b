"""The one OS lock every writer of a label file takes, and who holds it.

The lock is ``flock`` on a file we keep anyway (a label file's journal, the schema file): it
writes nothing of its own and dies with its process, so a crash leaves no stale lock. A lock
file that is unlinked and made anew while someone waits for it would give two holders; so,
once locked, the holder checks that the file it locked is still the one at the path, and
tries again if not.

A look at who holds a lock (:func:`held_by`, each video list's showing) takes a *shared*
lock for a moment, on the file opened to read: over NFS flock is emulated by the server's
byte-range locks, and an exclusive one needs the file open to write (EBADF otherwise, see
flock(2), "NFS details"), which another annotator's journal is not to us. A shared look
does not stop another look, and a writer who meets one tries again for a moment.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from .errors import LabelLockedError

_RETRIES = 20
#: How long a writer tries again when the lock is taken: a look at it (:func:`held_by`)
#: holds it a few microseconds, a writer for as long as its file is open.
_LOOK_S = 0.2


def _flock(fd: int, blocking: bool, shared: bool = False) -> bool:
    if sys.platform == "win32":  # pragma: no cover - no flock there
        return True
    import fcntl

    kind = fcntl.LOCK_SH if shared else fcntl.LOCK_EX
    try:
        fcntl.flock(fd, kind | (0 if blocking else fcntl.LOCK_NB))
    except BlockingIOError:
        return False
    return True


def _flock_soon(fd: int) -> bool:
    """The exclusive lock of ``fd``, tried again for :data:`_LOOK_S` while taken."""
    end = time.monotonic() + _LOOK_S
    while not _flock(fd, blocking=False):
        if time.monotonic() > end:
            return False
        time.sleep(0.01)
    return True


def lock_file(path: Path, what: str | os.PathLike[str] | None = None) -> int:
    """An fd of ``path`` (created if missing, opened for appending) holding its exclusive
    lock, or :class:`LabelLockedError` naming the holder when another has it; ``what`` is
    the file the message names (default ``path``)."""
    for _ in range(_RETRIES):
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_CLOEXEC, 0o666)
        try:
            if not _flock_soon(fd):
                holder = lock_holder(fd)
                raise LabelLockedError(f"{what or path}: is open in {holder}; close it first")
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(path))
            except FileNotFoundError:
                same = False
        except BaseException:
            os.close(fd)
            raise
        if same:
            return fd
        os.close(fd)  # the file was replaced while we waited: lock the new one
    raise LabelLockedError(f"{what or path}: its lock file keeps being replaced; try again")


def lock_folder(folder: Path) -> int:
    """An fd of ``folder`` holding its exclusive lock, waiting for it: for files replaced by
    rename on every write (the schema), whose own inode changes under a waiter."""
    fd = os.open(folder, os.O_RDONLY | os.O_CLOEXEC)
    try:
        _flock(fd, blocking=True)
    except BaseException:
        os.close(fd)
        raise
    return fd


def try_lock(path: Path) -> int | None:
    """An fd of the existing file ``path`` (opened to read) holding its exclusive lock, or
    None when another holds it; an OSError when it does not open. For a file we never
    write (a video), locked for a moment to claim it: see the labeler's ctrl+u."""
    fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    try:
        if _flock(fd, blocking=False):
            return fd
    except BaseException:  # (NFS: an exclusive lock on a file opened to read, EBADF)
        os.close(fd)
        raise
    os.close(fd)
    return None


def held_by(path: Path) -> tuple[str | None, int] | None:
    """Of an existing lock file: ``(holder, size)``, the holder as :func:`lock_holder` says
    it or None when free (it is not taken); None when there is no such file."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        holder = None if _flock(fd, blocking=False, shared=True) else lock_holder(fd)
        return holder, os.fstat(fd).st_size
    finally:
        os.close(fd)  # closing releases a lock we took to look


def describe_pid(pid: int) -> str:
    """``a labeler, pid N`` / ``tuilabel track, pid N`` / ``process N``, from /proc."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return f"another process, pid {pid}"
    words = [Path(a.decode("utf-8", "replace")).name for a in argv if a]
    if any(w.startswith("tuilabel") or w == "tuilabel.cli" for w in words):
        sub = next((w for w in words if w in _SUBCOMMANDS), None)
        if sub == "label":
            return f"a labeler, pid {pid}"
        if sub:
            return f"tuilabel {sub}, pid {pid}"
    if pid == os.getpid():
        return f"this process, pid {pid}"
    return f"another process, pid {pid}"


_SUBCOMMANDS = ("label", "track", "export", "agree", "sweep", "overlay", "import")


def lock_holder(fd: int) -> str:
    """Who holds the flock on ``fd``'s file, as :func:`describe_pid` says it (Linux's
    /proc/locks; elsewhere ``another process``)."""
    st = os.fstat(fd)
    dev = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    candidates: list[int] = []
    try:
        with open("/proc/locks", encoding="ascii", errors="replace") as fh:
            for line in fh:
                parts = line.split()
                if len(parts) < 6 or parts[1] != "FLOCK" or parts[2] != "ADVISORY":
                    continue
                if parts[5] == dev:
                    return describe_pid(int(parts[4]))
                if parts[5].rsplit(":", 1)[-1] == str(st.st_ino):
                    candidates.append(int(parts[4]))
    except (OSError, ValueError):
        pass
    if len(candidates) == 1:  # the device numbering of some file systems differs
        return describe_pid(candidates[0])
    return "another process"


def unlock(fd: int) -> None:
    os.close(fd)
