"""Per-episode CSV logs: one row per episode, written and flushed one at a time.

Floats are written with 10 significant digits, so equal runs give equal bytes.
"""

from __future__ import annotations

import math
import os
from pathlib import Path


def format_row(row: dict, columns) -> str:
    """One CSV line of `row`'s values in the order of `columns` (bools as 0/1)."""
    def fmt(value):
        if isinstance(value, bool):
            return str(int(value))
        if isinstance(value, float):
            return "nan" if math.isnan(value) else format(value, ".10g")
        return str(value)
    return ",".join(fmt(row[c]) for c in columns)


class CsvLog:
    """A CSV file with a header, one row written and flushed at a time.

    append=True continues an existing file (its header is kept, none is written).
    """

    def __init__(self, path, columns, append: bool = False):
        self.columns = columns
        self.file = open(path, "a" if append else "w", encoding="utf-8")
        if not append:
            self.file.write(",".join(columns) + "\n")
            self.file.flush()

    def write(self, row: dict) -> None:
        self.file.write(format_row(row, self.columns) + "\n")
        self.file.flush()

    def sync(self) -> None:
        """Make the rows written so far durable (fsync), as a checkpoint that counts them is."""
        self.file.flush()
        os.fsync(self.file.fileno())

    def close(self) -> None:
        self.file.close()


def read_log(path) -> list[dict]:
    """The rows of a per-episode CSV as dicts of floats (int for `episode`, `steps`, `start`)."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    rows = []
    for line in lines[1:]:
        row = {k: float(v) for k, v in zip(header, line.split(","))}
        for k in ("episode", "steps", "start"):
            if k in row:
                row[k] = int(row[k])
        rows.append(row)
    return rows


def truncate_log(path, episodes: int) -> None:
    """Keep the header and the rows of episodes 0 .. episodes - 1 of a log with an `episode`
    first column; drop the rest, and a torn last line (a run killed while writing it)."""
    path = Path(path)
    if not path.exists():
        return
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines = lines[:-1]  # torn: the process died in the middle of the line
    kept = [line for line in lines[1:] if int(line.split(",", 1)[0]) < episodes]
    path.write_text("".join(lines[:1] + kept), encoding="utf-8")


def check_log(path, columns, episodes, before: int, why: str) -> None:
    """Keep the rows of episodes before `before` in a log with an `episode` first column, as
    `truncate_log` does, after checking that the log has `columns`' header and that those rows
    are exactly `episodes` (episode numbers, in order). Otherwise ValueError: "'path' <what
    is wrong>, but <why>." (nothing is changed then)."""
    path = Path(path)
    header = ",".join(columns)
    if not path.is_file():
        raise ValueError(f"'{path}' is missing, but {why}.")
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    if not lines or lines[0].rstrip("\n") != header:
        raise ValueError(f"'{path}' does not start with its header ({header[:40]}...), but {why}.")
    if not lines[-1].endswith("\n"):
        lines = lines[:-1]  # torn: the process died in the middle of the line
    kept, numbers = [], []
    for line in lines[1:]:
        first = line.split(",", 1)[0]
        if not first.strip().isdigit():
            raise ValueError(f"'{path}' holds a row that is not an episode's ({line.strip()[:40]!r}), "
                             f"but {why}.")
        if int(first) < before:
            kept.append(line)
            numbers.append(int(first))
    if numbers != list(episodes):
        held = f"{len(numbers)} rows" + (f" (episodes {numbers[0]} to {numbers[-1]})" if numbers else "")
        raise ValueError(f"'{path}' holds {held} of episodes before {before}, but {why}.")
    path.write_text("".join(lines[:1] + kept), encoding="utf-8")
