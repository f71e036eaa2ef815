import math

import numpy as np
import pytest

from explore_kit.evaluate.baselines import (BASELINES, FrontierPolicy, RandomPolicy, WallFollowerPolicy,
                                   make_baseline)
from explore_kit.config import EnvConfig
from explore_kit.world.env import ExploreEnv
from explore_kit.world.episodes import run_test_episode
from explore_kit.world.starts import load_start_set
from explore_kit.evaluate.frontier import (clearance_m, frontier_cells, nearest_goal_path, plan_to_frontier,
                                           plan_to_point, plan_to_room)
from explore_kit.world.mapping import FREE, OCCUPIED, UNKNOWN, ExplorationGrid, Footprint, predict_poses
from explore_kit.world.maps import OccupancyMap
from explore_kit.world.sim import FORWARD, LEFT, RIGHT
from conftest import square_room


def two_rooms() -> OccupancyMap:
    """Two 3.5 x 3 m rooms side by side, joined by a 1.25 m door at the top of the wall
    between them. From the left room's lower half the right room is out of sight."""
    occ = np.zeros((14, 30), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[6:, 15:17] = True  # the partition, open in rows 1-5 (the door)
    return OccupancyMap(occ, 0.25, name="two rooms")


TWO_ROOMS_START = (1.5, 1.25, math.pi)  # lower left room, facing the left wall


def wall_ranges(distance_m: float, config: EnvConfig) -> np.ndarray:
    """The scan (fractions of the maximum range) of a robot facing a straight wall
    `distance_m` [m] ahead, with nothing else in sight: worked out, not simulated."""
    from explore_kit.world.sim import beam_angles_rad

    angles = beam_angles_rad(config)
    with np.errstate(divide="ignore"):
        dist = np.where(np.cos(angles) > 1e-9, distance_m / np.cos(angles), np.inf)
    return np.minimum(dist / config.max_range_m, 1.0).astype(np.float32)


# --- every baseline --------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_every_baseline_returns_valid_actions(name):
    env = ExploreEnv(square_room(), EnvConfig(max_steps=40))
    policy = make_baseline(name, env.config)
    assert policy.name == name
    obs, info = env.reset(options={"pose": (2.25, 2.25, 0.0)})
    policy.reset(0)
    for _ in range(40):
        action = policy.act(obs, info["pose"])
        assert type(action) is int and action in (FORWARD, LEFT, RIGHT)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    env.close()


def test_make_baseline_rejects_an_unknown_name_in_one_sentence():
    with pytest.raises(ValueError) as err:
        make_baseline("greedy")
    message = str(err.value)
    assert "'greedy'" in message and all(f"'{n}'" in message for n in BASELINES)
    assert message.count(".") == 1 and message.endswith(".")


def test_make_baseline_passes_the_config_on():
    config = EnvConfig(max_range_m=4.0)
    assert make_baseline("frontier", config).config is config
    assert make_baseline("wall", config).config is config


def test_spin_never_collides_on_map1_starts():
    starts = load_start_set("map1")[:3]
    env = ExploreEnv("map1", EnvConfig(max_steps=100))
    for start in starts:
        result = run_test_episode(env, make_baseline("spin"), start)
        assert not result.row["collided"] and result.row["steps"] == 100
    env.close()


def test_random_policy_is_the_same_for_the_same_seed_and_not_for_another():
    def actions(seed):
        policy = RandomPolicy()
        policy.reset(seed)
        return [policy.act(None, None) for _ in range(50)]

    assert actions(3) == actions(3) and actions(3) != actions(4)


def test_wall_follower_turns_away_from_a_wall_ahead_and_back_to_a_lost_wall():
    config = EnvConfig()
    right, left = WallFollowerPolicy(config), WallFollowerPolicy(config, side="left")
    blocked = wall_ranges(0.5, config)
    assert right.act(blocked, (0, 0, 0)) == LEFT and left.act(blocked, (0, 0, 0)) == RIGHT
    # A wall 0.9 m to the right only (beams right of the heading): turn back towards it.
    beside = np.ones(config.n_beams, dtype=np.float32)
    beside[:20] = 0.9 / config.max_range_m
    assert right.act(beside, (0, 0, 0)) == RIGHT
    assert right.act(np.ones(config.n_beams, dtype=np.float32), (0, 0, 0)) == FORWARD
    with pytest.raises(ValueError, match="side"):
        WallFollowerPolicy(side="up")


# --- the frontier explorer's own map -----------------------------------------------------------


def test_footprint_is_read_from_the_urdf():
    fp = Footprint.from_urdf()
    assert fp.front_m + fp.back_m == pytest.approx(0.45)
    assert 2 * fp.half_width_m == pytest.approx(0.38)
    assert 2 * fp.half_track_m == pytest.approx(0.33)
    # The swept circle of a pivot about one wheel is larger than the body's circle.
    assert fp.body_radius_m == pytest.approx(math.hypot(0.225, 0.19))
    assert fp.pivot_radius_m == pytest.approx(math.hypot(0.225, 0.355))
    assert fp.turn_room_m > fp.pivot_radius_m > fp.body_radius_m


def test_predicted_pivots_turn_about_the_wheel_that_stands_still():
    fp, config = Footprint.from_urdf(), EnvConfig()
    pose = (1.0, 2.0, 0.3)
    ahead = predict_poses(pose, [FORWARD] * 10, fp, config)[-1]
    assert math.dist(ahead[:2], pose[:2]) == pytest.approx(10 * 0.0975 * 5 * 0.1)
    for turn, side in ((LEFT, 1), (RIGHT, -1)):
        poses = predict_poses(pose, [turn] * 20, fp, config)
        wheel = lambda p: (p[0] + fp.axle_x_m * math.cos(p[2]) - side * fp.half_track_m * math.sin(p[2]),
                           p[1] + fp.axle_x_m * math.sin(p[2]) + side * fp.half_track_m * math.cos(p[2]))
        assert np.allclose([wheel(p) for p in poses], wheel(pose))
        assert np.sign(poses[-1][2] - pose[2]) == side


def test_footprint_hits_points_inside_the_body_only():
    fp = Footprint.from_urdf()
    poses = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, math.pi / 2]])
    point_ahead = np.array([[fp.front_m + 0.02, 0.0]])
    assert fp.hits(poses, point_ahead, margin_m=0.0).tolist() == [False, False]
    assert fp.hits(poses, point_ahead, margin_m=0.03).tolist() == [True, False]
    assert fp.hits(poses, np.empty((0, 2)), margin_m=0.1).tolist() == [False, False]


