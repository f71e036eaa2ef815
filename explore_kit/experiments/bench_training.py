"""Bench measures of training: our loop against Stable-Baselines3's DQN (and the fast backend
against the autograd one), and the share of a run spent writing checkpoints (see
`explore_kit.experiments.bench`)."""

from __future__ import annotations

import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from explore_kit.config import EnvConfig, paper
from explore_kit.experiments.bench_sim import rate
from explore_kit.learn.train import Run, epsilon_at, run_episode, train
from explore_kit.store.run_folder import RunFolder
from explore_kit.world.env import ExploreEnv


class _OursSide:
    """One paper-preset training run (no run folder), continued `n_steps` at a time: the loop of
    `train._train_episodes` (epsilon-greedy act, one update of each network per step, target
    sync), whole episodes, so a round runs at least n_steps."""

    def __init__(self, reward: str, seed: int, backend: str = "fast"):
        self.config = paper()
        self.config = replace(self.config, agent=replace(self.config.agent, backend=backend))
        self.run = Run(self.config, "map1", reward, seed)
        self.episode, self.seed = 0, seed

    def __call__(self, n_steps: int) -> float:
        run, config = self.run, self.config
        steps, start = 0, time.perf_counter()
        while steps < n_steps:
            epsilon = epsilon_at(self.episode, config.agent)
            row = run_episode(run.env, lambda obs: run.agent.act(obs, epsilon, run.rng),
                              learner=run.learner, episode=self.episode,
                              seed=self.seed if self.episode == 0 else None)
            if (self.episode + 1) % config.agent.target_sync_episodes == 0:
                run.agent.sync_target()
            self.episode += 1
            steps += row["steps"]
        return rate(steps, time.perf_counter() - start)

    def close(self):
        self.run.close()


class _SB3Side:
    """Stable-Baselines3's DQN on the same env and sizes, continued n_steps at a time: same
    network (64-64), batch 64, buffer 20,000, learning rate 0.002, one gradient step per env
    step (train_freq=1, gradient_steps=1), learning from step 64 as ours does."""

    def __init__(self, seed: int):
        from stable_baselines3 import DQN  # optional (the bench extra) and heavy

        self.env = ExploreEnv("map1", EnvConfig(random_start=True))
        self.model = DQN("MlpPolicy", self.env, learning_rate=0.002, buffer_size=20_000,
                         batch_size=64, gamma=0.99, train_freq=1, gradient_steps=1,
                         learning_starts=64, target_update_interval=2000,
                         policy_kwargs={"net_arch": [64, 64]}, seed=seed, device="cpu", verbose=0)
        self.first = True

    def __call__(self, n_steps: int) -> float:
        start = time.perf_counter()
        self.model.learn(total_timesteps=n_steps, reset_num_timesteps=self.first)
        self.first = False
        return rate(n_steps, time.perf_counter() - start)

    def close(self):
        self.env.close()


def training_rounds(rounds: int = 5, n_steps: int = 600, warmup_steps: int = 300,
                    seed: int = 0) -> dict:
    """{"curiosity", "curiosity_torch", "extrinsic", "sb3", "ours_vs_sb3", "fast_vs_torch"}:
    per round, training steps per second [1/s] of each side, in turns (curiosity, its autograd
    backend, SB3, extrinsic), after a warm-up of each past the first batch; "sb3" is absent
    (and so its ratio) without Stable-Baselines3."""
    sides = {"curiosity": _OursSide("curiosity", seed),
             "curiosity_torch": _OursSide("curiosity", seed, backend="torch"),
             "extrinsic": _OursSide("extrinsic", seed)}
    try:
        sides["sb3"] = _SB3Side(seed)
    except ImportError:
        pass
    order = [k for k in ("curiosity", "curiosity_torch", "sb3", "extrinsic") if k in sides]
    try:
        for name in order:
            sides[name](warmup_steps)
        out = {name: [] for name in order}
        for _ in range(rounds):
            for name in order:
                out[name].append(sides[name](n_steps))
        if "sb3" in out:
            out["ours_vs_sb3"] = [a / b for a, b in zip(out["curiosity"], out["sb3"])]
        out["fast_vs_torch"] = [a / b for a, b in zip(out["curiosity"], out["curiosity_torch"])]
        return out
    finally:
        for side in sides.values():
            side.close()


def checkpoint_overhead(episodes: int = 100, blocks: int = 5, reward: str = "curiosity",
                        seed: int = 0) -> dict:
    """The share [%] of a paper-preset training run (validation checks included) with a run
    folder that is spent in `RunFolder.save_checkpoint`, timed call by call inside the run.

    Trains the first `episodes` episodes (the preset's 1,000 cut short) into a temporary
    folder. Returns {"pct": over all episodes, "blocks_pct": per block of episodes//blocks
    episodes (each block's checkpoint time over its episodes' wall_s), "episodes",
    "mean_steps", "ms_per_call", "total_s"}.
    """
    calls = []
    original = RunFolder.save_checkpoint

    def timed(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return original(self, *args, **kwargs)
        finally:
            calls.append(time.perf_counter() - start)

    config = replace(paper(), episodes=episodes)
    RunFolder.save_checkpoint = timed
    try:
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            rows = train(config, reward=reward, seed=seed, out_dir=Path(folder) / "run", progress=False)
            total = time.perf_counter() - start
    finally:
        RunFolder.save_checkpoint = original
    size = max(1, episodes // blocks)
    blocks_pct = []
    for i in range(0, len(rows) - size + 1, size):
        # An episode's wall_s ends before its checkpoint: the block's time is both.
        ckpt = sum(calls[i:i + size])
        blocks_pct.append(100.0 * ckpt / (sum(r["wall_s"] for r in rows[i:i + size]) + ckpt))
    return {"pct": 100.0 * sum(calls) / total, "blocks_pct": blocks_pct, "episodes": len(rows),
            "mean_steps": float(np.mean([r["steps"] for r in rows])),
            "ms_per_call": 1000.0 * float(np.mean(calls)), "total_s": total}
