"""Bench measures of the simulator: the env against the bare pybullet calls of a step, and the
time to build a map's world (see `explore_kit.experiments.bench`)."""

from __future__ import annotations

import time

import numpy as np
import pybullet as p

from explore_kit.config import EnvConfig
from explore_kit.world.env import ExploreEnv
from explore_kit.world.maps import builtin_map_names, load_map
from explore_kit.world.sim import World


def rate(n: int, seconds: float) -> float:
    """n per second [1/s] (inf for no time)."""
    return n / seconds if seconds > 0 else float("inf")


class _EnvSide:
    """The env with uniformly random actions, resets included."""

    def __init__(self, map_name: str, seed: int):
        self.env = ExploreEnv(map_name)
        self.rng = np.random.default_rng(seed)
        self.env.reset(seed=seed)

    def __call__(self, n_steps: int) -> float:
        actions = self.rng.integers(3, size=n_steps)
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = self.env.step(int(action))
            if terminated or truncated:
                self.env.reset()
        return rate(n_steps, time.perf_counter() - start)

    def close(self):
        self.env.close()


class _CeilingSide:
    """The bare pybullet calls of one env step: one stepSimulation (all substeps) and one
    200-beam rayTestBatch, in the same world, nothing else."""

    def __init__(self, map_name: str):
        self.world = World(load_map(map_name), EnvConfig())
        self.world.reset_robot(*self.world.map.start)
        self.world.step(0)  # set the wheel motors once; the loop only steps and casts
        self.world.scan()   # fills the ray arrays at the robot's pose

    def __call__(self, n_steps: int) -> float:
        cid, ray_from, ray_to = self.world.client, self.world._ray_from, self.world._ray_to
        start = time.perf_counter()
        for _ in range(n_steps):
            p.stepSimulation(physicsClientId=cid)
            p.rayTestBatch(ray_from, ray_to, numThreads=1, physicsClientId=cid)
        return rate(n_steps, time.perf_counter() - start)

    def close(self):
        self.world.close()


def env_vs_ceiling(rounds: int = 5, n_steps: int = 1000, map_name: str = "map1", seed: int = 0) -> dict:
    """{"env": [...], "ceiling": [...], "ratio": [...]}: per round, the env's and the engine's
    steps per second [1/s] and their ratio, the two in turns after one warm-up round."""
    env, ceiling = _EnvSide(map_name, seed), _CeilingSide(map_name)
    try:
        env(n_steps // 5), ceiling(n_steps // 5)  # warm-up
        out = {"env": [], "ceiling": [], "ratio": []}
        for _ in range(rounds):
            a, b = env(n_steps), ceiling(n_steps)
            out["env"].append(a), out["ceiling"].append(b), out["ratio"].append(a / b)
        return out
    finally:
        env.close(), ceiling.close()


def map_build_s(map_name: str = "real/tb3_sandbox", repeats: int = 5) -> list[float]:
    """Seconds [s] to load a map and build its pybullet world (walls, robot), each repeat."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        world = World(load_map(map_name), EnvConfig())
        times.append(time.perf_counter() - start)
        world.close()
    return times


def largest_real_map() -> str:
    """Name of the built-in real map with the most cells."""
    real = [n for n in builtin_map_names() if n.startswith("real/")]
    return max(real, key=lambda n: load_map(n).occupied.size)
