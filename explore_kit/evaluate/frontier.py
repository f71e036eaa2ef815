"""The frontier explorer's own map and planner (Yamauchi 1997, "A frontier-based approach to
autonomous exploration").

The explorer knows nothing but its scans and its odometry pose. From them it builds its own
occupancy grid (`ExplorationGrid`: unknown / free / occupied cells), finds the frontiers
(free cells next to unknown ones), and plans the cheapest path to the nearest frontier on the
known free cells, kept away from walls by the robot's size (`plan_to_frontier`, Dijkstra
stopped at the first frontier it reaches). `plan_to_point` replans the path to a goal
already chosen (A*), `plan_to_room` finds a spot where the robot can turn on the spot.

The robot's size matters twice, and both come from `Footprint`:

- Planning: the body (0.45 x 0.38 m) around the axle centre fits in a circle of 0.29 m, so a
  path may only run through cells at least that far (plus a margin) from any wall. But a
  pivot turn swings the body about one wheel, and the swept circle reaches 0.59 m from the
  axle centre. Paths are therefore made to prefer cells with that much room (a cost on
  cells closer to walls), so the robot usually has room to turn where it has to.
- Safety: `Footprint.hits` tells whether any obstacle point lies inside the body at some
  pose; `predict_poses` says where the body will be after some actions. The policy uses
  both to veto an action that would touch a wall in the next few steps.

Grid convention (this module only): cell (row, col) covers x in [x0 + col*res, x0 + (col+1)*res)
and y in [y0 + row*res, ...), so rows grow with y, unlike the kit's maps (row 0 on top).
"""

from __future__ import annotations

import heapq
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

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
        self.state = np.full((0, 0), UNKNOWN, dtype=np.int8)
        self.origin_m = (0.0, 0.0)

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self.state = np.full((0, 0), UNKNOWN, dtype=np.int8)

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
            half = side * self.resolution_m / 2
            self.origin_m = (x - half, y - half)
            return
        rows, cols = self.state.shape
        (r0, r1), (c0, c1) = self.cell_of([x - reach, x + reach], [y - reach, y + reach])
        grow = math.ceil(self.grow_m / self.resolution_m)
        pad_low_r, pad_high_r = (grow - r0 if r0 < 0 else 0), (r1 - rows + 1 + grow if r1 >= rows else 0)
        pad_low_c, pad_high_c = (grow - c0 if c0 < 0 else 0), (c1 - cols + 1 + grow if c1 >= cols else 0)
        if pad_low_r or pad_high_r or pad_low_c or pad_high_c:
            self.state = np.pad(self.state, ((pad_low_r, pad_high_r), (pad_low_c, pad_high_c)),
                                constant_values=UNKNOWN)
            self.origin_m = (self.origin_m[0] - pad_low_c * self.resolution_m,
                             self.origin_m[1] - pad_low_r * self.resolution_m)

    # mapping

    def update(self, pose, ranges: np.ndarray) -> None:
        """Add one scan: `ranges` (n_beams,) as fractions of the maximum range, taken from
        `pose` = (x [m], y [m], heading [rad]), the LiDAR's position."""
        self._cover(pose[0], pose[1])
        dist = np.asarray(ranges, dtype=np.float64) * self.max_range_m
        # Free: every sample short of the beam's end.
        along = self._samples[None, :]
        passed = along < dist[:, None]
        fx, fy = beam_endpoints(pose, self.beam_angles[:, None], along)
        row, col = self.cell_of(fx[passed], fy[passed])
        not_wall = self.state[row, col] != OCCUPIED
        self.state[row[not_wall], col[not_wall]] = FREE
        # Occupied: the cell of each hit, nudged 1 mm into the wall (a beam that hits
        # nothing reads exactly 1.0).
        hit = ranges < 1.0
        row, col = self.cell_of(*beam_endpoints(pose, self.beam_angles[hit], dist[hit] + 1e-3))
        self.state[row, col] = OCCUPIED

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


# --- grid operations ----------------------------------------------------------------------------


