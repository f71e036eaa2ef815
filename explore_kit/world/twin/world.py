"""`TwinWorld`: K robots on one map or on K maps, stepped together by the compiled kernel.

The counterpart of ExploreEnv's World + CoverageGrid for many robots at once, without
pybullet: `reset(poses)`, then `step(actions)` returns every robot's scan, collision flag,
pose and explored cells after one control period. See explore_kit.world.twin.motion for what
the motion reproduces of pybullet's robot and what it leaves out.
"""

from __future__ import annotations

import math

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.world.lidar_grid import _MARGIN, _crossing_thresholds
from explore_kit.world.maps import OccupancyMap, count_wall_rectangles, load_map, merge_into_rectangles
from explore_kit.world.sim import beam_angles_rad, read_robot_spec, robot_urdf_path
from explore_kit.world.twin import kernel
from explore_kit.world.twin.motion import N_STATE

IDENTIFIED_MOTION = np.array([0.09657581, 0.32893397, 0.0624375, 41.61562876, 1.21429944,
                              1.44249262, 4.0, 0.0, 1.40284161])
"""motion.substep's parameters (motion.P_*), fitted to pybullet trajectories of random,
reflex and frontier policies by scripts/identify_twin.py (10-step rollouts): effective wheel
radius 0.0966 m (the URDF's 0.0975), effective track 0.329 m (0.33), axle 0.062 m ahead of the
centre of mass (0.06), mass over yaw inertia 41.6 /m², the friction bound per unit mass
1.21 m/s² driving and 1.40 m/s² braking, a velocity damping 1.44 /s, 4 solver iterations,
the circular friction bound (P_GRIP_LAT 0)."""

IDENTIFIED_FOR = {"robot_urdf": "diffbot.urdf", "wheel_speed_rad_s": 5.0,
                  "control_period_s": 0.1, "physics_hz": 60}
"""The EnvConfig fields the motion was identified for; a twin of anything else is refused."""

AXLE_AHEAD_M = 0.06
"""The body box's centre (the base link's frame, on the axle) ahead of the base's centre of
mass, which World.pose reports (diffbot.urdf: inertial origin x = -0.06)."""

CONTACT_MARGIN_M = 0.001
"""The gap [m] between the body box and a wall cell up to which the twin calls it a contact."""

CORNER_MARGIN_M = 0.007
"""The gap [m] between the body box and a corner of the wall mesh (a corner of a merged wall
rectangle) up to which the twin calls it a contact. pybullet's contact test
(getContactPoints) reports points a few mm apart: within about 1 mm where a corner of the
body meets a wall, but up to about 8 mm where a corner of the wall mesh meets the body's
side. Identified on poses within 3 cm of a wall (none touching): the two margins agreed with
pybullet on 99.0 % (map1), 98.7 % (real/depot), 96.3 % (real/tb3_sandbox), one margin of
1 mm on 99.3, 95.5 and 94.3 %."""


def wall_mesh_corners(occupied: np.ndarray) -> np.ndarray:
    """bool (rows + 3) * (cols + 3), flat: the points of the framed grid (row of points
    counted up from the frame's bottom, as lidar_grid's lines) that are corners of a wall
    rectangle of `sim.build_walls` (`merge_into_rectangles` of the framed grid)."""
    framed = np.pad(occupied, 1, constant_values=True)
    rows, cols = framed.shape
    corner = np.zeros((rows + 1, cols + 1), dtype=np.bool_)
    for r, c, n_rows, n_cols in merge_into_rectangles(framed):
        for v in (rows - r - n_rows, rows - r):
            corner[v, c] = corner[v, c + n_cols] = True
    return corner.ravel()


def check_representable(occ_map: OccupancyMap, config: EnvConfig) -> None:
    """ValueError naming the map (or the setting) if the twin cannot reproduce it exactly."""
    for key, value in IDENTIFIED_FOR.items():
        if getattr(config, key) != value:
            raise ValueError(
                f"The twin's motion was identified for {key}={value!r}, not {getattr(config, key)!r}: "
                f"map '{occ_map.name}' cannot be twinned with this config (rerun scripts/identify_twin.py).")
    framed = np.pad(occ_map.occupied, 1, constant_values=True)
    longest = max(max(n_rows, n_cols) for _, _, n_rows, n_cols in merge_into_rectangles(framed))
    if longest * _MARGIN >= 0.5:
        raise ValueError(
            f"Map '{occ_map.name}': a wall rectangle {longest} cells long reaches "
            f"{longest * _MARGIN:.2f} cells past its ends in pybullet's ray test, which the "
            f"twin's per-cell thresholds cannot hold (at most 0.5 cells).")
    if not np.isfinite(occ_map.resolution_m) or not all(np.isfinite(occ_map.origin_m)):
        raise ValueError(f"Map '{occ_map.name}': resolution or origin is not finite.")


