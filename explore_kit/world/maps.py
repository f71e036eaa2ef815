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
from PIL import Image

FREE_CHAR = "."
WALL_CHAR = "#"

MIN_RESOLUTION_M = 0.001
"""Finest cell side a map may have [m]. The coverage grid samples every beam every half cell:
at 1 mm and the 5 m LiDAR range that is 10,000 samples a beam, 2 million a scan (about 50 MB
of temporaries and 15 ms an env step); much finer cells end in a MemoryError."""
MAX_RESOLUTION_M = 1.0
"""Coarsest cell side a map may have [m], over twice the robot's length. A 5 m beam then still
crosses 5 cells (10 coverage samples); from 20 m cells up no sample is left and nothing would
ever count as explored."""
MAX_CELLS = 4096 * 4096
"""Most cells a map may have (16,777,216: a 205 m square at 0.05 m). Memory: the coverage grid
holds three bool arrays of this size and makes a fourth every env step (64 MB at the limit,
about 3 ms a step), and reading a ROS image takes two float64 arrays (256 MB)."""
MAX_WALL_RECTANGLES = 16_384
"""Most wall rectangles a map may need: `merge_into_rectangles` of the grid with the one-cell
frame `sim.build_walls` adds. build_walls makes all walls one triangle mesh of 8 vertices per
rectangle, and pybullet's createCollisionShape takes at most 131,072 vertices (measured with
pybullet 3.2.7: 16,384 rectangles build, 16,385 fail with "createCollisionShape failed")."""


def grid_to_cell(u, v, height: int | None = None):
    """(row, col) int64 of the cells holding grid points (u, v) [cells from the grid's corner].

    The kit's one rounding rule: floor, so a point a hair left of the grid (u = -1e-6) is in
    column -1, outside it, never in column 0. `height` (rows) counts rows from the top, as
    `OccupancyMap` does; None counts them up from v = 0. Unclipped.
    """
    col = np.floor(u).astype(np.int64)
    row_up = np.floor(v).astype(np.int64)
    return (row_up if height is None else height - 1 - row_up), col


def world_to_cell(x, y, origin_m, resolution_m: float, height: int | None = None):
    """(row, col) int64 of the cells holding world points (x, y) [m] on a grid whose corner
    cell starts at `origin_m` (x, y) [m], cells `resolution_m` [m] a side; `height` as in
    `grid_to_cell`. Unclipped."""
    return grid_to_cell((np.asarray(x) - origin_m[0]) / resolution_m,
                        (np.asarray(y) - origin_m[1]) / resolution_m, height)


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
        return world_to_cell(x, y, self.origin_m, self.resolution_m, self.shape[0])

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

    def _wall_centres(self):
        """World (x, y) [m] of the centres of all wall cells, the one-cell frame around the
        grid included (the walls `sim.build_walls` builds)."""
        rows, cols = np.nonzero(np.pad(self.occupied, 1, constant_values=True))
        return self.cell_to_world(rows - 1, cols - 1)

    def nearest_wall(self, x: float, y: float) -> tuple[float, tuple[float, float]]:
        """(distance [m] from the point (x, y) [m] to the nearest wall cell, that cell's centre
        (x, y) [m]); 0 inside a wall. The frame outside the grid counts as wall."""
        wx, wy = self._wall_centres()
        half = self.resolution_m / 2
        d = np.hypot(np.maximum(np.abs(wx - x) - half, 0.0), np.maximum(np.abs(wy - y) - half, 0.0))
        i = int(np.argmin(d))
        return float(d[i]), (float(wx[i]), float(wy[i]))

    def body_gap(self, x: float, y: float, heading: float, length_m: float,
                 width_m: float) -> tuple[float, tuple[float, float]]:
        """(gap [m] between a robot body and the nearest wall cell, that cell's centre (x, y) [m]).

        The body is a length_m x width_m rectangle centred on (x, y) [m], its length along
        `heading` [rad]. The gap is 0 if the body touches or overlaps a wall (separating axes),
        else the shortest distance between the two rectangles (attained at a corner of one).
        """
        wx, wy = self._wall_centres()
        h, a, b = self.resolution_m / 2, length_m / 2, width_m / 2
        c, s = math.cos(heading), math.sin(heading)
        dx, dy = wx - x, wy - y
        u, v = c * dx + s * dy, -s * dx + c * dy  # cell centres in the body frame
        overlap = ((np.abs(u) < a + h * (abs(c) + abs(s))) & (np.abs(v) < b + h * (abs(c) + abs(s)))
                   & (np.abs(dx) < h + a * abs(c) + b * abs(s))
                   & (np.abs(dy) < h + a * abs(s) + b * abs(c)))
        gap = np.full(dx.shape, np.inf)
        for sx in (-h, h):  # cell corners to the body, in the body frame
            for sy in (-h, h):
                cu, cv = c * (dx + sx) + s * (dy + sy), -s * (dx + sx) + c * (dy + sy)
                gap = np.minimum(gap, np.hypot(np.maximum(np.abs(cu) - a, 0.0),
                                               np.maximum(np.abs(cv) - b, 0.0)))
        for pa in (-a, a):  # body corners to the cells, in the world frame
            for pb in (-b, b):
                px, py = x + c * pa - s * pb, y + s * pa + c * pb
                gap = np.minimum(gap, np.hypot(np.maximum(np.abs(px - wx) - h, 0.0),
                                               np.maximum(np.abs(py - wy) - h, 0.0)))
        gap[overlap] = 0.0
        i = int(np.argmin(gap))
        return float(gap[i]), (float(wx[i]), float(wy[i]))


