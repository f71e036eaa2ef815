"""Policies on generated held-out maps: the maps a student might draw, which no one tuned for.

`run_on_generated(["frontier", "reflex"], TEST_MAP_SEEDS[:20], n_starts=5)` draws each map
with `world.generate.generate(seed)` (test seeds only: 2,000,000 and up, never trained or
tuned on), puts `n_starts` fixed starts on it (`starts.make_start_set`, seed STARTS_SEED) and
runs every baseline from every start, one process per core; `per_map` gives each map's mean
explored m² and collisions per policy, `paired_over_maps` the mean over maps of one policy's
lead over another with its interval, `markdown` the table.

    rows = run_on_generated(["frontier", "reflex"], TEST_MAP_SEEDS[:6], n_starts=3, sim="twin")
    paired_over_maps(rows, "frontier", "reflex")   # {"diff": ..., "ci_low": ..., "wins": ...}
"""

from __future__ import annotations

import multiprocessing as mp
from dataclasses import replace

import numpy as np

from explore_kit.config import EnvConfig, default_jobs
from explore_kit.evaluate.baselines import make_baseline
from explore_kit.evaluate.intervals import mean_ci
from explore_kit.evaluate.protocol import run_on_starts
from explore_kit.world.generate import check_seed, generate, seed_split
from explore_kit.world.starts import make_start_set

TEST_MAP_SEEDS = tuple(range(2_000_000, 2_000_020))
"""The first 20 seeds of world.generate's held-out test range."""

STARTS_SEED = 7
"""The seed of every generated map's fixed start set (make_start_set)."""


def generated_starts(seed: int, n_starts: int, config: EnvConfig | None = None):
    """(the generated map of `seed`, its `n_starts` fixed start poses (n, 3))."""
    config = config if config is not None else EnvConfig()
    occ = generate(seed)
    return occ, make_start_set(occ, n_starts, STARTS_SEED, config.start_clearance_m)


def _task(task) -> list[dict]:
    policy, seed, n_starts, config = task
    occ, starts = generated_starts(seed, n_starts, config)
    results = run_on_starts(make_baseline(policy, config), occ, starts, config)
    return [{"map_seed": seed, "policy": policy, "start": r.row["start"],
             "explored_m2": r.row["explored_m2"], "collided": r.row["collided"],
             "steps": r.row["steps"], "free_m2": r.row["free_m2"]} for r in results]


def run_on_generated(policies, map_seeds=TEST_MAP_SEEDS, n_starts: int = 5, sim: str | None = None,
                     jobs: int | None = None, config: EnvConfig | None = None) -> list[dict]:
    """One row per (map seed, policy, start): explored_m2 [m²], collided, steps, free_m2 [m²].

    policies: baseline names (evaluate.baselines); map_seeds: held-out seeds of
    world.generate (ValueError for a training or validation seed: those maps are for
    learning); sim: the world (default config.sim); jobs: processes (default one per core)."""
    config = config if config is not None else EnvConfig()
    config = replace(config, sim=sim) if sim is not None else config
    for seed in map_seeds:
        split = seed_split(check_seed(seed))
        if split != "test":
            kind = "training" if split == "train" else "validation"
            raise ValueError(f"Map seed {seed} is a {kind} seed: generated maps for testing come "
                             f"from the test range (2,000,000 and up).")
    tasks = [(policy, seed, n_starts, config) for seed in map_seeds for policy in policies]
    jobs = min(jobs or default_jobs(), len(tasks))
    if jobs <= 1:
        parts = [_task(task) for task in tasks]
    else:
        with mp.get_context("spawn").Pool(jobs) as pool:
            parts = pool.map(_task, tasks, chunksize=1)
    return [row for part in parts for row in part]


def per_map(rows: list[dict]) -> dict[tuple[int, str], dict]:
    """{(map seed, policy): {"explored_m2": mean [m²], "collisions": count, "starts": n}}."""
    out = {}
    for row in rows:
        out.setdefault((row["map_seed"], row["policy"]), []).append(row)
    return {key: {"explored_m2": float(np.mean([r["explored_m2"] for r in group])),
                  "collisions": int(sum(bool(r["collided"]) for r in group)), "starts": len(group)}
            for key, group in out.items()}


def paired_over_maps(rows: list[dict], policy: str, other: str, seed: int = 0) -> dict:
    """`policy` minus `other`, per map (the mean over its starts), then the mean over maps with
    its 95 % bootstrap interval over maps [m²]; "wins": the maps where `policy` leads, of
    "maps"."""
    table = per_map(rows)
    seeds = sorted({s for s, p in table if p == policy} & {s for s, p in table if p == other})
    diffs = np.array([table[(s, policy)]["explored_m2"] - table[(s, other)]["explored_m2"] for s in seeds])
    _, low, high = mean_ci(diffs, seed=seed)
    return {"diff": float(diffs.mean()), "ci_low": float(low), "ci_high": float(high),
            "wins": int((diffs > 0).sum()), "maps": len(seeds), "per_map": diffs.tolist()}


def markdown(rows: list[dict]) -> str:
    """Per map, each policy's mean explored m² over its starts and its collisions."""
    table = per_map(rows)
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    seeds = sorted({s for s, _ in table})
    lines = ["| map seed | free m² | starts | " + " | ".join(policies) + " |",
             "|---|---|---|" + "---|" * len(policies)]
    for s in seeds:
        free = next(r["free_m2"] for r in rows if r["map_seed"] == s)
        cells = [f"{table[(s, p)]['explored_m2']:.1f} ({table[(s, p)]['collisions']} coll.)"
                 for p in policies]
        lines.append(f"| {s} | {free:.1f} | {table[(s, policies[0])]['starts']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
