"""The LiDAR as an exact ray march on the occupancy grid, vectorised over the beams in numpy.

`sim.build_walls` builds the walls as the side faces of axis-aligned rectangles over the
occupied cells (`maps.merge_into_rectangles` of the grid inside a one-cell wall frame), so a
beam cast with pybullet's `rayTestBatch` stops where it first crosses a grid line into a
wall cell. `GridLidar` finds that crossing on the grid itself (Amanatides-Woo: a beam's
crossings of the vertical and of the horizontal grid lines are two arithmetic sequences along
it) and returns the same ranges without pybullet.

One pybullet detail is reproduced: Bullet's ray-triangle test accepts a point up to
1e-4 x |N| / |edge| outside a triangle's edge (btTriangleRaycastCallback), which for the wall
faces means a face reaches 1e-4 x its own length [m] past each of its two vertical ends. A
beam that passes a wall corner that closely hits the face's extension in pybullet, and so it
does here (`_MARGIN`); without this, about one beam in a thousand on the 0.05 m real maps
passed a corner here and hit the next wall behind it.

What is not reproduced: Bullet's quantised bounding boxes, which can cut a face's extension
short, so a beam that grazes a corner is flagged (`GridLidar.march`) and `scan_like_pybullet`
recasts it with pybullet. Measured on 300 random free poses a map (60,000 beams): every
other beam reads the same float32 range as `World.scan`; grazing beams were 8, 7, 5 and 208
(map1, map2, real/depot, real/tb3_sandbox), of which 26 on tb3_sandbox differ, by up to 2.05
cells, in the march alone (tests/test_lidar_grid.py checks one cell on every beam).

Not used by the kit: it is not faster. `measure_grid_vs_pybullet` (9 interleaved rounds of
200 scans, on a busy 2-core machine) gave grid / pybullet time per scan 1.06 on map1, 1.05
on map2, 2.36 on real/depot (mostly open space: half the beams run the full 5 m, 100 cells
of each axis) and 0.75 on real/tb3_sandbox. numpy pays per call and per crossing, pybullet's
BVH per ray; World.scan stays with pybullet.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.world.maps import OccupancyMap, load_map, merge_into_rectangles
from explore_kit.world import sim
from explore_kit.world.sim import World, beam_endpoints

_MARGIN = 1e-4
"""Bullet's edge tolerance of a ray-triangle hit, as a fraction of the face's length: a wall
face of length L [m] reaches _MARGIN * L [m] past its ends (_MARGIN * L / resolution cells)."""

_CHUNKS = (12, 24)
"""Line crossings per axis examined in the first passes over the beams [crossings]; beams that
have hit by then drop out, the rest take the remaining crossings in one last pass."""


class GridLidar:
    """Ranges of a LiDAR fan cast on an occupancy grid, as `sim.World.scan` gives them.

    occ_map: the map (surrounded by a one-cell wall frame, as `sim.build_walls` does);
    angles_rad: beam directions relative to the heading [rad] (`sim.beam_angles_rad`);
    max_range_m: LiDAR range [m]. The sensor must sit in a free cell of the map, as the
    robot's centre does (from inside a wall cell pybullet sees the faces of the merged wall
    rectangles, which the grid does not hold).
    """

    def __init__(self, occ_map: OccupancyMap, angles_rad, max_range_m: float):
        self.map = occ_map
        self.angles_rad = np.asarray(angles_rad, dtype=np.float64)
        self.max_range_m = float(max_range_m)
        self._range_cells = self.max_range_m / occ_map.resolution_m
        # Most crossings of one axis within range, one spare.
        self._n_cross = math.floor(self._range_cells) + 2
        *self._thresholds, self._lines = _crossing_thresholds(occ_map.occupied)

    def scan(self, pose) -> np.ndarray:
        """float32 (n_beams,) ranges / max range, in [0, 1], from the sensor at `pose`
        (x [m], y [m], heading [rad]); a beam that meets no wall within range reads 1.0.
        A beam that grazes a wall corner is taken to hit the face's extension (`march`)."""
        return self.march(pose)[0]

    def march(self, pose) -> tuple[np.ndarray, np.ndarray]:
        """(ranges, grazes): `scan`'s float32 ranges and a bool (n_beams,) array, True for the
        beams whose hit is a face's extension past a wall corner (`_MARGIN`), not a wall cell.

        Whether pybullet registers those hits also depends on its quantised bounding boxes,
        which this march does not model: recast them there to match `World.scan` on every
        beam (`scan_like_pybullet`). All other beams hit a wall cell's face, or nothing.
        """
        x, y, heading = pose
        res = self.map.resolution_m
        rows, cols = self.map.shape
        # Sensor in the framed grid's units [cells]: the frame's outer corner is (0, 0).
        u0 = (x - self.map.origin_m[0]) / res + 1.0
        v0 = (y - self.map.origin_m[1]) / res + 1.0
        if not (1.0 <= u0 <= cols + 1.0 and 1.0 <= v0 <= rows + 1.0):
            raise ValueError(f"GridLidar: the sensor at ({x}, {y}) m is outside the map.")
        angles = heading + self.angles_rad
        dx, dy = np.cos(angles), np.sin(angles)
        n_lines_cols = self._lines[1]
        # Vertical lines u = const: index [row, line]; horizontal lines v = const: [line, col].
        axes = (self._axis(u0, v0, dx, dy, line_stride=1, across_stride=n_lines_cols, axis=0),
                self._axis(v0, u0, dy, dx, line_stride=n_lines_cols, across_stride=1, axis=1))
        n = len(angles)
        best = np.full(n, np.inf)
        grazes = np.zeros(n, dtype=bool)
        active = np.arange(n)
        k0 = 0
        for chunk in (*_CHUNKS, self._n_cross):
            if not active.size:
                break
            size = min(chunk, self._n_cross - k0)
            last = k0 + size >= self._n_cross
            k = np.arange(k0, k0 + size, dtype=np.float64)
            reached = np.inf
            t_hit, graze = best[active], grazes[active]
            for axis in axes:
                t, t_next, graze_axis = self._first_hit(axis, active, k)
                graze = np.where(t < t_hit, graze_axis, graze)
                t_hit = np.minimum(t_hit, t)
                reached = np.minimum(reached, t_next)
            best[active], grazes[active] = t_hit, graze
            if last:
                break
            # Done: a hit no later than every crossing not yet examined, or the range reached.
            done = (t_hit <= reached) | (reached > self._range_cells)
            active = active[~done]
            k0 += size
        grazes &= best < self._range_cells
        t = np.minimum(best, self._range_cells)
        return (t / self._range_cells).astype(np.float32), grazes

    def _axis(self, a0, b0, da, db, line_stride, across_stride, axis):
        """Per-beam constants of the crossings of the lines `a` = const (all in cells).

        a0, b0: sensor along the lines' normal and along the lines; da, db: beam direction.
        Crossing k (0, 1, ...) lies at t0 + step_t * k along the beam, at b = b0' + step_b * k
        across, on line first + sign * k: flat index base + step_i * k + across_stride * floor(b)
        into the thresholds of this axis and direction.
        """
        up = da > 0
        sign = np.where(up, 1.0, -1.0)
        # First line crossed: floor(a0) + 1 going up, floor(a0) going down (at t = 0 if the
        # sensor sits on it); then one line a cell.
        first = np.floor(a0) + up
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = (first - a0) * sign / np.abs(da)
        # Beams that cross no line of this axis within range (parallel or nearly): none.
        t0 = np.where(t0 <= self._range_cells + 1.0, t0, np.inf)
        # Past the first crossing, a step longer than the range only has to stay longer.
        step_t = 1.0 / np.maximum(np.abs(da), 1.0 / (self._range_cells + 2.0))
        b_first = b0 + np.where(np.isfinite(t0), t0, 0.0) * db
        size = self._lines[0] * self._lines[1]
        base = (axis * 2 + (~up)) * size + line_stride * first
        return t0, step_t, b_first, step_t * db, base, line_stride * sign, across_stride

    def _first_hit(self, axis, beams, k):
        """(t of the first hit among crossings `k` of the `beams`, inf if none; t of the
        crossing after them) [cells], and whether that hit is a face's extension (a graze)."""
        t0, step_t, b_first, step_b, base, step_i, across_stride = axis
        t0, step_t = t0[beams], step_t[beams]
        b = b_first[beams, None] + step_b[beams, None] * k
        cell = np.floor(b)  # maps.grid_to_cell's rule: floor
        frac = b - cell
        index = (cell * across_stride + base[beams, None] + step_i[beams, None] * k).astype(np.intp)
        low = np.take(self._thresholds[0], index, mode="clip")
        high = np.take(self._thresholds[1], index, mode="clip")
        hit = (frac <= low) | (frac >= high)
        first = hit.argmax(axis=1)
        rows = np.arange(len(beams))
        hit_first = hit[rows, first]
        t = np.where(hit_first, t0 + step_t * k[first], np.inf)
        graze = hit_first & (low[rows, first] < 1.5)  # a free cell: a face's extension
        return t, t0 + step_t * (k[-1] + 1.0), graze