def test_grid_marks_free_occupied_and_unknown_from_a_worked_out_scan():
    """No env, no map: a scan of a wall 2 m ahead, from a pose the grid was never told about."""
    config = EnvConfig()
    grid = ExplorationGrid(config, resolution_m=0.1)
    x, y = 30.0, -7.0
    grid.update((x, y, 0.0), wall_ranges(2.0, config))

    def state(px, py):
        return int(grid.state[grid.cell_of(px, py)])

    assert state(x + 1.0, y) == FREE and state(x + 1.9, y + 0.5) == FREE
    assert state(x + 2.05, y) == OCCUPIED and state(x + 2.05, y - 1.5) == OCCUPIED
    assert state(x + 2.5, y) == UNKNOWN      # behind the wall
    assert state(x - 1.0, y) == UNKNOWN      # behind the robot, out of the 180 deg view
    # Open space: free up to the range, unknown past it.
    grid.reset()
    grid.update((x, y, math.pi / 2), np.ones(config.n_beams, dtype=np.float32))
    assert state(x, y + 4.9) == FREE and state(x, y + 5.2) == UNKNOWN
    assert grid.known_area_m2() == pytest.approx(math.pi * 5.0**2 / 2, rel=0.03)


def test_grid_grows_as_the_robot_moves_and_keeps_what_it_saw():
    config = EnvConfig()
    grid = ExplorationGrid(config, resolution_m=0.1)
    grid.update((0.0, 0.0, 0.0), wall_ranges(2.0, config))
    shape = grid.state.shape
    grid.update((25.0, 10.0, math.pi), wall_ranges(1.0, config))
    assert grid.state.shape[0] > shape[0] and grid.state.shape[1] > shape[1]
    assert grid.state[grid.cell_of(2.05, 0.0)] == OCCUPIED  # the first wall, still there
    assert grid.state[grid.cell_of(23.95, 10.0)] == OCCUPIED


def test_grid_marks_the_cells_of_a_simulated_scan_in_a_small_room():
    room = square_room()  # free inside x, y in [0.25, 4.25] m
    env = ExploreEnv(room)
    obs, info = env.reset(options={"pose": (2.25, 2.25, 0.0)})
    grid = ExplorationGrid(env.config, resolution_m=0.1)
    grid.update(info["pose"], obs)
    env.close()
    state = lambda px, py: int(grid.state[grid.cell_of(px, py)])
    for py in (0.6, 1.5, 2.25, 3.0, 3.9):
        assert state(4.3, py) == OCCUPIED  # the east wall, faced
        assert state(3.5, py) == FREE
    assert state(2.25, 4.3) == OCCUPIED and state(2.25, 0.2) == OCCUPIED  # north and south
    assert state(1.0, 2.25) == UNKNOWN     # behind the robot
    assert state(4.8, 2.25) == UNKNOWN     # beyond the wall
    # Every cell it calls free is free in the true map.
    rows, cols = np.nonzero(grid.state == FREE)
    px, py = grid.centre_of(rows, cols)
    assert all(room.is_free(a, b) for a, b in zip(px, py))