class TwinWorld:
    """K differential-drive robots with their LiDARs and explored cells, stepped at once.

    maps: one map (every robot on it) or a list of K maps (a name, a YAML path or an
    OccupancyMap each); config: the EnvConfig (LiDAR, control period; only the identified
    robot settings, IDENTIFIED_FOR); n_robots: K.

    State per robot (`states`, float64 (K, 8), motion.N_STATE): x [m], y [m], heading [rad]
    of the base's centre of mass (as World.pose), its velocity vx, vy [m/s] in the world
    frame, yaw rate [rad/s], left and right wheel speeds [rad/s].
    """

    def __init__(self, maps, config: EnvConfig | None = None, n_robots: int | None = None,
                 motion_params: np.ndarray | None = None):
        self.config = config if config is not None else EnvConfig()
        maps = [maps] if isinstance(maps, (str, OccupancyMap)) or hasattr(maps, "__fspath__") else list(maps)
        self.maps = [load_map(m) for m in maps]
        if n_robots is None:
            n_robots = len(self.maps)
        if len(self.maps) not in (1, n_robots):
            raise ValueError(f"TwinWorld: {len(self.maps)} maps for {n_robots} robots (give 1 or {n_robots}).")
        for occ in self.maps:
            check_representable(occ, self.config)
        self.n_robots = n_robots
        cfg = self.config
        spec = read_robot_spec(robot_urdf_path(cfg.robot_urdf))
        self.robot = spec
        self.motion_params = np.array(IDENTIFIED_MOTION if motion_params is None else motion_params,
                                      dtype=np.float64)
        self.angles = beam_angles_rad(cfg).astype(np.float64)
        self.cos_a, self.sin_a = np.cos(self.angles), np.sin(self.angles)
        n_maps = len(self.maps)
        self.map_f = np.zeros((n_maps, 4))
        self.map_i = np.zeros((n_maps, kernel.N_MAP_I), dtype=np.int64)
        lows, highs, grids, frees, corners, dists = [], [], [], [], [], []
        thr_off = grid_off = vert_off = dist_off = 0
        self._samples = []
        for k, occ in enumerate(self.maps):
            low, high, lines = _crossing_thresholds(occ.occupied)
            range_cells = cfg.max_range_m / occ.resolution_m
            rows, cols = occ.shape
            self.map_f[k] = (occ.origin_m[0], occ.origin_m[1], occ.resolution_m, range_cells)
            self.map_i[k] = (rows, cols, lines[0], lines[1], thr_off, grid_off,
                             math.floor(range_cells) + 2, vert_off, dist_off, 0)
            corners.append(wall_mesh_corners(occ.occupied))
            # The framed grid's wall distance, rows counted up from the bottom (cast's skips).
            framed = np.pad(occ.occupied, 1, constant_values=True)[::-1]
            dists.append(kernel.chessboard_distance(np.ascontiguousarray(framed)).ravel())
            mean_free = dists[-1][~framed.ravel()].mean() if (~framed).any() else 0.0
            self.map_i[k, kernel.MI_JUMPS] = mean_free >= kernel.JUMP_WHEN_MEAN_DISTANCE
            dist_off += dists[-1].size
            vert_off += corners[-1].size
            lows.append(low), highs.append(high)
            grids.append(occ.occupied.ravel()), frees.append(~occ.occupied.ravel())
            thr_off += low.size
            grid_off += rows * cols
            self._samples.append(np.arange(0.25, range_cells, 0.5, dtype=np.float32))
        if len({s.size for s in self._samples}) != 1 or any(
                not np.array_equal(s, self._samples[0]) for s in self._samples):
            raise ValueError("TwinWorld: the maps of one TwinWorld must share one resolution "
                             "(the coverage samples along a beam are the same for all robots).")
        self.samples = self._samples[0]
        self.low, self.high = np.concatenate(lows), np.concatenate(highs)
        self.grid, self.free = np.concatenate(grids), np.concatenate(frees)
        self.corners = np.concatenate(corners)
        self.wall_distance = np.concatenate(dists)
        self.robot_map = np.zeros(n_robots, dtype=np.int64) if n_maps == 1 else np.arange(n_robots)
        cells = self.map_i[self.robot_map, MI_ROWS] * self.map_i[self.robot_map, MI_COLS]
        self.seen_off = np.concatenate(([0], np.cumsum(cells)[:-1])).astype(np.int64)
        self.seen = np.zeros(int(cells.sum()), dtype=np.bool_)
        self.n_free = np.array([int(self.free[self.map_i[m, MI_GRID_OFF]:self.map_i[m, MI_GRID_OFF]
                                            + c].sum()) for m, c in zip(self.robot_map, cells)])
        self.n_seen = np.zeros(n_robots, dtype=np.int64)
        self.states = np.zeros((n_robots, N_STATE))
        self.ranges = np.ones((n_robots, cfg.n_beams), dtype=np.float32)
        self.grazes = np.zeros((n_robots, cfg.n_beams), dtype=np.bool_)
        self.collided = np.zeros(n_robots, dtype=np.bool_)
        self._all = np.ones(n_robots, dtype=np.bool_)
        self._dt = cfg.control_period_s / cfg.substeps

    # --- stepping ---------------------------------------------------------------------------

    def reset(self, poses, velocities=None, robots=None):
        """Put robots at `poses` (n, 3: x [m], y [m], heading [rad] of the centre of mass),
        at rest or with `velocities` (n, 5: vx, vy [m/s], yaw rate [rad/s], left and right
        wheel speeds [rad/s], state columns 3-7), forget what they saw, then scan and mark
        from there. robots: their indices (default all). Returns the scans, float32
        (K, n_beams) (the world's own array)."""
        robots = np.arange(self.n_robots) if robots is None else np.asarray(robots, dtype=np.int64)
        poses = np.asarray(poses, dtype=np.float64).reshape(len(robots), 3)
        self.states[robots] = 0.0
        self.states[robots, :3] = poses
        if velocities is not None:
            self.states[robots, 3:] = np.asarray(velocities, dtype=np.float64).reshape(len(robots), 5)
        for i in robots:
            off, n = self.seen_off[i], self._cells(i)
            self.seen[off:off + n] = False
        self.n_seen[robots] = 0
        active = np.zeros(self.n_robots, dtype=np.bool_)
        active[robots] = True
        self._kernel(np.full(self.n_robots, -1, dtype=np.int64), active)
        return self.ranges

    def step(self, actions):
        """One control period for every robot: actions (K,) ints 0 forward, 1 left, 2 right.

        Returns (ranges float32 (K, n_beams) / max range, collided bool (K,), poses float64
        (K, 3), explored fraction float64 (K,)). The arrays are the world's own (copy to
        keep). A robot that collided keeps moving as if the wall were not there (motion)."""
        actions = np.asarray(actions, dtype=np.int64)
        if actions.shape != (self.n_robots,) or ((actions < 0) | (actions > 2)).any():
            raise ValueError(f"TwinWorld.step: actions must be {self.n_robots} ints in 0..2.")
        self._kernel(actions, self._all)
        return self.ranges, self.collided, self.states[:, :3], self.n_seen / self.n_free

    def _kernel(self, actions, active):
        cfg, spec = self.config, self.robot
        kernel.step_robots(self.states, actions, active, self.robot_map, self.seen_off,
                           self.map_f, self.map_i, self.low, self.high, self.wall_distance, self.grid,
                           self.corners, self.free,
                           self.seen, self.n_seen, self.angles, self.cos_a, self.sin_a,
                           self.samples, self.motion_params, cfg.wheel_speed_rad_s, self._dt,
                           cfg.substeps, cfg.max_range_m, spec.body_length_m / 2,
                           spec.body_width_m / 2, AXLE_AHEAD_M, CONTACT_MARGIN_M, CORNER_MARGIN_M,
                           self.ranges, self.grazes, self.collided)

    # --- single queries ---------------------------------------------------------------------

    def scan_at(self, pose, robot: int = 0):
        """(ranges float32 (n_beams,), grazes bool (n_beams,)) from `pose` on robot's map,
        without moving anything."""
        ranges = np.empty(self.config.n_beams, dtype=np.float32)
        grazes = np.empty(self.config.n_beams, dtype=np.bool_)
        kernel.cast(float(pose[0]), float(pose[1]), float(pose[2]), self.cos_a, self.sin_a,
                    int(self.robot_map[robot]), self.map_f, self.map_i, self.low, self.high,
                    self.wall_distance, ranges, grazes)
        return ranges, grazes

    def collides_at(self, pose, robot: int = 0) -> bool:
        """The footprint test at `pose` (x, y, heading of the centre of mass) on robot's map."""
        spec = self.robot
        return bool(kernel.footprint_hits(float(pose[0]), float(pose[1]), float(pose[2]),
                                          int(self.robot_map[robot]), self.map_f, self.map_i,
                                          self.grid, self.corners, spec.body_length_m / 2,
                                          spec.body_width_m / 2, AXLE_AHEAD_M, CONTACT_MARGIN_M,
                                          CORNER_MARGIN_M))

    def explored(self, robot: int) -> np.ndarray:
        """bool (rows, cols): free cells robot has seen."""
        m = self.robot_map[robot]
        rows, cols = self.map_i[m, MI_ROWS], self.map_i[m, MI_COLS]
        off, g = self.seen_off[robot], self.map_i[m, MI_GRID_OFF]
        n = rows * cols
        return (self.seen[off:off + n] & self.free[g:g + n]).reshape(rows, cols)

    def _cells(self, robot: int) -> int:
        m = self.robot_map[robot]
        return int(self.map_i[m, MI_ROWS] * self.map_i[m, MI_COLS])


MI_ROWS, MI_COLS, MI_GRID_OFF = kernel.MI_ROWS, kernel.MI_COLS, kernel.MI_GRID_OFF
