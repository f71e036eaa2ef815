"""The replay memory on disk: `replay.npy`, a ring of transitions patched in place.

Each checkpoint holds only the transitions added since the last one (`last_slots`); after it
is safely on disk, `patch_replay_file` writes them into their slots. Patching is idempotent, so
a process killed in the middle leaves slots that the next load rewrites from the same
checkpoint. Never loads pickled data.

The file is allocated for real (`allocate`: posix_fallocate, else a write of every block), never
left sparse: a full disk fails at once, in one sentence naming the disk and the space needed,
instead of a SIGBUS when a memory map touches a hole the disk has no room for.
"""

from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

import numpy as np


REPLAY_FIELDS = ("obs", "action", "reward", "next_obs", "done")


def last_slots(buffer, added: int) -> np.ndarray:
    """The buffer slots written by the last `added` transitions, oldest first."""
    count = min(int(added), buffer.capacity)
    return (buffer.next_index - count + np.arange(count)) % buffer.capacity


def replay_dtype(buffer) -> np.dtype:
    return np.dtype([(name, getattr(buffer, name).dtype, getattr(buffer, name).shape[1:])
                     for name in REPLAY_FIELDS])


def read_replay(path: Path):
    """replay.npy as a read-only memory map; ValueError in one sentence naming it if it is not
    a replay file (empty, cut, another kind of file). Never loads pickled data."""
    try:
        return np.load(path, mmap_mode="r", allow_pickle=False)
    except (ValueError, EOFError) as error:
        raise ValueError(f"The replay memory '{path}' is empty or damaged (not a NumPy array "
                         f"file this run wrote): pass --overwrite to start again.") from error


class DiskFullError(OSError):
    """The disk has no room for the replay memory: an OSError whose text is the one sentence
    (errno None, so the command line prints it as it is)."""


def allocate(path: Path, size: int, name: str | None = None) -> None:
    """Give `path` real disk blocks for its first `size` bytes (its holes, if sparse, filled with
    zeros the disk has room for); DiskFullError in one sentence naming the disk and the space
    needed if it has not (`name`: the file's name in it, default path's). Never shrinks the file
    or changes its bytes."""
    with open(path, "r+b") as file:
        try:
            if hasattr(os, "posix_fallocate"):
                os.posix_fallocate(file.fileno(), 0, size)
            else:  # no fallocate (macOS, Windows): write the zeros past the end ourselves
                file.seek(0, os.SEEK_END)
                block = bytes(1 << 20)
                while (left := size - file.tell()) > 0:
                    file.write(block[:left])
                file.flush()
                os.fsync(file.fileno())
        except OSError as error:
            if error.errno not in (errno.ENOSPC, errno.EDQUOT):
                raise
            free = shutil.disk_usage(path.parent).free
            raise DiskFullError(
                f"The disk holding '{path.parent}' is full: the replay memory "
                f"'{name or path.name}' needs {size / 1e6:,.1f} MB and {free / 1e6:,.1f} MB are free; free some space or "
                f"choose another --out.") from None


def patch_replay_file(path: Path, buffer, replay: dict):
    """Write the checkpoint's transitions into their slots of replay.npy (created if missing),
    fsync it, and return the file as a read-only memory map."""
    dtype, shape = replay_dtype(buffer), (buffer.capacity,)
    if path.exists():
        ring = read_replay(path)
        if ring.dtype != dtype or ring.shape != shape:
            raise ValueError(f"The replay memory '{path}' does not fit this run (another "
                             f"buffer size or scan length): pass --overwrite to start again.")
        size = ring.offset + ring.nbytes
        if getattr(os.stat(path), "st_blocks", size) * 512 < size:  # sparse: an older kit's
            allocate(path, size)
    else:
        new = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        try:  # allocated whole under a temporary name: a full disk leaves no file behind
            with open(new, "wb") as file:
                np.lib.format.write_array_header_1_0(
                    file, {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False,
                           "shape": shape})
                offset = file.tell()
            allocate(new, offset + dtype.itemsize * shape[0], name=path.name)
            os.replace(new, path)
        except BaseException:
            new.unlink(missing_ok=True)
            raise
        ring = np.load(path, mmap_mode="r")
    slots = replay["slots"].numpy()
    if len(slots):
        records = np.empty(len(slots), dtype)
        for name in REPLAY_FIELDS:
            records[name] = replay[name].numpy()
        # The slots are consecutive but for one wrap: at most two writes.
        breaks = np.flatnonzero(np.diff(slots) != 1) + 1
        with open(path, "r+b") as file:
            for run_slots, run_records in zip(np.split(slots, breaks), np.split(records, breaks)):
                file.seek(ring.offset + int(run_slots[0]) * dtype.itemsize)
                file.write(run_records.tobytes())
            file.flush()
            os.fdatasync(file.fileno()) if hasattr(os, "fdatasync") else os.fsync(file.fileno())
    return ring
