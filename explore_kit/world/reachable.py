"""The physical upper bound on coverage: which free cells any policy could ever see.

A coverage figure means little without its ceiling. Some free cells of a map can never be
seen: a room behind a gap narrower than the robot, the far side of a wall. This module finds

1. the *reachable* cells: where the robot's centre can go from the start set, by a flood
   fill through the free space eroded by the robot's clearance radius;
2. the *visible* cells: free cells within LiDAR range and line of sight of a reachable cell;
3. `coverage_bound(map_name)`: their areas [m²], the visible area being the bound to report
   beside every explored-area figure, and a description of the free regions the robot
   cannot enter (`narrow_passages`).

Which clearance radius. The body is a 0.45 x 0.38 m box, so at every heading a disc of its
half-width, 0.19 m, around the centre is covered by the body: no centre position closer
than 0.19 m to a wall is possible, and a corridor wider than 0.38 m is passable driving
aligned with it. The bound uses this half-width, so the reachable set is a superset of the
truth and the visible area a true upper bound. Turning needs more: the body's circumscribed
circle is 0.295 m, and a pivot about one wheel sweeps a disc of 0.42 m around that wheel.
So passages narrower than 0.59 m (twice 0.295 m) are listed too, as "tight spots": the robot
passes them only driving straight through, aligned, never turning inside.

How. The clearance is measured on a lattice of 0.05 m sub-cells (a 0.25 m cell of map1 and
map2 holds 5 x 5 of them; the real maps' 0.05 m cells are their own lattice): for each
sub-cell centre, the distance [m] to the nearest wall cell. A sub-cell counts as clear for a
radius r when its clearance is at least r minus half a sub-cell (the true centre may sit
between lattice points). That is exact for gaps of whole 0.25 m cells (map1, map2); on the
real maps' 0.05 m cells a gap of an odd number of cells can pass for up to 0.05 m wider
than it is (0.35 m counts as passable for the 0.38 m body): the bound errs generous.
The flood fill is a widest-path search (Dijkstra with max-min instead of sums): it gives for
every sub-cell the largest radius with which the centre can get there, so the reachable set
for any radius, and the width of the gap in front of an unreachable room, come from one
pass. Walls outside the grid: the simulator frames every map with a wall, and so does this.

What the bound ignores: the episode's 400-step limit (a 400-step episode drives at most
about 20 m) and the kinematics (the robot turns only by pivoting about a wheel). It is the
area a perfect policy with unlimited time could see, not what a 400-step episode can.
`explore_kit.world.step_budget` adds the step limit: the area visible from the part of the
reachable space within the path length an episode can drive, per start.
"""

from __future__ import annotations

import copy
import functools
import heapq
import math
from collections import deque

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.world.maps import OccupancyMap, grid_to_cell, load_map, world_to_cell
from explore_kit.world.sim import beam_endpoints, read_robot_spec, robot_urdf_path
from explore_kit.world.starts import load_start_set, map_fingerprint

LATTICE_M = 0.05
"""Side of the sub-cells on which the robot's clearance is measured [m]."""
CLEARANCE_CAP_M = 0.5
"""Clearances are measured up to this distance [m]; larger ones count as this."""
MIN_REGION_M2 = 0.05
"""Unreachable free regions smaller than this [m²] (the corners a round body cannot fill)
are counted in the total but not listed one by one."""
MAX_REGIONS = 20
"""At most this many unreachable regions are listed, the largest first."""


# --- the robot's size -------------------------------------------------------------------------


def robot_radii_m(config: EnvConfig | None = None) -> dict:
    """The robot's clearance radii [m] from its URDF: half-width, circumscribed, pivot-swept.

    half_width_m: the largest disc around the centre always inside the body (0.19 m);
    circumscribed_m: the smallest disc around the centre holding the body (0.295 m), the room
    needed to take any heading on the spot; pivot_swept_m: the disc around one wheel that a
    full pivot turn sweeps (0.42 m).
    """
    config = config if config is not None else EnvConfig()
    spec = read_robot_spec(robot_urdf_path(config.robot_urdf))
    half_l, half_w = spec.body_length_m / 2, spec.body_width_m / 2
    return {
        "half_width_m": half_w,
        "circumscribed_m": math.hypot(half_l, half_w),
        "pivot_swept_m": math.hypot(half_l, half_w + spec.wheel_separation_m / 2),
    }


