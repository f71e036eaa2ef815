"""`measure_twin_speed`: the twin's env steps per second against the pybullet env's."""

from __future__ import annotations

import os
import time

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.world.maps import load_map
from explore_kit.world.twin.world import TwinWorld


def measure_twin_speed(map_name: str = "map1", n_robots: int = 64, twin_steps: int = 300,
                       pybullet_steps: int = 600, rounds: int = 3, seed: int = 0) -> dict:
    """Env steps per second of the twin (K = n_robots robots, every beam cast and the
    explored cells marked; a robot that collides is put back at a random free pose, as an
    env would reset it) and of the pybullet ExploreEnv on the same map, random actions.

    The twin runs in this process's thread only (its kernel is not parallel: a core's
    rate whatever NUMBA_NUM_THREADS says). `rounds` alternating rounds of each, after one
    warm-up (compilation, caches); the best round of each is kept (a busy machine only
    slows a round down). Returns {"twin_steps_per_s_per_core", "pybullet_steps_per_s",
    "twin_vs_pybullet", "n_robots", "map", "twin_steps", "pybullet_steps", "rounds",
    "numba_threads"}.
    """
    from explore_kit.world.env import ExploreEnv

    config = EnvConfig(random_start=True)
    occ = load_map(map_name)
    rng = np.random.default_rng(seed)
    twin = TwinWorld(occ, config, n_robots)
    rows, cols = np.nonzero(occ.clear_cells(config.start_clearance_m))  # sample_free_pose's cells

    def free_poses(n):
        pick = rng.integers(len(rows), size=n)
        x, y = occ.cell_to_world(rows[pick], cols[pick])
        return np.stack([x, y, rng.uniform(-np.pi, np.pi, n)], axis=1)

    twin.reset(free_poses(n_robots))
    env = ExploreEnv(occ, config)
    env.reset(seed=seed)

    def twin_round(steps):
        actions = rng.integers(0, 3, size=(steps, n_robots))
        start = time.perf_counter()
        for a in actions:
            _, collided, _, _ = twin.step(a)
            if collided.any():
                hit = np.flatnonzero(collided)
                twin.reset(free_poses(len(hit)), robots=hit)
        return steps * n_robots / (time.perf_counter() - start)

    def pybullet_round(steps):
        actions = rng.integers(0, 3, size=steps)
        start = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(int(a))
            if terminated or truncated:
                env.reset()
        return steps / (time.perf_counter() - start)

    try:
        twin_round(20), pybullet_round(20)
        twin_rates, pybullet_rates = [], []
        for _ in range(rounds):
            twin_rates.append(twin_round(twin_steps))
            pybullet_rates.append(pybullet_round(pybullet_steps))
    finally:
        env.close()
    twin_rate, pybullet_rate = max(twin_rates), max(pybullet_rates)
    return {"twin_steps_per_s_per_core": twin_rate, "pybullet_steps_per_s": pybullet_rate,
            "twin_vs_pybullet": twin_rate / pybullet_rate, "n_robots": n_robots, "map": map_name,
            "twin_steps": twin_steps, "pybullet_steps": pybullet_steps, "rounds": rounds,
            "numba_threads": os.environ.get("NUMBA_NUM_THREADS", "")}
