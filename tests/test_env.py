import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import explore_kit
from explore_kit.config import EnvConfig
from explore_kit.world.env import ExploreEnv
from conftest import square_room


@pytest.mark.parametrize("map_name", ["map1", "map2"])
def test_gymnasium_check_env(map_name):
    env = ExploreEnv(map_name)
    check_env(env, skip_render_check=True)
    env.close()


def test_registered_with_gymnasium():
    env = gym.make("ExploreKit-v0", map="map2")
    obs, info = env.reset(seed=0)
    assert obs.shape == (200,) and obs.dtype == np.float32
    assert set(info) == {"pose", "collided", "coverage", "coverage_m2", "step"}
    env.close()


def test_driving_into_a_wall_gives_minus_100_and_terminates():
    env = ExploreEnv(square_room(start=(2.25, 2.25, 0.0)))
    env.reset(seed=0)
    rewards = []
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(0)
        rewards.append(reward)
        if terminated:
            break
    assert terminated and not truncated and info["collided"]
    assert rewards[-1] == -100.0 and set(rewards[:-1]) == {0.0}
    env.close()


def test_truncated_at_max_steps():
    env = ExploreEnv(square_room(start=(2.25, 2.25, 0.0)), EnvConfig(max_steps=30))
    env.reset(seed=0)
    for step in range(30):
        _, reward, terminated, truncated, info = env.step(1)  # spinning never collides here
    assert truncated and not terminated and info["step"] == 30 and reward == 0.0
    env.close()


def test_coverage_never_decreases_and_passes_90_percent_after_a_full_spin():
    env = ExploreEnv(square_room(start=(2.25, 2.25, 0.0)))
    _, info = env.reset(seed=0)
    history = [info["coverage"]]
    heading_turned = 0.0
    previous = info["pose"][2]
    while heading_turned < 2 * math.pi:
        _, _, terminated, _, info = env.step(1)
        assert not terminated
        heading_turned += (info["pose"][2] - previous + math.pi) % (2 * math.pi) - math.pi
        previous = info["pose"][2]
        history.append(info["coverage"])
    assert all(b >= a for a, b in zip(history, history[1:]))
    assert history[-1] > 0.9
    assert info["coverage_m2"] == pytest.approx(info["coverage"] * env.map.free_area_m2)
    env.close()


def test_same_seed_gives_same_trajectory():
    def trajectory(seed):
        env = ExploreEnv("map1", EnvConfig(random_start=True))
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        poses = []
        for _ in range(60):
            _, _, terminated, truncated, info = env.step(int(rng.integers(3)))
            poses.append(info["pose"])
            if terminated or truncated:
                env.reset()
        env.close()
        return np.array(poses)

    assert np.array_equal(trajectory(3), trajectory(3))
    assert not np.array_equal(trajectory(3), trajectory(4))


@pytest.mark.parametrize("map_name", ["map1", "map2"])
def test_a_seeded_reset_forgets_the_history_before_it(map_name):
    env = ExploreEnv(map_name)
    env.reset()  # step() needs a reset first
    rng = np.random.default_rng(0)
    outcomes = set()
    for _ in range(25):
        for _ in range(int(rng.integers(0, 40))):  # a different history every time
            _, _, terminated, truncated, _ = env.step(int(rng.integers(3)))
            if terminated or truncated:
                env.reset()
        env.reset(seed=123)
        poses = tuple(env.step(a)[4]["pose"] for a in (0, 1, 0, 2))
        outcomes.add((poses, env.ranges.tobytes()))
    assert len(outcomes) == 1  # bit for bit the same after every history
    env.close()


def test_start_pose_from_the_map_and_from_options():
    env = ExploreEnv("map1")
    _, info = env.reset(seed=0)
    assert np.allclose(info["pose"], env.map.start, atol=1e-3)
    _, info = env.reset(options={"pose": (3.0, 4.0, 0.0)})
    assert np.allclose(info["pose"], (3.0, 4.0, 0.0), atol=1e-3)
    env.close()


