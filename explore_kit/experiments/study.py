"""`explore-kit study`: would a better curiosity have helped? Six arms, one protocol (issue 9).

Arms (`ARMS`), each trained on Map-1 with N seeds and the paper's Double DQN, every run for
the same budget of env steps (`study_config`: 20,000, TrainConfig.total_steps; an arm whose
episodes end early in collisions plays more of them, not fewer steps), epsilon decayed over the
first 6,000 of them (AgentConfig.epsilon_decay_steps):

    extrinsic             Eq. 8 alone
    curiosity             the paper: Eq. 8 + scale * the forward model's error (Eq. 9)
    curiosity-normalised  the same module, its reward centred and divided by a running std of
                          the intrinsic return (Burda et al. 2019; CuriosityConfig.normalize)
    rnd                   random network distillation (explore_kit.learn.rnd), normalised likewise
    icm                   Pathak et al.'s whole ICM (explore_kit.learn.icm), normalised likewise
    coverage              Eq. 8 + coverage_scale * the explored m² each step gains

The protocol:

1. **Sweep** (arms with a scale): every value of the arm's `sweep` trained with `SWEEP_SEEDS`
   (never the study's seeds) on Map-1. The score of a run is its greedy policy's mean explored
   area on Map-1's *validation* starts (validation.csv), averaged over the checks made after
   epsilon has decayed (with a step budget: checks made once the run had taken
   AgentConfig.epsilon_decay_steps env steps, read from log.csv's steps; without one, episode
   + 1 >= AgentConfig.epsilon_decay_episodes; if a run is too short for one, its last check).
   The arm keeps the value with the best mean score over sweep seeds
   (the first listed on a tie). Nothing is tuned on Map-2 or the real maps. The sweep's run
   folders stay in out/sweep/ and its scores in sweep.csv / sweep.json.
2. **Runs**: every arm, at its chosen value, for every seed: `train`, then `reproduce`'s
   per-run tests (`evaluate_run` of best.pt, the policy of the best validation check, from
   every fixed start of each test map, in the run's tests/ folder) in out/runs/ARM_seedS/;
   the baselines (reflex, frontier) on the same starts in out/baselines/.
3. **Report** through `compare.report` (the kit's evaluation): per map the mean explored area
   and the IQM over seeds with intervals, each arm against extrinsic and every baseline
   (difference paired by start, probability of improvement); out/compare.*, coverage_*.png and
   bars_*.png as `reproduce` writes them; then study.md / study.json, the study's table (IQM
   [95 % CI], P(arm > extrinsic), P(arm > reflex), P(arm > frontier) per map) and
   study_iqm.png. study.json's `env_steps` holds the env steps every run trained, summed
   from its log.csv, so a reader can check they are equal (`trained_env_steps`).

The sweep's runs, and then the study's, are dealt into `jobs` populations (one per core:
`reproduce.train_and_test`, `population.train_population`; every arm can share one, each run's
folder byte for byte what `train` alone writes). Populations and baselines go through
`executors.run_tasks`, so `--executor ray` spreads them over a cluster (`--jobs` as its CPUs).
`quick_config()` and `QUICK_*` make `--quick` a smoke test of every arm in a few hundred env steps.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from explore_kit.config import TrainConfig, check_choice, default_jobs, paper, quick
from explore_kit.evaluate.compare import PolicySpec, outcome
from explore_kit.evaluate.compare import markdown as compare_markdown
from explore_kit.evaluate.compare import report as compare_report
from explore_kit.evaluate.protocol import load_results
from explore_kit.experiments.executors import check_executor, run_tasks
from explore_kit.experiments.reproduce import (TEST_MAPS, check_inputs, deal, evaluate_baseline,
                                               train_and_test)
from explore_kit.show.compare_figures import write_report
from explore_kit.store.layout import baseline_results_file, results_file
from explore_kit.store.logs import format_row, read_log
from explore_kit.store.manifest import git_commit, invocation_command, package_versions
from explore_kit.store.lock import FolderLock
from explore_kit.store.run_folder import BEST_FILE, LOG_FILE, VALIDATION_FILE

# --- the arms ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Arm:
    """One arm: a reward, changes to CuriosityConfig, and the scale field and values swept."""

    name: str
    reward: str
    curiosity: dict = field(default_factory=dict)
    scale_field: str | None = None
    """"scale" (intrinsic) or "coverage_scale"; None: nothing to sweep."""
    sweep: tuple = ()

    def config(self, base: TrainConfig, value=None) -> TrainConfig:
        """`base` with this arm's curiosity options and, if given, its scale set to `value`."""
        changes = dict(self.curiosity)
        if value is not None:
            changes[self.scale_field] = float(value)
        return replace(base, curiosity=replace(base.curiosity, **changes)) if changes else base


