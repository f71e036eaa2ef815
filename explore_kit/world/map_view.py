"""What the learned explorer sees: its scan, its last actions, and its own map around it.

A scan alone cannot tell a place seen before from a new one (two equal scans, one in a room
already explored and one in a room never seen, ask for different actions). So the explorer
also sees the map it has built itself (`mapping.ExplorationGrid`, from its scans and odometry
poses only, as the frontier explorer's), as heading-aligned crops centred on the robot at
two or more scales:

    crop cell (i, j) at scale s covers, in the robot's frame (x forward, y left),
    x in [(i - K/2) c_s, (i - K/2 + 1) c_s),  y in [(j - K/2) c_s, (j - K/2 + 1) c_s)

with K = ViewSpec.cells and c_s = ViewSpec.scales_m[s] [m]; its three channels are the
fractions of that square that are known free, known wall and visited (where the robot's
body has been), sampled on a sub-grid of `sub` x `sub` points; unknown is what is left.

`ExplorerView.observe(ranges, pose, last_action)` returns one float32 vector:
[scan min-pooled to ViewSpec.scan_ranges values | last ViewSpec.last_actions actions one-hot |
crops flattened (scale, channel, i, j)]. It is the same in both worlds: it needs only the scan
and the odometry pose, which pybullet and the twin give alike.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from explore_kit.config import EnvConfig
from explore_kit.world.mapping import FREE, OCCUPIED, UNKNOWN, ExplorationGrid, Footprint, mark_disc, mark_scan

N_ACTIONS = 3
CHANNELS = ("free", "wall", "visited")
"""The crop channels: fractions of each crop cell known free, known wall, visited."""
MAX_SUB = 4
"""At most MAX_SUB x MAX_SUB sub-samples per crop cell (a 1 m cell: 4 x 4, one per 0.25 m)."""


@dataclass(frozen=True)
class ViewSpec:
    """The shape of the explorer's observation."""

    cells: int = 16
    """Side of every crop [crop cells]."""
    scales_m: tuple[float, ...] = (0.25, 1.0)
    """Side of one crop cell at each scale [m]: 16 x 0.25 m = 4 m and 16 x 1 m = 16 m across."""
    grid_resolution_m: float = 0.1
    """The explorer's own grid [m per cell], the frontier explorer's."""
    scan_ranges: int = 40
    """The scan min-pooled to this many values (200 beams in groups of 5)."""
    last_actions: int = 4
    """Previous actions seen, one-hot each."""
    visited_radius_m: float = 0.2
    """Cells within this distance of the axle centre count as visited [m]."""

    @property
    def crop_size(self) -> int:
        return len(self.scales_m) * len(CHANNELS) * self.cells * self.cells

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return self.scan_ranges + self.last_actions * N_ACTIONS + self.crop_size

    def to_dict(self) -> dict:
        return {**asdict(self), "scales_m": list(self.scales_m)}

    @classmethod
    def from_dict(cls, d: dict) -> "ViewSpec":
        return cls(**{**d, "scales_m": tuple(d["scales_m"])})

    def check(self, n_beams: int) -> None:
        """ValueError in one sentence if this view does not fit a scan of n_beams ranges."""
        if self.scan_ranges < 1 or n_beams % self.scan_ranges:
            raise ValueError(f"An explorer view pools {n_beams} beams into groups, so "
                             f"scan_ranges must divide {n_beams}, got {self.scan_ranges}.")
        if len(self.scales_m) < 1 or self.cells < 2 or min(self.scales_m) <= 0:
            raise ValueError(f"An explorer view needs at least one scale > 0 m and crops of 2 "
                             f"cells or more, got scales {self.scales_m} and {self.cells} cells.")


def crop_cell_of(point, centre_pose, scale_m: float, cells: int) -> tuple[int, int] | None:
    """(i, j) of the crop cell (side scale_m [m], a crop of cells x cells) that holds the world
    point (x, y) [m], for a crop centred on centre_pose (x [m], y [m], heading [rad]): i counts
    along the heading, j to the left, as `fill_crops` fills them; None outside the crop."""
    dx, dy = point[0] - centre_pose[0], point[1] - centre_pose[1]
    c, s = math.cos(centre_pose[2]), math.sin(centre_pose[2])
    ahead, left = c * dx + s * dy, -s * dx + c * dy          # the point in the robot's frame
    i, j = math.floor(ahead / scale_m + cells / 2), math.floor(left / scale_m + cells / 2)
    return (i, j) if 0 <= i < cells and 0 <= j < cells else None