# --- clearance on the lattice -----------------------------------------------------------------


def lattice_factor(occ_map: OccupancyMap, lattice_m: float = LATTICE_M) -> int:
    """Sub-cells per map cell along one side: 5 for 0.25 m cells, 1 for 0.05 m cells."""
    return max(1, round(occ_map.resolution_m / lattice_m))


def clearance_lattice(occ_map: OccupancyMap, lattice_m: float = LATTICE_M,
                      cap_m: float = CLEARANCE_CAP_M) -> np.ndarray:
    """float32 (rows*f, cols*f): distance [m] from each sub-cell centre to the nearest wall.

    The distance is to the nearest point of a wall sub-cell's square (0 inside a wall),
    capped at `cap_m`; outside the grid counts as wall.
    """
    f = lattice_factor(occ_map, lattice_m)
    step = occ_map.resolution_m / f
    walls = np.repeat(np.repeat(occ_map.occupied, f, axis=0), f, axis=1)
    k = math.ceil(cap_m / step) + 1
    padded = np.pad(walls, k, constant_values=True)
    rows, cols = walls.shape
    clearance = np.full(walls.shape, cap_m, dtype=np.float32)
    # One shifted copy of the walls per offset: a wall `gap` metres away lowers the clearance.
    for di in range(-k, k + 1):
        for dj in range(-k, k + 1):
            gap = math.hypot(max(abs(di) - 0.5, 0.0), max(abs(dj) - 0.5, 0.0)) * step
            if gap >= cap_m:
                continue
            wall_there = padded[k + di:k + di + rows, k + dj:k + dj + cols]
            np.minimum(clearance, np.where(wall_there, gap, cap_m), out=clearance)
    return clearance


def lattice_index(occ_map: OccupancyMap, points_m, f: int):
    """(row, col) on the f-times-finer lattice of world points (n, >=2) [m].

    ValueError if a point lies outside the map.
    """
    points = np.atleast_2d(np.asarray(points_m, dtype=np.float64))
    step = occ_map.resolution_m / f
    row, col = world_to_cell(points[:, 0], points[:, 1], occ_map.origin_m, step,
                             occ_map.shape[0] * f)
    inside = (row >= 0) & (row < occ_map.shape[0] * f) & (col >= 0) & (col < occ_map.shape[1] * f)
    if not inside.all():
        bad = int(np.flatnonzero(~inside)[0])
        raise ValueError(f"Start {points[bad, :2].tolist()} lies outside map '{occ_map.name}'.")
    return row, col


