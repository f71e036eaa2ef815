"""reachable: the coverage bound on hand-made rooms with known gaps, and on map1."""

import numpy as np
import pytest

from explore_kit.world import reachable as rc
from explore_kit.world.maps import OccupancyMap

from conftest import square_room

HALF_WIDTH_M = 0.19  # the robot's half-width, the clearance the bound uses


def split_room(gap_cells: int, resolution_m: float = 0.25, rows: int = 8, cols: int = 17,
               closed: bool = False) -> OccupancyMap:
    """A room of rows x cols free cells inside a one-cell wall, split in the middle column
    by a wall with a gap of `gap_cells` centred in it (none if closed)."""
    occ = np.ones((rows + 2, cols + 2), dtype=bool)
    occ[1:-1, 1:-1] = False
    wall = 1 + cols // 2
    occ[1:-1, wall] = True
    if not closed:
        top = 1 + (rows - gap_cells) // 2
        occ[top:top + gap_cells, wall] = False
    return OccupancyMap(occ, resolution_m, name=f"split room, gap {gap_cells}")


def left_start(occ_map):
    """One start pose in the middle of the left half of a split room."""
    x, y = occ_map.cell_to_world(occ_map.shape[0] // 2, occ_map.shape[1] // 4)
    return np.array([[float(x), float(y), 0.0]])


def halves(occ_map):
    """bool masks of the free cells left and right of the splitting wall."""
    free = ~occ_map.occupied
    wall = 1 + (occ_map.shape[1] - 2) // 2
    left, right = free.copy(), free.copy()
    left[:, wall:] = False
    right[:, :wall + 1] = False
    return left, right


def test_robot_radii_come_from_the_urdf():
    radii = rc.robot_radii_m()
    assert radii["half_width_m"] == pytest.approx(0.19)
    assert radii["circumscribed_m"] == pytest.approx(np.hypot(0.225, 0.19))
    assert radii["pivot_swept_m"] == pytest.approx(np.hypot(0.225, 0.19 + 0.165))


def test_a_gap_narrower_than_the_robot_stops_it_and_is_described():
    room = split_room(gap_cells=1)  # 0.25 m < 0.38 m
    reach = rc.reachable_cells(room, left_start(room), HALF_WIDTH_M)
    left, right = halves(room)
    assert reach[left].all() and not reach[right].any()
    area, regions = rc.unreachable_regions(room, left_start(room), HALF_WIDTH_M)
    assert area == pytest.approx(right.sum() * 0.0625)
    (region,) = regions
    assert region["separated_by"] == "narrow gap"
    assert region["gap_width_m"] == pytest.approx(0.25)
    assert region["area_m2"] == pytest.approx(right.sum() * 0.0625)
    (spot,) = rc.tight_spots(room, 0.2945, 2 * HALF_WIDTH_M)
    assert spot["passable"] == "no" and spot["width_m"] == 0.25


def test_a_gap_wider_than_the_robot_lets_it_through_aligned_only():
    room = split_room(gap_cells=2)  # 0.5 m: wider than 0.38 m, narrower than 0.59 m
    reach = rc.reachable_cells(room, left_start(room), HALF_WIDTH_M)
    assert reach[~room.occupied].all()
    assert rc.unreachable_regions(room, left_start(room), HALF_WIDTH_M) == (0.0, [])
    # With room to turn (0.295 m) the robot stays on its side.
    _, right = halves(room)
    assert not rc.reachable_cells(room, left_start(room), 0.2945)[right].any()
    (spot,) = rc.tight_spots(room, 0.2945, 2 * HALF_WIDTH_M)
    assert spot["passable"] == "aligned" and spot["width_m"] == 0.5
    # A three-cell gap (0.75 m) is no tight spot, and passable while turning.
    wide = split_room(gap_cells=3)
    assert rc.tight_spots(wide, 0.2945, 2 * HALF_WIDTH_M) == []
    assert rc.reachable_cells(wide, left_start(wide), 0.2945)[halves(wide)[1]].any()


def test_fine_maps_resolve_gaps_to_one_cell():
    # 0.05 m cells: a 0.30 m gap stops the robot, a 0.45 m gap does not.
    for gap_cells, passes in ((6, False), (9, True)):
        room = split_room(gap_cells, resolution_m=0.05, rows=30, cols=41)
        reach = rc.reachable_cells(room, left_start(room), HALF_WIDTH_M)
        assert reach[halves(room)[0]].any()
        assert reach[halves(room)[1]].any() == passes, gap_cells


def test_visible_holds_reachable_sees_through_a_gap_and_stays_in_free_space():
    room = split_room(gap_cells=1)
    reach = rc.reachable_cells(room, left_start(room), HALF_WIDTH_M)
    visible = rc.visible_cells(room, reach, max_range_m=5.0)
    _, right = halves(room)
    assert (visible >= reach).all()
    assert not (visible & room.occupied).any()
    assert 0 < (visible & right).sum() < right.sum()  # through the gap, not round the corner


def test_a_closed_room_is_neither_reachable_nor_visible():
    room = split_room(gap_cells=0, closed=True)
    reach = rc.reachable_cells(room, left_start(room), HALF_WIDTH_M)
    visible = rc.visible_cells(room, reach, max_range_m=5.0)
    _, right = halves(room)
    assert not visible[right].any()
    _, (region,) = rc.unreachable_regions(room, left_start(room), HALF_WIDTH_M)
    assert region["separated_by"] == "walls" and "gap_width_m" not in region


def test_visibility_ends_at_the_lidar_range():
    room = square_room(inner_cells=30, resolution_m=0.25)
    viewpoint = np.zeros(room.shape, dtype=bool)
    viewpoint[16, 16] = True
    visible = rc.visible_cells(room, viewpoint, max_range_m=1.0)
    rows, cols = np.nonzero(visible)
    dist = np.hypot(rows - 16, cols - 16) * 0.25
    assert dist.max() <= 1.0 + 0.25 and dist.max() > 0.75
    assert visible.sum() < np.pi * (1.0 / 0.25 + 1) ** 2


def test_chord_widths_of_a_corridor():
    occ = np.ones((5, 8), dtype=bool)
    occ[1:3, 1:7] = False  # a corridor 2 cells high, 6 long
    widths = rc.chord_widths_m(OccupancyMap(occ, 0.25))
    assert widths[1, 3] == 0.5 and widths[0, 0] == 0.0


def test_a_start_outside_the_map_is_refused():
    room = split_room(gap_cells=2)
    with pytest.raises(ValueError, match="outside"):
        rc.reachable_cells(room, [[-5.0, 0.5, 0.0]], HALF_WIDTH_M)


def test_coverage_bound_of_map1_is_bounded_by_the_free_area_and_cached():
    bound = rc.coverage_bound("map1")
    assert bound["reachable_m2"] <= bound["visible_m2"] <= bound["free_m2"]
    assert bound["free_m2"] == pytest.approx(73.4375)
    assert bound["visible_frac"] == pytest.approx(bound["visible_m2"] / bound["free_m2"], abs=1e-3)
    turning = bound["visible_turning_m2_min"], bound["visible_turning_m2_mean"]
    assert turning[0] <= turning[1] <= bound["visible_m2"]
    bound["narrow_passages"]["tight_spots"].clear()  # a copy: the cache is untouched
    assert rc.coverage_bound("map1")["narrow_passages"]["tight_spots"]