NORMALISED = {"normalize": "centred"}
ARMS = {arm.name: arm for arm in (
    Arm("extrinsic", "extrinsic"),
    Arm("curiosity", "curiosity", {}, "scale", (10.0, 100.0, 1000.0)),
    Arm("curiosity-normalised", "curiosity", NORMALISED, "scale", (1.0, 10.0, 100.0)),
    Arm("rnd", "curiosity", {"module": "rnd", **NORMALISED}, "scale", (1.0, 10.0, 100.0)),
    Arm("icm", "curiosity", {"module": "icm", **NORMALISED}, "scale", (1.0, 10.0, 100.0)),
    Arm("coverage", "coverage", {}, "coverage_scale", (0.1, 1.0, 10.0)),
)}
"""The study's arms. Sweep values (docs/study.md): the paper's arm 10/100/1000, the values
that chose its scale (docs/results.md, "Curiosity scale"); the normalised arms pay O(1) per
step, so 1 to 100 against the -100 of a collision; coverage pays about 0.1 to 1 m² per step,
so 0.1 to 10."""
BASELINES = ("reflex", "frontier")
"""Baselines tested beside the arms: the probability of improvement is reported over each."""
DEFAULT_SEEDS = tuple(range(10))
SWEEP_SEEDS = (100, 101)
"""Seeds of the sweep: none of the study's, so the chosen scale is not fitted to its runs."""
SWEEP_DIR, RUNS_DIR = "sweep", "runs"
QUICK_SEEDS = (0, 1)
QUICK_SWEEP_SEEDS = (100,)
QUICK_SWEEP_VALUES = 2
"""--quick sweeps the first two values of each arm, one seed each."""


STUDY_STEPS, STUDY_DECAY_STEPS = 20_000, 6_000
"""Every study run's training budget [env steps] (TrainConfig.total_steps), and the env steps
over which its epsilon decays (AgentConfig.epsilon_decay_steps: the first 30 %)."""
STUDY_EPISODES = STUDY_STEPS
"""The most episodes a study run may play (TrainConfig.episodes): an upper bound only, as
large as the budget, so that no run, however early its episodes end, stops short of it."""
STUDY_VALIDATION_EVERY, STUDY_TEST_STARTS = 20, 20
QUICK_STEPS, QUICK_DECAY_STEPS = 240, 72
"""--quick's budget and epsilon decay [env steps]: a smoke test, at least four episodes (of at
most 60 steps)."""


def study_config() -> TrainConfig:
    """The study's preset: the paper's (`config.paper()`) but a budget of 20,000 env steps per
    run (TrainConfig.total_steps; about what 200 episodes gave, and the same for every arm, the
    last episode cut at the budget), epsilon decayed over the first 6,000 of them
    (AgentConfig.epsilon_decay_steps), a validation check every 20 episodes, and tests from the
    first 20 of each map's 50 fixed starts, so that 60 runs and a sweep fit a 2-core machine.
    `episodes` (20,000) is only an upper bound: every episode takes at least one step. In the
    reference run (epsilon over 300 episodes) the greedy policy's mean Map-1 validation area
    at episode 200 was 19.9 m² (extrinsic) and 18.3 m² (curiosity), against 18.8 and 22.6 at
    episode 1,000 (ten seeds, results/*_seed*/validation.csv), so the short study can
    understate a reward that learns slowly.
    `--preset paper` trains the paper's 1,000 episodes."""
    base = paper()
    return replace(base, episodes=STUDY_EPISODES, total_steps=STUDY_STEPS,
                   validation_every=STUDY_VALIDATION_EVERY, eval_episodes=STUDY_TEST_STARTS,
                   agent=replace(base.agent, epsilon_decay_steps=STUDY_DECAY_STEPS))


