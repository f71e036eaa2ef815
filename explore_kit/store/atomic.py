"""Files written whole or not at all: a temporary file, fsync, then a rename."""

from __future__ import annotations

import errno
import io
import os
from pathlib import Path

import torch


def atomic_write(path, data: bytes) -> None:
    """Write `data` to a temporary file beside `path`, fsync it, then rename it to `path`.

    A reader sees the old file or the new one, never half of one, whenever the process dies
    (kill -9, out of memory, Ctrl-C). The folder itself is not fsynced, so after a power cut
    the rename may be undone to an earlier file (the OS's journal commits every few seconds).
    If writing fails (a full disk), the temporary file is removed, `path` is untouched, and
    OSError names `path`.
    """
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(temporary, "wb") as file:
            file.write(data)
            file.flush()
            os.fdatasync(file.fileno()) if hasattr(os, "fdatasync") else os.fsync(file.fileno())
        os.replace(temporary, path)
    except OSError as error:
        temporary.unlink(missing_ok=True)
        raise OSError(error.errno or errno.EIO, f"{error.strerror or 'Could not write'}; the "
                      f"previous file is kept", str(path)) from error
    except BaseException:  # Ctrl-C while writing: the previous file is kept
        temporary.unlink(missing_ok=True)
        raise


def save_torch(path, state) -> None:
    """torch.save(state) to `path`, atomically (`atomic_write`)."""
    buffer = io.BytesIO()
    torch.save(state, buffer)
    atomic_write(path, buffer.getbuffer())
