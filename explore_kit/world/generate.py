"""Training maps drawn from a seed: rooms, corridors, doors the robot can pass, and clutter.

`generate(seed)` returns an `OccupancyMap` like the kit's own (map1, map2): 0.25 m cells, walls
0.5 m thick, an outer wall, rooms made by splitting the rectangle again and again (a BSP), now
and then a corridor strip across a part of it with doors along both sides (long corridors,
dead-end rooms, loops where a wall gets a second door), small clutter blocks (pillars,
tables, desks) and a start pose. `map_files.write_map_yaml` writes it in the kit's ASCII-grid
YAML, and `load_map` of that file gives the same map back (`map_files.same_map`).
`explore-kit generate-map --seed N --out FILE.yaml` does both from the command line.

Randomness. One `numpy.random.default_rng(seed)` (PCG64, the same stream on every machine)
draws everything; nothing else is random. Same seed, same grid bytes, start and text.

How wide a door. The robot turns by pivoting about a wheel; the room a pivot needs around
the axle centre is `Footprint.from_urdf().turn_room_m`, 0.585 m for the kit's 0.45 x 0.38 m
body. Doors, and every gap clutter leaves, are at least that, rounded up to whole cells:
3 cells = 0.75 m at 0.25 m (doors are 3 to 5 cells, 0.75 to 1.25 m; corridors 1.0 to 1.5 m).

What every map is checked for (`generate_checks.check_generated`; a draw that fails is redrawn from the same
generator, at most MAX_ATTEMPTS times, and then `generate` raises ValueError naming the seed):
- the start keeps EnvConfig.start_clearance_m (0.45 m) and the body touches no wall
  (`maps.check_start`, as ExploreEnv checks the kit's maps);
- all free space is one place for the robot with room to turn: from the start, the centre of
  a disc of the body's circumscribed radius (0.294 m, `reachable.robot_radii_m`) reaches every
  door's middle, and that disc, moved wherever its centre can go, covers every free cell
  (`reachable.unreachable_regions` finds 0 m² left) - so no room is shut off by a door or by
  clutter;
- no passage is narrower than the robot needs to turn (`reachable.tight_spots` at the
  circumscribed radius finds none);
- the free area is FREE_FRACTION_RANGE of the map's area.
The reach is measured on a 0.125 m lattice (half a cell), which is exact for gaps of whole
0.25 m cells at these radii and takes about 20 ms a map (the kit's 0.05 m lattice: 160 ms).

Seed ranges, so that later code never trains or tunes on test maps: TRAIN_SEEDS (0 to
999,999), VALIDATION_SEEDS (1,000,000 to 1,999,999), TEST_SEEDS (2,000,000 to 2**32 - 1,
held out); `seed_split(seed)` names the range. None of them overlaps the start sets' seeds
(1,997,001 and 1,997,002 draw poses on map1 and map2, not maps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.world.generate_checks import check_generated, footprint
from explore_kit.world.maps import OccupancyMap
from explore_kit.world.starts import AHEAD_CLEAR_M, free_distance_m

GENERATOR_VERSION = 1
"""Bumped whenever the same seed would draw a different map; named in every description."""

TRAIN_SEEDS = range(0, 1_000_000)
"""Seeds of training maps."""
VALIDATION_SEEDS = range(1_000_000, 2_000_000)
"""Seeds of validation maps (choosing weights, tuning); never trained on."""
TEST_SEEDS = range(2_000_000, 2**32)
"""Seeds of held-out test maps: never trained or tuned on."""
MAX_SEED = 2**32 - 1

RESOLUTION_M = 0.25
"""Cell side of generated maps [m], as map1 and map2."""
SIZE_RANGE_M = ((10.0, 14.0), (8.0, 12.0))
"""(width, height) ranges [m] a map's outer size is drawn from (map1 is 12 x 10 m)."""
WALL_M = 0.5
"""Thickness of outer and inner walls [m] (two cells, as map1 and map2)."""
MIN_ROOM_M = 2.0
"""Smallest side of a room [m]."""
DOOR_MAX_M = 1.25
"""Widest door [m]; the narrowest is the robot's turn room (`door_min_m`: 0.585 m, 0.75 m in
whole 0.25 m cells)."""
CORRIDOR_WIDTH_RANGE_M = (1.0, 1.5)
"""Width of a corridor strip [m]."""
CLUTTER_SIZES_M = ((0.25, 0.25), (0.5, 0.5), (0.5, 0.75), (0.5, 1.0), (0.25, 0.75))
"""Clutter blocks (rows x cols before a random quarter turn) [m]: pillars, tables, desks."""
MAX_ATTEMPTS = 8
"""Draws `generate` tries for one seed before it gives up with a ValueError."""
REACH_LATTICE_M = RESOLUTION_M / 2
"""Lattice of the reach checks [m]: half a cell."""


