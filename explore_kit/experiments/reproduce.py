"""The paper's whole experiment: both rewards on Map-1 for each seed, tested on Map-2 and the
real maps, beside the baselines that do not learn.

`reproduce(out_dir, seeds, config)` runs, in parallel processes (one per core):

1. every training run (reward x seed) on Map-1; right after it, the run's two selected
   policies (`best.pt`, chosen on the validation starts, and `best_paper.pt`, the paper's
   longest episode) are tested from every start of each test map's fixed start set and
   written to the run's `tests/` folder;
2. every baseline (random, spin, reflex, wall, frontier) on the same starts, in `baselines/`.

Then it writes `summary.json` and `summary.md` with both protocols: the paper's (the longest
training episode's weights, episode steps, beside the paper's numbers) and the kit's
(validation selection, explored area with intervals, every baseline). Each step skips what
an earlier call finished, so a cut run goes on with --resume.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from explore_kit.config import TrainConfig, default_jobs, default_sim, paper
from explore_kit.evaluate.baselines import make_baseline
from explore_kit.evaluate.compare import PolicySpec, markdown, outcome, report
from explore_kit.evaluate.protocol import load_results, run_on_starts, save_results
from explore_kit.experiments.executors import check_executor, run_tasks
from explore_kit.learn.fast.population import PopulationRun, train_population
from explore_kit.learn.policies import load_q_policy
from explore_kit.learn.run import run_context as learn_run_context
from explore_kit.learn.options import check_options, check_selection
from explore_kit.learn.train import REWARDS, evaluate, random_policy_baseline
from explore_kit.show.compare_figures import write_report
from explore_kit.show.figures import save_all
from explore_kit.store.layout import (SELECTION_FILES, baseline_results_file, results_file, run_dir,
                                      selection_results_file)
from explore_kit.store.logs import read_log
from explore_kit.store.manifest import cpu_platform, git_commit, invocation_command, package_versions
from explore_kit.store.lock import FolderLock
from explore_kit.store.run_folder import BEST_FILE, CONFIG_FILE, LOG_FILE, RunFolder
from explore_kit.world.maps import load_map
from explore_kit.world.starts import load_start_set, read_start_set, start_set_path

TEST_MAPS = ("map2", "real/tb3_sandbox", "real/depot")
"""Maps every policy is tested on; all test-only, nothing is tuned on them."""
BASELINE_NAMES = ("random", "spin", "reflex", "wall", "frontier")
MADE_BY_FILE = "made_by.json"
RECORDED_EPISODES = 10
"""Map-2 test episodes per policy in test_map2.rrd (the first starts of the fixed set)."""

# Sec. IV-B: the longest training episode and the longest and shortest test episode.
PAPER_NUMBERS = {
    "curiosity": {"train_max_steps": 92, "test_max_steps": 356, "test_min_steps": 205},
    "extrinsic": {"train_max_steps": 79, "test_max_steps": 283, "test_min_steps": 77},
}


def _done(path: Path) -> bool:
    return path.is_file() and path.with_suffix(".npz").is_file()


def evaluate_run(folder, config: TrainConfig, maps=TEST_MAPS, selections=tuple(SELECTION_FILES)) -> None:
    """Test the selected policies of a finished run (default both, best.pt and best_paper.pt)
    from every start of each map's fixed set (the first config.eval_episodes poses); files
    already written are kept."""
    for selection in selections:
        name = SELECTION_FILES[selection]
        policy = load_q_policy(Path(folder) / name, n_beams=config.env.n_beams, name=selection)
        for map_name in maps:
            path = selection_results_file(folder, selection, map_name)
            if _done(path):
                continue
            starts = load_start_set(map_name, "test", config.env)[: config.eval_episodes]
            path.parent.mkdir(exist_ok=True)
            save_results(path, run_on_starts(policy, map_name, starts, config.env))


def evaluate_baseline(out_dir, name: str, map_name, config: TrainConfig) -> Path:
    """A baseline from every start of a map's fixed set, written to baselines/."""
    path = baseline_results_file(out_dir, name, map_name)
    if not _done(path):
        starts = load_start_set(map_name, "test", config.env)[: config.eval_episodes]
        path.parent.mkdir(exist_ok=True)
        save_results(path, run_on_starts(make_baseline(name, config.env), map_name, starts, config.env))
    return path