def test_clearance_frontiers_and_nearest_goal_path():
    occupied = np.zeros((9, 9), dtype=bool)
    occupied[4, 4] = True
    room = clearance_m(occupied, 0.1, 1.0)
    assert room[4, 4] == 0 and room[4, 5] == pytest.approx(0.05) and room[4, 7] == pytest.approx(0.25)
    assert room[0, 4] == pytest.approx(0.35)
    state = np.full((5, 6), UNKNOWN, dtype=np.int8)
    state[1:4, 1:4] = FREE
    state[2, 4] = OCCUPIED
    expected = np.zeros((5, 6), dtype=bool)
    expected[1, 1:4] = expected[3, 1:4] = expected[1:4, 1] = True  # sides facing unknown
    expected[1:4, 3] = [True, False, True]  # (2, 3) faces the wall, not the unknown
    assert (frontier_cells(state) == expected).all()
    # Around a wall: the path goes round it, costing its length in cells.
    cost = np.ones((5, 7))
    cost[0:4, 3] = np.inf
    cells, length = nearest_goal_path(cost, (0, 0), lambda r, c: (r, c) == (0, 6))
    assert cells[0] == (0, 0) and cells[-1] == (0, 6)
    assert all(np.isfinite(cost[c]) for c in cells)
    assert length == pytest.approx(6 * math.sqrt(2) + 2)  # 3 diagonals and 1 step, twice
    assert nearest_goal_path(cost, (0, 0), lambda r, c: False) is None


def test_planners_on_a_grid_of_worked_out_scans():
    config, fp = EnvConfig(), Footprint.from_urdf()
    grid = ExplorationGrid(config, resolution_m=0.1)
    grid.update((0.0, 0.0, 0.0), wall_ranges(1.6, config))  # free from x = 0 to the wall at 1.6
    plan = plan_to_frontier(grid, (0.0, 0.0), fp)
    goal = tuple(plan.path_m[-1])
    assert frontier_cells(grid.state)[grid.cell_of(*goal)]
    start_cell = grid.centre_of(*grid.cell_of(0.0, 0.0))
    assert math.dist(goal, start_cell) >= 0.3 - 1e-9 and plan.cost_m >= 0.3 - 1e-9
    # Every path cell is known free and clear of the wall by the body.
    assert all(grid.state[grid.cell_of(px, py)] == FREE for px, py in plan.path_m)
    assert plan.path_m[:, 0].max() < 1.6 - fp.body_radius_m
    other = plan_to_frontier(grid, (0.0, 0.0), fp, banned=[goal])
    assert math.dist(tuple(other.path_m[-1]), goal) >= 0.5
    # A* to a chosen point ends there; an unknown point cannot be reached.
    to_point = plan_to_point(grid, (0.0, 0.0), (0.5, 1.0), fp)
    assert grid.cell_of(*to_point.path_m[-1]) == grid.cell_of(0.5, 1.0)
    assert plan_to_point(grid, (0.0, 0.0), (-1.0, 0.0), fp) is None
    # 0.35 m from the wall there is no room to turn: go back to where there is.
    room = plan_to_room(grid, (1.25, 0.0), fp)
    assert 1.6 - room.path_m[-1][0] >= fp.turn_room_m - 0.1
    assert plan_to_room(grid, (0.2, 0.0), fp).path_m.shape == (1, 2)  # room right here


# --- the frontier explorer in the simulator ----------------------------------------------------


def test_frontier_explores_two_rooms_it_was_never_given_without_collision():
    env = ExploreEnv(two_rooms(), EnvConfig(max_steps=150))
    frontier = run_test_episode(env, FrontierPolicy(env.config), TWO_ROOMS_START)
    spin = run_test_episode(env, make_baseline("spin"), TWO_ROOMS_START)
    env.close()
    assert not frontier.row["collided"] and frontier.row["steps"] == 150
    assert frontier.row["explored_frac"] >= 0.9
    assert spin.row["explored_frac"] < 0.75  # the right room must be driven to


def test_frontier_is_deterministic_for_the_same_start():
    env = ExploreEnv("map1", EnvConfig(max_steps=120))
    start = load_start_set("map1")[0]
    policy = FrontierPolicy(env.config)

    def episode():
        obs, info = env.reset(options={"pose": tuple(start)})
        policy.reset(0)
        actions = []
        for _ in range(120):
            actions.append(policy.act(obs, info["pose"]))
            obs, _, terminated, truncated, info = env.step(actions[-1])
            if terminated or truncated:
                break
        return actions, info["pose"]

    first, second = episode(), episode()
    env.close()
    assert first[0] == second[0] and first[1] == pytest.approx(second[1])
    assert len(set(first[0])) > 1  # it did more than one thing


