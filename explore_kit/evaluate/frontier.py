"""The frontier explorer's own map and planner (Yamauchi 1997, "A frontier-based approach to
autonomous exploration").

The explorer knows nothing but its scans and its odometry pose. From them it builds its own
occupancy grid (`explore_kit.world.mapping.ExplorationGrid`: unknown / free / occupied cells),
finds the frontiers
(free cells next to unknown ones), and plans the cheapest path to the nearest frontier on the
known free cells, kept away from walls by the robot's size (`plan_to_frontier`, Dijkstra
stopped at the first frontier it reaches). `plan_to_point` replans the path to a goal
already chosen (A*), `plan_to_room` finds a spot where the robot can turn on the spot.

The robot's size matters twice, and both come from `explore_kit.world.mapping.Footprint`:

- Planning: the body (0.45 x 0.38 m) around the axle centre fits in a circle of 0.29 m, so a
  path may only run through cells at least that far (plus a margin) from any wall. But a
  pivot turn swings the body about one wheel, and the swept circle reaches 0.59 m from the
  axle centre. Paths are therefore made to prefer cells with that much room (a cost on
  cells closer to walls), so the robot usually has room to turn where it has to.
  That circle shuts every door narrower than about 0.67 m, and the kit's generated maps
  have doors from 0.6 m: with `squeeze`, a path may also pass cells with half the body's
  width (plus the margin) of room, where the robot can only drive straight through, at
  `SQUEEZE_COST` times the cost. The explorer plans so only when nothing can be reached
  otherwise (`FrontierPolicy._replan`).
- Safety: `Footprint.hits` tells whether any obstacle point lies inside the body at some
  pose; `predict_poses` says where the body will be after some actions. The policy uses
  both to veto an action that would touch a wall in the next few steps.

Grid convention (this module and `explore_kit.world.mapping`): cell (row, col) covers x in [x0 + col*res, x0 + (col+1)*res)
and y in [y0 + row*res, ...), so rows grow with y, unlike the kit's maps (row 0 on top).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from explore_kit.world.mapping import FREE, OCCUPIED, UNKNOWN, ExplorationGrid, Footprint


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


SQUEEZE_COST = 3.0
"""With `squeeze`: how many times the dearest roomy cell (1 + penalty) a squeezing cell costs."""


def path_costs(grid: ExplorationGrid, start: tuple[int, int], footprint: Footprint,
               margin_m: float, penalty: float, squeeze: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(cost, room) of every cell for `nearest_goal_path`, and each cell's room [m].

    Only known-free cells at least `footprint.body_radius_m + margin_m` from a wall can be on
    a path, and cells with less than the room a pivot needs (`footprint.turn_room_m`) cost
    up to 1 + `penalty` times their length. With `squeeze`, cells with at least
    `footprint.half_width_m + margin_m` of room can be on it too (a door the body fits
    through straight), each at SQUEEZE_COST * (1 + penalty).
    """
    res = grid.resolution_m
    room = clearance_m(grid.state == OCCUPIED, res, footprint.turn_room_m + res)
    block = footprint.body_radius_m + margin_m
    cost = cell_costs(room, block, footprint.turn_room_m, penalty)
    if squeeze:
        tight = (room >= footprint.half_width_m + margin_m) & (room < block)
        cost[tight] = SQUEEZE_COST * (1.0 + penalty)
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
                     banned=(), squeeze: bool = False) -> Plan | None:
    """The cheapest path from `start_xy` (the axle centre [m]) to the nearest frontier.

    The path runs on the cells of `path_costs`. A goal is a frontier cell with at least
    `goal_room_m` [m] of room (the robot turns there to look into the unknown), in a cluster
    of at least `min_cluster` frontier cells, at least `min_goal_m` [m] from the start, and
    not within 0.5 m of a `banned` world point. None if no such frontier can be reached.
    `squeeze`: paths may pass doors the body only fits through straight (`path_costs`).

    The cluster is counted over all frontier cells, roomy or not: across a corridor 1.0 to
    1.25 m wide only 1 to 3 cells have `goal_room_m` of room, so a cluster of roomy cells
    alone is always "too small" there and the explorer used to stop at the first such
    corridor (scripts/diagnose_frontier.py).
    """
    res = grid.resolution_m
    start = tuple(int(v) for v in grid.cell_of(*start_xy))
    cost, room = path_costs(grid, start, footprint, margin_m, penalty, squeeze)
    every_frontier = frontier_cells(grid.state)
    frontier = every_frontier & (room >= goal_room_m)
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
        size, cells = cluster_size(every_frontier, r, c, min_cluster)
        if size < min_cluster:
            for cell in cells:
                small[cell] = True
            return False
        return True

    return to_plan(grid, nearest_goal_path(cost, start, is_goal))


def plan_to_point(grid: ExplorationGrid, start_xy, goal_xy, footprint: Footprint,
                  margin_m: float = 0.04, penalty: float = 3.0, squeeze: bool = False) -> Plan | None:
    """The cheapest path from `start_xy` to the cell of `goal_xy` (world points [m]), on the
    cells of `path_costs` (with `squeeze`, through narrow doors too); None if it cannot be
    reached."""
    start = tuple(int(v) for v in grid.cell_of(*start_xy))
    goal = tuple(int(v) for v in grid.cell_of(*goal_xy))
    cost, _ = path_costs(grid, start, footprint, margin_m, penalty, squeeze)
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
