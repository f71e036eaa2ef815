"""The vector entry point of `ExploreKit-v0`: K robots as one gymnasium VectorEnv.

`gymnasium.make_vec("ExploreKit-v0", num_envs=K, vectorization_mode="vector_entry_point",
sim="twin")` calls `make_vector_env` and returns a `TwinVectorEnv`: K robots of one
TwinWorld, stepped by the twin's kernel in one call. With `sim="pybullet"` (the default, as
for `ExploreEnv`) it returns gymnasium's own SyncVectorEnv of K ExploreEnvs, at most
MAX_PYBULLET_ROBOTS of them.

Both follow gymnasium 1.x's default autoreset mode, AutoresetMode.NEXT_STEP: the step after
a robot's episode ended (terminated or truncated) ignores that robot's action, resets it and
returns its reset observation with reward 0, terminated and truncated False. `info` holds,
for every robot, what ExploreEnv's info holds for one (`pose`, `collided`, `coverage`,
`coverage_m2`, `step`), each key with gymnasium's `_key` mask (all True here).
"""

from __future__ import annotations

from functools import partial

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from explore_kit.config import EnvConfig
from explore_kit.world.env import BEFORE_RESET, ExploreEnv, check_sim, import_twin_world
from explore_kit.world.maps import OccupancyMap, check_start, load_map, resolve_map_path

MAX_PYBULLET_ROBOTS = 16
"""The most pybullet worlds one process is asked to hold in a vector env (one pybullet
client, its walls and robot each, stepped one after the other: about 1,500 steps per second
shared by all of them). More robots: sim="twin", or vectorization_mode="async"."""

INFO_KEYS = ("pose", "collided", "coverage", "coverage_m2", "step")


def make_vector_env(num_envs: int = 1, map: str | OccupancyMap = "map1",
                    config: EnvConfig | None = None, sim: str = "pybullet",
                    render_mode: str | None = None) -> VectorEnv:
    """The vector entry point of ExploreKit-v0: a TwinVectorEnv of num_envs robots for
    sim="twin", gymnasium's SyncVectorEnv of num_envs ExploreEnvs for sim="pybullet"."""
    check_sim(sim)
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}.")
    if sim == "twin":
        return TwinVectorEnv(int(num_envs), map, config, render_mode=render_mode)
    if num_envs > MAX_PYBULLET_ROBOTS:
        raise ValueError(
            f"A pybullet vector env holds at most {MAX_PYBULLET_ROBOTS} robots in one process, "
            f"not {num_envs}: use sim='twin', or vectorization_mode='async' for pybullet worlds "
            f"in several processes.")
    return gym.vector.SyncVectorEnv(
        [partial(ExploreEnv, map, config, render_mode, sim) for _ in range(num_envs)],
        autoreset_mode=AutoresetMode.NEXT_STEP)