@dataclass(frozen=True)
class Door:
    """An opening in a wall: cells [row0, row1) x [col0, col1) of the wall, now free."""

    row0: int
    row1: int
    col0: int
    col1: int
    in_vertical_wall: bool
    """True if the wall runs north-south (the door's width is then along the rows)."""

    @property
    def width_cells(self) -> int:
        return (self.row1 - self.row0) if self.in_vertical_wall else (self.col1 - self.col0)


@dataclass
class _Layout:
    occupied: np.ndarray
    doors: list
    rooms: int = 0
    corridors: int = 0
    clutter: int = 0


def seed_split(seed: int) -> str:
    """'train', 'validation' or 'test': which range of generated-map seeds `seed` is in."""
    seed = check_seed(seed)
    if seed in TRAIN_SEEDS:
        return "train"
    return "validation" if seed in VALIDATION_SEEDS else "test"


def check_seed(seed) -> int:
    """The seed as an int, or a ValueError in one sentence (a whole number in [0, 2**32 - 1])."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"A generated-map seed must be a whole number, got {seed!r}.")
    if not 0 <= int(seed) <= MAX_SEED:
        raise ValueError(f"A generated-map seed must be between 0 and {MAX_SEED} (2**32 - 1), "
                         f"got {seed}.")
    return int(seed)


def door_min_m(config: EnvConfig | None = None) -> float:
    """The narrowest door [m]: the room the robot's pivot needs (Footprint.turn_room_m, 0.585 m)."""
    config = config if config is not None else EnvConfig()
    return footprint(config.robot_urdf).turn_room_m


@dataclass(frozen=True)
class _Cells:
    """The generator's sizes in cells for one resolution."""

    wall: int
    room: int
    door_min: int
    door_max: int
    corridor_min: int
    corridor_max: int

    @classmethod
    def at(cls, resolution_m: float, config: EnvConfig) -> "_Cells":
        def up(m):
            return max(1, math.ceil(m / resolution_m - 1e-9))
        door_min = up(door_min_m(config))
        return cls(wall=up(WALL_M), room=up(MIN_ROOM_M), door_min=door_min,
                   door_max=max(door_min, up(DOOR_MAX_M)),
                   corridor_min=max(door_min, up(CORRIDOR_WIDTH_RANGE_M[0])),
                   corridor_max=max(door_min, up(CORRIDOR_WIDTH_RANGE_M[1])))


# --- drawing ----------------------------------------------------------------------------------


def _blocked_by_door(doors, r0, r1, c0, c1, margin: int = 1) -> bool:
    """Would wall cells [r0, r1) x [c0, c1), grown by `margin`, touch a door's opening?"""
    return any(d.row0 < r1 + margin and r0 - margin < d.row1 and d.col0 < c1 + margin
               and c0 - margin < d.col1 for d in doors)


def _wall_positions(rng, lo: int, hi: int, vertical: bool, layout, rect,
                    k: _Cells) -> int | None:
    """A random first row/col in [lo, hi] for a wall of k.wall cells that blocks no door."""
    r0, r1, c0, c1 = rect
    options = []
    for p in range(lo, hi + 1):
        cells = (r0, r1, p, p + k.wall) if vertical else (p, p + k.wall, c0, c1)
        if not _blocked_by_door(layout.doors, *cells):
            options.append(p)
    return int(rng.choice(options)) if options else None


