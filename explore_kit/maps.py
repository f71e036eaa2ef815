"""Occupancy maps: the kit's ASCII-grid YAML and ROS map_server YAML+PGM, loaded alike.

Conventions: row 0 of the grid is the top (largest y), x grows to the right, `origin` is the
world position [m] of the lower-left corner of the grid. `True` means occupied (a wall).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

FREE_CHAR = "."
WALL_CHAR = "#"


@dataclass(frozen=True)
class OccupancyMap:
    """A 2-D occupancy grid in metres."""

    occupied: np.ndarray
    """bool array (rows, cols); row 0 is the top of the map."""
    resolution_m: float
    """Side of one square cell [m]."""
    origin_m: tuple[float, float] = (0.0, 0.0)
    """World (x, y) of the grid's lower-left corner [m]."""
    start: tuple[float, float, float] | None = None
    """Start pose (x [m], y [m], heading [rad]), or None for a random free pose."""
    name: str = "map"
    description: str = ""

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the grid."""
        return self.occupied.shape

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) of the map [m]."""
        rows, cols = self.shape
        return cols * self.resolution_m, rows * self.resolution_m

    @property
    def free_area_m2(self) -> float:
        """Area of all free cells [m²]."""
        return float((~self.occupied).sum()) * self.resolution_m**2

    def world_to_cell(self, x, y):
        """Grid (row, col) of world points (x, y) [m]; arrays in, int arrays out (unclipped)."""
        col = np.floor((np.asarray(x) - self.origin_m[0]) / self.resolution_m).astype(np.int64)
        row_from_bottom = np.floor((np.asarray(y) - self.origin_m[1]) / self.resolution_m)
        return self.shape[0] - 1 - row_from_bottom.astype(np.int64), col

    def cell_to_world(self, row, col):
        """World (x, y) [m] of the centre of grid cells (row, col)."""
        x = self.origin_m[0] + (np.asarray(col) + 0.5) * self.resolution_m
        y = self.origin_m[1] + (self.shape[0] - 1 - np.asarray(row) + 0.5) * self.resolution_m
        return x, y

    def is_free(self, x: float, y: float) -> bool:
        """True if the world point (x, y) [m] lies in a free cell inside the map."""
        row, col = self.world_to_cell(x, y)
        rows, cols = self.shape
        return bool(0 <= row < rows and 0 <= col < cols and not self.occupied[row, col])

    def clear_cells(self, clearance_m: float) -> np.ndarray:
        """bool (rows, cols): free cells with no wall within `clearance_m` [m] (square window)."""
        k = max(0, math.ceil(clearance_m / self.resolution_m))
        blocked = _dilate(self.occupied, k)
        return ~blocked

    def sample_free_pose(self, rng: np.random.Generator, clearance_m: float):
        """A random pose (x, y, heading) in a free cell at least `clearance_m` from any wall."""
        rows, cols = np.nonzero(self.clear_cells(clearance_m))
        if len(rows) == 0:
            raise ValueError(
                f"Map '{self.name}' has no free cell with {clearance_m} m clearance for a start pose."
            )
        i = rng.integers(len(rows))
        x, y = self.cell_to_world(rows[i], cols[i])
        return float(x), float(y), float(rng.uniform(-math.pi, math.pi))


def _dilate(mask: np.ndarray, k: int) -> np.ndarray:
    """Binary dilation of `mask` by a (2k+1)² square, with cells outside the grid counted as set."""
    if k == 0:
        return mask.copy()
    padded = np.pad(mask, k, constant_values=True)
    # Separable max filter: first along rows, then along columns.
    rows = np.zeros_like(padded)
    for d in range(2 * k + 1):
        rows[:, k:-k] |= padded[:, d : d + mask.shape[1]]
    out = np.zeros(mask.shape, dtype=bool)
    for d in range(2 * k + 1):
        out |= rows[d : d + mask.shape[0], k:-k]
    return out


