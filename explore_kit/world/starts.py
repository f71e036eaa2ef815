"""Fixed start sets: the poses every policy is tested from, the same for all, stored beside the map.

Why fixed starts. With a random start per episode, two policies are tested on different
episodes and one unlucky start facing a wall can decide a comparison. So every map gets one
fixed set of start poses, drawn once by `make_start_set` from the map and a fixed seed that no
training run uses, and stored as data next to the map (`maps/map2.starts.csv`). Every policy,
learned or not, is tested on the same set, start by start. Map-1 also gets a separate
validation set (`maps/map1.validation.csv`) for choosing which weights of a run to keep.
Poses are (x [m], y [m], heading [rad]).
"""

from __future__ import annotations

import hashlib
import math
import sys
from pathlib import Path

import numpy as np

from explore_kit.config import EnvConfig, check_choice
from explore_kit.world.maps import OccupancyMap, load_map, resolve_map_path

START_SET_KINDS = {"test": 50, "validation": 10}
"""The kinds of start set and how many poses each holds by default."""
START_SET_SEEDS = {"test": 1_997_001, "validation": 1_997_002}
"""Seeds of the start sets: fixed, and far from every training seed (0, 1, 2, ...)."""
AHEAD_CLEAR_M = 1.0
"""A start's heading is chosen so that the beam straight ahead is clear for this far [m]."""
START_COLUMNS = ("x_m", "y_m", "heading_rad")


def map_fingerprint(occ_map: OccupancyMap) -> str:
    """A short hash of the grid, resolution and origin: a start set names the map it was made for."""
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(occ_map.occupied).tobytes())
    digest.update(repr((occ_map.shape, occ_map.resolution_m, tuple(occ_map.origin_m))).encode())
    return digest.hexdigest()[:16]


def free_distance_m(occ_map: OccupancyMap, x: float, y: float, heading: float,
                    max_m: float) -> float:
    """How far [m] a ray from (x, y) along `heading` runs through free cells of the grid,
    up to `max_m`; marched every quarter cell (a map-only check, no physics)."""
    step = occ_map.resolution_m / 4
    d = np.arange(step, max_m + step, step)
    row, col = occ_map.world_to_cell(x + d * math.cos(heading), y + d * math.sin(heading))
    rows, cols = occ_map.shape
    inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
    blocked = ~inside
    blocked[inside] = occ_map.occupied[row[inside], col[inside]]
    hit = np.flatnonzero(blocked)
    return float(max_m if len(hit) == 0 else d[hit[0]] - step)


def make_start_set(occ_map: OccupancyMap, n: int, seed: int, clearance_m: float,
                   ahead_clear_m: float = AHEAD_CLEAR_M, at_most: bool = False) -> np.ndarray:
    """`n` start poses (x [m], y [m], heading [rad]) as a float64 array (n, 3).

    Each pose sits at the centre of a different free cell with no wall within `clearance_m`
    [m], and faces a heading drawn uniformly until the beam straight ahead is clear for at
    least `ahead_clear_m` [m] (cells where 100 draws fail are skipped). One generator seeded
    with `seed` draws everything, so the same map and seed give the same set. Values are
    rounded to 6 decimals, as the start set file stores them. A map with room for fewer than
    `n`: ValueError saying how many, or with `at_most` those fewer poses.
    """
    rng = np.random.default_rng(seed)
    rows, cols = np.nonzero(occ_map.clear_cells(clearance_m))
    if len(rows) == 0:
        raise ValueError(f"Map '{occ_map.name}' has no free cell with {clearance_m} m clearance "
                         f"for a start pose.")
    poses = []
    for i in rng.permutation(len(rows)):
        x, y = (float(v) for v in occ_map.cell_to_world(rows[i], cols[i]))
        for _ in range(100):
            heading = float(rng.uniform(-math.pi, math.pi))
            if free_distance_m(occ_map, x, y, heading, ahead_clear_m) >= ahead_clear_m:
                poses.append((x, y, heading))
                break
        if len(poses) == n:
            return np.round(np.array(poses), 6)  # as the CSV stores them
    if at_most and poses:
        return np.round(np.array(poses), 6)
    raise ValueError(f"Map '{occ_map.name}' has room for only {len(poses)} start poses with "
                     f"{clearance_m} m clearance and {ahead_clear_m} m clear ahead; {n} asked.")


def start_set_path(map_name, kind: str = "test") -> Path:
    """Where a map's start set lives: beside its YAML, as NAME.starts.csv or NAME.validation.csv."""
    check_kind(kind)
    yaml_path = resolve_map_path(map_name)
    suffix = "starts" if kind == "test" else kind
    return yaml_path.with_name(f"{yaml_path.stem}.{suffix}.csv")


