"""The explorer's observation: its own map marked exactly as before, crops that tell a seen place
from a new one, and the batched training views equal to the one-robot view step by step."""

import numpy as np
import pytest

from explore_kit.config import EnvConfig
from explore_kit.world.generate import generate
from explore_kit.world.map_view import CHANNELS, ExplorerView, ExplorerViews, ViewSpec
from explore_kit.world.mapping import FREE, OCCUPIED, ExplorationGrid
from explore_kit.world.sim import beam_endpoints
from explore_kit.world.twin.world import TwinWorld


def numpy_update(grid: ExplorationGrid, pose, ranges) -> None:
    """ExplorationGrid.update as it was written in numpy before the compiled loop."""
    grid._cover(pose[0], pose[1])
    dist = np.asarray(ranges, dtype=np.float64) * grid.max_range_m
    along = grid._samples[None, :]
    passed = along < dist[:, None]
    fx, fy = beam_endpoints(pose, grid.beam_angles[:, None], along)
    row, col = grid.cell_of(fx[passed], fy[passed])
    not_wall = grid.state[row, col] != OCCUPIED
    grid.state[row[not_wall], col[not_wall]] = FREE
    hit = ranges < 1.0
    row, col = grid.cell_of(*beam_endpoints(pose, grid.beam_angles[hit], dist[hit] + 1e-3))
    grid.state[row, col] = OCCUPIED


def drive(world, maps, rng, steps, on_step):
    """Mostly-forward random driving; a robot that collides restarts at a random free pose.
    on_step(actions or None for a restart, restarted robots) after every step."""
    for _ in range(steps):
        actions = np.where(rng.random(len(maps)) < 0.3, rng.integers(3, size=len(maps)), 0)
        world.step(actions)
        hit = np.flatnonzero(world.collided)
        if hit.size:
            poses = np.array([maps[i].sample_free_pose(rng, 0.45) for i in hit])
            world.reset(poses, robots=hit)
            actions = actions.copy()
            actions[hit] = -1
        on_step(actions, hit)


def test_compiled_marking_equals_the_numpy_marking_cell_for_cell():
    world = TwinWorld("map2", EnvConfig(), 1)
    occ = world.maps[0]
    world.reset([occ.start])
    ref, new = ExplorationGrid(), ExplorationGrid()
    rng = np.random.default_rng(3)
    most = [0, 0.0]  # the most wall cells and free area [m²] one episode's grid held

    def check(actions, hit):
        if hit.size:
            ref.reset(), new.reset()
        pose, ranges = tuple(world.states[0, :3]), world.ranges[0].copy()
        numpy_update(ref, pose, ranges)
        new.update(pose, ranges)
        assert ref.origin_m == new.origin_m and np.array_equal(ref.state, new.state)
        most[:] = max(most[0], int((new.state == OCCUPIED).sum())), max(most[1], new.known_area_m2())

    drive(world, [occ], rng, 600, check)
    assert most[0] > 100 and most[1] > 10


def test_batched_views_equal_one_view_per_robot():
    maps = [generate(seed) for seed in range(3)]
    world = TwinWorld(maps, EnvConfig(), 3)
    rng = np.random.default_rng(1)
    world.reset(np.array([m.sample_free_pose(rng, 0.45) for m in maps]))
    one = [ExplorerView() for _ in maps]
    many = ExplorerViews(3)
    many.reset(range(3), world.states[:, :3], maps)
    first = many.observe(world.ranges, world.states[:, :3])
    assert np.array_equal(first, np.stack([v.observe(world.ranges[i], world.states[i, :3])
                                           for i, v in enumerate(one)]))

    def check(actions, hit):
        for i in hit:
            one[i].reset()
        if hit.size:
            many.reset(hit, world.states[hit, :3], [maps[i] for i in hit])
        a = np.stack([v.observe(world.ranges[i], world.states[i, :3],
                                None if actions[i] < 0 else int(actions[i])) for i, v in enumerate(one)])
        assert np.array_equal(a, many.observe(world.ranges, world.states[:, :3], actions))

    drive(world, maps, rng, 500, check)


def test_two_equal_scans_at_a_seen_and_a_new_place_give_two_observations():
    # The scan alone cannot know what has been explored: the same scan, once on an empty map
    # and once after the robot has driven around, gives the same scan part, other crops.
    world = TwinWorld("map2", EnvConfig(), 1)
    occ = world.maps[0]
    world.reset([occ.start])
    scan, pose = world.ranges[0].copy(), tuple(world.states[0, :3])
    fresh = ExplorerView().observe(scan, pose)
    travelled = ExplorerView()
    travelled.observe(scan, pose)
    for _ in range(60):
        world.step(np.array([0 if world.ranges[0][90:110].min() > 0.2 else 1]))
        travelled.observe(world.ranges[0], world.states[0, :3], 0)
    again = travelled.observe(scan, pose, 0)
    spec = ViewSpec()
    assert np.array_equal(fresh[:spec.scan_ranges], again[:spec.scan_ranges])
    crops_fresh, crops_again = ExplorerView().crops(fresh), travelled.crops(again)
    visited = CHANNELS.index("visited")
    assert crops_again[:, visited].sum() > crops_fresh[:, visited].sum()
    assert crops_again[:, CHANNELS.index("free")].sum() > crops_fresh[:, CHANNELS.index("free")].sum()


def test_a_view_that_does_not_fit_the_scan_is_refused_in_one_sentence():
    with pytest.raises(ValueError, match="scan_ranges must divide 200, got 30"):
        ExplorerView(spec=ViewSpec(scan_ranges=30))


def test_a_map_too_large_for_the_training_grids_is_refused():
    views = ExplorerViews(1, map_size_m=(8.0, 8.0))
    occ = generate(0)
    with pytest.raises(ValueError, match=f"Map 'gen-0' is .* m, more than the 8 x 8 m"):
        views.reset([0], np.array([occ.start]), [occ])


def test_crop_cell_of_finds_the_cell_fill_crops_fills():
    # A visited patch of 5 x 5 grid cells (0.5 m) on an empty grid always catches a sub-sample
    # (every 0.25 m at 1 m crop cells), and lights only the crop cells around the one
    # crop_cell_of names for its centre.
    from explore_kit.world.map_view import crop_cell_of, fill_crops

    rng = np.random.default_rng(5)
    state = np.full((200, 200), -1, dtype=np.int8)
    checked = 0
    for _ in range(60):
        pose = (float(rng.uniform(8, 12)), float(rng.uniform(8, 12)), float(rng.uniform(-np.pi, np.pi)))
        row, col = (int(v) for v in rng.integers(40, 160, size=2))
        visited = np.zeros_like(state, dtype=np.bool_)
        visited[row - 2:row + 3, col - 2:col + 3] = True
        centre = ((col + 0.5) * 0.1, (row + 0.5) * 0.1)
        out = np.zeros((1, 3, 16, 16), dtype=np.float32)
        fill_crops(state, visited, 0.0, 0.0, 0.1, pose[0], pose[1], np.cos(pose[2]), np.sin(pose[2]),
                   np.array([1.0]), np.array([4]), out)
        cell = crop_cell_of(centre, pose, 1.0, 16)
        lit = [tuple(int(v) for v in ij) for ij in np.argwhere(out[0, 2] > 0)]
        if cell is None or min(cell) < 1 or max(cell) > 14:
            continue  # near the crop's edge the patch may fall outside
        assert lit and all(abs(i - cell[0]) <= 1 and abs(j - cell[1]) <= 1 for i, j in lit)
        assert cell in lit or len(lit) > 1
        checked += 1
    assert checked >= 20
