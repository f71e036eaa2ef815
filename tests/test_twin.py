"""The twin (explore_kit.world.twin) against pybullet, step by step.

Transitions are recorded fresh from ExploreEnv (seeded), so the test follows the kit's
pybullet world as it is built today. Measured with the identified parameters (recordings of
scripts/identify_twin.py, about 900-1,700 settled transitions a policy):
one step, random policy: median 1.8 mm and 0.31 deg, 95th percentile 4.3 mm and 1.13 deg
(the issue's target, 1 mm, 0.1 deg, 3 mm, 0.5 deg, is NOT reached for random actions);
reflex: 0.58 mm, 0.045 deg, 2.5 mm, 0.31 deg; frontier: 0.62 mm, 0.053 deg, 2.8 mm,
0.54 deg. After 20 steps, median: random 31 mm and 4.7 deg (target 2 cm, 2 deg: not
reached), reflex 8 mm and 0.7 deg, frontier 10 mm and 0.9 deg. The bounds below are those
figures with a margin for the smaller samples here. The floor under any planar twin
(identify.hidden_state_spread, results/twin_floor.json), random: median 0.67 mm and 0.15 deg,
95th percentile 2.3 mm and 0.53 deg; reflex 0.32 mm, 0.04 deg, 1.1 mm, 0.23 deg.
"""

import math

import numpy as np
import pybullet as p
import pytest

from explore_kit.config import EnvConfig
from explore_kit.world.coverage import CoverageGrid
from explore_kit.world.maps import OccupancyMap, load_map
from explore_kit.world.sim import World
from explore_kit.world.twin import TwinWorld, check_representable
from explore_kit.world.twin.identify import (RandomRule, ReflexRule, horizon_errors, one_step_errors,
                                             record_transitions, summary)
from explore_kit.world.twin.world import IDENTIFIED_MOTION
from conftest import square_room

CONFIG = EnvConfig()


@pytest.fixture(scope="module")
def reflex_data():
    runs = [record_transitions(ReflexRule(CONFIG), "map2", 1, seed=11, max_steps=250),
            record_transitions(ReflexRule(CONFIG), "real/depot", 1, seed=12, max_steps=250)]
    return {k: np.concatenate([r[k] for r in runs]) for k in runs[0]}


@pytest.fixture(scope="module")
def frontier_data():
    from explore_kit.evaluate.baselines import make_baseline

    return record_transitions(make_baseline("frontier", CONFIG), "map2", 1, seed=14, max_steps=300)


@pytest.fixture(scope="module")
def random_data():
    return record_transitions(RandomRule(), "map1", 14, seed=13)


def test_one_step_reflex_within_the_issue_target(reflex_data):
    s = summary(*one_step_errors(reflex_data, IDENTIFIED_MOTION))
    assert s["n"] >= 300
    assert s["median_mm"] <= 1.0 and s["median_deg"] <= 0.1, s
    assert s["p95_mm"] <= 3.0 and s["p95_deg"] <= 0.5, s


def test_one_step_random_as_measured_above_the_issue_target(random_data):
    """Random actions change the action at two steps in three: the twin's error is about
    twice the target's (module docstring); this holds it where it was measured."""
    s = summary(*one_step_errors(random_data, IDENTIFIED_MOTION))
    assert s["n"] >= 300
    assert s["median_mm"] <= 2.2 and s["median_deg"] <= 0.4, s
    assert s["p95_mm"] <= 5.5 and s["p95_deg"] <= 1.4, s


def test_one_step_pooled_over_policies(reflex_data, random_data, frontier_data):
    """As many transitions of each policy (random, reflex, frontier): the issue's medians
    hold (measured on the recordings: 0.77 mm and 0.081 deg), its 95th percentiles (3 mm,
    0.5 deg) do not (measured 3.5 mm and 0.80 deg; the random policy's steps make them)."""
    errors = [one_step_errors(d, IDENTIFIED_MOTION) for d in (reflex_data, random_data, frontier_data)]
    n = min(len(e[0]) for e in errors)
    s = summary(np.concatenate([e[0][:n] for e in errors]), np.concatenate([e[1][:n] for e in errors]))
    assert s["median_mm"] <= 1.0 and s["median_deg"] <= 0.1, s
    assert s["p95_mm"] <= 4.5 and s["p95_deg"] <= 1.0, s


def test_twenty_steps(reflex_data, random_data):
    pos, head = horizon_errors(reflex_data, IDENTIFIED_MOTION, 20, 5)
    assert len(pos) >= 30
    assert np.median(pos[:, -1]) <= 0.02 and np.degrees(np.median(head[:, -1])) <= 2.0
    pos, head = horizon_errors(random_data, IDENTIFIED_MOTION, 20, 5)
    assert len(pos) >= 20
    assert np.median(pos[:, -1]) <= 0.045 and np.degrees(np.median(head[:, -1])) <= 6.5
    # The error grows with the horizon: a twin that ignored the actions would not.
    assert np.median(pos[:, -1]) > np.median(pos[:, 0])


