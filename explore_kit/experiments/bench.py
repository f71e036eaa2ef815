"""The benchmark: speeds measured in rounds, as ratios that noise on a shared machine cannot fake.

`explore-kit bench` prints a table and can write JSON. Every ratio is measured in rounds: after
a warm-up that is not counted, the two sides run in turns (A B A B ...), each round gives one
ratio of two figures taken seconds apart, and the key reports the median over the rounds,
with `<key>_spread`, the [min, max] of the rounds' values (as `population` and `lidar_grid`
report theirs). A burst of load moves one
round, not the median, and a wide spread says the machine was busy. Plain speeds are the
medians of the same rounds.

Keys (figures per second are env steps per second unless said otherwise):

- `env_steps_per_s`, `engine_ceiling_steps_per_s`, `env_vs_ceiling`: the env with random actions
  against the bare pybullet calls of a step, in turns.
- `map_build_s` (`map_build_map`): building the largest real map's world, median of builds.
- `train_steps_per_s_curiosity`, `train_steps_per_s_extrinsic`, `sb3_dqn_steps_per_s`,
  `ours_vs_sb3`: one training run per side continued round after round (ours: the paper
  preset's loop, `train.Run` and `train.run_episode`; SB3's DQN with the same sizes), in turns.
- `train_steps_per_s_curiosity_torch`, `fast_vs_torch`: the same curiosity run on the autograd
  backend (`AgentConfig.backend="torch"`), in the same turns, and the fast backend's speed over it.
- `rerun_overhead_pct`: a Map-2 evaluation with every step logged against the same one unlogged.
- `frontier_steps_per_s`: the frontier explorer, one round per start of Map-2's fixed set.
- `population_steps_per_s_per_core`: K = 6 curiosity runs trained as one population
  (`population.measure_population_speed`).
- `lidar_grid_vs_pybullet`: the grid lidar's scans against pybullet's ray casts on Map-2
  (`lidar_grid.measure_grid_vs_pybullet`).
- `checkpoint_overhead_pct`: the share of a paper-preset training run with a run folder spent
  in `RunFolder.save_checkpoint` (one call per episode), timed inside the run; its spread is
  over blocks of episodes. Early episodes are short (epsilon near 1), so this share of the
  first episodes is an upper bound on a whole run's.

A measure whose module is missing reads null, with the reason in `notes` and printed.
"""

from __future__ import annotations

import importlib
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pybullet as p

from explore_kit.config import EnvConfig
from explore_kit.world.env import ExploreEnv
from explore_kit.world.maps import load_map
from explore_kit.world.sim import World


def _rate(n: int, seconds: float) -> float:
    return n / seconds if seconds > 0 else float("inf")


def _median_spread(values) -> tuple[float, list[float]]:
    """The median of per-round values and their [min, max]."""
    values = np.asarray(values, dtype=float)
    return float(np.median(values)), [float(values.min()), float(values.max())]


def _put(results: dict, key: str, values) -> None:
    """results[key] = median of the rounds' values, results[key + '_spread'] = [min, max]."""
    results[key], results[f"{key}_spread"] = _median_spread(values)


# --- env against the engine -------------------------------------------------------------------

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
        return _rate(n_steps, time.perf_counter() - start)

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
        return _rate(n_steps, time.perf_counter() - start)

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
    from explore_kit.world.maps import builtin_map_names

    real = [n for n in builtin_map_names() if n.startswith("real/")]
    return max(real, key=lambda n: load_map(n).occupied.size)


# --- training: ours against SB3 ---------------------------------------------------------------

class _OursSide:
    """One paper-preset training run (no run folder), continued `n_steps` at a time: the loop of
    `train._train_episodes` (epsilon-greedy act, one update of each network per step, target
    sync), whole episodes, so a round runs at least n_steps."""

    def __init__(self, reward: str, seed: int, backend: str = "fast"):
        from dataclasses import replace

        from explore_kit.config import paper
        from explore_kit.learn.train import Run

        self.config = paper()
        self.config = replace(self.config, agent=replace(self.config.agent, backend=backend))
        self.run = Run(self.config, "map1", reward, seed)
        self.episode, self.seed = 0, seed

    def __call__(self, n_steps: int) -> float:
        from explore_kit.learn.train import epsilon_at, run_episode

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
        return _rate(steps, time.perf_counter() - start)

    def close(self):
        self.run.close()


class _SB3Side:
    """Stable-Baselines3's DQN on the same env and sizes, continued n_steps at a time: same
    network (64-64), batch 64, buffer 20,000, learning rate 0.002, one gradient step per env
    step (train_freq=1, gradient_steps=1), learning from step 64 as ours does."""

    def __init__(self, seed: int):
        from stable_baselines3 import DQN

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
        return _rate(n_steps, time.perf_counter() - start)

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


# --- evaluation, recording, frontier ----------------------------------------------------------