def _add_wall(rng, layout: _Layout, rect, p: int, vertical: bool, k: _Cells, doors: int) -> None:
    """Wall at first col (vertical) or row p across `rect`, with `doors` openings in it."""
    r0, r1, c0, c1 = rect
    occ = layout.occupied
    if vertical:
        occ[r0:r1, p:p + k.wall] = True
    else:
        occ[p:p + k.wall, c0:c1] = True
    length = (r1 - r0) if vertical else (c1 - c0)
    placed: list[tuple[int, int]] = []
    for _ in range(doors):
        width = int(rng.integers(k.door_min, min(k.door_max, length) + 1))
        free = [a for a in range(0, length - width + 1)
                if all(a + width + k.door_min <= b or b + w + k.door_min <= a for b, w in placed)]
        if not free:
            break
        a = int(rng.choice(free))
        placed.append((a, width))
        if vertical:
            door = Door(r0 + a, r0 + a + width, p, p + k.wall, True)
        else:
            door = Door(p, p + k.wall, c0 + a, c0 + a + width, False)
        occ[door.row0:door.row1, door.col0:door.col1] = False
        layout.doors.append(door)


def _split(rng, layout: _Layout, rect, depth: int, k: _Cells) -> None:
    """Split `rect` (rows [r0, r1) x cols [c0, c1) of free cells) into rooms, recursively."""
    r0, r1, c0, c1 = rect
    h, w = r1 - r0, c1 - c0
    can = {True: w >= 2 * k.room + k.wall, False: h >= 2 * k.room + k.wall}  # vertical wall?
    area_m2 = h * w * RESOLUTION_M**2
    if not (can[True] or can[False]) or (depth >= 2 and rng.random() < 0.25 + 0.1 * depth
                                         and area_m2 < 20.0):
        layout.rooms += 1
        return
    if can[True] and can[False]:
        vertical = bool(rng.random() < (0.75 if w > h else 0.25 if h > w else 0.5))
    else:
        vertical = can[True]
    length = w if vertical else h
    span_lo, span_hi = (c0, c1) if vertical else (r0, r1)
    corridor = int(rng.integers(k.corridor_min, k.corridor_max + 1))
    if depth <= 1 and length >= 2 * k.room + 2 * k.wall + corridor and rng.random() < 0.55:
        # A corridor strip: wall, corridor, wall, with doors into both sides.
        lo = span_lo + k.room
        hi = span_hi - k.room - 2 * k.wall - corridor
        p = _wall_positions(rng, lo, hi, vertical, layout, rect, k)
        q = None if p is None else p + k.wall + corridor
        if p is not None and not _blocked_by_door(layout.doors, *(
                (r0, r1, q, q + k.wall) if vertical else (q, q + k.wall, c0, c1))):
            side = (r1 - r0) if vertical else (c1 - c0)
            n_doors = 1 + int(side >= 4 * k.room and rng.random() < 0.5)
            _add_wall(rng, layout, rect, p, vertical, k, n_doors)
            _add_wall(rng, layout, rect, q, vertical, k, 1 + int(rng.random() < 0.4))
            layout.corridors += 1
            for half in _halves(rect, vertical, p, q + k.wall):
                _split(rng, layout, half, depth + 1, k)
            return
    p = _wall_positions(rng, span_lo + k.room, span_hi - k.room - k.wall, vertical, layout,
                        rect, k)
    if p is None:  # every place for a wall would block a door: keep the room whole
        layout.rooms += 1
        return
    side = (r1 - r0) if vertical else (c1 - c0)
    _add_wall(rng, layout, rect, p, vertical, k, 1 + int(side >= 3 * k.room and rng.random() < 0.25))
    for half in _halves(rect, vertical, p, p + k.wall):
        _split(rng, layout, half, depth + 1, k)


def _halves(rect, vertical: bool, end: int, start: int) -> tuple[tuple, tuple]:
    """The two parts of `rect` = (r0, r1, c0, c1) [cells] either side of a wall (or a corridor
    and its walls) across it: the first ends at `end`, the second begins at `start`."""
    r0, r1, c0, c1 = rect
    if vertical:
        return (r0, r1, c0, end), (r0, r1, start, c1)
    return (r0, end, c0, c1), (start, r1, c0, c1)