def in_sim(config: TrainConfig, sim: str | None) -> TrainConfig:
    """`config` in the world `sim` ("pybullet" or "twin"; None: config's own)."""
    if sim is None or sim == config.env.sim:
        return config
    return replace(config, env=replace(config.env, sim=sim))


def train_and_test(config: TrainConfig, runs, progress, overwrite: bool, resume: bool, maps,
                   commit, command: str, selections=tuple(SELECTION_FILES),
                   test_sim: str | None = None) -> list[str]:
    """Training runs as one population in one process (`population.train_population`: their
    networks stacked, each run's folder as `train` writes it), then each run's tests of
    `selections` on `maps` (none if maps is empty). runs: (reward, seed, folder) or
    (reward, seed, folder, config), a run's config defaulting to `config`. A complete run of
    the same config is kept, an unfinished one is resumed when asked; command is printed
    when a run is cut. test_sim: the world the tests run in (None: each run's own,
    config.env.sim). Returns the run folders."""
    runs = [(run[0], run[1], Path(run[2]), run[3] if len(run) > 3 else config) for run in runs]
    todo = []
    for reward, seed, out, run_config in runs:
        folder = RunFolder(out, overwrite=overwrite, resume=resume and (out / CONFIG_FILE).exists(),
                           resume_command=command)
        if not overwrite and folder.is_complete():
            folder.check_same_run(run_context(run_config, reward, seed))
        else:
            todo.append(PopulationRun(reward, seed, folder, run_config))
    start = time.perf_counter()
    if todo:
        train_population(config, map="map1", runs=todo, progress=progress)
    train_s = time.perf_counter() - start
    members = [str(spec.out_dir.path) for spec in todo]
    for reward, seed, out, run_config in runs:
        evaluate_run(out, in_sim(run_config, test_sim), maps, selections)
        if str(out) in members:
            (out / MADE_BY_FILE).write_text(json.dumps(
                {"commit": commit[0], "uncommitted_changes": commit[1], "train_s": train_s,
                 "population": [Path(m).name for m in members],
                 "train_and_test_s": time.perf_counter() - start}, indent=2) + "\n")
    return [str(out) for _, _, out, _ in runs]


def populations(out: Path, seeds, jobs: int) -> list[list[tuple]]:
    """The (reward, seed, run folder) of every run, dealt into `jobs` populations (one per
    core) so that each gets as many of the slower curiosity runs as the others."""
    runs = [(reward, seed, run_dir(out, reward, seed)) for reward in REWARDS for seed in seeds]
    return deal(runs, jobs)


def deal(runs: list, jobs: int) -> list[list]:
    """`runs` dealt round-robin into at most `jobs` non-empty groups, so that every group gets
    its share of each kind of run when runs come ordered by kind."""
    groups = [runs[i::jobs] for i in range(jobs)]
    return [group for group in groups if group]


def run_context(config: TrainConfig, reward: str, seed: int, map_name="map1") -> dict:
    """What a reproduction's run is, as `RunFolder.open` checks it (`run.run_context`)."""
    return learn_run_context(config, map_name, reward, seed)


def check_inputs(runs, maps, baselines, env, train_map="map1") -> None:
    """Every input of an experiment, before its first episode and before anything is written:
    each run's options ((reward, config) pairs), the training map, every test map and its
    stored start set, every baseline. ValueError (FileNotFoundError for a missing map file)
    in one sentence for the first that is wrong."""
    for reward, config in runs:
        check_options(config, reward)
        check_selection(config)
        if config.episodes <= 0:
            raise ValueError(f"episodes must be at least 1, got {config.episodes}.")
    for map_name in dict.fromkeys([train_map, *maps]):
        occ_map = load_map(map_name)
        starts = start_set_path(map_name, "test")
        if map_name != train_map and starts.is_file():
            read_start_set(starts, occ_map, env.start_clearance_m)
    for name in baselines:
        make_baseline(name, env)


def _run_task(task) -> str:
    """A pool task: ("population", args) or ("baseline", (out, name, map, config))."""
    kind, args = task
    return train_and_test(*args) if kind == "population" else str(evaluate_baseline(*args))


