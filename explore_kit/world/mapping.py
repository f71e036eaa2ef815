"""The robot's own map, built from its scans and odometry pose only, and its body.

- `ExplorationGrid`: an occupancy grid (UNKNOWN / FREE / OCCUPIED cells) that a scan at a
  pose updates and that grows as the robot moves; it never needs the true map's size.
- `Footprint`: the robot's body as a rectangle about its odometry pose [m], read from the
  URDF; `Footprint.hits` tells whether any obstacle point lies inside the body at some pose.
- `predict_poses`: where the body will be after some actions (the kinematics of Sec. III-C).

The frontier explorer (`explore_kit.evaluate.frontier`) plans on this grid; a learner can use
it as well.

Grid convention (this module and the planner only): cell (row, col) covers x in
[x0 + col*res, x0 + (col+1)*res) and y in [y0 + row*res, ...), so rows grow with y, unlike the
kit's maps (row 0 on top).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from numba import njit

from explore_kit.config import EnvConfig
from explore_kit.world.maps import world_to_cell
from explore_kit.world.sim import FORWARD, LEFT, beam_angles_rad, beam_endpoints, read_robot_spec, robot_urdf_path

UNKNOWN, FREE, OCCUPIED = -1, 0, 1
"""Cell states of an `ExplorationGrid` (int8)."""


# --- the robot's body ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Footprint:
    """The robot's body as a rectangle in the frame of its odometry pose [m].

    The pose is the body's centre of mass, which pybullet reports; it lies `axle_x_m` behind
    the wheel axle (the geometric centre), so the body reaches `front_m` ahead of the pose
    and `back_m` behind it. x is forward, y is left.
    """

    front_m: float = 0.285
    back_m: float = 0.165
    half_width_m: float = 0.19
    axle_x_m: float = 0.06
    """Where the wheel axle sits ahead of the pose [m]."""
    half_track_m: float = 0.165
    """Half the distance between the wheels [m]."""
    wheel_radius_m: float = 0.0975

    @classmethod
    def from_urdf(cls, name: str = "diffbot.urdf") -> "Footprint":
        """Read the body box, wheels and centre of mass from a robot URDF in assets/."""
        path = robot_urdf_path(name)
        spec = read_robot_spec(path)
        com = ET.parse(path).getroot().find("link[@name='base_link']/inertial/origin")
        com_x = float(com.get("xyz").split()[0]) if com is not None else 0.0
        half_length = spec.body_length_m / 2
        return cls(front_m=half_length - com_x, back_m=half_length + com_x,
                   half_width_m=spec.body_width_m / 2, axle_x_m=-com_x,
                   half_track_m=spec.wheel_separation_m / 2, wheel_radius_m=spec.wheel_radius_m)

    @property
    def body_radius_m(self) -> float:
        """Radius of the circle around the axle centre that holds the body [m] (0.29 m)."""
        return math.hypot(self.front_m - self.axle_x_m, self.half_width_m)

    @property
    def pivot_radius_m(self) -> float:
        """Radius of the circle the body sweeps when it pivots about one wheel [m] (0.42 m)."""
        return math.hypot(self.front_m - self.axle_x_m, self.half_width_m + self.half_track_m)

    @property
    def turn_room_m(self) -> float:
        """Room a pivot needs around the axle centre, whichever wheel it turns about [m] (0.59 m)."""
        return self.pivot_radius_m + self.half_track_m

    def axle_centre(self, pose) -> tuple[float, float]:
        """World (x, y) [m] of the wheel axle's centre, the point the planner moves."""
        x, y, heading = pose
        return x + self.axle_x_m * math.cos(heading), y + self.axle_x_m * math.sin(heading)

    def hits(self, poses: np.ndarray, points: np.ndarray, margin_m: float) -> np.ndarray:
        """bool (n_poses,): does any world point (n, 2) [m] lie inside the body, grown by
        `margin_m` on every side, at each of the poses (n_poses, 3)?"""
        if len(points) == 0:
            return np.zeros(len(poses), dtype=bool)
        dx = points[None, :, 0] - poses[:, None, 0]
        dy = points[None, :, 1] - poses[:, None, 1]
        c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        ahead, left = c * dx + s * dy, -s * dx + c * dy  # the points in each body frame
        inside = ((ahead <= self.front_m + margin_m) & (ahead >= -self.back_m - margin_m)
                  & (np.abs(left) <= self.half_width_m + margin_m))
        return inside.any(axis=1)