def rerun_overhead_rounds(rounds: int = 5, episodes: int = 4, seed: int = 0) -> list[float]:
    """Per round, the extra time [%] of a Map-2 evaluation with every step logged to a .rrd
    file against the same evaluation (same seed, so the same steps) unlogged, in turns."""
    import torch

    from explore_kit.learn.agent import QNetwork
    from explore_kit.show.recording import Recorder
    from explore_kit.store.reference import policy_path
    from explore_kit.learn.train import evaluate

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
    from dataclasses import replace

    from explore_kit.evaluate.baselines import FrontierPolicy
    from explore_kit.evaluate.protocol import load_start_set, run_on_starts

    starts = load_start_set(map_name)[:n_starts]
    run_on_starts(FrontierPolicy(), map_name, starts[:1], replace(EnvConfig(), max_steps=20))
    rates = []
    for pose in starts:
        start = time.perf_counter()
        results = run_on_starts(FrontierPolicy(), map_name, pose[None])
        rates.append(_rate(sum(r.row["steps"] for r in results), time.perf_counter() - start))
    return rates


# --- checkpoints ------------------------------------------------------------------------------

def checkpoint_overhead(episodes: int = 100, blocks: int = 5, reward: str = "curiosity",
                        seed: int = 0) -> dict:
    """The share [%] of a paper-preset training run (validation checks included) with a run
    folder that is spent in `RunFolder.save_checkpoint`, timed call by call inside the run.

    Trains the first `episodes` episodes (the preset's 1,000 cut short) into a temporary
    folder. Returns {"pct": over all episodes, "blocks_pct": per block of episodes//blocks
    episodes (each block's checkpoint time over its episodes' wall_s), "episodes",
    "mean_steps", "ms_per_call", "total_s"}.
    """
    from dataclasses import replace

    from explore_kit.config import paper
    from explore_kit.store.run_folder import RunFolder
    from explore_kit.learn.train import train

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


# --- measures of other modules ----------------------------------------------------------------

def _external(module: str, function: str, **kwargs) -> tuple[dict | None, str | None]:
    """(module.function(**kwargs), None), or (None, why not) if the module or function is
    missing or the call fails."""
    try:
        fn = getattr(importlib.import_module(f"explore_kit.{module}"), function)
    except (ImportError, AttributeError) as err:
        return None, f"explore_kit.{module}.{function} is not available ({err})"
    try:
        return fn(**kwargs), None
    except Exception as err:  # a bench reports, it does not stop on another module's failure
        return None, f"explore_kit.{module}.{function} failed ({type(err).__name__}: {err})"


def _spread_list(spread):
    """A (min, max) pair as the bench's [min, max] list (None stays None)."""
    return None if spread is None else [float(v) for v in spread]


# --- the whole benchmark ----------------------------------------------------------------------

class _Sections:
    """Wall and CPU seconds of each part of the bench, for `bench_sections_s`."""

    def __init__(self):
        self.times, self.name, self.start = {}, None, None

    def __call__(self, name: str) -> None:
        now = (time.perf_counter(), time.process_time())
        if self.name is not None:
            self.times[self.name] = [round(now[0] - self.start[0], 2), round(now[1] - self.start[1], 2)]
        self.name, self.start = name, now