TRAIN_SIM = "twin"
"""The world `reproduce` trains in unless told: the twin, because training the paper's protocol
in the twin and testing in pybullet decides no difference against training in pybullet
(results/sim_to_sim.md, 10 seeds per side); the tests run in pybullet where it imports
(`config.default_sim`)."""

DEFAULT_SEEDS = tuple(range(10))
"""Training seeds per reward: ten, so that intervals over seeds can decide something."""


def reproduce(out_dir="runs/reproduce", seeds=DEFAULT_SEEDS, config: TrainConfig | None = None,
              jobs: int | None = None, progress: bool = True, overwrite: bool = False,
              resume: bool = False, recorder_factory=None, maps=TEST_MAPS,
              baselines=BASELINE_NAMES, resume_command: str | None = None,
              executor: str = "local", address: str | None = None,
              test_sim: str | None = None) -> dict:
    """Train both rewards for every seed on Map-1, test the selected policies and the
    baselines on every map in `maps` from its fixed start set.

    Returns the summary (also written to out_dir/summary.json and summary.md).
    `recorder_factory(path) -> Recorder`, if given, records the Map-2 test of the first
    seed's two policies side by side in out_dir/test_map2.rrd. The folder is locked while
    this runs (`store.lock.FolderLock`); resume_command is printed when a run is cut.
    executor, address: where the runs execute (`executors.run_tasks`: a local process pool by
    default, or Ray); checked before anything runs. The runs train in config.env.sim (config
    None: the paper preset in `TRAIN_SIM`, the twin) and their policies and the baselines are
    tested in test_sim (None: pybullet where it imports, else the twin); manifest.json
    records both.
    """
    check_executor(executor, address)
    config = config if config is not None else in_sim(paper(), TRAIN_SIM)
    test_sim = test_sim if test_sim is not None else default_sim()
    test_sim = in_sim(config, test_sim).env.sim  # checked (EnvConfig.sim) before anything runs
    check_inputs([(reward, config) for reward in REWARDS], maps, baselines, config.env)
    out = Path(out_dir)
    if (out / "summary.json").exists() and not (overwrite or resume):
        raise ValueError(f"Output folder '{out}' already holds a reproduction: pass --overwrite "
                         f"to replace it or --resume to finish it.")
    out.mkdir(parents=True, exist_ok=True)
    lock = FolderLock(out)
    lock.acquire("explore-kit reproduce")
    try:
        return _reproduce(out, seeds, config, jobs, progress, overwrite, resume,
                          recorder_factory, maps, baselines,
                          resume_command or f"reproduce(out_dir={str(out)!r}, resume=True)",
                          executor, address, test_sim)
    finally:
        lock.release()


def _reproduce(out: Path, seeds, config, jobs, progress, overwrite, resume, recorder_factory,
               maps, baselines, resume_command, executor="local", address=None,
               test_sim=None) -> dict:
    start = time.perf_counter()
    test_config = in_sim(config, test_sim)
    commit = git_commit()  # the code that trains, read before anything runs
    jobs = jobs or default_jobs()
    # One population per core, each with its own progress-bar line.
    tasks = [("population", (config, group, i if progress else False, overwrite, resume,
                              tuple(maps), commit, resume_command, tuple(SELECTION_FILES),
                              test_config.env.sim))
             for i, group in enumerate(populations(out, seeds, jobs))]
    tasks += [("baseline", (out, name, map_name, test_config)) for name in baselines
              for map_name in maps]
    run_tasks(tasks, _run_task, executor=executor, address=address, jobs=jobs)
    train_s = time.perf_counter() - start

    if recorder_factory is not None:
        record_side_by_side(out, seeds[0], test_config, recorder_factory)
    summary = summarize(out, seeds, config, test_config)
    summary["kit"] = kit_report(out, seeds, config, maps, baselines)
    summary["wall_s"] = {"train": train_s, "total": time.perf_counter() - start, "jobs": jobs}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "summary.md").write_text(summary_markdown(summary) + "\n")
    save_all(out)
    write_manifest(out, seeds, config, summary["wall_s"], commit, test_config.env.sim)
    return summary