def check_start(occ_map: OccupancyMap, body_length_m: float, body_width_m: float,
                clearance_m: float, where: str | None = None) -> None:
    """ValueError in one sentence if the map's `start` is too close to a wall for the robot.

    A start must keep `clearance_m` [m] (EnvConfig.start_clearance_m, as a random start does)
    between its centre and every wall, and the robot's body, a body_length_m x body_width_m
    rectangle [m] at the start heading, may not touch one (else the first step can end the
    episode with -100). `where` opens the message (default: "Map 'NAME'"). No start: nothing.
    """
    if occ_map.start is None:
        return
    where = where or f"Map '{occ_map.name}'"
    x, y, heading = occ_map.start
    start = "[" + ", ".join(f"{float(v):g}" for v in occ_map.start) + "]"
    centre_m, (wx, wy) = occ_map.nearest_wall(x, y)
    gap_m, (bx, by) = occ_map.body_gap(x, y, heading, body_length_m, body_width_m)
    body = f"the robot's {body_length_m:g} x {body_width_m:g} m body"
    if centre_m < clearance_m:
        raise ValueError(
            f"{where}: start {start} is {centre_m:.3f} m from the nearest wall (the cell centred "
            f"at ({wx:.3f}, {wy:.3f}) m){f', so {body} overlaps a wall' if gap_m <= 0 else ''}, "
            f"but a start needs {clearance_m:g} m of clearance (EnvConfig.start_clearance_m).")
    if gap_m <= 0:
        raise ValueError(
            f"{where}: at start {start} {body} overlaps the wall cell centred at ({bx:.3f}, "
            f"{by:.3f}) m, although its centre keeps the start clearance of {clearance_m:g} m "
            f"(EnvConfig.start_clearance_m) from the nearest wall, {centre_m:.3f} m away.")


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
    return Path(__file__).resolve().parents[2] / "maps"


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
    An OccupancyMap is returned as it is, once checked. Bad files raise FileNotFoundError or
    ValueError with one sentence naming the file and the problem (`check_grid` lists the
    limits: finite numbers, resolution, cells, wall rectangles).
    """
    if isinstance(name_or_path, OccupancyMap):
        check_grid(name_or_path, f"Map '{name_or_path.name}'")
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
    check_grid(occ, f"Map file '{path}'")
    return occ


def check_grid(occ: OccupancyMap, where: str) -> None:
    """ValueError in one sentence, opened by `where`, unless the map can be simulated.

    Checks: finite resolution, origin and start; MIN_RESOLUTION_M <= resolution <=
    MAX_RESOLUTION_M; at most MAX_CELLS cells, at least one free; at most MAX_WALL_RECTANGLES
    wall rectangles; the start's centre in a free cell (its clearance needs the robot and the
    config: `check_start`, which ExploreEnv calls).
    """
    resolution = occ.resolution_m
    if not _finite(resolution):
        raise ValueError(f"{where}: 'resolution' must be a finite number, got {resolution}.")
    _check_resolution(where, float(resolution))
    for key, value in (("origin", occ.origin_m), ("start", occ.start)):
        if value is not None and not all(_finite(v) for v in value):
            raise ValueError(f"{where}: '{key}' must hold finite numbers, got {list(value)}.")
    occupied = occ.occupied
    if not isinstance(occupied, np.ndarray) or occupied.ndim != 2 or occupied.dtype != bool:
        raise ValueError(f"{where}: the grid must be a 2-D bool array, got "
                         f"{getattr(occupied, 'dtype', type(occupied).__name__)} "
                         f"{getattr(occupied, 'shape', '')}.")
    _check_cells(where, *occupied.shape)
    if occupied.all():
        raise ValueError(f"{where} has no free cell.")
    _check_wall_rectangles(where, occupied)
    if occ.start is not None and not occ.is_free(occ.start[0], occ.start[1]):
        raise ValueError(f"{where}: start {list(occ.start)} is inside a wall or outside the map.")


def _finite(value) -> bool:
    """True for a real number that is neither NaN nor infinite (False for huge ints too)."""
    try:
        return not isinstance(value, bool) and math.isfinite(value)
    except (TypeError, OverflowError):
        return False


def _check_resolution(where: str, resolution: float) -> None:
    if not MIN_RESOLUTION_M <= resolution <= MAX_RESOLUTION_M:
        raise ValueError(f"{where}: 'resolution' must be between {MIN_RESOLUTION_M} and "
                         f"{MAX_RESOLUTION_M} m per cell, got {resolution}.")


def _check_cells(where: str, rows: int, cols: int) -> None:
    if rows * cols > MAX_CELLS:
        raise ValueError(f"{where}: the grid has {rows} x {cols} = {rows * cols:,} cells, more "
                         f"than the {MAX_CELLS:,} the kit takes (the memory of the coverage grid).")


def count_wall_rectangles(occupied: np.ndarray) -> int:
    """Wall rectangles `sim.build_walls` makes of a grid: `merge_into_rectangles` of the grid
    inside its one-cell frame."""
    return len(merge_into_rectangles(np.pad(occupied, 1, constant_values=True)))


def _check_wall_rectangles(where: str, occupied: np.ndarray) -> None:
    # Each rectangle starts at a run of wall cells in a row, so the runs (counted fast) bound
    # the rectangles; merge only when that bound is over the limit.
    framed = np.pad(occupied, 1, constant_values=True)
    runs = framed.shape[0] + int(np.count_nonzero(framed[:, 1:] & ~framed[:, :-1]))
    if runs <= MAX_WALL_RECTANGLES:
        return
    n = count_wall_rectangles(occupied)
    if n > MAX_WALL_RECTANGLES:
        raise ValueError(f"{where}: its walls need {n:,} rectangles, more than the "
                         f"{MAX_WALL_RECTANGLES:,} one pybullet mesh can hold (131,072 vertices, "
                         f"8 a rectangle); merge scattered wall cells or use a coarser grid.")


def _number(path: Path, spec: dict, key: str, default=None) -> float:
    """spec[key] as a finite float, or a ValueError naming the file and key."""
    value = spec.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"Map file '{path}': '{key}' must be a number, got {value!r}.")
    if not _finite(value):
        raise ValueError(f"Map file '{path}': '{key}' must be a finite number, got {value!r}.")
    return float(value)


def _pose(path: Path, spec: dict, key: str, n: int):
    """spec[key] as a tuple of n finite floats (None if absent), or a ValueError."""
    value = spec.get(key)
    if value is None:
        return None
    if not isinstance(value, (list, tuple)) or len(value) != n or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
    ):
        raise ValueError(f"Map file '{path}': '{key}' must be a list of {n} numbers, got {value!r}.")
    if not all(_finite(v) for v in value):
        raise ValueError(f"Map file '{path}': '{key}' must be a list of {n} finite numbers, "
                         f"got {value!r}.")
    return tuple(float(v) for v in value)


def _resolution(path: Path, spec: dict) -> float:
    """The map file's cell side [m]: positive and within the kit's limits, or a ValueError."""
    resolution = _number(path, spec, "resolution")
    if resolution <= 0:
        raise ValueError(f"Map file '{path}': 'resolution' must be positive, got {resolution}.")
    _check_resolution(f"Map file '{path}'", resolution)
    return resolution


def _load_ascii(path: Path, spec: dict) -> OccupancyMap:
    """The kit's format: `grid` lines of '#' (wall) and '.' (free)."""
    resolution = _resolution(path, spec)
    if not isinstance(spec["grid"], str):
        raise ValueError(f"Map file '{path}': 'grid' must be a block of text lines.")
    lines = [line.rstrip() for line in spec["grid"].strip("\n").splitlines()]
    if not lines or not lines[0]:
        raise ValueError(f"Map file '{path}': 'grid' is empty.")
    width = len(lines[0])
    _check_cells(f"Map file '{path}'", len(lines), width)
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
    image_path = path.parent / str(spec["image"])
    if not image_path.is_file():
        raise FileNotFoundError(f"Map file '{path}' names image '{image_path}', which does not exist.")
    resolution = _resolution(path, spec)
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
            cols, rows = img.size  # read from the header: refuse a huge image before decoding it
            if rows * cols <= MAX_CELLS:
                pixels = np.asarray(img.convert("L"), dtype=np.float64)
    except Exception:
        raise ValueError(f"Map image '{image_path}' could not be read as an image.") from None
    _check_cells(f"Map file '{path}'", rows, cols)
    negate = spec.get("negate", 0)
    if isinstance(negate, str) or negate not in (0, 1):  # a number (true and false are 1 and 0)
        raise ValueError(f"Map file '{path}': negate must be 0 or 1 (a number, as map_server "
                         f"reads it), got {negate!r}.")
    occupancy = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    free = occupancy < free_thresh
    return OccupancyMap(
        occupied=~free,  # occupied and unknown alike are walls
        resolution_m=resolution,
        origin_m=(origin[0], origin[1]),
        start=_pose(path, spec, "start", 3),
        name=str(spec.get("name", path.stem)),
        description=str(spec.get("description", "")),
    )