class TwinVectorEnv(VectorEnv):
    """num_envs robots on one map (or one map each: `map` a list of num_envs maps of one
    resolution) in one TwinWorld, with ExploreEnv's observation, reward and episode ends.

    reset(seed=..., options={"poses": (K, 3)}) starts every robot at the given poses (x [m],
    y [m], heading [rad]); without poses, at the map's start, or at a random free pose drawn
    from the vector env's np_random if config.random_start or the map has none (robot after
    robot, and so again at each autoreset). Observations are float32 (K, n_beams), rewards
    float64 (K,), actions (K,) integers 0 forward, 1 left, 2 right.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, map: str | OccupancyMap | list = "map1",
                 config: EnvConfig | None = None, render_mode: str | None = None):
        if render_mode is not None:
            raise ValueError(f"The twin vector env does not render, got render_mode={render_mode!r}.")
        self.config = config if config is not None else EnvConfig()
        maps = map if isinstance(map, (list, tuple)) else [map]
        self.maps = [load_map(m) for m in maps]
        self._map_sources = [f"Map '{o.name}'" if isinstance(m, OccupancyMap)
                             else f"Map file '{resolve_map_path(m)}'" for m, o in zip(maps, self.maps)]
        self.world = import_twin_world()(self.maps, self.config, num_envs)
        self.num_envs = num_envs
        self.render_mode = None
        self.single_observation_space = gym.spaces.Box(0.0, 1.0, (self.config.n_beams,), np.float32)
        self.single_action_space = gym.spaces.Discrete(3)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self._ended = np.zeros(num_envs, dtype=np.bool_)  # reset at the next step (NEXT_STEP)
        self._start_checked = [False] * len(self.maps)
        self._cell_m2 = self.world.maps[0].resolution_m**2
        self._reset_needed: str | None = BEFORE_RESET

    def _start_poses(self, robots: np.ndarray) -> np.ndarray:
        poses = np.empty((len(robots), 3))
        for j, i in enumerate(robots):
            m = int(self.world.robot_map[i])
            occ = self.maps[m]
            if self.config.random_start or occ.start is None:
                poses[j] = occ.sample_free_pose(self.np_random, self.config.start_clearance_m)
            else:
                if not self._start_checked[m]:
                    robot = self.world.robot
                    check_start(occ, robot.body_length_m, robot.body_width_m,
                                self.config.start_clearance_m, self._map_sources[m])
                    self._start_checked[m] = True
                poses[j] = occ.start
        return poses

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._reset_needed = BEFORE_RESET
        super().reset(seed=seed)
        everyone = np.arange(self.num_envs)
        poses = (options or {}).get("poses")
        if poses is None:
            poses = self._start_poses(everyone)
        else:
            poses = np.asarray(poses, dtype=np.float64)
            if poses.shape != (self.num_envs, 3) or not np.isfinite(poses).all():
                raise ValueError(f"options['poses'] must be {self.num_envs} finite (x, y, heading) "
                                 f"rows, got an array of shape {poses.shape}.")
        self.world.reset(poses)
        self.steps[:] = 0
        self._ended[:] = False
        self._reset_needed = None
        return self.world.ranges.copy(), self._info(np.zeros(self.num_envs, dtype=np.bool_))

    def step(self, actions):
        if self._reset_needed is not None:
            raise gym.error.ResetNeeded(self._reset_needed)
        actions = np.asarray(actions)
        if (actions.shape != (self.num_envs,) or actions.dtype.kind not in "iu"
                or ((actions < 0) | (actions > 2)).any()):
            raise ValueError(f"Actions must be {self.num_envs} integers 0 (forward), 1 (left) or "
                             f"2 (right), got {actions.dtype} of shape {actions.shape}.")
        ended = self._ended.copy()
        self.world.step(actions.astype(np.int64))
        self.steps += 1
        collided = self.world.collided & ~ended
        terminated = collided.copy()
        truncated = ~terminated & ~ended & (self.steps >= self.config.max_steps)
        rewards = np.where(terminated, self.config.collision_reward, 0.0)
        if ended.any():
            robots = np.flatnonzero(ended)
            self.world.reset(self._start_poses(robots), robots=robots)
            self.steps[robots] = 0
        self._ended = terminated | truncated
        return self.world.ranges.copy(), rewards, terminated, truncated, self._info(collided)

    def _info(self, collided: np.ndarray) -> dict:
        world = self.world
        info = {
            "pose": world.states[:, :3].copy(),
            "collided": collided,
            "coverage": world.n_seen / world.n_free,
            "coverage_m2": world.n_seen * self._cell_m2,
            "step": self.steps.copy(),
        }
        every = np.ones(self.num_envs, dtype=np.bool_)
        for key in INFO_KEYS:
            info[f"_{key}"] = every.copy()
        return info

    def explored(self, robot: int) -> np.ndarray:
        """bool (rows, cols): the free cells robot has seen in its episode."""
        return self.world.explored(robot)