def test_a_frontier_across_a_corridor_is_a_goal_though_few_of_its_cells_have_room_to_turn():
    """A corridor 1.1 m wide ending in the unknown: only its middle cells have 0.45 m of room,
    too few for a cluster of 6, but the frontier across it has 11 cells. The cluster counts
    them all, so the explorer goes on down the corridor (it used to stop there)."""
    config, fp = EnvConfig(), Footprint.from_urdf()
    grid = ExplorationGrid(config, resolution_m=0.1)
    state = np.full((40, 60), OCCUPIED, dtype=np.int8)
    state[5:35, 5:30] = FREE        # a room 3 x 2.5 m
    state[14:25, 30:55] = FREE      # a corridor 1.1 m wide to the right
    state[14:25, 55:59] = UNKNOWN   # ... whose end nobody has seen
    grid.state, grid.origin_m = state, (0.0, 0.0)
    start = tuple(grid.centre_of(20, 15))
    frontier = frontier_cells(grid.state)
    assert frontier[14:25, 54].all() and frontier.sum() == 11
    room = clearance_m(grid.state == OCCUPIED, 0.1, 1.0)
    assert 1 <= (room[14:25, 54] >= 0.45).sum() < 6  # the roomy part alone is "too small"
    plan = plan_to_frontier(grid, start, fp)
    assert plan is not None and grid.cell_of(*plan.path_m[-1])[1] == 54


def door_grid(door_cells: int) -> tuple[ExplorationGrid, tuple[float, float]]:
    """A known room 3 x 2.5 m, a wall 0.3 m thick with a door `door_cells` x 0.1 m wide in
    it, and a known strip 1 m deep beyond it that ends in the unknown; the robot in the room."""
    grid = ExplorationGrid(EnvConfig(), resolution_m=0.1)
    state = np.full((40, 60), OCCUPIED, dtype=np.int8)
    state[5:35, 5:30] = FREE                          # the room
    middle = 20
    state[middle - door_cells // 2:middle - door_cells // 2 + door_cells, 30:33] = FREE  # the door
    state[5:35, 33:43] = FREE                         # beyond it: seen through the door
    state[5:35, 43:55] = UNKNOWN
    grid.state, grid.origin_m = state, (0.0, 0.0)
    return grid, tuple(grid.centre_of(20, 15))


def test_a_door_the_body_fits_through_only_straight_is_planned_through_only_with_squeeze():
    """A 0.6 m door (the narrowest `world.generate` draws) shuts out a path that keeps the
    body's whole circle (0.29 m + 0.04 m) from the walls: with `squeeze` the path goes through
    it, each cell of it at least half the body's width plus the margin from the walls."""
    fp = Footprint.from_urdf()
    grid, start = door_grid(6)
    assert plan_to_frontier(grid, start, fp) is None
    plan = plan_to_frontier(grid, start, fp, squeeze=True)
    assert plan is not None and grid.cell_of(*plan.path_m[-1])[1] >= 42  # beyond the door
    room = clearance_m(grid.state == OCCUPIED, 0.1, 1.0)
    cells = [tuple(int(v) for v in grid.cell_of(px, py)) for px, py in plan.path_m]
    assert min(room[c] for c in cells) >= fp.half_width_m + 0.04 - 1e-6
    assert min(room[c] for c in cells) < fp.body_radius_m + 0.04  # it did squeeze
    # A door as wide as the whole circle needs is planned through without squeezing; letting
    # the path squeeze too only adds cells, so its plan costs no more.
    wide, start = door_grid(9)
    plain, squeezed = plan_to_frontier(wide, start, fp), plan_to_frontier(wide, start, fp, squeeze=True)
    assert plain is not None and squeezed.cost_m <= plain.cost_m + 1e-9
    # Narrower than the body: shut either way.
    shut, start = door_grid(3)
    assert plan_to_frontier(shut, start, fp, squeeze=True) is None


def test_the_explorer_squeezes_through_a_narrow_door_only_when_nothing_else_is_left():
    """The explorer in a room whose only way out is a 0.6 m door: its plan goes through
    the door (squeezing); given a frontier reachable with room, it keeps to that."""
    policy = FrontierPolicy(EnvConfig())
    grid, start = door_grid(6)
    policy.grid, policy.look, policy.plan = grid, None, None
    policy._replan(start)
    assert policy.look is not None and grid.cell_of(*policy.goal)[1] >= 42
    policy.reset(0)
    grid, start = door_grid(6)
    grid.state[11:15, 19:23] = UNKNOWN  # an unseen patch of the room itself, with room round it
    policy.grid = grid
    policy._replan(start)
    assert policy.look is not None and grid.cell_of(*policy.goal)[1] < 30
