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
- `population_steps_per_s_per_core`: K = 6 curiosity runs trained as one population in pybullet
  (`population_speed.measure_population_speed`).
- `twin_population_steps_per_s_per_core`: K = 10 curiosity runs (a `reproduce` population: 20
  runs on 2 cores) trained as one population in the twin, updates included, and
  `twin_population_split`: the share of its time in the world, acting, the intrinsic reward,
  storing, the updates and the episode ends (`population_speed.PARTS`).
- `{population,twin_population}_updates_ceiling_steps_per_s_per_core`: that rate over the
  updates' share, the most the paper's protocol (one update per env step) allows were the
  world and everything else free; `*_update_gflop_per_s`: the matrix products' arithmetic
  at that rate (`population_speed.update_flop_per_step`), beside `sgemm_gflop_per_s_per_core`,
  this thread's float32 matrix-product rate measured in the same run.
- `lidar_grid_vs_pybullet`: the grid lidar's scans against pybullet's ray casts on Map-2
  (`lidar_grid.measure_grid_vs_pybullet`).
- `twin_steps_per_s_per_core`, `twin_vs_pybullet`: the numba twin's env steps per second, K = 64
  robots of one TwinWorld on Map-1 (200 beams cast, explored cells marked, collided robots put
  back), in this one thread, and that rate over the pybullet ExploreEnv's on the same map
  (`twin.measure_twin_speed`, the two in turns; it keeps the best round of each, so these two
  keys have no spread, and the pybullet keys above stay as they are).
- `checkpoint_overhead_pct`: the share of a paper-preset training run with a run folder spent
  in `RunFolder.save_checkpoint` (one call per episode), timed inside the run; its spread is
  over blocks of episodes. Early episodes are short (epsilon near 1), so this share of the
  first episodes is an upper bound on a whole run's.

A measure whose module is missing reads null, with the reason in `notes` and printed. The
measures live by what they time: `bench_sim` (env, engine, map build), `bench_training` (ours
against SB3, fast against torch, checkpoints), `bench_evaluation` (Rerun's overhead, the frontier
explorer); this module runs them all and reports.
"""

from __future__ import annotations

import importlib
import json
import time
from pathlib import Path

import numpy as np

from explore_kit.experiments.bench_evaluation import frontier_rounds, rerun_overhead_rounds
from explore_kit.experiments.bench_sim import env_vs_ceiling, largest_real_map, map_build_s
from explore_kit.experiments.bench_training import checkpoint_overhead, training_rounds
from explore_kit.learn.runtime import set_torch_for_small_nets
from explore_kit.store.manifest import git_commit, package_versions


def _median_spread(values) -> tuple[float, list[float]]:
    """The median of per-round values and their [min, max]."""
    values = np.asarray(values, dtype=float)
    return float(np.median(values)), [float(values.min()), float(values.max())]


def _put(results: dict, key: str, values) -> None:
    """results[key] = median of the rounds' values, results[key + '_spread'] = [min, max]."""
    results[key], results[f"{key}_spread"] = _median_spread(values)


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


def _population(results: dict, notes: dict, name: str, quick: bool, k: int, sim: str) -> None:
    """`{name}_steps_per_s_per_core` (with its spread), `{name}_vs_single_run` and
    `{name}_split` from `population_speed.measure_population_speed` (K = k curiosity runs in
    world `sim`); all null, with the reason in notes, if it cannot run."""
    measured, why = _external("learn.fast.population_speed", "measure_population_speed", k=k,
                              reward="curiosity", seconds=1.0 if quick else 2.5,
                              rounds=2 if quick else 4, sim=sim)
    key = f"{name}_steps_per_s_per_core"
    ceiling, gflop = f"{name}_updates_ceiling_steps_per_s_per_core", f"{name}_update_gflop_per_s"
    for field in (key, f"{key}_spread", f"{name}_vs_single_run", f"{name}_vs_single_run_spread",
                  ceiling, gflop):
        results[field] = None
    if measured is not None:
        results[key] = measured["population_steps_per_s_per_core"]
        results[f"{key}_spread"] = _median_spread(measured["population_rounds"])[1]
        results[f"{name}_vs_single_run"] = measured["ratio_median"]
        results[f"{name}_vs_single_run_spread"] = _spread_list(measured["ratio_spread"])
        results[f"{name}_split"] = measured["split"]
        results[ceiling] = measured["updates_ceiling_steps_per_s_per_core"]
        results[gflop] = measured["update_gflop_per_s"]
        results["sgemm_gflop_per_s_per_core"] = measured["sgemm_gflop_per_s"]
        results[name] = measured
    if why:
        notes[key] = why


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

    _population(results, notes, "population", quick, k=6, sim="pybullet")
    section("twin_population")
    _population(results, notes, "twin_population", quick, k=10, sim="twin")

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

    section("twin")
    twin, why = _external("world.twin", "measure_twin_speed", map_name="map1", n_robots=64,
                          twin_steps=100 if quick else 300, pybullet_steps=200 if quick else 600,
                          rounds=rounds)
    for key in ("twin_steps_per_s_per_core", "twin_vs_pybullet"):
        results[key] = None if twin is None else twin.get(key)
        if twin is not None and key not in twin:
            why = f"measure_twin_speed returned no {key}: {sorted(twin)}"
    if twin is not None:
        results["twin"] = twin
    if why:
        notes["twin_steps_per_s_per_core"] = notes["twin_vs_pybullet"] = why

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
    "twin_population_steps_per_s_per_core": (">=", 2000),
    "twin_steps_per_s_per_core": (">=", 50_000),
    "twin_vs_pybullet": (">=", 40),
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
        if key.endswith(("_spread", "_split")) or key in (
                "notes", "population", "twin_population", "lidar_grid", "twin", "bench_sections_s"):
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
    for name in ("population", "twin_population"):
        if results.get(f"{name}_split"):
            lines.append(f"{name} time: " + ", ".join(
                f"{part} {100 * share:.0f} %" for part, share in results[f"{name}_split"].items()))
    if "bench_sections_s" in results:
        lines.append("parts [wall s, CPU s]: " + ", ".join(
            f"{name} {wall:.0f}/{cpu:.0f}" for name, (wall, cpu) in results["bench_sections_s"].items()))
    for key, why in results.get("notes", {}).items():
        lines.append(f"note: {key} is null: {why}")
    return "\n".join(lines)


def main(json_path: str | None = None, quick: bool = False) -> dict:
    """Run the benchmark with torch set as for training (one thread, denormals flushed), print
    the table, write JSON if asked."""
    set_torch_for_small_nets()
    start, cpu = time.perf_counter(), time.process_time()
    results = run(quick=quick)
    results["bench_wall_s"] = time.perf_counter() - start
    results["bench_cpu_s"] = time.process_time() - cpu
    print(format_table(results))
    if json_path:
        commit, uncommitted = git_commit()
        results = {**results, "commit": commit, "uncommitted_changes": uncommitted,
                   "versions": package_versions()}
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {path}")
    return results