class ExplorerView:
    """One robot's observation builder: its grid, visited cells and last actions."""

    def __init__(self, config: EnvConfig | None = None, spec: ViewSpec | None = None):
        self.config = config if config is not None else EnvConfig()
        self.spec = spec if spec is not None else ViewSpec()
        self.spec.check(self.config.n_beams)
        self.footprint = Footprint.from_urdf(self.config.robot_urdf)
        self.grid = ExplorationGrid(self.config, self.spec.grid_resolution_m)
        self.scales = np.array(self.spec.scales_m, dtype=np.float64)
        # Sub-samples per crop cell side: about one per grid cell, 1 to MAX_SUB.
        self.sub = np.array([min(MAX_SUB, max(1, math.ceil(s / self.spec.grid_resolution_m)))
                             for s in self.spec.scales_m], dtype=np.int64)
        self.reset()

    def reset(self) -> None:
        """A new episode: an empty map and no previous action."""
        self.grid.reset()
        self.actions = np.zeros((self.spec.last_actions, N_ACTIONS), dtype=np.float32)

    def observe(self, ranges: np.ndarray, pose, last_action: int | None = None) -> np.ndarray:
        """Add the scan `ranges` (n_beams, fractions of the max range) taken at odometry `pose`
        (x [m], y [m], heading [rad]) to the map, note `last_action` (the action that led
        here; None at an episode's start), and return the observation (float32 (spec.size,))."""
        spec, x, y, heading = self.spec, float(pose[0]), float(pose[1]), float(pose[2])
        ranges = np.asarray(ranges, dtype=np.float32)
        self.grid.update((x, y, heading), ranges)
        ax, ay = self.footprint.axle_centre((x, y, heading))
        self.grid.mark_visited(ax, ay, spec.visited_radius_m)
        if last_action is not None and spec.last_actions:
            self.actions[:-1] = self.actions[1:]
            self.actions[-1] = 0.0
            self.actions[-1, int(last_action)] = 1.0
        out = np.empty(spec.size, dtype=np.float32)
        n = spec.scan_ranges
        out[:n] = ranges.reshape(n, -1).min(axis=1)
        m = n + self.actions.size
        out[n:m] = self.actions.ravel()
        crops = out[m:].reshape(len(self.scales), len(CHANNELS), spec.cells, spec.cells)
        grid = self.grid
        fill_crops(grid.state, grid.visited, grid.origin_m[0], grid.origin_m[1],
                   grid.resolution_m, ax, ay, math.cos(heading), math.sin(heading),
                   self.scales, self.sub, crops)
        return out

    def crops(self, obs: np.ndarray) -> np.ndarray:
        """The crops of an observation as (scales, channels, cells, cells), for pictures."""
        spec = self.spec
        return obs[-spec.crop_size:].reshape(len(self.scales), len(CHANNELS), spec.cells, spec.cells)


@njit(cache=True)
def fill_crops(state, visited, x0, y0, res, x, y, cos_h, sin_h, scales_m, sub, out):
    """out[s, channel, i, j]: the fraction of crop cell (i, j) at scale s (side scales_m[s] [m],
    row i along the heading, column j to the left, centred on (x, y) [m]) whose sub-samples
    (sub[s] x sub[s] points, at their centres) fall on FREE, OCCUPIED and visited cells of the
    grid (corner (x0, y0) [m], cells res [m]); outside the grid counts as unknown."""
    n_rows, n_cols = state.shape
    cells = out.shape[2]
    inv = 1.0 / res
    for s in range(scales_m.size):
        n = sub[s]
        step = scales_m[s] / n                  # between sub-samples [m]
        first = -cells * scales_m[s] / 2.0 + step / 2.0
        w = 1.0 / (n * n)
        # grid coordinates (u, v) move by (du_p, dv_p) per sample ahead, (du_q, dv_q) to the left
        du_p, dv_p = step * cos_h * inv, step * sin_h * inv
        du_q, dv_q = -step * sin_h * inv, step * cos_h * inv
        u0 = (x - x0) * inv + first * (cos_h - sin_h) * inv
        v0 = (y - y0) * inv + first * (sin_h + cos_h) * inv
        for i in range(cells):
            for j in range(cells):
                out[s, 0, i, j] = 0.0
                out[s, 1, i, j] = 0.0
                out[s, 2, i, j] = 0.0
        for i in range(cells):
            for a in range(n):
                p = i * n + a
                up, vp = u0 + p * du_p, v0 + p * dv_p
                for j in range(cells):
                    free = wall = seen = 0
                    for b in range(n):
                        q = j * n + b
                        u, v = up + q * du_q, vp + q * dv_q
                        if u < 0.0 or v < 0.0:
                            continue
                        col, row = int(u), int(v)
                        if row >= n_rows or col >= n_cols:
                            continue
                        cell = state[row, col]
                        free += cell == FREE
                        wall += cell == OCCUPIED
                        seen += visited[row, col]
                    out[s, 0, i, j] += free * w
                    out[s, 1, i, j] += wall * w
                    out[s, 2, i, j] += seen * w