def _crossing_thresholds(occupied: np.ndarray):
    """(low, high, (rows, cols)): float64 flat arrays over (axis, direction, line, across cell) of the framed
    grid; a crossing at fraction f [0, 1) across its cell hits a wall iff f <= low or
    f >= high.

    Axis 0: vertical lines u = L, index [row, L]; axis 1: horizontal lines v = L, index
    [L, col]; rows count up from the frame's bottom. Direction 0 goes towards larger u (v):
    it enters the cell after the line, direction 1 the cell before it. A wall cell entered
    always hits (low 2); a free cell hits within the margin of a face ending on that line.
    """
    framed = np.pad(occupied, 1, constant_values=True)
    rows, cols = framed.shape
    up = framed[::-1]  # row 0 at the bottom
    wall = np.ones((rows + 3, cols + 3), dtype=bool)  # cells beyond the frame count as wall
    wall[:rows, :cols] = up
    shape = (rows + 3, cols + 3)
    lo = np.full((2,) + shape, -1.0)  # [axis, line/row, ...] margins below / left of a line
    hi = np.full((2,) + shape, -1.0)
    for r, c, n_rows, n_cols in merge_into_rectangles(framed):
        y0, y1 = rows - r - n_rows, rows - r  # lines of the bottom and top faces
        x0, x1 = c, c + n_cols                # lines of the left and right faces
        side, flat = _MARGIN * n_rows, _MARGIN * n_cols
        for line in (x0, x1):  # left and right faces end at y1 (top) and y0 (bottom)
            lo[0, y1, line] = max(lo[0, y1, line], side)
            if y0 >= 1:
                hi[0, y0 - 1, line] = max(hi[0, y0 - 1, line], side)
        for line in (y0, y1):  # bottom and top faces end at x1 (right) and x0 (left)
            lo[1, line, x1] = max(lo[1, line, x1], flat)
            if x0 >= 1:
                hi[1, line, x0 - 1] = max(hi[1, line, x0 - 1], flat)
    low = np.empty((2, 2) + shape)
    high = np.empty((2, 2) + shape)
    # The cell each crossing enters: [axis][direction] as a shift of the wall array.
    before_u = np.ones_like(wall)
    before_u[:, 1:] = wall[:, :-1]  # cell (row, L - 1)
    before_v = np.ones_like(wall)
    before_v[1:, :] = wall[:-1, :]  # cell (L - 1, col)
    entered = ((wall, before_u), (wall, before_v))
    for a in range(2):
        for d in range(2):
            low[a, d] = np.where(entered[a][d], 2.0, lo[a])
            high[a, d] = np.where(entered[a][d], -1.0, 1.0 - hi[a])
    return low.ravel(), high.ravel(), shape


