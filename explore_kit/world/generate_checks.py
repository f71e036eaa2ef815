"""What every generated map is checked for (`check_generated`; explore_kit.world.generate
lists the checks): a valid start, all free space reachable with room to turn, doors passable,
no passage narrower than a turn, and a free fraction within FREE_FRACTION_RANGE.
"""

from __future__ import annotations

import functools

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.world.maps import OccupancyMap, check_grid, check_start
from explore_kit.world.mapping import Footprint
from explore_kit.world.reachable import (clearance_lattice, coarsen, disc_dilate, lattice_index,
                                         robot_radii_m, tight_spots)

FREE_FRACTION_RANGE = (0.45, 0.85)
"""A valid map's free area is this fraction of its whole area (map1: 0.61, map2: 0.60)."""


@functools.lru_cache(maxsize=None)
def footprint(urdf: str) -> Footprint:
    return Footprint.from_urdf(urdf)


def reach_with_turn_room(occ_map: OccupancyMap, radius_m: float,
                         lattice_m: float | None = None) -> tuple[np.ndarray, int]:
    """(bool lattice (rows*f, cols*f), f): where the centre of a disc of `radius_m` [m] can go
    from the map's start, 4-connected, on a lattice of `lattice_m` [m] (default half a cell).

    The same cells as `reachable.reachable_cells(occ_map, [start], radius_m, lattice_m,
    fine=True)` (the same clearance lattice and threshold, tests/test_generate.py checks it),
    found by filling whole runs of sub-cells along rows and columns in turn instead of the
    widest-path search: many times faster, for one radius only.
    """
    lattice_m = occ_map.resolution_m / 2 if lattice_m is None else lattice_m
    clearance = clearance_lattice(occ_map, lattice_m)
    f = clearance.shape[0] // occ_map.shape[0]
    step = occ_map.resolution_m / f
    passable = clearance >= max(radius_m - 0.5 * step, 1e-6)
    row, col = lattice_index(occ_map, [occ_map.start], f)
    reach = np.zeros_like(passable)
    reach[row, col] = passable[row, col]
    # Fill whole runs of passable sub-cells at once, along rows then along columns, until
    # nothing changes: as many rounds as the paths have turns, not steps.
    row_runs, col_runs = _run_ids(passable), _run_ids(passable.T).T
    count = int(reach.sum())
    while True:
        for runs in (row_runs, col_runs):
            hit = np.zeros(int(runs.max()) + 1, dtype=bool)
            hit[runs[reach]] = True
            hit[0] = False
            reach = hit[runs]
        new = int(reach.sum())
        if new == count:
            break
        count = new
    return reach, f


def _run_ids(mask: np.ndarray) -> np.ndarray:
    """int (rows, cols): a number per run of True cells along each row (1, 2, ...), 0 off them."""
    rows, cols = mask.shape
    before = np.concatenate([np.zeros((rows, 1), dtype=bool), mask[:, :-1]], axis=1)
    ids = np.cumsum((mask & ~before).ravel()).reshape(rows, cols)
    return np.where(mask, ids, 0)


def check_generated(occ_map: OccupancyMap, doors=(), config: EnvConfig | None = None) -> None:
    """ValueError in one sentence unless the map is valid (the module docstring lists the
    checks); `doors` (Door list) are checked to be passable with room to turn."""
    config = config if config is not None else EnvConfig()
    where = f"Map '{occ_map.name}'"
    check_grid(occ_map, where)
    if occ_map.start is None:
        raise ValueError(f"{where} has no start pose.")
    radii = robot_radii_m(config)
    body = footprint(config.robot_urdf)
    check_start(occ_map, body.front_m + body.back_m, 2 * body.half_width_m,
                config.start_clearance_m, where)
    frac = float((~occ_map.occupied).mean())
    lo, hi = FREE_FRACTION_RANGE
    if not lo <= frac <= hi:
        raise ValueError(f"{where}: {100 * frac:.1f} % of it is free, outside the "
                         f"{100 * lo:g} to {100 * hi:g} % a generated map keeps.")
    turn = radii["circumscribed_m"]
    centres, f = reach_with_turn_room(occ_map, turn)
    step = occ_map.resolution_m / f
    for d in doors:
        mid = np.array([[occ_map.origin_m[0] + (d.col0 + d.col1) / 2 * occ_map.resolution_m,
                         occ_map.origin_m[1] + (occ_map.shape[0] - (d.row0 + d.row1) / 2)
                         * occ_map.resolution_m]])
        row, col = lattice_index(occ_map, mid - 1e-9, f)  # the lattice point just below-left
        if not centres[row[0], col[0]]:
            raise ValueError(f"{where}: the robot cannot turn in or reach the door at "
                             f"({mid[0, 0]:.3f}, {mid[0, 1]:.3f}) m from the start.")
    covered = coarsen(disc_dilate(centres, turn / step), f)
    unreached = ~occ_map.occupied & ~covered
    if unreached.any():
        rows, cols = np.nonzero(unreached)
        x, y = occ_map.cell_to_world(rows[0], cols[0])
        raise ValueError(f"{where}: {unreached.sum() * occ_map.resolution_m**2:.2f} m² of free "
                         f"space (first at ({float(x):.3f}, {float(y):.3f}) m) is out of reach "
                         f"of the robot's body with room to turn from the start.")
    tight = tight_spots(occ_map, turn, 2 * radii["half_width_m"])
    if tight:
        raise ValueError(f"{where}: a passage at {tight[0]['centre_m']} m is "
                         f"{tight[0]['width_m']:g} m wide, narrower than the "
                         f"{2 * turn:.2f} m the robot needs to turn.")