def merge_into_rectangles(occupied: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the occupied cells with few axis-aligned rectangles, greedily.

    Returns (row, col, n_rows, n_cols) per rectangle. Each run of occupied cells in a row is
    grown downwards while the rows below hold the same run, so a wall becomes one box, not
    hundreds (a 384x384 real map builds in well under a second).
    """
    todo = occupied.copy()
    rows, cols = todo.shape
    rects = []
    for r in range(rows):
        line = todo[r]
        if not line.any():
            continue
        # Start and end columns of each run of True in this row.
        edges = np.flatnonzero(np.diff(np.concatenate(([0], line.view(np.int8), [0]))))
        for c0, c1 in zip(edges[::2], edges[1::2]):
            r1 = r + 1
            while r1 < rows and todo[r1, c0:c1].all():
                r1 += 1
            todo[r:r1, c0:c1] = False
            rects.append((r, int(c0), r1 - r, int(c1 - c0)))
    return rects


# --- loading ----------------------------------------------------------------------------------


def builtin_map_names() -> list[str]:
    """Names accepted by `load_map`: 'map1', 'map2', 'real/tb3_sandbox', ..."""
    root = _maps_root()
    names = [p.stem for p in root.iterdir() if p.suffix == ".yaml"]
    real = root / "real"
    if real.is_dir():
        names += [f"real/{p.stem}" for p in real.iterdir() if p.suffix == ".yaml"]
    return sorted(names)


def _maps_root() -> Path:
    """The kit's map folder: package data in a wheel, the top-level maps/ in a checkout."""
    packaged = resources.files("explore_kit") / "maps"
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parent.parent / "maps"


def resolve_map_path(name_or_path) -> Path:
    """A built-in map name or a path -> the YAML file's path (FileNotFoundError if none)."""
    if isinstance(name_or_path, OccupancyMap):
        raise TypeError("resolve_map_path takes a name or a path, not an OccupancyMap.")
    text = str(name_or_path)
    candidate = Path(text).expanduser()
    if candidate.suffix in (".yaml", ".yml") or candidate.exists():
        if not candidate.is_file():
            raise FileNotFoundError(f"Map file '{candidate}' does not exist.")
        return candidate
    builtin = _maps_root() / f"{text}.yaml"
    if builtin.is_file():
        return builtin
    raise FileNotFoundError(
        f"No map named '{text}': give a YAML path or one of {', '.join(builtin_map_names())}."
    )


def load_map(name_or_path) -> OccupancyMap:
    """Load a kit map (ASCII `grid:`) or a ROS map_server map (`image:`) into an OccupancyMap.

    `name_or_path` is a built-in name ("map1", "map2", "real/tb3_sandbox", ...) or a YAML path.
    An OccupancyMap is returned as it is. Bad files raise FileNotFoundError or ValueError with
    one sentence naming the file and the problem.
    """
    if isinstance(name_or_path, OccupancyMap):
        return name_or_path
    path = resolve_map_path(name_or_path)
    try:
        spec = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ValueError(f"Map file '{path}' is not valid YAML{where}.") from None
    if not isinstance(spec, dict):
        raise ValueError(f"Map file '{path}' must hold a YAML mapping with 'grid' or 'image'.")
    if "grid" in spec:
        occ = _load_ascii(path, spec)
    elif "image" in spec:
        occ = _load_ros(path, spec)
    else:
        raise ValueError(f"Map file '{path}' has neither a 'grid' nor an 'image' key.")
    if occ.occupied.all():
        raise ValueError(f"Map file '{path}' has no free cell.")
    if occ.start is not None and not occ.is_free(occ.start[0], occ.start[1]):
        raise ValueError(
            f"Map file '{path}': start {list(occ.start)} is inside a wall or outside the map."
        )
    return occ


def _number(path: Path, spec: dict, key: str, default=None) -> float:
    """spec[key] as a float, or a ValueError naming the file and key."""
    value = spec.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"Map file '{path}': '{key}' must be a number, got {value!r}.")
    return float(value)