def write_manifest(out: Path, seeds, config: TrainConfig, wall_s: dict, commit=None,
                   test_sim: str | None = None) -> Path:
    """manifest.json: the command, commit (as `git_commit()` returns it when this call began),
    seeds, config (its env.sim the world the runs trained in), test_sim (the world of the
    tests), package versions and wall time; every earlier call that worked on the same
    folder (a cut run resumed) in `invocations`, and the commit each run trained at."""
    commit, uncommitted = commit if commit is not None else git_commit()
    command = invocation_command()
    path = out / "manifest.json"
    earlier = []
    if path.is_file():  # a cut run resumed: keep what the earlier calls were
        old = json.loads(path.read_text())
        earlier = old.get("invocations") or [{k: old.get(k) for k in ("command", "commit",
                                                                      "uncommitted_changes", "wall_s")}]
    made_by = {}
    for run in sorted(out.glob(f"*_seed*/{MADE_BY_FILE}")):
        made_by[run.parent.name] = json.loads(run.read_text())
    manifest = {
        "command": command,
        "commit": commit,
        "uncommitted_changes": uncommitted,
        "seeds": list(seeds),
        "config": config.to_dict(),
        "test_sim": test_sim if test_sim is not None else config.env.sim,
        "versions": package_versions(),
        "cpu": cpu_platform(),
        "wall_s": wall_s,
        "cpus": default_jobs(),
        "invocations": earlier + [{"command": command, "commit": commit,
                                   "uncommitted_changes": uncommitted, "wall_s": wall_s}],
        "runs": made_by,
        "run_train_s_total": sum(m.get("train_s", 0.0) for m in made_by.values()),
    }
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    return path


def record_side_by_side(out: Path, seed: int, config: TrainConfig, recorder_factory) -> Path:
    """The first recording users open: both best policies on Map-2, entity roots
    `curiosity/` and `extrinsic/`, with the side-by-side blueprint."""
    path = out / "test_map2.rrd"
    recorder = recorder_factory(path)
    for reward in REWARDS:
        evaluate(run_dir(out, reward, seed) / BEST_FILE, map="map2",
                 episodes=min(RECORDED_EPISODES, config.eval_episodes), config=config,
                 recorder=recorder, root=reward)
    recorder.close()
    return path


def _stats(values) -> dict:
    values = np.asarray(values, dtype=float)
    return {"mean": float(values.mean()), "std": float(values.std(ddof=1)) if len(values) > 1 else 0.0,
            "per_seed": [float(v) for v in values]}


def summarize(out: Path, seeds, config: TrainConfig, test_config: TrainConfig | None = None) -> dict:
    """Per reward, mean and spread over seeds of the numbers the paper reports, plus ours.
    The random policy runs on Map-1 in the training world (config) and on Map-2 in the
    test world (test_config, default config)."""
    test_config = test_config if test_config is not None else config
    summary = {"seeds": list(seeds), "episodes": config.episodes, "eval_episodes": config.eval_episodes}
    for reward in REWARDS:
        train_rows = [read_log(run_dir(out, reward, s) / LOG_FILE) for s in seeds]
        # The paper's protocol: the longest training episode's weights, on Map-2's fixed starts.
        test_rows = [read_log(selection_results_file(run_dir(out, reward, s), "paper", "map2")) for s in seeds]
        last = min(100, config.episodes)
        summary[reward] = {
            "train_max_steps": _stats([max(r["steps"] for r in rows) for rows in train_rows]),
            "train_last100_mean_steps": _stats([np.mean([r["steps"] for r in rows[-last:]]) for rows in train_rows]),
            "test_max_steps": _stats([max(r["steps"] for r in rows) for rows in test_rows]),
            "test_min_steps": _stats([min(r["steps"] for r in rows) for rows in test_rows]),
            "test_mean_steps": _stats([np.mean([r["steps"] for r in rows]) for rows in test_rows]),
            "test_mean_coverage_m2": _stats([np.mean([r["explored_m2"] for r in rows]) for rows in test_rows]),
            "paper": PAPER_NUMBERS[reward],
        }
    for name, world in (("map1", config), ("map2", test_config)):
        rows = random_policy_baseline(name, episodes=100, seed=0, config=world)
        summary[f"random_{name}"] = {
            "mean_steps": float(np.mean([r["steps"] for r in rows])),
            "mean_coverage_m2": float(np.mean([r["coverage_m2"] for r in rows])),
        }
    return summary


