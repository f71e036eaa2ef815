"""Bench measures of testing: what recording every step to Rerun costs an evaluation, and the
frontier explorer's speed (see `explore_kit.experiments.bench`)."""

from __future__ import annotations

import tempfile
import time
from dataclasses import replace
from pathlib import Path

import torch

from explore_kit.config import EnvConfig
from explore_kit.evaluate.baselines import FrontierPolicy
from explore_kit.evaluate.protocol import run_on_starts
from explore_kit.experiments.bench_sim import rate
from explore_kit.learn.nets import QNetwork
from explore_kit.learn.train import evaluate
from explore_kit.show.recording import Recorder
from explore_kit.store.reference import policy_path
from explore_kit.world.starts import load_start_set


def rerun_overhead_rounds(rounds: int = 5, episodes: int = 4, seed: int = 0) -> list[float]:
    """Per round, the extra time [%] of a Map-2 evaluation with every step logged to a .rrd
    file against the same evaluation (same seed, so the same steps) unlogged, in turns."""
    try:
        policy = policy_path("curiosity")
    except FileNotFoundError:  # no reference run yet: a fixed random network
        policy = QNetwork(generator=torch.Generator().manual_seed(seed))
    pct = []
    with tempfile.TemporaryDirectory() as folder:
        # Warm-up, not counted: Rerun's first recording starts its writer threads.
        with Recorder(Path(folder) / "warmup.rrd") as recorder:
            evaluate(policy, map="map2", episodes=1, seed=seed, recorder=recorder)
        evaluate(policy, map="map2", episodes=1, seed=seed)
        for _ in range(rounds):
            start = time.perf_counter()
            evaluate(policy, map="map2", episodes=episodes, seed=seed)
            plain = time.perf_counter() - start
            start = time.perf_counter()
            with Recorder(Path(folder) / "bench.rrd") as recorder:
                evaluate(policy, map="map2", episodes=episodes, seed=seed, recorder=recorder)
            pct.append(100.0 * ((time.perf_counter() - start) / plain - 1.0))
    return pct


def frontier_rounds(n_starts: int = 3, map_name: str = "map2") -> list[float]:
    """Env steps per second [1/s] of the frontier explorer (`baselines.FrontierPolicy`), its
    mapping, planning and safety checks included, one round per pose of the map's fixed test
    start set (one episode of at most 400 steps each), after a short warm-up episode."""
    starts = load_start_set(map_name)[:n_starts]
    run_on_starts(FrontierPolicy(), map_name, starts[:1], replace(EnvConfig(), max_steps=20))
    rates = []
    for pose in starts:
        start = time.perf_counter()
        results = run_on_starts(FrontierPolicy(), map_name, pose[None])
        rates.append(rate(sum(r.row["steps"] for r in results), time.perf_counter() - start))
    return rates
