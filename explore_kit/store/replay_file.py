"""The replay memory on disk: `replay.npy`, a ring of transitions patched in place.

Each checkpoint holds only the transitions added since the last one (`last_slots`); after it
is safely on disk, `patch_replay_file` writes them into their slots. Patching is idempotent, so
a process killed in the middle leaves slots that the next load rewrites from the same
checkpoint. Never loads pickled data.
"""

from __future__ import annotations

import os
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


def patch_replay_file(path: Path, buffer, replay: dict):
    """Write the checkpoint's transitions into their slots of replay.npy (created if missing),
    fsync it, and return the file as a read-only memory map."""
    dtype, shape = replay_dtype(buffer), (buffer.capacity,)
    if path.exists():
        ring = read_replay(path)
        if ring.dtype != dtype or ring.shape != shape:
            raise ValueError(f"The replay memory '{path}' does not fit this run (another "
                             f"buffer size or scan length): pass --overwrite to start again.")
    else:
        np.lib.format.open_memmap(path, mode="w+", dtype=dtype, shape=shape).flush()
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