def predict_poses(pose, actions, footprint: Footprint, config: EnvConfig) -> np.ndarray:
    """The poses (len(actions), 3) after each of `actions`, by the kinematics of Sec. III-C.

    Forward moves r*w*dt (0.049 m); a turn pivots the body about the wheel that stands still
    by r*w*dt / (2 * half_track) (8.5 deg). No slip, no inertia: the caller adds the lag by
    repeating the action the robot is still carrying out.
    """
    x, y, heading = pose
    travel = footprint.wheel_radius_m * config.wheel_speed_rad_s * config.control_period_s
    dtheta = travel / (2 * footprint.half_track_m)
    out = np.empty((len(actions), 3))
    for i, action in enumerate(actions):
        if action == FORWARD:
            x, y = x + travel * math.cos(heading), y + travel * math.sin(heading)
        else:
            side = 1.0 if action == LEFT else -1.0  # the left wheel stands still in a left turn
            c, s = math.cos(heading), math.sin(heading)
            wx = x + footprint.axle_x_m * c - side * footprint.half_track_m * s
            wy = y + footprint.axle_x_m * s + side * footprint.half_track_m * c
            turn = side * dtheta
            ct, st = math.cos(turn), math.sin(turn)
            x, y = wx + ct * (x - wx) - st * (y - wy), wy + st * (x - wx) + ct * (y - wy)
            heading += turn
        out[i] = x, y, heading
    return out


# --- the explorer's own map ---------------------------------------------------------------------


class ExplorationGrid:
    """An occupancy grid built from scans and poses only; it grows as the robot moves.

    `update(pose, ranges)` marks the cells a scan passed through as FREE and the cells its
    hits fell in as OCCUPIED. Walls do not move and the pose is exact, so an occupied cell
    stays occupied. The grid starts as the square the LiDAR can reach from the first pose
    and is padded whenever the robot could see past its edge: it never needs the map's size.
    """

    def __init__(self, config: EnvConfig | None = None, resolution_m: float = 0.1,
                 grow_m: float = 2.0):
        config = config if config is not None else EnvConfig()
        self.resolution_m = resolution_m
        self.max_range_m = config.max_range_m
        self.beam_angles = beam_angles_rad(config)
        self.grow_m = grow_m
        # Distances sampled along every beam, every half cell.
        self._samples = np.arange(0.0, self.max_range_m, resolution_m / 2)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self.state = np.full((0, 0), UNKNOWN, dtype=np.int8)
        self.visited = np.zeros((0, 0), dtype=np.bool_)
        """Cells the robot has been on (`mark_visited`), the shape of `state`."""
        self.origin_m = (0.0, 0.0)

    # coordinates

    def cell_of(self, x, y):
        """(row, col) of world points [m]; int arrays, not clipped to the grid."""
        return world_to_cell(x, y, self.origin_m, self.resolution_m)  # row 0 at the bottom

    def centre_of(self, row, col):
        """World (x, y) [m] of cell centres."""
        res = self.resolution_m
        return (self.origin_m[0] + (np.asarray(col) + 0.5) * res,
                self.origin_m[1] + (np.asarray(row) + 0.5) * res)

    def _cover(self, x: float, y: float) -> None:
        """Grow the grid so that it holds every cell the LiDAR can reach from (x, y)."""
        reach = self.max_range_m + self.resolution_m
        if self.state.size == 0:  # first scan: a square around the first pose
            side = math.ceil(2 * (reach + self.grow_m) / self.resolution_m)
            self.state = np.full((side, side), UNKNOWN, dtype=np.int8)
            self.visited = np.zeros((side, side), dtype=np.bool_)
            half = side * self.resolution_m / 2
            self.origin_m = (x - half, y - half)
            return
        rows, cols = self.state.shape
        res, (x0, y0) = self.resolution_m, self.origin_m
        c0, c1 = math.floor((x - reach - x0) / res), math.floor((x + reach - x0) / res)
        r0, r1 = math.floor((y - reach - y0) / res), math.floor((y + reach - y0) / res)
        if r0 >= 0 and c0 >= 0 and r1 < rows and c1 < cols:
            return  # grid_to_cell's floor, on scalars: the grid holds them already
        grow = math.ceil(self.grow_m / self.resolution_m)
        pad_low_r, pad_high_r = (grow - r0 if r0 < 0 else 0), (r1 - rows + 1 + grow if r1 >= rows else 0)
        pad_low_c, pad_high_c = (grow - c0 if c0 < 0 else 0), (c1 - cols + 1 + grow if c1 >= cols else 0)
        if pad_low_r or pad_high_r or pad_low_c or pad_high_c:
            pads = ((pad_low_r, pad_high_r), (pad_low_c, pad_high_c))
            self.state = np.pad(self.state, pads, constant_values=UNKNOWN)
            self.visited = np.pad(self.visited, pads, constant_values=False)
            self.origin_m = (self.origin_m[0] - pad_low_c * self.resolution_m,
                             self.origin_m[1] - pad_low_r * self.resolution_m)

    # mapping

    def update(self, pose, ranges: np.ndarray) -> None:
        """Add one scan: `ranges` (n_beams,) as fractions of the maximum range, taken from
        `pose` = (x [m], y [m], heading [rad]), the LiDAR's position.

        Free: every cell a sample (every half cell along a beam) short of the beam's end falls
        in, unless it is a wall. Occupied: the cell of each hit, nudged 1 mm into the wall (a
        beam that hits nothing reads exactly 1.0). `mark_scan` does it, a compiled loop."""
        self._cover(pose[0], pose[1])
        angles = pose[2] + self.beam_angles
        mark_scan(self.state, self.origin_m[0], self.origin_m[1], self.resolution_m,
                  float(pose[0]), float(pose[1]), np.cos(angles), np.sin(angles),
                  np.asarray(ranges, dtype=np.float64) * self.max_range_m, self._samples,
                  self.max_range_m)

    def mark_visited(self, x: float, y: float, radius_m: float) -> None:
        """Mark the cells whose centres lie within `radius_m` [m] of (x, y) [m] as visited
        (where the robot has been); the grid must already hold them (`update` first)."""
        mark_disc(self.visited, self.origin_m[0], self.origin_m[1], self.resolution_m,
                  float(x), float(y), float(radius_m))

    def occupied_points(self, x: float, y: float, radius_m: float) -> np.ndarray:
        """World centres (n, 2) [m] of the occupied cells within `radius_m` of (x, y) (a square)."""
        (r0, r1), (c0, c1) = self.cell_of([x - radius_m, x + radius_m], [y - radius_m, y + radius_m])
        r0, c0 = max(r0, 0), max(c0, 0)
        rows, cols = np.nonzero(self.state[r0:r1 + 1, c0:c1 + 1] == OCCUPIED)
        px, py = self.centre_of(rows + r0, cols + c0)
        return np.stack([px, py], axis=1)

    def known_area_m2(self) -> float:
        """Area [m²] of the cells known to be free."""
        return float(np.count_nonzero(self.state == FREE)) * self.resolution_m**2


