"""The twin the gymnasium way: ExploreEnv(sim="twin") for one robot and the batched twin as
the vector entry point of ExploreKit-v0 (gymnasium 1.x NEXT_STEP autoreset), their refusals,
and robot i of the vector env giving the single twin env's bits."""

import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import explore_kit  # noqa: F401  (registers ExploreKit-v0)
from explore_kit.config import EnvConfig
from explore_kit.world.env import ExploreEnv
from explore_kit.world.vector_env import INFO_KEYS, MAX_PYBULLET_ROBOTS, TwinVectorEnv, make_vector_env
from conftest import square_room

ROOM_START = (2.25, 2.25, 0.0)  # facing the wall 1.75 m ahead


@pytest.mark.parametrize("map_name", ["map1", "map2"])
def test_gymnasium_check_env_on_the_twin(map_name):
    env = ExploreEnv(map_name, sim="twin")
    check_env(env, skip_render_check=True)
    env.close()


def test_single_twin_env_ends_and_renders_as_the_pybullet_env_does():
    env = ExploreEnv(square_room(start=ROOM_START), sim="twin", render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    assert set(info) == set(INFO_KEYS) and info["pose"] == ROOM_START and info["step"] == 0
    assert 0 < info["coverage"] <= 1 and info["coverage_m2"] > 0
    assert env.render().ndim == 3
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(0)
        if terminated:
            break
    assert terminated and not truncated and info["collided"] and reward == -100.0
    with pytest.raises(gym.error.ResetNeeded):
        env.step(0)


def test_make_vec_returns_the_twin_vector_env_with_num_envs_robots():
    env = gym.make_vec("ExploreKit-v0", num_envs=64, vectorization_mode="vector_entry_point", sim="twin")
    assert isinstance(env.unwrapped, TwinVectorEnv) and env.num_envs == 64
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = env.reset(seed=0)
    assert obs.shape == (64, 200) and obs.dtype == np.float32 and obs in env.observation_space
    assert set(info) == set(INFO_KEYS) | {f"_{k}" for k in INFO_KEYS}
    assert info["pose"].shape == (64, 3) and info["_pose"].all()
    actions = env.action_space.sample()
    obs, rewards, terminated, truncated, info = env.step(actions)
    assert obs in env.observation_space and rewards.shape == terminated.shape == (64,)
    assert (info["step"] == 1).all() and (info["coverage_m2"] > 0).all()
    env.close()


def test_next_step_autoreset_returns_the_reset_observation():
    env = make_vector_env(2, square_room(start=ROOM_START), EnvConfig(max_steps=40), sim="twin")
    first, _ = env.reset(seed=0)
    ends = []
    for t in range(80):
        # robot 0 drives into the wall (terminates), robot 1 spins until max_steps (truncates)
        obs, rewards, terminated, truncated, info = env.step(np.array([0, 1]))
        if terminated[0] or truncated[1]:
            ends.append((t, bool(terminated[0]), bool(truncated[1])))
        if terminated[0]:
            assert rewards[0] == -100.0 and info["collided"][0] and not truncated[0]
            obs, rewards, terminated, truncated, info = env.step(np.array([0, 1]))
            assert np.array_equal(obs[0], first[0]) and rewards[0] == 0.0
            assert not terminated[0] and not truncated[0] and not info["collided"][0]
            assert info["step"][0] == 0 and tuple(info["pose"][0]) == ROOM_START
        if truncated[1]:
            assert info["step"][1] == 40 and not terminated[1]
            obs, _, terminated, truncated, info = env.step(np.array([0, 1]))
            assert np.array_equal(obs[1], first[1]) and info["step"][1] == 0
            assert not truncated[1]
            break
    assert any(e[1] for e in ends) and ends[-1][2]


def test_robot_i_of_the_vector_env_gives_the_single_twin_envs_bits():
    config = EnvConfig(random_start=True)
    vec = make_vector_env(8, "map2", config, sim="twin")
    first, vinfo = vec.reset(seed=3)
    rng = np.random.default_rng(3)
    actions = rng.integers(0, 3, size=(120, 8))
    vec_steps = [vec.step(a) for a in actions]
    for i in (0, 5):
        single = ExploreEnv("map2", config, sim="twin")
        obs, info = single.reset(seed=0, options={"pose": tuple(vinfo["pose"][i])})
        assert np.array_equal(obs, first[i]) and info["coverage"] == vinfo["coverage"][i]
        compared = 0
        for a, (vobs, vrew, vterm, vtrunc, vi) in zip(actions[:, i], vec_steps):
            obs, reward, terminated, truncated, info = single.step(int(a))
            assert np.array_equal(obs, vobs[i]) and reward == vrew[i]
            assert (terminated, truncated) == (vterm[i], vtrunc[i])
            assert info["pose"] == tuple(vi["pose"][i])
            assert info["coverage"] == vi["coverage"][i] and info["coverage_m2"] == vi["coverage_m2"][i]
            assert info["step"] == vi["step"][i] and info["collided"] == vi["collided"][i]
            compared += 1
            if terminated or truncated:
                break
        assert compared >= 10


def test_bad_input_is_one_clear_sentence(monkeypatch):
    with pytest.raises(ValueError, match=r"^sim must be 'pybullet' or 'twin', got 'mujoco'\.$"):
        ExploreEnv("map1", sim="mujoco")
    with pytest.raises(ValueError, match="sim must be 'pybullet' or 'twin'"):
        gym.make_vec("ExploreKit-v0", num_envs=2, vectorization_mode="vector_entry_point", sim="mujoco")
    with pytest.raises(ValueError, match=f"at most {MAX_PYBULLET_ROBOTS} robots in one process, not 64"):
        gym.make_vec("ExploreKit-v0", num_envs=64, vectorization_mode="vector_entry_point", sim="pybullet")
    with pytest.raises(ValueError, match="which sim='twin' does not have"):
        ExploreEnv("map1", sim="twin", render_mode="human")
    vec = make_vector_env(4, "map1", sim="twin")
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="Actions must be 4 integers"):
        vec.step(np.zeros(4))
    monkeypatch.setitem(sys.modules, "numba", None)  # `import numba` now fails
    with pytest.raises(ImportError, match=r"^sim='twin' needs numba, which is not installed"):
        ExploreEnv("map1", sim="twin")
    with pytest.raises(ImportError, match="needs numba"):
        make_vector_env(4, "map1", sim="twin")


def test_a_few_pybullet_robots_are_gymnasiums_sync_vector_env():
    env = gym.make_vec("ExploreKit-v0", num_envs=2, vectorization_mode="vector_entry_point", map="map2")
    assert isinstance(env, gym.vector.SyncVectorEnv)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = env.reset(seed=0)
    assert obs.shape == (2, 200) and {"pose", "coverage_m2", "_pose"} <= set(info)
    env.close()