def quick_config() -> TrainConfig:
    """--quick: every arm for a budget of 240 env steps of episodes of at most 60 (a smoke
    test; its numbers mean nothing), epsilon decayed over the first 72."""
    base = quick()
    return replace(base, episodes=QUICK_STEPS, total_steps=QUICK_STEPS, eval_episodes=2,
                   validation_every=2, validation_starts=2, env=replace(base.env, max_steps=60),
                   agent=replace(base.agent, epsilon_decay_steps=QUICK_DECAY_STEPS))


def check_arms(names) -> list[str]:
    """The arm names, each known (ValueError in one sentence otherwise), 'extrinsic' included."""
    names = [check_choice(name, tuple(ARMS), "study arm") for name in names]
    if "extrinsic" not in names:
        raise ValueError("The study compares every arm with 'extrinsic': keep it in --arms.")
    return names


# --- paths ------------------------------------------------------------------------------------


def sweep_dir(out, arm: str, value, seed: int) -> Path:
    return Path(out) / SWEEP_DIR / arm / f"{ARMS[arm].scale_field}{value:g}_seed{seed}"


def run_dir(out, arm: str, seed: int) -> Path:
    return Path(out) / RUNS_DIR / f"{arm}_seed{seed}"


# --- tasks (module level, picklable: the local pool and Ray import them by name) ----------------


def _run_task(task):
    """("population", args): `reproduce.train_and_test(*args)`, training runs as one
    population then testing them; ("baseline", args): `reproduce.evaluate_baseline(*args)`."""
    kind, args = task
    return train_and_test(*args) if kind == "population" else str(evaluate_baseline(*args))


def population_tasks(runs, config: TrainConfig, jobs: int, overwrite: bool, maps, commit,
                     progress: bool) -> list[tuple]:
    """The study's runs, (reward, seed, folder, config) ordered by arm, dealt into `jobs`
    population tasks; with maps, each run's best.pt is tested after training (the study
    compares best.pt), without, nothing is (the sweep)."""
    command = "the same explore-kit study call"
    return [("population", (config, group, i if progress else False, overwrite, True, tuple(maps),
                            commit, command, ("validation",)))
            for i, group in enumerate(deal(list(runs), jobs))]


def trained_env_steps(folder) -> int:
    """The env steps a run trained [env steps]: the steps of its log.csv, summed."""
    return int(sum(r["steps"] for r in read_log(Path(folder) / LOG_FILE)))


def check_env_steps(folder) -> dict[int, int]:
    """{episode: the env steps the run had taken when the check after it was made} of every
    episode in the run's log.csv: the steps of that episode and all before it, summed."""
    rows = read_log(Path(folder) / LOG_FILE)
    steps = np.cumsum([int(r["steps"]) for r in rows]).tolist()
    return dict(zip((int(r["episode"]) for r in rows), steps))


def validation_score(folder, config: TrainConfig) -> tuple[float, int]:
    """(mean explored m² of the checks after epsilon decayed, how many) of a sweep run; its
    last check alone if none came after the decay. With AgentConfig.epsilon_decay_steps, a
    check is late once the run had taken that many env steps when it was made (`check_env_steps`,
    from log.csv); otherwise once episode + 1 >= epsilon_decay_episodes."""
    rows = read_log(Path(folder) / VALIDATION_FILE)
    if not rows:
        raise ValueError(f"Sweep run '{folder}' has no validation check: train it for at least "
                         f"validation_every = {config.validation_every} episodes.")
    decay_steps = config.agent.epsilon_decay_steps
    if decay_steps is None:
        late = [r for r in rows if r["episode"] + 1 >= config.agent.epsilon_decay_episodes]
    else:
        at = check_env_steps(folder)
        late = [r for r in rows if at[int(r["episode"])] >= decay_steps]
    late = late or rows[-1:]
    return float(np.mean([r["explored_m2_mean"] for r in late])), len(late)


# --- the study --------------------------------------------------------------------------------