def grow(mask: np.ndarray, diagonal: bool = True) -> np.ndarray:
    """`mask` grown by one cell: to the 4 side neighbours, or to all 8 with `diagonal`."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    if diagonal:  # grow the row-grown mask along columns: a 3 x 3 square
        mask = out.copy()
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


def clearance_m(occupied: np.ndarray, resolution_m: float, max_m: float) -> np.ndarray:
    """float32 (rows, cols): about the distance [m] from each cell's centre to the nearest
    occupied cell's edge, capped at `max_m`.

    The occupied cells are grown one cell at a time, alternately to 4 and to 8 neighbours,
    which grows an octagon close to a circle (within 6 %); a cell first reached after k
    growths is about k cells from an occupied cell's centre, and half a cell less from its edge.
    """
    dist = np.full(occupied.shape, max_m, dtype=np.float32)
    dist[occupied] = 0.0
    reached = occupied.copy()
    for k in range(1, math.ceil(max_m / resolution_m + 0.5) + 1):
        grown = grow(reached, diagonal=k % 2 == 0)
        dist[grown & ~reached] = min(max_m, (k - 0.5) * resolution_m)
        reached = grown
    return dist


def frontier_cells(state: np.ndarray) -> np.ndarray:
    """bool (rows, cols): FREE cells with at least one UNKNOWN side neighbour (the frontiers)."""
    return (state == FREE) & grow(state == UNKNOWN, diagonal=False)


def cluster_size(frontier: np.ndarray, row: int, col: int, enough: int) -> tuple[int, list]:
    """Size of the 8-connected frontier cluster holding (row, col), counted up to `enough`
    cells, and the cells counted (a flood fill that stops early)."""
    rows, cols = frontier.shape
    seen, todo = {(row, col)}, [(row, col)]
    while todo and len(seen) < enough:
        r, c = todo.pop()
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                n = (r + dr, c + dc)
                if 0 <= n[0] < rows and 0 <= n[1] < cols and n not in seen and frontier[n]:
                    seen.add(n)
                    todo.append(n)
    return len(seen), list(seen)


# --- planning -----------------------------------------------------------------------------------


@dataclass
class Plan:
    """A path: world points [m] from the robot's cell to the goal cell."""

    path_m: np.ndarray
    """float (n, 2): cell centres [m], first the robot's cell, last the goal."""
    cost_m: float
    """Path cost [m]: length, with the cells close to walls counted longer."""


NEIGHBOURS = ((-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0),
              (-1, -1, math.sqrt(2)), (-1, 1, math.sqrt(2)), (1, -1, math.sqrt(2)), (1, 1, math.sqrt(2)))


def cell_costs(clearance: np.ndarray, block_m: float, prefer_m: float, penalty: float) -> np.ndarray:
    """Cost [per cell length] of entering each cell: 1 with `prefer_m` [m] of room or more,
    rising linearly to 1 + `penalty` at `block_m` [m]; infinite closer than `block_m`."""
    tight = np.clip((prefer_m - clearance) / (prefer_m - block_m), 0.0, 1.0)
    cost = 1.0 + penalty * tight
    cost[clearance < block_m] = np.inf
    return cost


def octile_cells(a: tuple[int, int], b: tuple[int, int]) -> float:
    """Length [cells] of the shortest 8-neighbour path between two cells on an open grid."""
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return max(dr, dc) + (math.sqrt(2) - 1) * min(dr, dc)


