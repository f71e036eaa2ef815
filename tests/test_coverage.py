"""CoverageGrid marks the cells along each beam up to its hit, and none behind a wall.

A property test: scans of the real sim (`sim.World.scan`) from many random poses (a seeded
loop) on small hand-made maps, each checked against an exact walk of every beam through the
grid. Cell units [cells] from the grid's lower-left corner; rows counted up from there
(`row_up`) until turned into the map's rows (row 0 on top).
"""

import math

import numpy as np
import pytest

from explore_kit.config import EnvConfig
from explore_kit.world.coverage import CoverageGrid
from explore_kit.world.maps import OccupancyMap
from explore_kit.world.sim import World, beam_angles_rad
from conftest import square_room

CONFIG = EnvConfig(n_beams=60, fov_rad=2 * math.pi)  # all round: beams in every direction
TOL = 1e-3
"""Slack [cells] for the float32 arithmetic of the coverage samples (errors near 1e-5)."""


def ascii_map(text: str, resolution_m: float = 0.25, name: str = "test") -> OccupancyMap:
    """An OccupancyMap from rows of '#' (wall) and '.' (free), the top row first."""
    rows = text.split()
    return OccupancyMap(np.array([[c == "#" for c in row] for row in rows]), resolution_m,
                        name=name)


ROOMS = ascii_map("""
####################
#........#.........#
#........#.........#
#..##....#.........#
#..##..............#
#..................#
#........#.........#
#........#...#####.#
##.#######...#...#.#
#............#...#.#
#............#####.#
#..................#
#....#.............#
####################
""", name="rooms")
"""Two rooms joined by a door and a gap, a pillar, and a sealed box of free cells
(rows 8-9, cols 14-16) that no beam from outside can reach."""
SEALED = (slice(8, 10), slice(14, 17))

OPEN = OccupancyMap(np.zeros((10, 14), dtype=bool), 0.25, origin_m=(-1.0, 0.5), name="open")
"""No wall in the grid at all: every beam ends on the wall frame around it, on the edge."""


def cells_along(start, end) -> dict:
    """{(row_up, col): length [cells]} of the cells the segment start-end [cells] runs through."""
    (u0, v0), (u1, v1) = start, end
    ts = {0.0, 1.0}
    for a, b in ((u0, u1), (v0, v1)):
        lo, hi = sorted((a, b))
        ts.update((k - a) / (b - a) for k in range(math.floor(lo) + 1, math.ceil(hi)))
    ts = sorted(ts)
    length = math.hypot(u1 - u0, v1 - v0)
    out: dict = {}
    for t0, t1 in zip(ts, ts[1:]):
        tm = (t0 + t1) / 2
        cell = (math.floor(v0 + tm * (v1 - v0)), math.floor(u0 + tm * (u1 - u0)))
        out[cell] = out.get(cell, 0.0) + (t1 - t0) * length
    return out


def near_cells(start, direction, length: float) -> set:
    """(row_up, col) of every cell within TOL [cells] of the segment from `start` along the
    unit `direction` for `length` [cells]: the cells a rounding error could put a sample in."""
    (u, v), (du, dv) = start, direction
    cells = set()
    for side in (-TOL, 0.0, TOL):  # the band's centre line and both edges
        a = (u - du * TOL - dv * side, v - dv * TOL + du * side)
        b = (u + du * (length + TOL) - dv * side, v + dv * (length + TOL) + du * side)
        cells |= set(cells_along(a, b))
    return cells


def random_poses(occ_map: OccupancyMap, n: int, seed: int, exclude=None) -> list:
    """`n` poses (x [m], y [m], heading [rad]) uniform in the free cells (not in `exclude`)."""
    free = ~occ_map.occupied
    if exclude is not None:
        free[exclude] = False
    rows, cols = np.nonzero(free)
    rng = np.random.default_rng(seed)
    poses = []
    for i in rng.integers(len(rows), size=n):
        x, y = occ_map.cell_to_world(rows[i], cols[i])
        dx, dy = rng.uniform(-0.45, 0.45, size=2) * occ_map.resolution_m
        poses.append((float(x + dx), float(y + dy), float(rng.uniform(-math.pi, math.pi))))
    return poses