def _pose(path: Path, spec: dict, key: str, n: int):
    """spec[key] as a tuple of n floats (None if absent), or a ValueError."""
    value = spec.get(key)
    if value is None:
        return None
    if not isinstance(value, (list, tuple)) or len(value) != n or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
    ):
        raise ValueError(f"Map file '{path}': '{key}' must be a list of {n} numbers, got {value!r}.")
    return tuple(float(v) for v in value)


def _load_ascii(path: Path, spec: dict) -> OccupancyMap:
    """The kit's format: `grid` lines of '#' (wall) and '.' (free)."""
    resolution = _number(path, spec, "resolution")
    if resolution <= 0:
        raise ValueError(f"Map file '{path}': 'resolution' must be positive, got {resolution}.")
    if not isinstance(spec["grid"], str):
        raise ValueError(f"Map file '{path}': 'grid' must be a block of text lines.")
    lines = [line.rstrip() for line in spec["grid"].strip("\n").splitlines()]
    if not lines or not lines[0]:
        raise ValueError(f"Map file '{path}': 'grid' is empty.")
    width = len(lines[0])
    for i, line in enumerate(lines):
        if len(line) != width:
            raise ValueError(
                f"Map file '{path}': grid row {i} has {len(line)} characters, row 0 has {width}."
            )
        bad = set(line) - {FREE_CHAR, WALL_CHAR}
        if bad:
            raise ValueError(
                f"Map file '{path}': grid row {i} has unknown character {sorted(bad)[0]!r}; "
                f"use '{WALL_CHAR}' for walls and '{FREE_CHAR}' for free cells."
            )
    occupied = np.array([[ch == WALL_CHAR for ch in line] for line in lines], dtype=bool)
    return OccupancyMap(
        occupied=occupied,
        resolution_m=resolution,
        origin_m=_pose(path, spec, "origin", 2) or (0.0, 0.0),
        start=_pose(path, spec, "start", 3),
        name=str(spec.get("name", path.stem)),
        description=str(spec.get("description", "")),
    )


def _load_ros(path: Path, spec: dict) -> OccupancyMap:
    """ROS map_server format: a PGM/PNG image and thresholds; unknown cells become walls."""
    from PIL import Image

    image_path = path.parent / str(spec["image"])
    if not image_path.is_file():
        raise FileNotFoundError(f"Map file '{path}' names image '{image_path}', which does not exist.")
    resolution = _number(path, spec, "resolution")
    if resolution <= 0:
        raise ValueError(f"Map file '{path}': 'resolution' must be positive, got {resolution}.")
    occupied_thresh = _number(path, spec, "occupied_thresh", 0.65)
    free_thresh = _number(path, spec, "free_thresh", 0.196)
    if not 0.0 <= free_thresh < occupied_thresh <= 1.0:
        raise ValueError(
            f"Map file '{path}': thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1, "
            f"got free_thresh={free_thresh}, occupied_thresh={occupied_thresh}."
        )
    origin = _pose(path, spec, "origin", 3) or (0.0, 0.0, 0.0)
    try:
        with Image.open(image_path) as img:
            pixels = np.asarray(img.convert("L"), dtype=np.float64)
    except Exception:
        raise ValueError(f"Map image '{image_path}' could not be read as an image.") from None
    occupancy = pixels / 255.0 if spec.get("negate", 0) else (255.0 - pixels) / 255.0
    free = occupancy < free_thresh
    return OccupancyMap(
        occupied=~free,  # occupied and unknown alike are walls
        resolution_m=resolution,
        origin_m=(origin[0], origin[1]),
        start=_pose(path, spec, "start", 3),
        name=str(spec.get("name", path.stem)),
        description=str(spec.get("description", "")),
    )