def study(out_dir="runs/study", arms=tuple(ARMS), seeds=DEFAULT_SEEDS, config: TrainConfig | None = None,
          sweep_seeds=SWEEP_SEEDS, sweep_values: int | None = None, maps=None, baselines=BASELINES,
          jobs: int | None = None, overwrite: bool = False, executor: str = "local",
          address: str | None = None, progress: bool = False) -> dict:
    """Sweep, train, test and report every arm (module docstring); returns study.json's content.

    config: the preset (default study_config()); sweep_values: how many of each arm's values to sweep
    (None: all); maps: test maps (default reproduce.TEST_MAPS); jobs: populations (default one
    per core); progress: one bar per population. Finished runs are kept, so a cut study goes on
    where it stopped when called again (overwrite=True starts every run anew).
    """
    check_executor(executor, address)
    arms = check_arms(arms)
    config = config if config is not None else study_config()
    maps = tuple(maps if maps is not None else TEST_MAPS)
    jobs = jobs or default_jobs()
    if len(seeds) < 2:
        raise ValueError("The study needs at least 2 seeds per arm for intervals over seeds.")
    check_study_inputs(arms, config, sweep_values, maps, baselines)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lock = FolderLock(out)
    lock.acquire("explore-kit study")
    try:
        start = time.perf_counter()
        commit = git_commit()
        chosen, sweep_rows = _sweep(out, arms, config, sweep_seeds, sweep_values, jobs, overwrite,
                                    executor, address, progress)
        sweep_s = time.perf_counter() - start
        runs = [(ARMS[arm].reward, seed, run_dir(out, arm, seed), ARMS[arm].config(config, chosen.get(arm)))
                for arm in arms for seed in seeds]
        tasks = population_tasks(runs, config, jobs, overwrite, maps, commit, progress)
        tasks += [("baseline", (out, name, map_name, config)) for name in baselines for map_name in maps]
        run_tasks(tasks, _run_task, executor=executor, address=address, jobs=jobs)
        runs_s = time.perf_counter() - start - sweep_s
        result = report(out, arms, seeds, config, maps, baselines)
        result.update(chosen_scales=chosen, sweep=sweep_rows, seeds=list(seeds),
                      env_steps={f"{arm}_seed{seed}": trained_env_steps(run_dir(out, arm, seed))
                                 for arm in arms for seed in seeds},
                      sweep_seeds=list(sweep_seeds), config=config.to_dict(),
                      arms={a: {"reward": ARMS[a].reward, "curiosity": ARMS[a].curiosity,
                                "scale_field": ARMS[a].scale_field} for a in arms},
                      command=invocation_command(), commit=commit[0],
                      uncommitted_changes=commit[1], versions=package_versions(),
                      wall_s={"sweep": sweep_s, "runs": runs_s,
                              "total": time.perf_counter() - start})
        (out / "study.json").write_text(json.dumps(result, indent=2) + "\n")
        (out / "study.md").write_text(markdown(result) + "\n")
        return result
    finally:
        lock.release()


