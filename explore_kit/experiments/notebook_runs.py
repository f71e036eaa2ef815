"""The runs the notebooks share, made or loaded once per kernel, so that each section can bind
them again (a lab plan skips sections; see tests/test_notebook_sections.py).

They live here, not in `explore_kit.course`, because they train and test with
`experiments.reproduce` and record with `show`, which the course's checks may not import
(the layers of pyproject.toml). Notebooks 00, 05 and 06 call them:

- `recorded_map2_test`: 00's greedy test on Map-2, every step in a Rerun recording;
- `training_runs`: 05's runs of a `ex05.RunPlan` (the reference run, or a short training here);
- `test_runs`: 06's runs and their tests (the reference run, or a tiny one here).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import tempfile
from pathlib import Path
from types import SimpleNamespace

from explore_kit import config
from explore_kit.course.ex05_training import RunPlan
from explore_kit.course.scoreboard import is_int
from explore_kit.evaluate import baselines, compare
from explore_kit.experiments import reproduce
from explore_kit.learn import train
from explore_kit.show import figures, recording
from explore_kit.store import layout, reference
from explore_kit.store.manifest import versions_differ


def side_by_side_recorder(path):
    """The Map-2 test recording of both best policies, as `explore-kit reproduce` writes it (06 reads it)."""
    return recording.Recorder(path, properties={"map": "map2", "reward": "both"}, blueprint="side_by_side")


_RECORDED: dict = {}


def recorded_map2_test(policy_file, rrd_path, episodes: int, cfg, source: str = "") -> list[dict]:
    """Greedy test episodes on Map-2 from its first `episodes` fixed starts (`train.evaluate`,
    TrainConfig `cfg`), every step written to the Rerun recording `rrd_path`: one row per
    episode (steps of 0.1 s, explored m², collided). Memoised by arguments; run again when the
    recording file is gone."""
    if not is_int(episodes) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, not {episodes!r}.")
    rrd_path = Path(rrd_path)
    key = (str(policy_file), str(rrd_path), int(episodes), cfg)
    if key not in _RECORDED or not rrd_path.is_file():
        rrd_path.parent.mkdir(parents=True, exist_ok=True)
        with recording.Recorder(rrd_path, properties={"map": "map2", "policy": source, "seed": 0}) as rec:
            _RECORDED[key] = train.evaluate(policy_file, map="map2", episodes=episodes, seed=0,
                                            recorder=rec, config=cfg)
    return _RECORDED[key]


@functools.lru_cache(maxsize=4)
def training_runs(plan: RunPlan) -> tuple[dict, dict]:
    """(train_runs, validation): {reward: [log rows of each seed]} and {reward: [validation rows
    of each seed]} of the plan's runs, training them first where the plan says so (quick: a
    few seconds per run; short training: minutes, resumed where it stopped). Memoised: the
    sections after the first call read them for free."""
    if plan.mode == "quick":
        for seed in plan.seeds:
            for reward in train.REWARDS:
                train.train(plan.cfg, map="map1", reward=reward, seed=seed, progress=False,
                            out_dir=layout.run_dir(plan.out, reward, seed))
    elif plan.mode == "short training":
        reproduce.reproduce(plan.out, seeds=plan.seeds, config=plan.cfg, resume=True,
                            recorder_factory=side_by_side_recorder)
    folder = layout.run_dir(plan.out, "curiosity", plan.seeds[0])
    made_with = config.from_dict(json.loads((folder / "config.json").read_text())["config"])
    if made_with != plan.cfg:
        raise ValueError(f"{plan.out} was made with another config than the plan's.")
    train_runs = {r: [train.read_log(layout.run_dir(plan.out, r, s) / train.LOG_FILE) for s in plan.seeds]
                  for r in train.REWARDS}
    validation = {r: [train.read_log(layout.run_dir(plan.out, r, s) / train.VALIDATION_FILE) for s in plan.seeds]
                  for r in train.REWARDS}
    return train_runs, validation


_RUNS: dict = {}


def test_runs(quick: bool, retrain: bool = False, train_episodes: int = 150) -> SimpleNamespace:
    """What the notebook tests and reads, as attributes: mode ("reference run", "quick" or
    "short training"), cfg, seeds, maps, out (the runs' folder), summary (summary.json),
    report (compare.json's content), baselines, outcomes ({(label, map): compare.Outcome}),
    train_runs and test_runs (`figures.load_reproduction`), eval_episodes, same_machine,
    rrd (the side-by-side recording) and scratch (quick mode's temporary folder, else None).

    The reference run (`reference.RESULTS_DIR`) unless `retrain` or it is missing; then quick
    mode trains 1 seed x 2 rewards (`config.quick()`) into a temporary folder and runs
    `compare` on 3 starts of Map-2 and the sandbox, and full mode trains `train_episodes`
    episodes per run into runs/ (reused by notebook 05). Memoised by arguments; made again
    when its folder is gone."""
    if not is_int(train_episodes) or train_episodes < 1:
        raise ValueError(f"train_episodes must be an int >= 1, not {train_episodes!r}.")
    key = (bool(quick), bool(retrain), int(train_episodes))
    if key not in _RUNS or not Path(_RUNS[key].out).is_dir():
        _RUNS[key] = _load_test_runs(*key)
    return _RUNS[key]


def _load_test_runs(quick: bool, retrain: bool, train_episodes: int) -> SimpleNamespace:
    use_reference = reference.has_reference() and not retrain
    scratch = None
    base = reproduce.BASELINE_NAMES
    if quick and not use_reference:
        mode, cfg, seeds, maps = "quick", config.quick(), (0,), ("map2", "real/tb3_sandbox")
        scratch = tempfile.TemporaryDirectory(prefix="explore_kit_06_")   # removed when the kernel stops
        out = Path(scratch.name)
        # Train and test the two picks on Map-2 (the paper's protocol needs them); the baselines
        # and the real map run in `compare` below.
        summary = reproduce.reproduce(out, seeds=seeds, config=cfg, jobs=1, maps=("map2",), baselines=(),
                                      recorder_factory=side_by_side_recorder)
        specs = (compare.expand_policies(list(base) + [str(out)], cfg.env)
                 + compare.expand_policies([str(out)], cfg.env, file_name=train.BEST_PAPER_FILE, suffix=" (paper pick)"))
        outcomes = compare.run_compare(specs, maps, cfg.eval_episodes, cfg.env, jobs=1, progress=False)
        report = compare.report(outcomes, specs, maps, cfg.env)
    else:
        if use_reference:
            mode, out = "reference run", reference.RESULTS_DIR
            cfg = config.from_dict(json.loads((out / "manifest.json").read_text())["config"])   # the run's own preset
            summary = json.loads((out / "summary.json").read_text())
            seeds = tuple(summary["seeds"])
        else:
            mode = "short training"
            paper = config.paper()
            decay = round(paper.agent.epsilon_decay_episodes * train_episodes / paper.episodes)
            cfg = dataclasses.replace(paper, episodes=train_episodes,
                                      agent=dataclasses.replace(paper.agent, epsilon_decay_episodes=decay))
            seeds = (0, 1)
            digest = hashlib.sha1(json.dumps(cfg.to_dict(), sort_keys=True).encode()).hexdigest()[:8]
            out = Path("runs") / f"notebooks_{train_episodes}ep_{digest}"  # the folder notebook 05 uses
            print(f"No reference run in {reference.RESULTS_DIR} (or retrain): a SHORT training of "
                  f"{train_episodes} episodes per run (the paper: {paper.episodes}) into {out}; "
                  f"finished runs are reused.")
            summary = reproduce.reproduce(out, seeds=seeds, config=cfg, resume=True,
                                          recorder_factory=side_by_side_recorder)
        report = json.loads((out / "compare.json").read_text())
        maps = tuple(m["map"] for m in report["maps"])
        base = tuple(r["policy"] for r in report["rows"] if r["map"] == maps[0] and r["policy"] in baselines.BASELINES)
        # The episodes behind compare.json, from the test files reproduce wrote.
        _, outcomes = reproduce.kit_outcomes(out, seeds, maps, base)
    train_runs, test_runs = figures.load_reproduction(out)     # test_runs: the paper's picks on Map-2
    return SimpleNamespace(mode=mode, cfg=cfg, seeds=seeds, maps=maps, out=Path(out), summary=summary,
                           report=report, baselines=tuple(base), outcomes=outcomes, train_runs=train_runs,
                           test_runs=test_runs, eval_episodes=summary["eval_episodes"],
                           same_machine=not versions_differ(out), rrd=Path(out) / "test_map2.rrd", scratch=scratch)


def cleanup_test_runs() -> int:
    """Remove the temporary folders quick mode trained into (none with the reference run) and
    forget them; returns how many were removed. Loads nothing."""
    removed = 0
    for key, loaded in list(_RUNS.items()):
        if loaded.scratch is not None:
            loaded.scratch.cleanup()
            del _RUNS[key]
            removed += 1
    return removed
