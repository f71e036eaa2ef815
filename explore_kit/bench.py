"""The benchmark: speeds measured in one run, as ratios that a noisy machine cannot fake.

`explore-kit bench` prints a table and can write JSON. Every ratio compares two figures
measured in the same process one after the other, so a slow or busy machine moves both.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pybullet as p

from .config import EnvConfig
from .env import ExploreEnv
from .maps import load_map
from .sim import World


def _rate(n: int, seconds: float) -> float:
    return n / seconds if seconds > 0 else float("inf")


def env_steps_per_s(n_steps: int = 5000, map_name: str = "map1", seed: int = 0) -> float:
    """Env steps per second [1/s] with uniformly random actions, resets included."""
    env = ExploreEnv(map_name)
    rng = np.random.default_rng(seed)
    actions = rng.integers(3, size=n_steps)
    env.reset(seed=seed)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(int(action))
        if terminated or truncated:
            env.reset()
    seconds = time.perf_counter() - start
    env.close()
    return _rate(n_steps, seconds)


def engine_ceiling_steps_per_s(n_steps: int = 5000, map_name: str = "map1") -> float:
    """The bare pybullet calls of one env step per second [1/s]: one stepSimulation
    (all substeps) and one 200-beam rayTestBatch, in the same world, nothing else."""
    world = World(load_map(map_name), EnvConfig())
    world.reset_robot(*world.map.start)
    world.step(0)  # set the wheel motors once; the loop below only steps and casts
    world.scan()   # fills the ray arrays at the robot's pose
    cid, ray_from, ray_to = world.client, world._ray_from, world._ray_to
    start = time.perf_counter()
    for _ in range(n_steps):
        p.stepSimulation(physicsClientId=cid)
        p.rayTestBatch(ray_from, ray_to, numThreads=1, physicsClientId=cid)
    seconds = time.perf_counter() - start
    world.close()
    return _rate(n_steps, seconds)


def map_build_s(map_name: str = "real/tb3_sandbox") -> float:
    """Seconds [s] to load a map and build its pybullet world (walls, robot)."""
    start = time.perf_counter()
    world = World(load_map(map_name), EnvConfig())
    seconds = time.perf_counter() - start
    world.close()
    return seconds


def largest_real_map() -> str:
    """Name of the built-in real map with the most cells."""
    from .maps import builtin_map_names

    real = [n for n in builtin_map_names() if n.startswith("real/")]
    return max(real, key=lambda n: load_map(n).occupied.size)


def train_steps_per_s(reward: str, episodes: int = 20, seed: int = 0) -> float:
    """Training env steps per second [1/s], one gradient step of each network per env step
    (the paper preset, single-threaded torch; the first `batch_size` steps have no update)."""
    from dataclasses import replace

    from .config import paper
    from .train import train

    config = replace(paper(), episodes=episodes)
    start = time.perf_counter()
    rows = train(config, reward=reward, seed=seed, progress=False)
    return _rate(sum(r["steps"] for r in rows), time.perf_counter() - start)


def sb3_dqn_steps_per_s(n_steps: int = 4000, seed: int = 0) -> float | None:
    """Stable-Baselines3's DQN on the same env and sizes [env steps/s]; None without SB3.

    Same network (64-64), batch 64, buffer 20,000, learning rate 0.002, one gradient step
    per env step (train_freq=1, gradient_steps=1), learning from step 64 as ours does.
    """
    try:
        from stable_baselines3 import DQN
    except ImportError:
        return None
    env = ExploreEnv("map1", EnvConfig(random_start=True))
    model = DQN("MlpPolicy", env, learning_rate=0.002, buffer_size=20_000, batch_size=64,
                gamma=0.99, train_freq=1, gradient_steps=1, learning_starts=64,
                target_update_interval=2000, policy_kwargs={"net_arch": [64, 64]}, seed=seed,
                device="cpu", verbose=0)
    start = time.perf_counter()
    model.learn(total_timesteps=n_steps)
    seconds = time.perf_counter() - start
    env.close()
    return _rate(n_steps, seconds)


def frontier_steps_per_s(n_starts: int = 5, map_name: str = "map2") -> float:
    """Env steps per second [1/s] of the frontier explorer (`baselines.FrontierPolicy`), its
    mapping, planning and safety checks included, over the first `n_starts` poses of the
    map's fixed test start set (one episode of at most 400 steps each)."""
    from .baselines import FrontierPolicy
    from .evaluation import load_start_set, run_on_starts

    starts = load_start_set(map_name)[:n_starts]
    start = time.perf_counter()
    results = run_on_starts(FrontierPolicy(), map_name, starts)
    seconds = time.perf_counter() - start
    return _rate(sum(r.row["steps"] for r in results), seconds)