@pytest.mark.parametrize("bad", [3, -1, 1.5, "left", None, True])
def test_bad_action_is_a_clear_error(bad):
    env = ExploreEnv("map1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="Action must be"):
        env.step(bad)
    env.close()


def test_numpy_integer_actions_are_accepted():
    env = ExploreEnv("map1")
    env.reset(seed=0)
    env.step(np.int64(2))
    env.step(np.array(1))
    env.close()


def test_rgb_array_render_and_bad_render_mode():
    env = ExploreEnv("map1", render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert (image == (30, 160, 60)).all(axis=2).any()  # the robot is drawn
    env.close()
    with pytest.raises(ValueError, match="render_mode"):
        ExploreEnv("map1", render_mode="movie")


def test_scan_points_lie_on_walls():
    env = ExploreEnv("map2")
    env.reset(seed=0)
    points = env.scan_points()
    m = env.map
    rows, cols = m.world_to_cell(points[:, 0] + 0.01 * np.sign(points[:, 0] - env.pose[0]),
                                 points[:, 1] + 0.01 * np.sign(points[:, 1] - env.pose[1]))
    assert len(points) > 0 and m.occupied[rows, cols].mean() > 0.9
    env.close()


def test_package_exports():
    assert explore_kit.ExploreEnv is ExploreEnv
    assert explore_kit.load_map("map1").name == "Map-1"


# --- order of calls: gymnasium's ResetNeeded ----------------------------------------------------


def test_step_before_reset_is_refused_as_gymnasium_does():
    env = ExploreEnv(square_room(start=(2.25, 2.25, 0.0)))
    with pytest.raises(gym.error.ResetNeeded) as err:
        env.step(0)
    assert str(err.value) == "Cannot call env.step() before calling env.reset()"
    env.reset(seed=0)
    env.step(0)  # fine after a reset
    env.close()


def test_step_after_a_collision_or_truncation_is_refused_until_reset():
    env = ExploreEnv(square_room(start=(2.25, 2.25, 0.0)))
    env.reset(seed=0)
    terminated = False
    while not terminated:
        _, _, terminated, _, info = env.step(0)
    with pytest.raises(gym.error.ResetNeeded) as err:
        env.step(0)
    assert str(err.value) == (f"Cannot call env.step() after the episode ended (a collision at "
                              f"step {info['step']}): call env.reset() first")
    assert env.steps == info["step"]  # nothing moved
    env.close()

    env = ExploreEnv(square_room(start=(2.25, 2.25, 0.0)), EnvConfig(max_steps=3))
    env.reset(seed=0)
    for _ in range(3):
        *_, truncated, _ = env.step(1)
    assert truncated
    with pytest.raises(gym.error.ResetNeeded, match=r"ended \(truncated at max_steps=3\)"):
        env.step(1)
    env.reset()
    env.step(1)
    env.close()


def test_a_failed_reset_leaves_the_env_needing_one():
    env = ExploreEnv(square_room(start=(2.25, 2.25, 0.0)))
    env.reset(seed=0)
    env.step(1)
    with pytest.raises(TypeError):
        env.reset(options={"pose": (1.0,)})  # a pose needs x, y and heading
    with pytest.raises(gym.error.ResetNeeded, match="before calling env.reset"):
        env.step(0)
    env.close()


# --- the map's start: the robot's body and the config's clearance -------------------------------


def test_a_start_on_a_wall_is_refused_when_an_episode_would_start_there(write_map):
    path = write_map("name: tight\nresolution: 0.25\nstart: [0.375, 0.625, 0.0]\ngrid: |\n"
                     "  ######\n  #....#\n  #....#\n  ######\n")
    env = ExploreEnv(path)  # loading is fine: the clearance is the config's
    with pytest.raises(ValueError) as err:
        env.reset(seed=0)
    assert str(err.value) == (
        f"Map file '{path}': start [0.375, 0.625, 0] is 0.125 m from the nearest wall (the cell "
        f"centred at (0.375, 0.875) m), so the robot's 0.45 x 0.38 m body overlaps a wall, but a "
        f"start needs 0.45 m of clearance (EnvConfig.start_clearance_m).")
    with pytest.raises(gym.error.ResetNeeded):
        env.step(0)
    env.close()


def test_the_start_check_uses_the_configs_clearance_and_only_a_start_in_use():
    room = square_room(start=(0.75, 2.25, 0.0))  # 0.5 m from the west wall
    env = ExploreEnv(room, EnvConfig(start_clearance_m=0.6))
    with pytest.raises(ValueError, match=r"0\.500 m from the nearest wall .* needs 0\.6 m"):
        env.reset()
    env.reset(options={"pose": (2.25, 2.25, 0.0)})  # a given pose: the map's start is not used
    env.close()
    env = ExploreEnv(room, EnvConfig(start_clearance_m=0.6, random_start=True))
    env.reset(seed=0)  # random starts: the map's start is not used either
    env.close()
    env = ExploreEnv(room)  # the default 0.45 m
    _, info = env.reset(seed=0)
    assert np.allclose(info["pose"], room.start, atol=1e-3)
    env.close()