def widest_path(clearance: np.ndarray, seeds: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """float32 like `clearance`: for each sub-cell, the largest clearance [m] over all
    4-connected paths from a seed, of the smallest clearance along the path (0: unreachable).

    So the centre of a robot of radius r can reach exactly the sub-cells whose value is >= r.
    Dijkstra's algorithm with max-min in place of sums: always extend the widest path found.
    """
    rows, cols = clearance.shape
    # One ring of zero clearance around the lattice, so every neighbour index is valid.
    clear = np.pad(clearance, 1).ravel().tolist()
    width = cols + 2
    best = [0.0] * len(clear)
    heap = []
    for r, c in zip(*seeds):
        i = (int(r) + 1) * width + int(c) + 1
        if clear[i] > best[i]:
            best[i] = clear[i]
            heap.append((-clear[i], i))
    heapq.heapify(heap)
    while heap:
        neg, i = heapq.heappop(heap)
        if -neg < best[i]:
            continue  # an older, narrower entry
        for j in (i - 1, i + 1, i - width, i + width):
            through = min(-neg, clear[j])
            if through > best[j]:
                best[j] = through
                heapq.heappush(heap, (-through, j))
    return np.array(best, dtype=np.float32).reshape(rows + 2, cols + 2)[1:-1, 1:-1]


_REACH_CACHE: dict = {}


def reach_lattice(occ_map: OccupancyMap, starts, lattice_m: float = LATTICE_M):
    """(widest-path values (rows*f, cols*f) [m], f) for `starts` (n, >=2) world poses [m].

    Cached in-process by the map's fingerprint and the starts (a few maps' worth).
    """
    points = np.ascontiguousarray(np.atleast_2d(np.asarray(starts, dtype=np.float64))[:, :2])
    key = (map_fingerprint(occ_map), points.tobytes(), float(lattice_m))
    if key not in _REACH_CACHE:
        f = lattice_factor(occ_map, lattice_m)
        seeds = lattice_index(occ_map, points, f)
        values = widest_path(clearance_lattice(occ_map, lattice_m), seeds)
        if len(_REACH_CACHE) >= 16:
            _REACH_CACHE.pop(next(iter(_REACH_CACHE)))
        _REACH_CACHE[key] = (values, f)
    return _REACH_CACHE[key]


def coarsen(lattice: np.ndarray, f: int) -> np.ndarray:
    """bool (rows, cols): map cells holding at least one True sub-cell of an f-times-finer grid."""
    rows, cols = lattice.shape[0] // f, lattice.shape[1] // f
    return lattice.reshape(rows, f, cols, f).any(axis=(1, 3))


# --- reachable and visible --------------------------------------------------------------------


def reachable_cells(occ_map: OccupancyMap, starts, robot_radius_m: float,
                    lattice_m: float = LATTICE_M, fine: bool = False) -> np.ndarray:
    """bool grid: free cells that the robot's centre can reach from any of `starts`.

    `starts` (n, 2 or 3) world poses [m]; `robot_radius_m` the clearance kept from walls
    (the module docstring says which to use). 4-connected flood fill on the 0.05 m lattice;
    a map cell is reachable when its centre can enter any part of it. fine=True returns the
    lattice itself ((rows*f, cols*f), f = `lattice_factor`). A start without the clearance
    adds nothing.
    """
    values, f = reach_lattice(occ_map, starts, lattice_m)
    lattice = values >= max(robot_radius_m - 0.5 * occ_map.resolution_m / f, 1e-6)
    return lattice if fine else coarsen(lattice, f)


def viewpoints(occ_map: OccupancyMap, reachable: np.ndarray, spacing_m: float) -> np.ndarray:
    """float (n, 2): (col, row) in map-cell units of one reachable cell per block of
    `spacing_m`; `reachable` is on the map grid or an f-times-finer lattice of it."""
    f = reachable.shape[0] // occ_map.shape[0]
    step = occ_map.resolution_m / f
    block = max(1, round(spacing_m / step))
    rows, cols = np.nonzero(reachable)
    blocks_per_row = reachable.shape[1] // block + 1
    _, first = np.unique((rows // block) * blocks_per_row + cols // block, return_index=True)
    return np.stack([(cols[first] + 0.5) / f, (rows[first] + 0.5) / f], axis=1)


def visible_cells(occ_map: OccupancyMap, reachable: np.ndarray, max_range_m: float,
                  spacing_m: float = 0.5, n_rays: int = 360, chunk: int = 32) -> np.ndarray:
    """bool (rows, cols): free cells within `max_range_m` [m] and line of sight of a reachable cell.

    `reachable` is a bool grid of the map's shape, or the finer lattice of
    `reachable_cells(..., fine=True)`. Rays are cast all around (the LiDAR sees 180 degrees,
    but the robot can turn) from one viewpoint per `spacing_m` block, `n_rays` rays each,
    sampled every half cell and stopped at the first wall, as `CoverageGrid` marks cells.
    Neighbouring viewpoints fill the gaps between one viewpoint's rays far out. Reachable
    cells count as visible (the robot's own cell is seen). On real/depot, 0.5 m spacing takes
    about 2 s and finds 0.2 % less than 0.25 m spacing (four times slower).
    """
    res = occ_map.resolution_m
    pad = math.ceil(max_range_m / res) + 2
    walls = np.pad(occ_map.occupied, pad, constant_values=True)
    width = walls.shape[1]
    walls_flat = walls.ravel()
    seen = np.zeros(walls.size, dtype=bool)
    # Sample offsets of every ray in map cells: (n_rays, samples); rows grow downwards.
    angles = np.linspace(0.0, 2 * math.pi, n_rays, endpoint=False)
    dist = np.arange(0.25, max_range_m / res, 0.5)
    d_col, d_up = beam_endpoints((0.0, 0.0, 0.0), angles[:, None], dist)
    points = viewpoints(occ_map, reachable, spacing_m) + pad
    for start in range(0, len(points), chunk):
        p = points[start:start + chunk, None, None, :]
        row, col = grid_to_cell(p[..., 0] + d_col, p[..., 1] - d_up)  # rows grow downwards
        index = row * width + col
        blocked = np.logical_or.accumulate(walls_flat[index], axis=2)
        seen[index[~blocked]] = True
    visible = seen.reshape(walls.shape)[pad:-pad, pad:-pad] & ~occ_map.occupied
    return visible | coarsen(reachable, reachable.shape[0] // occ_map.shape[0])


def visible_by_start(occ_map: OccupancyMap, starts, reachable_fine: np.ndarray,
                     max_range_m: float) -> np.ndarray:
    """float (n,): for each start, the area [m²] visible from the part of `reachable_fine`
    (a lattice from `reachable_cells(..., fine=True)`) connected to it; 0 for a start
    outside it. One visibility pass per connected part that holds a start."""
    f = reachable_fine.shape[0] // occ_map.shape[0]
    label = np.zeros(reachable_fine.shape, dtype=np.int64)
    for k, cells in enumerate(components(reachable_fine), start=1):
        label[cells[:, 0], cells[:, 1]] = k
    start_labels = label[lattice_index(occ_map, np.asarray(starts)[:, :2], f)]
    area = {0: 0.0}
    for k in set(start_labels.tolist()) - {0}:
        seen = visible_cells(occ_map, label == k, max_range_m)
        area[k] = float(seen.sum()) * occ_map.resolution_m**2
    return np.array([area[k] for k in start_labels.tolist()])


# --- what the robot cannot enter --------------------------------------------------------------


def disc_dilate(mask: np.ndarray, radius_cells: float) -> np.ndarray:
    """Binary dilation of `mask` by a disc of `radius_cells` (centre to centre)."""
    k = int(math.floor(radius_cells))
    padded = np.pad(mask, k)
    out = np.zeros_like(mask)
    rows, cols = mask.shape
    for di in range(-k, k + 1):
        for dj in range(-k, k + 1):
            if di * di + dj * dj <= radius_cells * radius_cells:
                out |= padded[k + di:k + di + rows, k + dj:k + dj + cols]
    return out


def components(mask: np.ndarray) -> list[np.ndarray]:
    """4-connected groups of True cells of `mask`, each as an (n, 2) array of (row, col)."""
    todo = mask.copy()
    rows, cols = mask.shape
    groups = []
    for r0, c0 in zip(*np.nonzero(mask)):
        if not todo[r0, c0]:
            continue
        todo[r0, c0] = False
        queue, cells = deque([(r0, c0)]), []
        while queue:
            r, c = queue.popleft()
            cells.append((r, c))
            for rr, cc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
                if 0 <= rr < rows and 0 <= cc < cols and todo[rr, cc]:
                    todo[rr, cc] = False
                    queue.append((rr, cc))
        groups.append(np.array(cells))
    return groups


def unreachable_regions(occ_map: OccupancyMap, starts, robot_radius_m: float,
                        lattice_m: float = LATTICE_M) -> tuple[float, list[dict]]:
    """(area [m²], regions): free cells that no part of the robot's round core can cover.

    A free cell is covered when it lies within `robot_radius_m` of a reachable centre. The
    others form regions; each region of at least MIN_REGION_M2 is described by its area,
    centre and bounding box [m], and how it is cut off: "walls" (no free path at all) or
    "narrow gap", with the gap's width [m] (twice the best clearance on the way in, to
    within a lattice step) and where its mouth is.
    """
    values, f = reach_lattice(occ_map, starts, lattice_m)
    step = occ_map.resolution_m / f
    centre = values >= max(robot_radius_m - 0.5 * step, 1e-6)
    covered = coarsen(disc_dilate(centre, robot_radius_m / step), f)
    free = ~occ_map.occupied
    cut_off = free & ~covered
    area = float(cut_off.sum()) * occ_map.resolution_m**2
    # Best clearance with which each map cell can be reached (0: not by any free path).
    best = values.reshape(occ_map.shape[0], f, occ_map.shape[1], f).max(axis=(1, 3))
    return area, largest_places(occ_map, cut_off, lambda cells, region_m2: _describe_region(
        occ_map, cells, best, cut_off, region_m2))


def largest_places(occ_map: OccupancyMap, mask: np.ndarray, describe) -> list[dict]:
    """`describe(cells, area [m²])` of each 4-connected group of `mask` of at least
    MIN_REGION_M2, the largest "area_m2" first, at most MAX_REGIONS of them."""
    places = []
    for cells in components(mask):
        area = len(cells) * occ_map.resolution_m**2
        if area >= MIN_REGION_M2:
            places.append(describe(cells, area))
    places.sort(key=lambda r: -r["area_m2"])
    return places[:MAX_REGIONS]


def _describe_region(occ_map, cells, best, cut_off, region_m2) -> dict:
    """One unreachable region as a dict of plain numbers (see `unreachable_regions`)."""
    x, y = occ_map.cell_to_world(cells[:, 0], cells[:, 1])
    gap = float(best[cells[:, 0], cells[:, 1]].max())
    region = _place(occ_map, cells, region_m2)
    if gap <= 0.0:
        return {**region, "separated_by": "walls"}
    # The mouth: region cells with a free neighbour outside the region.
    rows, cols = occ_map.shape
    free_outside = ~occ_map.occupied & ~cut_off
    mouth = [i for i, (r, c) in enumerate(cells)
             if any(0 <= rr < rows and 0 <= cc < cols and free_outside[rr, cc]
                    for rr, cc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)))]
    mouth_x, mouth_y = x[mouth], y[mouth]
    return {**region, "separated_by": "narrow gap", "gap_width_m": round(2 * gap, 3),
            "mouth_m": [round(float(mouth_x.mean()), 3), round(float(mouth_y.mean()), 3)]}


# --- passages narrower than the robot can turn in ----------------------------------------------


def _runs_along_rows(free: np.ndarray) -> np.ndarray:
    """int (rows, cols): length [cells] of the run of free cells along its row through each cell."""
    rows, cols = free.shape
    before = np.concatenate([np.zeros((rows, 1), dtype=bool), free[:, :-1]], axis=1)
    run_id = np.cumsum((free & ~before).ravel()).reshape(rows, cols)  # a new id at each run start
    lengths = np.bincount(run_id[free], minlength=int(run_id.max()) + 1)
    return np.where(free, lengths[run_id], 0)


def chord_widths_m(occ_map: OccupancyMap) -> np.ndarray:
    """float (rows, cols): the shorter of the horizontal and vertical free runs through each
    free cell [m] (0 in walls): the width of the corridor or gap the cell lies in. Exact for
    the axis-aligned walls of map1 and map2; a diagonal corridor reads up to 1.4 times wider.
    """
    free = ~occ_map.occupied
    cells = np.minimum(_runs_along_rows(free), _runs_along_rows(free.T).T)
    return cells * occ_map.resolution_m


def tight_spots(occ_map: OccupancyMap, turn_radius_m: float, body_width_m: float) -> list[dict]:
    """Free places narrower than 2 * `turn_radius_m` [m], the largest first (at most MAX_REGIONS).

    Each: area [m²], centre and bounding box [m], width_m (the narrowest chord), and
    "passable": "aligned" if at least `body_width_m` wide (the robot fits driving straight
    through, but cannot turn there), "no" if narrower than the robot.
    """
    width = chord_widths_m(occ_map)
    narrow = ~occ_map.occupied & (width < 2 * turn_radius_m)

    def describe(cells, area):
        narrowest = float(width[cells[:, 0], cells[:, 1]].min())
        return {**_place(occ_map, cells, area), "width_m": round(narrowest, 3),
                "passable": "aligned" if narrowest >= body_width_m else "no"}

    return largest_places(occ_map, narrow, describe)


def _place(occ_map: OccupancyMap, cells: np.ndarray, area_m2: float) -> dict:
    """Area [m²], cell count, centre and bounding box (x0, y0, x1, y1) [m] of some cells."""
    x, y = occ_map.cell_to_world(cells[:, 0], cells[:, 1])
    half = occ_map.resolution_m / 2
    return {"area_m2": round(area_m2, 4), "cells": len(cells),
            "centre_m": [round(float(x.mean()), 3), round(float(y.mean()), 3)],
            "bbox_m": [round(float(x.min()) - half, 3), round(float(y.min()) - half, 3),
                       round(float(x.max()) + half, 3), round(float(y.max()) + half, 3)]}


# --- the bound --------------------------------------------------------------------------------


def coverage_bound(map_name, config: EnvConfig | None = None) -> dict:
    """The coverage ceiling of a map from its test start set: areas [m²] and narrow passages.

    free_m2: all free cells; reachable_m2: cells the robot's centre can reach (clearance
    0.19 m, the half-width); visible_m2: cells within LiDAR range and sight of those, the
    most any policy could explore (the bound to draw beside coverage figures);
    visible_frac: visible_m2 / free_m2; visible_turning_m2_mean and _min: over the start
    set, the area visible from the part reachable from that start with room to turn
    (0.295 m), what a policy that never squeezes through a passage narrower than 0.59 m
    could see (on map2 the two halves meet only through 0.5 m gaps);
    narrow_passages: {"unreached_free_m2": free area no part of the robot's core reaches,
    "unreached_regions": `unreachable_regions`, "tight_spots": `tight_spots`}.
    Cached per map and config in this process; a copy is returned.
    """
    config = config if config is not None else EnvConfig()
    return copy.deepcopy(_bound_cached(str(map_name), config))


@functools.lru_cache(maxsize=None)
def _bound_cached(map_name: str, config: EnvConfig) -> dict:
    occ_map = load_map(map_name)
    starts = load_start_set(map_name, "test", config)
    radii = robot_radii_m(config)
    body_width_m = 2 * radii["half_width_m"]
    cell_m2 = occ_map.resolution_m**2
    reach_fine = reachable_cells(occ_map, starts, radii["half_width_m"], fine=True)
    reach = coarsen(reach_fine, lattice_factor(occ_map))
    visible = visible_cells(occ_map, reach_fine, config.max_range_m)
    unreached_m2, regions = unreachable_regions(occ_map, starts, radii["half_width_m"])
    turning = reachable_cells(occ_map, starts, radii["circumscribed_m"], fine=True)
    visible_turning = visible_by_start(occ_map, starts, turning, config.max_range_m)
    return {
        "map": map_name,
        "free_m2": round(occ_map.free_area_m2, 4),
        "reachable_m2": round(float(reach.sum()) * cell_m2, 4),
        "visible_m2": round(float(visible.sum()) * cell_m2, 4),
        "visible_frac": round(float(visible.sum()) / float((~occ_map.occupied).sum()), 4),
        "visible_turning_m2_mean": round(float(visible_turning.mean()), 4),
        "visible_turning_m2_min": round(float(visible_turning.min()), 4),
        "robot_radius_m": round(radii["half_width_m"], 4),
        "turn_radius_m": round(radii["circumscribed_m"], 4),
        "max_range_m": config.max_range_m,
        "narrow_passages": {
            "unreached_free_m2": round(unreached_m2, 4),
            "unreached_regions": regions,
            "tight_spots": tight_spots(occ_map, radii["circumscribed_m"], body_width_m),
        },
    }