def check_kind(kind: str) -> str:
    """`kind` if it names a start set, else ValueError: "Unknown start set kind ...: use 'test'
    or 'validation'."."""
    return check_choice(kind, tuple(START_SET_KINDS), "start set kind")


def write_start_set(path: Path, poses: np.ndarray, occ_map: OccupancyMap, kind: str, seed: int,
                    clearance_m: float) -> None:
    """Write a start set as CSV, with a first comment line naming the map it belongs to."""
    header = (f"# explore_kit start set: kind={kind} map={occ_map.name!r} "
              f"map_fingerprint={map_fingerprint(occ_map)} seed={seed} "
              f"clearance_m={clearance_m} ahead_clear_m={AHEAD_CLEAR_M}\n")
    lines = [",".join(START_COLUMNS)] + [f"{x:.6f},{y:.6f},{h:.6f}" for x, y, h in poses]
    path.write_text(header + "\n".join(lines) + "\n")


def read_start_set(path: Path, occ_map: OccupancyMap, clearance_m: float) -> np.ndarray:
    """Read a start set, checking that it was made for `occ_map` and that every pose is free.

    ValueError in one sentence naming the file if it belongs to another map, is malformed, or
    holds a pose inside a wall.
    """
    lines = Path(path).read_text().splitlines()
    if not lines or not lines[0].startswith("# explore_kit start set:"):
        raise ValueError(f"Start set '{path}' does not begin with its '# explore_kit start set:' line.")
    fields = dict(item.split("=", 1) for item in lines[0].split(":", 1)[1].split() if "=" in item)
    if fields.get("map_fingerprint") != map_fingerprint(occ_map):
        raise ValueError(f"Start set '{path}' was made for another map than '{occ_map.name}' "
                         f"(fingerprint {fields.get('map_fingerprint')}, the map's is "
                         f"{map_fingerprint(occ_map)}): delete it to make a new one.")
    if len(lines) < 3 or lines[1].split(",") != list(START_COLUMNS):
        raise ValueError(f"Start set '{path}' must have the columns {','.join(START_COLUMNS)} "
                         f"and at least one pose.")
    try:
        poses = np.array([[float(v) for v in line.split(",")] for line in lines[2:]])
    except ValueError:
        raise ValueError(f"Start set '{path}' holds a value that is not a number.") from None
    if poses.ndim != 2 or poses.shape[1] != 3 or not np.isfinite(poses).all():
        raise ValueError(f"Start set '{path}' must hold three finite numbers per line.")
    clear = occ_map.clear_cells(clearance_m)
    row, col = occ_map.world_to_cell(poses[:, 0], poses[:, 1])
    rows, cols = occ_map.shape
    inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
    ok = inside.copy()
    ok[inside] = clear[row[inside], col[inside]]
    if not ok.all():
        bad = int(np.flatnonzero(~ok)[0])
        raise ValueError(f"Start set '{path}': pose {bad} {poses[bad].tolist()} is not a free cell "
                         f"with {clearance_m} m clearance on map '{occ_map.name}'.")
    return poses


def load_start_set(map_name, kind: str = "test", config: EnvConfig | None = None,
                   n: int | None = None) -> np.ndarray:
    """The fixed start poses (n, 3) of a map: read from beside the map, or made on first use.

    A map without a stored set (a map passed as a path, say) gets one made by `make_start_set`
    with the kind's seed, written next to the map file when that folder is writable, and a
    message on stderr says so. `n`: the default count of the kind (50 test, 10 validation); a
    small map with room for fewer gets as many as it has room for, and the message says how many.
    """
    check_kind(kind)
    config = config if config is not None else EnvConfig()
    occ_map = load_map(map_name)
    path = start_set_path(map_name, kind)
    if path.is_file():
        return read_start_set(path, occ_map, config.start_clearance_m)
    n = n or START_SET_KINDS[kind]
    poses = make_start_set(occ_map, n, START_SET_SEEDS[kind], config.start_clearance_m, at_most=True)
    try:
        write_start_set(path, poses, occ_map, kind, START_SET_SEEDS[kind], config.start_clearance_m)
        where = f"saved to {path}"
    except OSError:
        where = f"not saved ({path.parent} is not writable)"
    room = "" if len(poses) == n else f" (it has room for only {len(poses)} of the {n} asked)"
    print(f"explore_kit: map '{occ_map.name}' had no {kind} start set; made one of {len(poses)} poses"
          f"{room} (seed {START_SET_SEEDS[kind]}), {where}.", file=sys.stderr)
    return poses
