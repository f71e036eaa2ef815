"""A map written as the kit's ASCII-grid YAML (`load_map` reads it back unchanged)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import yaml

from explore_kit.world.maps import FREE_CHAR, WALL_CHAR, OccupancyMap


def map_yaml(occ_map: OccupancyMap) -> str:
    """The map as the kit's ASCII-grid YAML text (`load_map` reads it back unchanged)."""
    head = yaml.safe_dump({"name": occ_map.name, "description": occ_map.description},
                          sort_keys=False, allow_unicode=True, width=92)
    lines = [head.rstrip("\n"),
             f"resolution: {float(occ_map.resolution_m)!r}          # metres per character",
             f"origin: [{float(occ_map.origin_m[0])!r}, {float(occ_map.origin_m[1])!r}]"]
    if occ_map.start is not None:
        lines.append("start: [" + ", ".join(repr(float(v)) for v in occ_map.start)
                     + "]   # x [m], y [m], heading [rad]")
    lines.append("grid: |")
    chars = np.where(occ_map.occupied, WALL_CHAR, FREE_CHAR)
    lines += ["  " + "".join(row) for row in chars]
    return "\n".join(lines) + "\n"


def write_map_yaml(occ_map: OccupancyMap, path, overwrite: bool = False) -> Path:
    """Write the map as the kit's YAML at `path`; FileExistsError (one sentence) if the file
    exists and not `overwrite`. Written to a temporary file and renamed, so never half."""
    path = Path(path)
    if path.suffix not in (".yaml", ".yml"):
        raise ValueError(f"A map file's name must end in .yaml (load_map reads it by that), "
                         f"got '{path}'.")
    if path.exists() and not overwrite:
        raise FileExistsError(f"Map file '{path}' already exists; pass --overwrite "
                              f"(overwrite=True) to replace it.")
    if path.exists() and path.is_dir():
        raise IsADirectoryError(f"'{path}' is a folder, not a map file.")
    text = map_yaml(occ_map)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        if overwrite:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)  # fails if the file appeared meanwhile
    finally:
        tmp.unlink(missing_ok=True)
    return path


def same_map(a: OccupancyMap, b: OccupancyMap) -> bool:
    """True if the two maps have the same grid, resolution, origin, start, name and text."""
    return (a.occupied.shape == b.occupied.shape and bool(np.array_equal(a.occupied, b.occupied))
            and a.resolution_m == b.resolution_m and tuple(a.origin_m) == tuple(b.origin_m)
            and (None if a.start is None else tuple(a.start))
            == (None if b.start is None else tuple(b.start))
            and a.name == b.name and a.description == b.description)