# --- the compiled loops -------------------------------------------------------------------------


@njit(cache=True)
def mark_scan(state, x0, y0, res, x, y, cos_b, sin_b, dist_m, samples_m, max_range_m):
    """`ExplorationGrid.update`'s marking: for beam b (world direction cos_b[b], sin_b[b],
    length dist_m[b] [m]) every sample distance samples_m [m] short of its end marks its cell
    FREE unless OCCUPIED; then every beam shorter than the maximum range marks the cell 1 mm
    past its end OCCUPIED (max_range_m [m]: a beam that long hit nothing). Cells: floor((x - x0) / res) as `grid_to_cell` rounds."""
    n_rows, n_cols = state.shape
    for b in range(cos_b.size):
        for k in range(samples_m.size):
            along = samples_m[k]
            if not along < dist_m[b]:
                break
            u = (x + along * cos_b[b] - x0) / res
            v = (y + along * sin_b[b] - y0) / res
            # floor as int(): exact for u, v >= 0; a point left of the grid stays outside it
            col = int(u) if u >= 0.0 else -1
            row = int(v) if v >= 0.0 else -1
            if 0 <= row < n_rows and 0 <= col < n_cols and state[row, col] != OCCUPIED:
                state[row, col] = FREE
    for b in range(cos_b.size):
        if dist_m[b] < max_range_m:
            d = dist_m[b] + 1e-3
            col = int(np.floor((x + d * cos_b[b] - x0) / res))
            row = int(np.floor((y + d * sin_b[b] - y0) / res))
            state[row, col] = OCCUPIED


@njit(cache=True)
def mark_disc(mask, x0, y0, res, x, y, radius_m):
    """Set mask[row, col] for every cell whose centre lies within radius_m [m] of (x, y) [m]."""
    n_rows, n_cols = mask.shape
    reach = int(np.ceil(radius_m / res)) + 1
    c0, r0 = int(np.floor((x - x0) / res)), int(np.floor((y - y0) / res))
    for row in range(max(r0 - reach, 0), min(r0 + reach + 1, n_rows)):
        for col in range(max(c0 - reach, 0), min(c0 + reach + 1, n_cols)):
            dx, dy = x0 + (col + 0.5) * res - x, y0 + (row + 0.5) * res - y
            if dx * dx + dy * dy <= radius_m * radius_m:
                mask[row, col] = True