class ExplorerViews:
    """The views of many robots at once, for training: `ExplorerView`'s observation, built in
    one compiled call over all robots.

    Each robot's grid is a fixed array that holds its whole map (`reset` needs the map's
    corners); its cells lie on the same lattice as the growing `ExplorationGrid` of an
    `ExplorerView` started at the same pose would, so both give the same observation
    (tests/test_map_view.py checks it step by step). Every mark lies on the map (beams end at
    its walls), so a grid one cell larger than the map on each side holds them all.
    """

    def __init__(self, n_robots: int, config: EnvConfig | None = None, spec: ViewSpec | None = None,
                 map_size_m: tuple[float, float] = (16.0, 14.0)):
        one = ExplorerView(config, spec)
        self.config, self.spec, self.footprint = one.config, one.spec, one.footprint
        self.scales, self.sub = one.scales, one.sub
        grid = one.grid
        self.res, self.max_range_m, self.grow_m = grid.resolution_m, grid.max_range_m, grid.grow_m
        self.beam_angles, self.samples = grid.beam_angles, grid._samples
        cells = [math.ceil(s / self.res) + 4 for s in map_size_m]  # map, plus a cell each side
        self.grids = np.full((n_robots, cells[1], cells[0]), UNKNOWN, dtype=np.int8)
        self.visited = np.zeros((n_robots, cells[1], cells[0]), dtype=np.bool_)
        self.origins = np.zeros((n_robots, 2))
        self.actions = np.zeros((n_robots, self.spec.last_actions, N_ACTIONS), dtype=np.float32)
        self.crops = np.zeros((n_robots, len(self.scales), len(CHANNELS), self.spec.cells,
                               self.spec.cells), dtype=np.float32)
        self.map_size_m = tuple(map_size_m)

    def reset(self, robots, poses, maps) -> None:
        """New episodes for `robots` starting at `poses` (n, 3) on `maps` (n OccupancyMaps, at
        most map_size_m across: ValueError in one sentence for a larger one)."""
        reach = self.max_range_m + self.res
        side = math.ceil(2 * (reach + self.grow_m) / self.res)
        half = side * self.res / 2
        for r, pose, occ in zip(robots, poses, maps):
            if any(have > room for have, room in zip(occ.size_m, self.map_size_m)):
                raise ValueError(f"Map '{occ.name}' is {occ.size_m[0]:g} x {occ.size_m[1]:g} m, "
                                 f"more than the {self.map_size_m[0]:g} x {self.map_size_m[1]:g} m "
                                 f"the explorer's training grids hold.")
            self.grids[r] = UNKNOWN
            self.visited[r] = False
            self.actions[r] = 0.0
            for axis in (0, 1):  # ExplorationGrid's first square, moved by whole cells
                first = pose[axis] - half
                shift = math.floor((first - (occ.origin_m[axis] - self.res)) / self.res)
                self.origins[r, axis] = first - shift * self.res

    def observe(self, ranges: np.ndarray, poses: np.ndarray, last_actions=None,
                robots=None) -> np.ndarray:
        """Observations (n, spec.size) float32 of `robots` (default all; n of them) after their
        scans `ranges` (n_robots, n_beams) at `poses` (n_robots, 3), rows of every robot;
        `last_actions` (n_robots,) ints, -1 where there is none (None: none at all)."""
        spec = self.spec
        which = np.arange(len(poses)) if robots is None else np.asarray(robots, dtype=np.int64)
        ranges = np.asarray(ranges, dtype=np.float32)[which]
        poses = np.asarray(poses, dtype=np.float64)[which]
        n = len(which)
        angles = poses[:, 2:3] + self.beam_angles[None, :]
        observe_robots(self.grids, self.visited, self.origins, which, self.res, poses,
                       np.cos(angles), np.sin(angles),
                       ranges.astype(np.float64) * self.max_range_m, self.samples,
                       self.max_range_m, self.footprint.axle_x_m, spec.visited_radius_m,
                       self.scales, self.sub, self.crops)
        if last_actions is not None and spec.last_actions:
            last = np.asarray(last_actions)[which]
            acted = which[last >= 0]
            self.actions[acted, :-1] = self.actions[acted, 1:]
            self.actions[acted, -1] = 0.0
            self.actions[acted, -1, last[last >= 0]] = 1.0
        out = np.empty((n, spec.size), dtype=np.float32)
        k = spec.scan_ranges
        out[:, :k] = ranges.reshape(n, k, -1).min(axis=2)
        m = k + spec.last_actions * N_ACTIONS
        out[:, k:m] = self.actions[which].reshape(n, -1)
        out[:, m:] = self.crops[which].reshape(n, -1)
        return out


@njit(cache=True)
def observe_robots(grids, visited, origins, which, res, poses, cos_b, sin_b, dist_m, samples_m,
                   max_range_m, axle_x_m, visited_radius_m, scales_m, sub, crops):
    """For robot r = which[k] (its pose, beams and ranges in row k): mark its scan on grids[r],
    its axle's disc on visited[r], and fill crops[r] (`mark_scan`, `mark_disc`, `fill_crops`)."""
    for k in range(which.size):
        r = which[k]
        x, y, heading = poses[k, 0], poses[k, 1], poses[k, 2]
        ox, oy = origins[r, 0], origins[r, 1]
        mark_scan(grids[r], ox, oy, res, x, y, cos_b[k], sin_b[k], dist_m[k], samples_m, max_range_m)
        ch, sh = math.cos(heading), math.sin(heading)
        ax, ay = x + axle_x_m * ch, y + axle_x_m * sh
        mark_disc(visited[r], ox, oy, res, ax, ay, visited_radius_m)
        fill_crops(grids[r], visited[r], ox, oy, res, ax, ay, ch, sh, scales_m, sub, crops[r])