def rerun_overhead_pct(episodes: int = 10, repeats: int = 5, seed: int = 0) -> float:
    """Extra time [%] of a Map-2 evaluation with every step logged to a .rrd file, against
    the same evaluation (same seed, so the same steps) with no logging.

    The two are run in turns, `repeats` pairs; the median of the pairs' ratios is reported,
    so a burst of load on a shared machine moves one pair, not the result.
    """
    import tempfile

    import torch

    from .agent import QNetwork
    from .recording import Recorder
    from .reference import policy_path
    from .train import evaluate

    try:
        policy = policy_path("curiosity")
    except FileNotFoundError:  # no reference run yet: a fixed random network
        policy = QNetwork(generator=torch.Generator().manual_seed(seed))
    ratios = []
    with tempfile.TemporaryDirectory() as folder:
        # Warm-up, not counted: Rerun's first recording starts its writer threads.
        with Recorder(Path(folder) / "warmup.rrd") as recorder:
            evaluate(policy, map="map2", episodes=1, seed=seed, recorder=recorder)
        for _ in range(repeats):
            start = time.perf_counter()
            evaluate(policy, map="map2", episodes=episodes, seed=seed)
            plain = time.perf_counter() - start
            start = time.perf_counter()
            with Recorder(Path(folder) / "bench.rrd") as recorder:
                evaluate(policy, map="map2", episodes=episodes, seed=seed, recorder=recorder)
            ratios.append((time.perf_counter() - start) / plain)
    return 100.0 * (float(np.median(ratios)) - 1.0)


def run(quick: bool = False) -> dict:
    """Measure everything; `quick` uses fewer steps (for tests of the command itself)."""
    n = 500 if quick else 5000
    results = {}
    results["env_steps_per_s"] = env_steps_per_s(n)
    results["engine_ceiling_steps_per_s"] = engine_ceiling_steps_per_s(n)
    results["env_vs_ceiling"] = results["env_steps_per_s"] / results["engine_ceiling_steps_per_s"]
    big = largest_real_map()
    results["map_build_s"] = map_build_s(big)
    results["map_build_map"] = big
    results["train_steps_per_s_extrinsic"] = train_steps_per_s("extrinsic", 3 if quick else 20)
    results["train_steps_per_s_curiosity"] = train_steps_per_s("curiosity", 3 if quick else 20)
    sb3 = sb3_dqn_steps_per_s(500 if quick else 4000)
    if sb3 is not None:
        results["sb3_dqn_steps_per_s"] = sb3
        results["ours_vs_sb3"] = results["train_steps_per_s_curiosity"] / sb3
    results["rerun_overhead_pct"] = rerun_overhead_pct(2 if quick else 10, 1 if quick else 5)
    results["frontier_steps_per_s"] = frontier_steps_per_s(1 if quick else 5)
    return results


TARGETS = {
    "env_steps_per_s": (">=", 1200),
    "env_vs_ceiling": (">=", 0.7),
    "map_build_s": ("<", 2.0),
    "train_steps_per_s_curiosity": (">=", 600),
    "ours_vs_sb3": (">=", 1.5),
    "rerun_overhead_pct": ("<=", 10),
    "frontier_steps_per_s": (">=", 200),
}


def format_table(results: dict) -> str:
    """The results as an aligned text table with each target and whether it is met."""
    lines = [f"{'measure':34s} {'value':>12s}  target"]
    for key, value in results.items():
        if isinstance(value, float):
            shown = f"{value:12.3f}" if abs(value) < 100 else f"{value:12.0f}"
        else:
            shown = f"{value!s:>12s}"
        target = ""
        if key in TARGETS:
            op, bound = TARGETS[key]
            ok = {">=": value >= bound, "<": value < bound, "<=": value <= bound}[op]
            target = f"{op} {bound}  {'ok' if ok else 'MISSED'}"
        lines.append(f"{key:34s} {shown}  {target}")
    return "\n".join(lines)


def main(json_path: str | None = None, quick: bool = False) -> dict:
    """Run the benchmark with torch set as for training (one thread, denormals flushed), print
    the table, write JSON if asked."""
    from .runtime import set_torch_for_small_nets

    set_torch_for_small_nets()
    results = run(quick=quick)
    print(format_table(results))
    if json_path:
        from .reproduce import git_commit, package_versions

        commit, uncommitted = git_commit()
        results = {**results, "commit": commit, "uncommitted_changes": uncommitted,
                   "versions": package_versions()}
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {path}")
    return results