def check_scan(occ_map: OccupancyMap, pose, ranges, explored) -> None:
    """Assert `explored` (one scan's cells) against an exact walk of every beam."""
    rows, cols = occ_map.shape
    res = occ_map.resolution_m
    reach = CONFIG.max_range_m / res  # [cells]
    start = ((pose[0] - occ_map.origin_m[0]) / res, (pose[1] - occ_map.origin_m[1]) / res)
    allowed = np.zeros(occ_map.shape, dtype=bool)
    must = np.zeros(occ_map.shape, dtype=bool)
    for angle, r in zip(beam_angles_rad(CONFIG), ranges):
        d = (math.cos(pose[2] + angle), math.sin(pose[2] + angle))
        hit = r < 1.0
        length = float(r) * reach
        for row_up, col in near_cells(start, d, length):
            allowed[rows - 1 - min(max(row_up, 0), rows - 1), min(max(col, 0), cols - 1)] = True
        # Samples every half cell from a quarter cell out: a stretch of half a cell or more
        # between there and the hit (or the last sample of a miss) holds one.
        first, last = 0.25, (length if hit else reach - 0.5)
        walk = cells_along((start[0] + d[0] * first, start[1] + d[1] * first),
                           (start[0] + d[0] * last, start[1] + d[1] * last))
        for (row_up, col), inside in walk.items():
            if 0 <= row_up < rows and 0 <= col < cols and inside >= 0.5 + TOL:
                must[rows - 1 - row_up, col] = True
        if hit:  # the sim's hit is the first wall: the beam ran through free cells only
            before = cells_along(start, (start[0] + d[0] * length, start[1] + d[1] * length))
            walls = [cell for cell, inside in before.items() if inside > TOL
                     and 0 <= cell[0] < rows and 0 <= cell[1] < cols
                     and occ_map.occupied[rows - 1 - cell[0], cell[1]]]
            assert not walls, f"beam {angle:.3f} rad from {pose} passed walls {walls}"
    free = ~occ_map.occupied
    stray = np.argwhere(explored & ~allowed)
    missed = np.argwhere(must & free & ~explored)
    assert len(stray) == 0, f"from {pose}: cells no beam passed marked {stray.tolist()}"
    assert len(missed) == 0, f"from {pose}: cells a beam crossed not marked {missed.tolist()}"


@pytest.mark.parametrize("occ_map, exclude", [(square_room(), None), (ROOMS, SEALED),
                                              (OPEN, None)], ids=["square", "rooms", "open"])
def test_coverage_marks_the_cells_along_every_beam_up_to_its_hit(occ_map, exclude):
    world = World(occ_map, CONFIG)
    grid = CoverageGrid(occ_map, world.beam_angles, CONFIG.max_range_m)
    try:
        for pose in random_poses(occ_map, 60, seed=1, exclude=exclude):
            grid.reset()
            ranges = world.scan(pose)
            grid.update(pose, ranges)
            check_scan(occ_map, pose, ranges, grid.explored)
    finally:
        world.close()


def test_no_cell_behind_a_wall_is_ever_marked():
    world = World(ROOMS, CONFIG)
    grid = CoverageGrid(ROOMS, world.beam_angles, CONFIG.max_range_m)
    try:
        for pose in random_poses(ROOMS, 200, seed=2, exclude=SEALED):
            grid.update(pose, world.scan(pose))
    finally:
        world.close()
    assert not grid.explored[SEALED].any()
    assert grid.explored.sum() > 0.9 * (~ROOMS.occupied).sum() - 6  # all else was seen