def run(quick: bool = False) -> dict:
    """Measure everything; `quick` uses fewer rounds and steps (for tests of the command)."""
    rounds = 2 if quick else 5
    results, notes = {}, {}
    section = _Sections()
    section("env_vs_ceiling")

    ratio = env_vs_ceiling(rounds, 200 if quick else 1000)
    _put(results, "env_steps_per_s", ratio["env"])
    _put(results, "engine_ceiling_steps_per_s", ratio["ceiling"])
    _put(results, "env_vs_ceiling", ratio["ratio"])

    section("map_build")
    big = largest_real_map()
    _put(results, "map_build_s", map_build_s(big, rounds))
    results["map_build_map"] = big

    section("training")
    training = training_rounds(rounds, 150 if quick else 500, 100 if quick else 300)
    _put(results, "train_steps_per_s_extrinsic", training["extrinsic"])
    _put(results, "train_steps_per_s_curiosity", training["curiosity"])
    _put(results, "train_steps_per_s_curiosity_torch", training["curiosity_torch"])
    _put(results, "fast_vs_torch", training["fast_vs_torch"])
    if "sb3" in training:
        _put(results, "sb3_dqn_steps_per_s", training["sb3"])
        _put(results, "ours_vs_sb3", training["ours_vs_sb3"])
    else:
        notes["ours_vs_sb3"] = "stable-baselines3 is not installed (the bench extra)"
        results["sb3_dqn_steps_per_s"] = results["ours_vs_sb3"] = None

    section("rerun")
    _put(results, "rerun_overhead_pct", rerun_overhead_rounds(rounds, 1 if quick else 4))
    section("frontier")
    _put(results, "frontier_steps_per_s", frontier_rounds(1 if quick else 3))
    section("population")

    population, why = _external("learn.fast.population", "measure_population_speed", k=6,
                                reward="curiosity", seconds=1.0 if quick else 2.5,
                                rounds=2 if quick else 4)
    key = "population_steps_per_s_per_core"
    results[key] = results[f"{key}_spread"] = None
    results["population_vs_single_run"] = results["population_vs_single_run_spread"] = None
    if population is not None:
        if key not in population:
            why = f"measure_population_speed returned no {key}: {sorted(population)}"
        results[key] = population.get(key)
        if population.get("population_rounds"):
            results[f"{key}_spread"] = _median_spread(population["population_rounds"])[1]
        results["population_vs_single_run"] = population.get("ratio_median")
        results["population_vs_single_run_spread"] = _spread_list(population.get("ratio_spread"))
        results["population"] = population
    if why:
        notes[key] = why

    section("lidar_grid")
    grid, why = _external("world.lidar_grid", "measure_grid_vs_pybullet", map_name="map2",
                          rounds=rounds, scans_per_round=50 if quick else 300)
    key = "lidar_grid_vs_pybullet"
    if grid is not None:
        results[key] = grid.get("ratio_median")
        results[f"{key}_spread"] = _spread_list(grid.get("ratio_spread"))
        results["lidar_grid"] = grid
    else:
        results[key] = results[f"{key}_spread"] = None
    if why:
        notes[key] = why

    section("checkpoint")
    ckpt = checkpoint_overhead(episodes=10 if quick else 100, blocks=2 if quick else 5)
    results["checkpoint_overhead_pct"] = ckpt["pct"]
    results["checkpoint_overhead_pct_spread"] = _median_spread(ckpt["blocks_pct"])[1]
    results["checkpoint_overhead_blocks_pct"] = ckpt["blocks_pct"]
    results["checkpoint_overhead_episodes"] = ckpt["episodes"]
    results["checkpoint_overhead_mean_steps"] = ckpt["mean_steps"]
    results["checkpoint_ms_per_call"] = ckpt["ms_per_call"]
    results["rounds"] = rounds
    section(None)
    results["bench_sections_s"] = section.times  # [wall, CPU] seconds of each part
    if notes:
        results["notes"] = notes
    return results


TARGETS = {
    "env_steps_per_s": (">=", 1200),
    "env_vs_ceiling": (">=", 0.7),
    "map_build_s": ("<", 2.0),
    "train_steps_per_s_curiosity": (">=", 600),
    "ours_vs_sb3": (">=", 1.5),
    "rerun_overhead_pct": ("<=", 10),
    "frontier_steps_per_s": (">=", 200),
    "population_steps_per_s_per_core": (">=", 1500),
    "checkpoint_overhead_pct": ("<=", 5),
}


def _shown(value) -> str:
    if isinstance(value, float):
        return f"{value:.3f}" if abs(value) < 100 else f"{value:.0f}"
    if isinstance(value, list):
        return "[" + ", ".join(_shown(v) for v in value) + "]"
    return str(value)


def format_table(results: dict) -> str:
    """The results as an aligned text table: median, spread across rounds, target and whether
    it is met; then the notes (why a measure is null)."""
    lines = [f"{'measure':34s} {'median':>10s} {'spread [min, max]':>18s}  target"]
    for key, value in results.items():
        if key.endswith("_spread") or key in ("notes", "population", "lidar_grid", "bench_sections_s"):
            continue
        spread = results.get(f"{key}_spread")
        target = ""
        if key in TARGETS:
            op, bound = TARGETS[key]
            if value is None:
                target = f"{op} {bound}  not measured"
            else:
                ok = {">=": value >= bound, "<": value < bound, "<=": value <= bound}[op]
                target = f"{op} {bound}  {'ok' if ok else 'MISSED'}"
        lines.append(f"{key:34s} {_shown(value):>10s} {'' if spread is None else _shown(spread):>18s}  {target}")
    if "bench_sections_s" in results:
        lines.append("parts [wall s, CPU s]: " + ", ".join(
            f"{name} {wall:.0f}/{cpu:.0f}" for name, (wall, cpu) in results["bench_sections_s"].items()))
    for key, why in results.get("notes", {}).items():
        lines.append(f"note: {key} is null: {why}")
    return "\n".join(lines)


def main(json_path: str | None = None, quick: bool = False) -> dict:
    """Run the benchmark with torch set as for training (one thread, denormals flushed), print
    the table, write JSON if asked."""
    from explore_kit.learn.runtime import set_torch_for_small_nets

    set_torch_for_small_nets()
    start, cpu = time.perf_counter(), time.process_time()
    results = run(quick=quick)
    results["bench_wall_s"] = time.perf_counter() - start
    results["bench_cpu_s"] = time.process_time() - cpu
    print(format_table(results))
    if json_path:
        from explore_kit.store.manifest import git_commit, package_versions

        commit, uncommitted = git_commit()
        results = {**results, "commit": commit, "uncommitted_changes": uncommitted,
                   "versions": package_versions()}
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {path}")
    return results