def _add_clutter(rng, layout: _Layout, resolution_m: float, k: _Cells) -> None:
    """Free-standing blocks, each with a turn room's margin (k.door_min cells) of free floor
    around it and kept out of every door's mouth, so none closes a passage."""
    occ = layout.occupied
    m = k.door_min
    keep_out = np.zeros_like(occ)
    for d in layout.doors:
        g = m + 1
        keep_out[max(0, d.row0 - g):d.row1 + g, max(0, d.col0 - g):d.col1 + g] = True
    free_m2 = float((~occ).sum()) * resolution_m**2
    target = int(rng.integers(round(free_m2 / 25), round(free_m2 / 8) + 1))
    for _ in range(2 * target):
        if layout.clutter >= target:
            break
        bh, bw = CLUTTER_SIZES_M[int(rng.integers(len(CLUTTER_SIZES_M)))]
        bh, bw = (max(1, round(bh / resolution_m)), max(1, round(bw / resolution_m)))
        if rng.random() < 0.5:
            bh, bw = bw, bh
        # Every top-left corner (r, c) whose block has m free cells all round and no door's
        # mouth under it, found at once from window sums.
        fits = _window_sum(occ, bh + 2 * m, bw + 2 * m) == 0
        mouth = _window_sum(keep_out, bh, bw)[m:, m:][:fits.shape[0], :fits.shape[1]] > 0
        rows, cols = np.nonzero(fits & ~mouth)
        if len(rows) == 0:
            continue
        i = int(rng.integers(len(rows)))
        r, c = int(rows[i]) + m, int(cols[i]) + m
        occ[r:r + bh, c:c + bw] = True
        layout.clutter += 1


def _window_sum(mask: np.ndarray, h: int, w: int) -> np.ndarray:
    """int (rows - h + 1, cols - w + 1): True cells of `mask` in each h x w window, by its
    top-left cell (empty if the window is larger than the grid)."""
    total = np.zeros((mask.shape[0] + 1, mask.shape[1] + 1), dtype=np.int64)
    total[1:, 1:] = mask.cumsum(axis=0).cumsum(axis=1)
    return total[h:, w:] - total[:-h, w:] - total[h:, :-w] + total[:-h, :-w]


def _draw(rng, rows: int, cols: int, resolution_m: float, k: _Cells) -> _Layout:
    """One draw of the walls, doors and clutter of a rows x cols grid."""
    occupied = np.ones((rows, cols), dtype=bool)
    occupied[k.wall:rows - k.wall, k.wall:cols - k.wall] = False
    layout = _Layout(occupied, [])
    _split(rng, layout, (k.wall, rows - k.wall, k.wall, cols - k.wall), 0, k)
    _add_clutter(rng, layout, resolution_m, k)
    return layout


def _start(rng, occ_map: OccupancyMap, config: EnvConfig):
    """A start pose: a cell centre keeping the start clearance, facing an axis whose beam is
    clear for AHEAD_CLEAR_M (None if no cell has one)."""
    rows, cols = np.nonzero(occ_map.clear_cells(config.start_clearance_m))
    for i in rng.permutation(len(rows))[:50]:
        x, y = (float(v) for v in occ_map.cell_to_world(rows[i], cols[i]))
        headings = [h for h in (0.0, math.pi / 2, math.pi, -math.pi / 2)
                    if free_distance_m(occ_map, x, y, h, AHEAD_CLEAR_M) >= AHEAD_CLEAR_M]
        if headings:
            return x, y, float(headings[int(rng.integers(len(headings)))])
    return None


# --- checks -----------------------------------------------------------------------------------


# --- the generator ----------------------------------------------------------------------------


def generate(seed: int, size_m: tuple[float, float] | None = None,
             resolution_m: float = RESOLUTION_M, config: EnvConfig | None = None) -> OccupancyMap:
    """The map of `seed`: rooms, corridors, doors, clutter and a start, checked valid.

    size_m: (width, height) [m] of the whole map, outer wall included; None draws it from
    SIZE_RANGE_M. resolution_m: the cell side [m] (the checks are exact at 0.25 m). A seed
    whose MAX_ATTEMPTS draws all fail the checks raises ValueError in one sentence naming it.
    Named "gen-SEED"; its description states the seed, its range and GENERATOR_VERSION.
    """
    return generate_with_doors(seed, size_m, resolution_m, config)[0]


