"""The coverage ceiling of one episode: what a robot could see within the path it can drive in
config.max_steps steps.

`reachable.coverage_bound` ignores the step limit. A 400-step episode drives at most 19.5 m
(`drive_budget_m`), so no pose further than that along a path from the start is ever reached;
`budget_bound` is the area visible (`reachable.visible_cells`) from the reachable lattice cells
within that path length (`within_path_length`), per fixed start. `scripts/budget_bounds.py`
writes these bounds beside the policies' explored areas to results/bounds.md.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.world.maps import load_map
from explore_kit.world.reachable import lattice_index, reachable_cells, robot_radii_m, visible_cells
from explore_kit.world.sim import read_robot_spec, robot_urdf_path
from explore_kit.world.starts import load_start_set


def drive_budget_m(config: EnvConfig | None = None) -> float:
    """The longest path [m] the robot's centre can drive in one episode: max_steps steps of
    control_period_s at full speed on both wheels (wheel_speed_rad_s x the wheel radius); 19.5 m
    for the paper's 400 steps. A pivot turn moves the centre less, so no episode drives further."""
    config = config if config is not None else EnvConfig()
    wheel_radius_m = read_robot_spec(robot_urdf_path(config.robot_urdf)).wheel_radius_m
    return config.max_steps * config.control_period_s * config.wheel_speed_rad_s * wheel_radius_m


def within_path_length(lattice: np.ndarray, start: tuple[int, int], length_cells: float) -> np.ndarray:
    """bool, `lattice`'s shape: the True cells of `lattice` whose shortest 8-neighbour path
    from `start` (diagonal steps √2 long) through True cells is at most `length_cells` long."""
    best = np.full(lattice.shape, np.inf)
    if not lattice[start]:
        return np.zeros(lattice.shape, dtype=bool)
    best[start] = 0.0
    heap = [(0.0, *start)]
    rows, cols = lattice.shape
    while heap:
        d, r, c = heapq.heappop(heap)
        if d > best[r, c]:
            continue
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)):
            rr, cc = r + dr, c + dc
            step = math.sqrt(2.0) if dr and dc else 1.0
            if 0 <= rr < rows and 0 <= cc < cols and lattice[rr, cc] and d + step <= length_cells \
                    and d + step < best[rr, cc]:
                best[rr, cc] = d + step
                heapq.heappush(heap, (d + step, rr, cc))
    return np.isfinite(best)


def budget_bound(map_name, config: EnvConfig | None = None, robot_radius_m: float | None = None) -> dict:
    """The coverage ceiling of an episode of config.max_steps steps, per test start of the map.

    For each start: the area [m²] visible (`visible_cells`) from the lattice cells the robot's
    centre can reach with `robot_radius_m` of clearance (default the circumscribed radius, room
    to turn, as visible_turning_m2 of `coverage_bound`) along a path no longer than
    `drive_budget_m`. Returns {"map", "drive_budget_m", "robot_radius_m", "budget_m2_mean",
    "budget_m2_min", "budget_m2_max", "per_start_m2"}. A map whose every reachable cell lies
    within the budget gets its visible_turning_m2 back: there the step limit does not bind.
    """
    config = config if config is not None else EnvConfig()
    occ_map = load_map(map_name)
    starts = load_start_set(map_name, "test", config)
    radius = robot_radius_m if robot_radius_m is not None else robot_radii_m(config)["circumscribed_m"]
    lattice = reachable_cells(occ_map, starts, radius, fine=True)
    f = lattice.shape[0] // occ_map.shape[0]
    length_cells = drive_budget_m(config) / (occ_map.resolution_m / f)
    cells = lattice_index(occ_map, np.asarray(starts)[:, :2], f)
    areas = []
    for r, c in zip(*cells):
        near = within_path_length(lattice, (int(r), int(c)), length_cells)
        seen_cells = int(visible_cells(occ_map, near, config.max_range_m).sum()) if near.any() else 0
        areas.append(seen_cells * occ_map.resolution_m**2)
    areas = np.array(areas)
    return {"map": str(map_name), "drive_budget_m": round(drive_budget_m(config), 4),
            "robot_radius_m": round(radius, 4), "budget_m2_mean": round(float(areas.mean()), 4),
            "budget_m2_min": round(float(areas.min()), 4), "budget_m2_max": round(float(areas.max()), 4),
            "per_start_m2": [round(float(a), 4) for a in areas]}