def nearest_goal_path(cost: np.ndarray, start: tuple[int, int], is_goal,
                      heuristic=None) -> tuple[list, float] | None:
    """Dijkstra from `start` over the cells of finite `cost` (8 neighbours, diagonal steps
    √2 long); stops at the first cell popped for which `is_goal(row, col)` is true.

    Returns (the cells from start to goal, the path cost [cells]) or None. Stopping at the
    first goal is what makes the explorer's "nearest frontier" cheap to find. With a
    `heuristic(row, col)` that never overestimates the cost left to a goal, this is A*.
    """
    rows, cols = cost.shape
    width = cols + 2  # the grid gets a border of infinite cost: no bounds checks below
    flat = np.pad(cost, 1, constant_values=np.inf).ravel().tolist()
    h = heuristic or (lambda r, c: 0.0)
    first = (start[0] + 1) * width + start[1] + 1
    best = [math.inf] * len(flat)
    best[first] = 0.0
    parent = {}
    heap = [(h(*start), 0.0, first)]  # (cost + heuristic, cost, cell)
    steps = [(dr * width + dc, length) for dr, dc, length in NEIGHBOURS]
    while heap:
        _, d, i = heapq.heappop(heap)
        if d > best[i]:
            continue  # a stale entry: this cell was reached more cheaply since
        r, c = i // width - 1, i % width - 1
        if is_goal(r, c):
            path = [i]
            while path[-1] in parent:
                path.append(parent[path[-1]])
            return [(j // width - 1, j % width - 1) for j in reversed(path)], d
        for delta, length in steps:
            j = i + delta
            nd = d + length * flat[j]
            if nd < best[j]:
                best[j] = nd
                parent[j] = i
                key = nd + h(j // width - 1, j % width - 1) if heuristic else nd  # A*: + heuristic
                heapq.heappush(heap, (key, nd, j))
    return None


def path_costs(grid: ExplorationGrid, start: tuple[int, int], footprint: Footprint,
               margin_m: float, penalty: float) -> tuple[np.ndarray, np.ndarray]:
    """(cost, room) of every cell for `nearest_goal_path`, and each cell's room [m].

    Only known-free cells at least `footprint.body_radius_m + margin_m` from a wall can be on
    a path, and cells with less than the room a pivot needs (`footprint.turn_room_m`) cost
    up to 1 + `penalty` times their length.
    """
    res = grid.resolution_m
    room = clearance_m(grid.state == OCCUPIED, res, footprint.turn_room_m + res)
    block = footprint.body_radius_m + margin_m
    cost = cell_costs(room, block, footprint.turn_room_m, penalty)
    cost[grid.state != FREE] = np.inf
    # The robot may stand closer to a wall than a path may run (after a turn, say):
    # let it leave through the known-free cells around it.
    r0, c0 = start
    near = 2 + math.ceil(block / res)
    window = (slice(max(r0 - near, 0), r0 + near + 1), slice(max(c0 - near, 0), c0 + near + 1))
    escape = cost[window]
    escape[np.isinf(escape) & (grid.state[window] == FREE)] = 1.0 + penalty
    cost[start] = 1.0
    return cost, room


def to_plan(grid: ExplorationGrid, found) -> Plan | None:
    """A `nearest_goal_path` result as a Plan in world coordinates (None stays None)."""
    if found is None:
        return None
    cells, d = found
    px, py = grid.centre_of(*np.array(cells).T)
    return Plan(np.stack([px, py], axis=1), d * grid.resolution_m)


def plan_to_frontier(grid: ExplorationGrid, start_xy, footprint: Footprint,
                     margin_m: float = 0.04, penalty: float = 3.0, min_cluster: int = 6,
                     min_goal_m: float = 0.3, goal_room_m: float = 0.45,
                     banned=()) -> Plan | None:
    """The cheapest path from `start_xy` (the axle centre [m]) to the nearest frontier.

    The path runs on the cells of `path_costs`. A goal is a frontier cell with at least
    `goal_room_m` [m] of room (the robot turns there to look into the unknown), in a cluster
    of at least `min_cluster` cells, at least `min_goal_m` [m] from the start, and not
    within 0.5 m of a `banned` world point. None if no such frontier can be reached.
    """
    res = grid.resolution_m
    start = tuple(int(v) for v in grid.cell_of(*start_xy))
    cost, room = path_costs(grid, start, footprint, margin_m, penalty)
    frontier = frontier_cells(grid.state) & (room >= goal_room_m)
    small = np.zeros_like(frontier)
    banned_cells = [grid.cell_of(x, y) for x, y in banned]
    ban_r, min_goal_cells = 0.5 / res, min_goal_m / res

    def is_goal(r, c):
        if not frontier[r, c] or small[r, c]:
            return False
        if math.hypot(r - start[0], c - start[1]) < min_goal_cells:
            return False
        if any(math.hypot(r - br, c - bc) < ban_r for br, bc in banned_cells):
            return False
        size, cells = cluster_size(frontier, r, c, min_cluster)
        if size < min_cluster:
            for cell in cells:
                small[cell] = True
            return False
        return True

    return to_plan(grid, nearest_goal_path(cost, start, is_goal))


def plan_to_point(grid: ExplorationGrid, start_xy, goal_xy, footprint: Footprint,
                  margin_m: float = 0.04, penalty: float = 3.0) -> Plan | None:
    """The cheapest path from `start_xy` to the cell of `goal_xy` (world points [m]), on the
    cells of `path_costs`; None if it cannot be reached."""
    start = tuple(int(v) for v in grid.cell_of(*start_xy))
    goal = tuple(int(v) for v in grid.cell_of(*goal_xy))
    cost, _ = path_costs(grid, start, footprint, margin_m, penalty)
    if not (0 <= goal[0] < cost.shape[0] and 0 <= goal[1] < cost.shape[1]) or np.isinf(cost[goal]):
        return None
    return to_plan(grid, nearest_goal_path(cost, start, lambda r, c: (r, c) == goal,
                                           heuristic=lambda r, c: octile_cells((r, c), goal)))


def plan_to_room(grid: ExplorationGrid, start_xy, footprint: Footprint,
                 margin_m: float = 0.04, penalty: float = 3.0) -> Plan | None:
    """The cheapest path from `start_xy` (the axle centre [m]) to the nearest cell with the
    room a pivot needs, where the robot can turn on the spot for ever. None if none."""
    start = tuple(int(v) for v in grid.cell_of(*start_xy))
    cost, room = path_costs(grid, start, footprint, margin_m, penalty)
    roomy = room >= footprint.turn_room_m
    return to_plan(grid, nearest_goal_path(cost, start, lambda r, c: bool(roomy[r, c])))