def random_poses(occ: OccupancyMap, n: int, rng):
    rows, cols = np.nonzero(~occ.occupied)
    pick = rng.integers(len(rows), size=n)
    x, y = occ.cell_to_world(rows[pick], cols[pick])
    x = x + rng.uniform(-0.5, 0.5, n) * occ.resolution_m
    y = y + rng.uniform(-0.5, 0.5, n) * occ.resolution_m
    return np.stack([x, y, rng.uniform(-math.pi, math.pi, n)], 1)


@pytest.mark.parametrize("name", ["map1", "map2", "real/depot", "real/tb3_sandbox"])
def test_scan_and_explored_cells_equal_pybullet_and_coverage_grid(name):
    occ = load_map(name)
    world = World(occ, CONFIG)
    twin = TwinWorld(occ, CONFIG, 1)
    rng = np.random.default_rng(len(name))
    grazing = 0
    try:
        for pose in random_poses(occ, 40, rng):
            pose = tuple(float(v) for v in pose)
            expected = world.scan(pose)
            ranges, grazes = twin.scan_at(pose)
            assert ranges.dtype == np.float32
            # The same float32 ranges on every beam but those GridLidar calls grazing.
            assert np.array_equal(ranges[~grazes], expected[~grazes]), pose
            grazing += int(grazes.sum())
            if not grazes.any():
                coverage = CoverageGrid(occ, world.beam_angles, CONFIG.max_range_m)
                coverage.update(pose, expected)
                twin.reset([pose])
                assert np.array_equal(twin.explored(0), coverage.explored), pose
                assert twin.n_seen[0] == coverage.n_seen
    finally:
        world.close()
    assert grazing <= 0.01 * 40 * CONFIG.n_beams


def near_wall(twin, pose, within_m):
    """True if the body box at `pose` lies within `within_m` [m] of a wall (or touches one)."""
    from explore_kit.world.twin import kernel
    from explore_kit.world.twin.world import AXLE_AHEAD_M

    spec = twin.robot
    return kernel.footprint_hits(*pose, 0, twin.map_f, twin.map_i, twin.grid, twin.corners,
                                 spec.body_length_m / 2, spec.body_width_m / 2, AXLE_AHEAD_M,
                                 within_m, within_m)


def test_collision_flag_agrees_with_pybullet_near_walls():
    """Poses in free cells whose body lies within 0.1 m of a wall (most of them touch one)."""
    agree, total = 0, 0
    for name, n in (("map1", 200), ("real/depot", 200), ("real/tb3_sandbox", 200)):
        occ = load_map(name)
        world = World(occ, CONFIG)
        twin = TwinWorld(occ, CONFIG, 1)
        rng = np.random.default_rng(7)
        kept = 0
        try:
            while kept < n:
                x, y, h = (float(v) for v in random_poses(occ, 1, rng)[0])
                if not near_wall(twin, (x, y, h), 0.1):
                    continue
                kept += 1
                world.reset_robot(x, y, h)
                p.performCollisionDetection(physicsClientId=world.client)
                agree += world.in_collision() == twin.collides_at((x, y, h))
                total += 1
        finally:
            world.close()
    # Measured 99.75 % on 400 poses a map (map1, map2, depot, tb3_sandbox); the issue: 99.5 %.
    assert agree / total >= 0.995, agree / total


def test_same_seed_same_bits_and_robots_on_several_maps():
    maps = ["map1", "map2"]
    runs = []
    for _ in range(2):
        twin = TwinWorld([load_map(m) for m in maps * 2], CONFIG, 4)
        rng = np.random.default_rng(3)
        twin.reset([twin.maps[i].sample_free_pose(rng, 0.45) for i in range(4)])
        for _ in range(30):
            ranges, collided, poses, explored = twin.step(rng.integers(0, 3, 4))
        runs.append((twin.states.copy(), ranges.copy(), twin.seen.copy(), explored.copy()))
    for a, b in zip(*runs):
        assert a.tobytes() == b.tobytes()
    # Each robot scans its own map: robot 1 (map2) reads what a map2 twin reads there.
    states = runs[0][0]
    alone = TwinWorld("map2", CONFIG, 1)
    assert np.array_equal(alone.scan_at(states[1, :3])[0], runs[0][1][1])
    assert np.all(runs[0][3] > 0) and np.all(runs[0][3] <= 1)


def test_motion_turns_and_drives_like_pybullet_from_rest():
    twin = TwinWorld(square_room(inner_cells=40), CONFIG, 3)
    twin.reset([(5.0, 5.0, 0.0)] * 3)
    for _ in range(20):
        twin.step([0, 1, 2])
    x, y, h = twin.states[:, :3].T
    assert 0.85 < x[0] - 5.0 < 0.95 and abs(y[0] - 5.0) < 1e-9 and abs(h[0]) < 1e-9
    # pybullet's steady pivot: 1.40 rad/s; left and right mirror each other but for the
    # order the two wheel contacts are solved in (Gauss-Seidel), 1e-4 here.
    assert 2.6 < h[1] < 2.9 and h[1] == pytest.approx(-h[2], rel=1e-3)