def kit_policies(out_dir, seeds, baselines=BASELINE_NAMES):
    """The policies of the kit's protocol, with the files reproduce tested them from: each
    baseline, and each reward's two selections over the seeds (labels 'curiosity' for
    validation, 'curiosity (paper pick)' for the longest episode)."""
    specs = [PolicySpec(name, baseline=name) for name in baselines]
    for selection, suffix in (("validation", ""), ("paper", " (paper pick)")):
        specs += [PolicySpec(reward + suffix, files=tuple(
            str(run_dir(out_dir, reward, s) / SELECTION_FILES[selection]) for s in seeds))
            for reward in ("curiosity", "extrinsic")]  # curiosity first: "curiosity - extrinsic"
    return specs


def kit_outcomes(out, seeds, maps=TEST_MAPS, baselines=BASELINE_NAMES):
    """(policies, {(label, map): compare.Outcome}) read from the test files reproduce wrote:
    what `compare.run_compare` would give for `kit_policies`, without running anything."""
    def episodes(path):
        rows, curves = load_results(path)
        return list(zip(rows, curves))

    specs = kit_policies(out, seeds, baselines)
    outcomes = {}
    for spec in specs:
        for map_name in maps:
            files = ([baseline_results_file(out, spec.baseline, map_name)] if spec.baseline is not None
                     else [results_file(f, map_name) for f in spec.files])
            outcomes[(spec.label, map_name)] = outcome([episodes(f) for f in files])
    return specs, outcomes


def kit_report(out: Path, seeds, config: TrainConfig, maps=TEST_MAPS, baselines=BASELINE_NAMES) -> dict:
    """The kit's protocol from the test files reproduce wrote, through `compare.report`;
    writes compare.md/.csv/.json and the coverage and bar figures of every map into `out`."""
    specs, outcomes = kit_outcomes(out, seeds, maps, baselines)
    result = report(outcomes, specs, maps, config.env)
    write_report(out, result, outcomes, specs, maps)
    return result


def summary_markdown(summary: dict) -> str:
    """summary.md: the paper's protocol, then the kit's (compare.md's tables)."""
    parts = ["## The paper's protocol", "",
             "Best policy = the weights of the longest training episode; measure = episode steps; "
             f"{summary['eval_episodes']} fixed Map-2 starts per policy; mean ± std over seeds.", "",
             summary_table(summary)]
    if "kit" in summary:
        parts += ["", "## The kit's protocol", "",
                  "Best policy = the greedy policy that explored the most on Map-1's validation "
                  "starts; measure = explored area; the same fixed starts for every policy; "
                  "95 % bootstrap intervals over seeds and starts.", "", markdown(summary["kit"])]
    return "\n".join(parts)


def summary_table(summary: dict) -> str:
    """The paper-vs-ours table in Markdown (mean ± std over seeds)."""
    def cell(stat):
        return f"{stat['mean']:.1f} ± {stat['std']:.1f}"

    n = len(summary["seeds"])
    lines = [
        f"| measure | curiosity (ours, {n} seeds) | curiosity (paper) | extrinsic (ours) | extrinsic (paper) |",
        "|---|---|---|---|---|",
    ]
    rows = [
        ("training: max episode steps (Map-1)", "train_max_steps"),
        (f"training: mean steps of last {min(100, summary['episodes'])} episodes", "train_last100_mean_steps"),
        ("test: max episode steps (Map-2)", "test_max_steps"),
        ("test: min episode steps (Map-2)", "test_min_steps"),
        ("test: mean episode steps (Map-2)", "test_mean_steps"),
        ("test: mean explored area (Map-2) [m²]", "test_mean_coverage_m2"),
    ]
    for label, key in rows:
        cur, ext = summary["curiosity"], summary["extrinsic"]
        lines.append(f"| {label} | {cell(cur[key])} | {cur['paper'].get(key, '–')} | "
                     f"{cell(ext[key])} | {ext['paper'].get(key, '–')} |")
    r1, r2 = summary["random_map1"], summary["random_map2"]
    lines.append(f"| random policy: mean steps, Map-1 / Map-2 | {r1['mean_steps']:.1f} / "
                 f"{r2['mean_steps']:.1f} | – | (same) | – |")
    return "\n".join(lines)
