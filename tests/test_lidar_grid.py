"""The grid ray march (explore_kit.world.lidar_grid) against pybullet's rayTestBatch (World.scan).

Tolerance: one cell, i.e. a hit point within `resolution_m` [m] of World.scan's (0.25 m on
map1 and map2, 0.05 m on the real maps). Measured: 0 on every beam that does not graze a
wall corner (the float32 ranges are the same), and the grazing beams, recast by pybullet in
scan_like_pybullet, are World.scan's own.
"""

import math

import numpy as np
import pytest

from explore_kit.config import EnvConfig
from explore_kit.world.lidar_grid import GridLidar, measure_grid_vs_pybullet, scan_like_pybullet
from explore_kit.world.maps import OccupancyMap, builtin_map_names, load_map
from explore_kit.world.sim import World, beam_endpoints
from conftest import square_room

POSES_PER_MAP = 100


def pillars_room() -> OccupancyMap:
    """A 0.05 m room with pillars, a thin wall and single wall cells: many corners."""
    occ = square_room(inner_cells=80, resolution_m=0.05).occupied.copy()
    occ[20:24, 20:24] = occ[50:52, 30:60] = occ[60, 10:70] = True
    occ[35, 35] = occ[36, 36] = occ[70, 15] = True  # two cells touching at a corner
    return OccupancyMap(occ, 0.05, origin_m=(-1.3, 0.7), name="pillars")


def hand_made_maps():
    return [square_room(), square_room(inner_cells=30, resolution_m=0.1), pillars_room()]


def random_poses(occ: OccupancyMap, n: int, seed: int):
    """Poses anywhere inside random free cells, any heading (seeded)."""
    rng = np.random.default_rng(seed)
    rows, cols = np.nonzero(~occ.occupied)
    pick = rng.integers(len(rows), size=n)
    x, y = occ.cell_to_world(rows[pick], cols[pick])
    offsets = rng.uniform(-0.5, 0.5, size=(2, n)) * occ.resolution_m
    headings = rng.uniform(-math.pi, math.pi, size=n)
    return [(float(a), float(b), float(h)) for a, b, h in zip(x + offsets[0], y + offsets[1], headings)]


def hit_gap_cells(pose, angles, ranges_a, ranges_b, max_range_m, resolution_m):
    """Distance between the two hit points of every beam [cells]."""
    xa, ya = beam_endpoints(pose, angles, ranges_a * max_range_m)
    xb, yb = beam_endpoints(pose, angles, ranges_b * max_range_m)
    return np.hypot(xa - xb, ya - yb) / resolution_m


@pytest.mark.parametrize("occ", [*builtin_map_names(), *hand_made_maps()],
                         ids=lambda m: m if isinstance(m, str) else m.name)
def test_grid_hits_agree_with_pybullet_within_one_cell(occ):
    occ = load_map(occ)
    config = EnvConfig()
    world = World(occ, config)
    lidar = GridLidar(occ, world.beam_angles, config.max_range_m)
    gaps, misses, grazes = [], 0, 0
    for i, pose in enumerate(random_poses(occ, POSES_PER_MAP, seed=len(occ.name))):
        expected = world.scan(pose)
        ranges, grazing = lidar.march(pose)
        gap = hit_gap_cells(pose, world.beam_angles, expected, ranges, config.max_range_m,
                            occ.resolution_m)
        # Every beam that hits a wall cell (or nothing) is pybullet's, within one cell.
        assert gap[~grazing].max(initial=0.0) <= 1.0, (pose, np.flatnonzero(gap > 1.0))
        # Max-range beams: the same beams read 1.0.
        assert np.array_equal(expected[~grazing] == 1.0, ranges[~grazing] == 1.0), pose
        # With the grazing beams recast, every beam is pybullet's.
        both = scan_like_pybullet(world, lidar, pose)
        assert both.dtype == np.float32 and both.shape == (config.n_beams,)
        assert hit_gap_cells(pose, world.beam_angles, expected, both, config.max_range_m,
                             occ.resolution_m).max() <= 1.0, pose
        gaps.append(gap[~grazing])
        misses += int((expected == 1.0).sum())
        grazes += int(grazing.sum())
    world.close()
    gaps = np.concatenate(gaps)
    # Measured: the same float32 ranges on every beam that does not graze a corner.
    assert gaps.max() <= 1e-3, gaps.max()
    assert grazes <= 0.01 * POSES_PER_MAP * config.n_beams  # rare: 0.35 % on tb3_sandbox


def test_max_range_beams_and_a_square_room_by_hand():
    occ = square_room(inner_cells=16)  # walls 0.25 m thick, the room [0.25, 4.25]² m
    config = EnvConfig(max_range_m=3.0)
    world = World(occ, config)
    lidar = GridLidar(occ, world.beam_angles, config.max_range_m)
    pose = (1.0, 2.25, 0.0)  # 3.25 m to the right wall, 0.75 m to the left one
    ranges, grazing = lidar.march(pose)
    expected = world.scan(pose)
    world.close()
    assert not grazing.any()
    assert ranges[100] == 1.0 and expected[100] == 1.0  # straight ahead: out of range
    assert ranges[0] * 3.0 == pytest.approx(2.25 - 0.25)  # right (-90 deg): the bottom wall
    assert np.abs(ranges - expected).max() <= 1e-6


def test_sensor_outside_the_map_is_refused():
    lidar = GridLidar(square_room(), np.zeros(3), 5.0)
    with pytest.raises(ValueError, match="outside the map"):
        lidar.scan((-1.0, 1.0, 0.0))


def test_measure_grid_vs_pybullet_keys():
    result = measure_grid_vs_pybullet("map1", rounds=2, scans_per_round=3)
    assert {"ratio_median", "ratio_spread", "grid_us", "pybullet_us", "rounds"} <= set(result)
    low, high = result["ratio_spread"]
    assert 0 < low <= result["ratio_median"] <= high and result["rounds"] == 2