def test_maps_and_configs_the_twin_cannot_represent_are_refused():
    with pytest.raises(ValueError, match="wheel_speed_rad_s=5.0, not 4.0: map 'square room'"):
        TwinWorld(square_room(), EnvConfig(wheel_speed_rad_s=4.0), 1)
    long = np.zeros((3, 6000), dtype=bool)
    with pytest.raises(ValueError, match="Map 'corridor'.*6002 cells long"):
        check_representable(OccupancyMap(long, 0.01, name="corridor"), CONFIG)
    with pytest.raises(ValueError, match="one resolution"):
        TwinWorld([square_room(), square_room(inner_cells=30, resolution_m=0.1)], CONFIG, 2)
    with pytest.raises(ValueError, match="ints in 0..2"):
        TwinWorld(square_room(), CONFIG, 2).step([0, 3])


def test_measure_twin_speed_keys():
    from explore_kit.world.twin import measure_twin_speed

    result = measure_twin_speed("map1", n_robots=8, twin_steps=5, pybullet_steps=5, rounds=1)
    assert result["twin_steps_per_s_per_core"] > 0 and result["pybullet_steps_per_s"] > 0
    assert result["twin_vs_pybullet"] == pytest.approx(
        result["twin_steps_per_s_per_core"] / result["pybullet_steps_per_s"])
    assert result["n_robots"] == 8 and result["map"] == "map1"


@pytest.mark.parametrize("name", ["map1", "real/tb3_sandbox"])
def test_explored_cells_of_several_robots_over_steps_equal_coverage_grids(name):
    """Each robot's explored cells and n_seen, accumulated over steps (and after a reset of
    some), equal a CoverageGrid of its own fed the twin's poses (as Python floats, as the
    env gives them: CoverageGrid adds a float64 scalar's offset in float64) and scans."""
    occ = load_map(name)
    n = 4
    twin = TwinWorld(occ, CONFIG, n)
    rng = np.random.default_rng(11)
    angles = twin.angles
    grids = [CoverageGrid(occ, angles, CONFIG.max_range_m) for _ in range(n)]
    ranges = twin.reset(random_poses(occ, n, rng))
    for i in range(n):
        grids[i].update(tuple(float(v) for v in twin.states[i, :3]), ranges[i])
    for step in range(40):
        ranges, _, poses, fraction = twin.step(rng.integers(0, 3, n))
        if step == 20:
            ranges = twin.reset(random_poses(occ, 2, rng), robots=[1, 3])
            grids[1].reset(), grids[3].reset()
        for i in range(n):
            grids[i].update(tuple(float(v) for v in twin.states[i, :3]), ranges[i])
            assert np.array_equal(twin.explored(i), grids[i].explored), (step, i)
            assert twin.n_seen[i] == grids[i].n_seen, (step, i)


@pytest.mark.parametrize("name", ["map1", "map2", "real/depot", "real/tb3_sandbox"])
def test_beams_that_jump_far_from_walls_give_the_bits_of_the_full_march(name):
    """kernel.cast's jumps over crossings far from walls (SKIP_CELLS_LESS) change no bit of
    any beam: the same float32 ranges and graze flags with jumps forced on and off, from
    2,000 poses (inside walls too) on each map."""
    from explore_kit.world.twin import kernel

    occ = load_map(name)
    on, off = TwinWorld(occ, CONFIG, 1), TwinWorld(occ, CONFIG, 1)
    on.map_i[0, kernel.MI_JUMPS], off.map_i[0, kernel.MI_JUMPS] = 1, 0
    rng = np.random.default_rng(7)
    (x0, y0), (rows, cols) = occ.origin_m, occ.shape
    poses = np.stack([x0 + rng.uniform(0, cols * occ.resolution_m, 2000),
                      y0 + rng.uniform(0, rows * occ.resolution_m, 2000),
                      rng.uniform(-math.pi, math.pi, 2000)], 1)
    assert (on.wall_distance > kernel.SKIP_CELLS_LESS).any()  # some beams do jump
    for pose in poses:
        ranges_on, grazes_on = on.scan_at(pose)
        ranges_off, grazes_off = off.scan_at(pose)
        assert np.array_equal(ranges_on, ranges_off) and np.array_equal(grazes_on, grazes_off), pose


def test_the_planar_floor_puts_states_back_exactly_and_is_not_zero_for_random_actions():
    """identify.hidden_state_spread: retaking a step from a saved state put back to its own
    values changes nothing (so the spread it measures is pybullet's, not the procedure's), and
    with random actions the part of the state a planar twin leaves out moves the next pose
    (measured, 600 states: median 0.67 mm and 0.15 deg, 95th percentile 2.3 mm and 0.53 deg;
    results/twin_floor.json)."""
    from explore_kit.world.twin.identify import hidden_state_spread

    spread = hidden_state_spread(RandomRule(), "map1", episodes=4, draws=4, max_samples=120)
    assert spread["procedure_m"] < 1e-9
    s = summary(spread["pos_m"], spread["heading_rad"])
    assert s["n"] >= 60 and s["median_mm"] > 0.2 and s["median_deg"] > 0.04, s