def scan_like_pybullet(world, lidar: GridLidar, pose=None) -> np.ndarray:
    """`world.scan(pose)` from the grid: `lidar.march`, with the beams that graze a wall corner
    recast by pybullet's `rayTestBatch` (a few a scan on a 0.05 m map, most scans none).

    world: a `sim.World` on the same map; lidar: a GridLidar of its map, beams and range;
    pose: (x [m], y [m], heading [rad]), None for the robot's. float32 ranges / max range.
    """
    pose = world.pose() if pose is None else pose
    ranges, grazes = lidar.march(pose)
    if grazes.any():
        beams = np.flatnonzero(grazes)
        z = world.config.lidar_height_m
        ray_from = np.empty((len(beams), 3))
        ray_from[:] = (pose[0], pose[1], z)
        ray_to = np.empty_like(ray_from)
        ray_to[:, 0], ray_to[:, 1] = beam_endpoints(pose, world.beam_angles[beams],
                                                    world.config.max_range_m)
        ray_to[:, 2] = z
        hits = sim.require_pybullet().rayTestBatch(ray_from, ray_to, numThreads=1,
                                                   physicsClientId=world.client)
        ranges[beams] = [hit[2] for hit in hits]
    return ranges


def measure_grid_vs_pybullet(map_name: str = "map2", rounds: int = 9,
                             scans_per_round: int = 200, seed: int = 0) -> dict:
    """Time per scan of the grid LiDAR (`scan_like_pybullet`: what World.scan would do with
    it) against pybullet's (`World.scan`), on one map, from the same random free poses.

    After one warm-up round of each, `rounds` rounds alternate A B A B (pybullet, grid), each
    timing `scans_per_round` scans. Returns {"ratio_median": median over rounds of grid time
    / pybullet time (below 1: the grid is faster), "ratio_spread": (min, max) of that ratio
    over rounds, "grid_us", "pybullet_us": median µs per scan, "rounds", "scans_per_round",
    "map"}. Each ratio compares two neighbouring rounds, so a busy machine moves both.
    """
    occ = load_map(map_name)
    config = EnvConfig()
    world = World(occ, config)
    try:
        lidar = GridLidar(occ, world.beam_angles, config.max_range_m)
        rng = np.random.default_rng(seed)
        poses = [occ.sample_free_pose(rng, config.start_clearance_m / 2)
                 for _ in range(scans_per_round)]

        def pybullet_round():
            for pose in poses:
                world.scan(pose)

        def grid_round():
            for pose in poses:
                scan_like_pybullet(world, lidar, pose)

        def timed(run) -> float:
            start = time.perf_counter()
            run()
            return (time.perf_counter() - start) / scans_per_round * 1e6

        timed(pybullet_round), timed(grid_round)  # warm-up
        pybullet_us, grid_us = [], []
        for _ in range(rounds):
            pybullet_us.append(timed(pybullet_round))
            grid_us.append(timed(grid_round))
    finally:
        world.close()
    ratios = [g / b for g, b in zip(grid_us, pybullet_us)]
    return {"ratio_median": statistics.median(ratios),
            "ratio_spread": (min(ratios), max(ratios)),
            "grid_us": statistics.median(grid_us),
            "pybullet_us": statistics.median(pybullet_us),
            "rounds": rounds, "scans_per_round": scans_per_round, "map": map_name}
