"""One process per folder: an exclusive lock, `folder/.lock`, with the holder's pid; one run
per recording: `.NAME.rrd.lock` beside it (`RecordingLock`)."""

from __future__ import annotations

import os
from pathlib import Path

LOCK_FILE = ".lock"


class FolderInUseError(RuntimeError):
    """Another process holds the folder's lock."""


class FolderLock:
    """An exclusive lock on a folder, held by one process: `folder/.lock` with the holder's pid.

    The lock is the operating system's (flock), so it is released when its process exits,
    however it exits, and a lock file left behind by a killed process is taken over. Where
    flock is missing (Windows), the pid in the file is checked instead.
    """

    def __init__(self, folder):
        self.path = Path(folder) / LOCK_FILE
        self.handle = None

    def acquire(self, what: str = "") -> None:
        """Take the lock, or FolderInUseError naming the folder and the pid that holds it."""
        while True:
            handle = open(self.path, "a+", encoding="utf-8")
            if not _try_lock(handle, self.path):
                handle.seek(0)
                holder = handle.read().strip() or "another process"
                handle.close()
                raise FolderInUseError(self.in_use(holder))
            try:  # the holder we waited for may have removed the file: lock the one in place
                same = os.fstat(handle.fileno()).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            handle.close()
        handle.seek(0)
        handle.truncate()
        handle.write(f"process {os.getpid()}" + (f" ({what})" if what else ""))
        handle.flush()
        self.handle = handle

    def in_use(self, holder: str) -> str:
        """The refusal, in one sentence naming what is locked and by whom."""
        return (f"Run folder '{self.path.parent}' is in use by {holder}: wait for it to end or "
                f"stop it, then try again.")

    def release(self) -> None:
        """Remove the lock file and let go of the lock (nothing if it is not held)."""
        if self.handle is None:
            return
        self.path.unlink(missing_ok=True)
        self.handle.close()  # closing the file releases the flock
        self.handle = None


class RecordingLock(FolderLock):
    """An exclusive lock on one recording (`NAME.rrd` and its segments NAME-2.rrd, ...):
    `.NAME.rrd.lock` beside it, so two runs (another --out, the same --rrd) never write into
    one file. Released like a folder's lock, however its process ends."""

    def __init__(self, recording):
        recording = Path(recording)
        self.recording = recording
        self.path = recording.with_name(f".{recording.name}.lock")
        self.handle = None

    def in_use(self, holder: str) -> str:
        return (f"Recording '{self.recording}' is being written by {holder}: choose another "
                f"--rrd, or wait for that run to end.")


def _try_lock(handle, path: Path) -> bool:
    """True if this process now holds the lock on `handle`'s file."""
    try:
        import fcntl  # POSIX only: imported here so that the kit loads where it is missing
    except ImportError:  # no flock: trust a pid that is still alive
        handle.seek(0)
        text = handle.read().split()
        pid = int(text[1]) if len(text) > 1 and text[1].isdigit() else None
        return pid is None or pid == os.getpid() or not process_alive(pid)
    try:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False


def process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True