def generate_with_doors(seed: int, size_m: tuple[float, float] | None = None,
                        resolution_m: float = RESOLUTION_M,
                        config: EnvConfig | None = None) -> tuple[OccupancyMap, list[Door]]:
    """`generate`'s map and its doors (the openings cut in its walls)."""
    seed = check_seed(seed)
    config = config if config is not None else EnvConfig()
    if not (isinstance(resolution_m, (int, float)) and 0.05 <= resolution_m <= 0.5):
        raise ValueError(f"Generated maps take a resolution of 0.05 to 0.5 m per cell, got "
                         f"{resolution_m!r}.")
    k = _Cells.at(resolution_m, config)
    rng = np.random.default_rng(seed)
    if size_m is None:
        (w0, w1), (h0, h1) = SIZE_RANGE_M
        cols = int(rng.integers(round(w0 / resolution_m), round(w1 / resolution_m) + 1))
        rows = int(rng.integers(round(h0 / resolution_m), round(h1 / resolution_m) + 1))
    else:
        cols, rows = (max(1, round(float(v) / resolution_m)) for v in size_m)
        if cols * rows > 1_000_000:
            raise ValueError(f"Generated-map seed {seed}: a {size_m} m map at {resolution_m} m "
                             f"is over a million cells; ask for a smaller one.")
    name = f"gen-{seed}"
    reason = "no draw was tried"
    for attempt in range(MAX_ATTEMPTS):
        layout = _draw(rng, rows, cols, resolution_m, k)
        plain = OccupancyMap(layout.occupied, float(resolution_m), name=name)
        if (~layout.occupied).sum() == 0:
            reason = "the map has no free cell"
            continue
        start = _start(rng, plain, config)
        if start is None:
            reason = f"no free cell keeps the {config.start_clearance_m:g} m start clearance"
            continue
        occ = OccupancyMap(layout.occupied, float(resolution_m), (0.0, 0.0), start, name,
                           _description(seed, layout, plain, start, attempt))
        try:
            check_generated(occ, layout.doors, config)
        except ValueError as err:
            reason = str(err).rstrip(".")
            continue
        return occ, list(layout.doors)
    raise ValueError(f"Generated-map seed {seed} gave no valid {cols * resolution_m:g} x "
                     f"{rows * resolution_m:g} m map in {MAX_ATTEMPTS} draws (the last: "
                     f"{reason[0].lower() + reason[1:]}).")


def _description(seed: int, layout: _Layout, occ: OccupancyMap, start, attempt: int) -> str:
    width, height = occ.size_m
    widths = [d.width_cells * occ.resolution_m for d in layout.doors] or [0.0]
    return (f"Generated map (explore_kit.world.generate version {GENERATOR_VERSION}, seed {seed}, "
            f"a {seed_split(seed)} seed, draw {attempt + 1}), {width:g} x {height:g} m: "
            f"{_count(layout.rooms, 'room')}, {_count(layout.corridors, 'corridor')}, "
            f"{_count(len(layout.doors), 'door')} "
            f"{min(widths):g} to {max(widths):g} m wide, {_count(layout.clutter, 'clutter block')}; "
            f"{occ.free_area_m2:.2f} m2 free. Start [{start[0]:g}, {start[1]:g}, "
            f"{start[2]:.4f}].")


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def parse_size(text: str) -> tuple[float, float]:
    """'12x10' -> (12.0, 10.0): a map's width and height [m], or a ValueError in one sentence."""
    width, sep, height = str(text).lower().partition("x")
    try:
        size = (float(width), float(height))
    except ValueError:
        size = None
    if not sep or size is None or not all(math.isfinite(v) and v > 0 for v in size):
        raise ValueError(f"A map size is WIDTHxHEIGHT in metres, such as 12x10, got {text!r}.")
    return size