def check_study_inputs(arms, config: TrainConfig, sweep_values, maps, baselines) -> None:
    """Every run's options (each arm's config and each swept value), the maps and baselines
    (`reproduce.check_inputs`), and that a sweep run validates at least once, all before the
    first episode: one sentence for the first that is wrong."""
    runs = [(ARMS[arm].reward, ARMS[arm].config(config, value)) for arm in arms
            for value in (None, *ARMS[arm].sweep[:sweep_values])]
    check_inputs(runs, maps, baselines, config.env)
    swept = [arm for arm in arms if ARMS[arm].scale_field and ARMS[arm].sweep[:sweep_values]]
    if swept and config.episodes < config.validation_every:
        raise ValueError(f"The sweep picks each arm's scale by its validation checks, one every "
                         f"validation_every = {config.validation_every} episodes: give at least "
                         f"{config.validation_every} episodes, got {config.episodes}.")
    # With a step budget a run plays at least ceil(total_steps / max_steps) episodes.
    fewest = None if config.total_steps is None else -(-config.total_steps // config.env.max_steps)
    if swept and fewest is not None and fewest < config.validation_every:
        raise ValueError(f"The sweep picks each arm's scale by its validation checks, one every "
                         f"validation_every = {config.validation_every} episodes, and a budget of "
                         f"{config.total_steps} env steps may end after {fewest} episodes of "
                         f"{config.env.max_steps} steps: give a budget of at least "
                         f"{config.validation_every * config.env.max_steps} env steps.")


def _sweep(out, arms, config, sweep_seeds, sweep_values, jobs, overwrite, executor, address,
           progress=False):
    """Train every sweep run, score each on Map-1's validation starts; ({arm: value}, rows)."""
    plan = [(arm, value, seed) for arm in arms if ARMS[arm].scale_field
            for value in ARMS[arm].sweep[:sweep_values] for seed in sweep_seeds]
    runs = [(ARMS[arm].reward, seed, sweep_dir(out, arm, value, seed), ARMS[arm].config(config, value))
            for arm, value, seed in plan]
    tasks = population_tasks(runs, config, jobs, overwrite, (), git_commit(), progress)
    run_tasks(tasks, _run_task, executor=executor, address=address, jobs=jobs)
    rows = []
    for arm, value, seed in plan:
        folder = sweep_dir(out, arm, value, seed)
        score, checks = validation_score(folder, config)
        rows.append({"arm": arm, "field": ARMS[arm].scale_field, "value": value, "seed": seed,
                     "validation_explored_m2": score, "checks": checks,
                     "env_steps": trained_env_steps(folder)})
    chosen = {}
    for arm in dict.fromkeys(r["arm"] for r in rows):
        values = list(dict.fromkeys(r["value"] for r in rows if r["arm"] == arm))
        means = [np.mean([r["validation_explored_m2"] for r in rows
                          if r["arm"] == arm and r["value"] == v]) for v in values]
        chosen[arm] = values[int(np.argmax(means))]
    if rows:
        columns = list(rows[0])
        (out / "sweep.csv").write_text("\n".join([",".join(columns)] + [
            format_row(r, columns) for r in rows]) + "\n")
    (out / "sweep.json").write_text(json.dumps({"chosen": chosen, "rows": rows}, indent=2) + "\n")
    return chosen, rows


# --- the report -------------------------------------------------------------------------------


def study_outcomes(out, arms, seeds, maps, baselines):
    """(policies, {(label, map): compare.Outcome}) from the test files the runs wrote; arms
    first (extrinsic last of them, so every comparison reads 'arm - extrinsic'), then baselines."""
    ordered = [a for a in arms if a != "extrinsic"] + ["extrinsic"]
    specs = [PolicySpec(arm, files=tuple(str(run_dir(out, arm, s) / BEST_FILE) for s in seeds))
             for arm in ordered]
    specs += [PolicySpec(name, baseline=name) for name in baselines]
    outcomes = {}
    for spec in specs:
        for map_name in maps:
            files = ([baseline_results_file(out, spec.baseline, map_name)] if spec.baseline
                     else [results_file(f, map_name) for f in spec.files])
            outcomes[(spec.label, map_name)] = outcome([list(zip(*load_results(f))) for f in files])
    return specs, outcomes


def report(out, arms, seeds, config: TrainConfig, maps, baselines) -> dict:
    """compare.report of every arm and baseline, written as reproduce writes it, and the
    study's table: {"compare": ..., "table": [{map, arm, iqm..., poi_over_<x>...}]}."""
    specs, outcomes = study_outcomes(out, arms, seeds, maps, baselines)
    result = compare_report(outcomes, specs, maps, config.env)
    write_report(out, result, outcomes, specs, maps)
    table = []
    for map_name in maps:
        for spec in specs:
            if not spec.learned:
                continue
            row = next(r for r in result["rows"] if r["map"] == str(map_name) and r["policy"] == spec.label)
            line = {"map": str(map_name), "arm": spec.label, "iqm_m2": row.get("iqm_m2"),
                    "iqm_ci_low": row.get("iqm_ci_low"), "iqm_ci_high": row.get("iqm_ci_high"),
                    "mean_m2": row["explored_m2_mean"]}
            for other in ("extrinsic", *baselines):
                pair = next((c for c in result["comparisons"] if c["map"] == str(map_name)
                             and c["a"] == spec.label and c["b"] == other), None)
                if pair is not None:
                    line[f"diff_over_{other}"] = [pair["diff_m2"], pair["diff_ci_low"], pair["diff_ci_high"]]
                    line[f"decided_over_{other}"] = pair["decided"]
                    if "poi" in pair:
                        line[f"poi_over_{other}"] = [pair["poi"], pair["poi_ci_low"], pair["poi_ci_high"]]
            table.append(line)
    _figure(out, table, maps, [s.label for s in specs if s.learned], result)
    return {"compare": result, "table": table, "maps": [str(m) for m in maps],
            "baselines": list(baselines)}


def _figure(out, table, maps, arms, result) -> Path:
    """study_iqm.png: per map, each arm's IQM with its interval, the baselines as lines."""
    matplotlib.use("Agg")  # a file only, no window
    fig, axes = plt.subplots(1, len(maps), figsize=(4.2 * len(maps), 3.6), squeeze=False)
    for ax, map_name in zip(axes[0], maps):
        lines = [t for t in table if t["map"] == str(map_name)]
        y = np.arange(len(lines))
        point = np.array([t["iqm_m2"] if t["iqm_m2"] is not None else t["mean_m2"] for t in lines])
        low = np.array([t["iqm_ci_low"] if t["iqm_ci_low"] is not None else p for t, p in zip(lines, point)])
        high = np.array([t["iqm_ci_high"] if t["iqm_ci_high"] is not None else p for t, p in zip(lines, point)])
        ax.errorbar(point, y, xerr=[point - low, high - point], fmt="o", capsize=3)
        for r in result["rows"]:
            if r["map"] == str(map_name) and r["policy"] not in arms:
                ax.axvline(r["explored_m2_mean"], ls="--", lw=1, color="grey")
                ax.text(r["explored_m2_mean"], len(lines) - 0.5, r["policy"], rotation=90,
                        fontsize=7, va="top", color="grey")
        ax.set_yticks(y, [t["arm"] for t in lines])
        ax.set_xlabel("explored m², IQM over seeds [95 % CI]")
        ax.set_title(str(map_name), fontsize=9)
    fig.tight_layout()
    path = Path(out) / "study_iqm.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _interval(value) -> str:
    return "–" if value is None else f"{value[0]:.2f} [{value[1]:.2f}, {value[2]:.2f}]"


def _budget_text(result: dict) -> str:
    """What every run trained: its step budget and the env steps the runs took (min to max,
    from study.json's env_steps), or, without a budget, its episodes."""
    config, max_steps = result["config"], result["config"]["env"]["max_steps"]
    budget = config.get("total_steps")
    if budget is None:
        return f"{config['episodes']} episodes of at most {max_steps} steps"
    steps = list(result.get("env_steps", {}).values())
    took = ("" if not steps else f" (trained: {min(steps)} env steps" +
            (" each)" if min(steps) == max(steps) else f" to {max(steps)}, not equal)"))
    decay = config["agent"].get("epsilon_decay_steps")
    decay_text = "" if decay is None else f", epsilon decayed over the first {decay}"
    return (f"a budget of {budget} env steps per run{took}, in episodes of at most "
            f"{max_steps} steps (the last cut at the budget){decay_text}")


def markdown(result: dict) -> str:
    """study.md: the chosen scales, the study's table per map, then compare.md's tables."""
    parts = ["## Chosen scales (Map-1 validation starts, after epsilon decayed)", "",
             "| arm | field | chosen | swept: mean validation explored m² |", "|---|---|---|---|"]
    for arm, value in result["chosen_scales"].items():
        rows = [r for r in result["sweep"] if r["arm"] == arm]
        values = list(dict.fromkeys(r["value"] for r in rows))
        swept = ", ".join(f"{v:g}: {np.mean([r['validation_explored_m2'] for r in rows if r['value'] == v]):.1f}"
                          for v in values)
        parts.append(f"| {arm} | {rows[0]['field']} | {value:g} | {swept} |")
    baselines = result["baselines"]
    header = " | ".join(f"P(arm > {b}) [95 % CI]" for b in ("extrinsic", *baselines))
    for map_name in result["maps"]:
        parts += ["", f"## {map_name}", "",
                  f"| arm | IQM explored m² over seeds [95 % CI] | {header} |",
                  "|---|---|" + "---|" * (1 + len(baselines))]
        for t in (t for t in result["table"] if t["map"] == map_name):
            iqm_text = ("–" if t["iqm_m2"] is None else
                        f"{t['iqm_m2']:.1f} [{t['iqm_ci_low']:.1f}, {t['iqm_ci_high']:.1f}]")
            cells = ["–" if t["arm"] == b else _interval(t.get(f"poi_over_{b}"))
                     for b in ("extrinsic", *baselines)]
            parts.append(f"| {t['arm']} | {iqm_text} | " + " | ".join(cells) + " |")
    wall = result["wall_s"]
    parts += ["", f"Seeds {result['seeds']}, sweep seeds {result['sweep_seeds']}, "
              f"{_budget_text(result)}; wall time {wall['total']:.0f} s "
              f"(sweep {wall['sweep']:.0f} s). Made by `{result.get('command', '?')}` at commit "
              f"{(result.get('commit') or '?')[:7]}"
              f"{' with uncommitted changes' if result.get('uncommitted_changes') else ''}.",
              "", "## Every comparison (compare.md)", "",
              compare_markdown(result["compare"])]
    return "\n".join(parts)
