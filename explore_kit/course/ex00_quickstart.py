"""The checks of notebooks/00_quickstart.ipynb's exercises (`check_ex_00_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, is_int, wrong
from explore_kit.evaluate.intervals import MIN_PAIRED_SAMPLES


@exercise_check
def check_ex_00_1(answer, trained_on: str):
    """The name of the map the policy was trained on (the run's config.json says it)."""
    if answer is None:
        return False, NOT_DONE
    if not isinstance(answer, str):
        return False, f"{answer!r} is not a map's name: answer a string such as the maps' names in this notebook"
    if answer != trained_on:
        return wrong(f"the policy was not trained on {answer!r}: look at its run's config.json",
                     hint="the policy file sits in its run's folder, beside config.json; its \"map\" key names the map",
                     answer=f"{trained_on!r} (config.json of the policy's run)")
    return True, f"the policy was trained on {trained_on}"


@exercise_check
def check_ex_00_2(answer, explored_m2):
    """The index of the start from which the policy explored the least."""
    if answer is None:
        return False, NOT_DONE
    explored = np.asarray(explored_m2, dtype=float)
    if not is_int(answer) or not 0 <= answer < len(explored):
        return False, f"{answer!r} is not an index of one of the {len(explored)} recorded episodes"
    if explored[answer] > explored.min():
        return wrong(f"start {answer} explored {explored[answer]:.1f} m²; another explored less",
                     hint="the fixed starts are numbered from 0 in the order of `rows`: np.argmin over their coverage_m2",
                     answer=f"start {int(np.argmin(explored))} ({explored.min():.1f} m²)")
    return True, f"start {answer}: {explored[answer]:.1f} m², the least of {len(explored)}"


@exercise_check
def check_ex_00_3(answer, steps):
    """The number of the shortest recorded episode."""
    if answer is None:
        return False, NOT_DONE
    steps = np.asarray(steps)
    if not is_int(answer) or not 0 <= answer < len(steps):
        return False, f"{answer!r} is not the number of one of the {len(steps)} recorded episodes"
    if steps[answer] > steps.min():
        return wrong(f"episode {answer} lasted {steps[answer]} steps; one is shorter",
                     hint="episodes are numbered from 0 in the order of `rows`; compare their \"steps\"",
                     answer=f"episode {int(np.argmin(steps))} ({steps.min()} steps)")
    return True, f"episode {answer}: {steps[answer]} steps, the shortest"


# --- what the notebook's sections share, memoised so that each section can bind it again -------
# Each returns the same objects for the same arguments (treat them as read-only); the cost of a
# training, a recording or a table is paid once when the sections run in order.

N_COMPARE = MIN_PAIRED_SAMPLES
"""Starts of Map-2 the notebook's table runs when it does not read the reference run's files
(at least): the fewest a verdict is made from."""

BASELINES_SHOWN = ("reflex", "frontier")
"""The baselines the notebook sets beside its policy."""

POLICY_LABEL = "curiosity (seed 0)"


def _check_folder(runs_dir) -> Path:
    if not isinstance(runs_dir, (str, Path)) or not str(runs_dir):
        raise ValueError(f"runs_dir must be a folder's path, not {runs_dir!r}.")
    return Path(runs_dir)


@functools.lru_cache(maxsize=4)
def _policy(quick: bool, runs_dir: str):
    from explore_kit import config
    from explore_kit.learn import train
    from explore_kit.store import reference

    if reference.has_reference():
        source = (f"reference run ({reference.RESULTS_DIR}), curiosity, seed 0, "
                  f"validation-selected best.pt")
        return reference.policy_path("curiosity"), source, None, None
    tiny = config.quick() if quick else config.with_changes(
        config.quick(), episodes=60, agent=config.with_changes(config.quick().agent, epsilon_decay_episodes=40))
    out = Path(runs_dir) / "tiny_policy"
    log = train.train(tiny, map="map1", reward="curiosity", seed=0, out_dir=out, overwrite=True, progress=True)
    source = (f"tiny policy trained here: {tiny.episodes} episodes of at most {tiny.env.max_steps} "
              f"steps on Map-1, curiosity, seed 0, validation-selected best.pt")
    return out / "best.pt", source, log, tiny


def policy(quick: bool, runs_dir) -> tuple[Path, str, list | None, object | None]:
    """(policy file, where it comes from in words, training log, training config): the
    reference run's curiosity best.pt of seed 0 if `reference.has_reference()`, else a tiny
    policy trained here on Map-1 into `runs_dir`/tiny_policy (30 episodes of at most 150
    steps in quick mode, 60 otherwise; 10 to 30 s), whose log and config are returned too
    (None for the reference). Memoised by arguments."""
    return _policy(bool(quick), str(_check_folder(runs_dir)))


@functools.lru_cache(maxsize=4)
def _map2_results(policy_file: str, cfg, from_files: bool):
    import explore_kit
    from explore_kit.evaluate import baselines, protocol
    from explore_kit.learn.policies import QPolicy
    from explore_kit.store import layout, reference
    from explore_kit.world.starts import load_start_set

    results = {}
    if from_files:
        results[POLICY_LABEL] = protocol.load_results(
            layout.selection_results_file(reference.run_folder("curiosity", 0), "validation", "map2"))
        for name in BASELINES_SHOWN:
            results[name] = protocol.load_results(layout.baseline_results_file(reference.RESULTS_DIR, name, "map2"))
        return results, f"{reference.RESULTS_DIR} (written by explore-kit reproduce)"
    starts = load_start_set("map2", "test", cfg.env)[:max(cfg.eval_episodes, N_COMPARE)]
    runs = {POLICY_LABEL: QPolicy(explore_kit.learn.checkpoints.load_policy(policy_file)),
            **{name: baselines.make_baseline(name, cfg.env) for name in BASELINES_SHOWN}}
    for name, one in runs.items():
        done = protocol.run_on_starts(one, "map2", starts, cfg.env)
        results[name] = ([r.row for r in done], np.stack([r.curve_m2 for r in done]))
    return results, f"run here on the first {len(starts)} starts"


def map2_results(policy_file, cfg, from_files: bool) -> tuple[dict, str]:
    """({policy: (rows, curves)}, where from): the policy and BASELINES_SHOWN on Map-2's fixed
    starts, one row (explored m², steps, collided) and one coverage curve [m² after each step]
    per start, start i in row i. `from_files`: the reference run's 50-start test files; else
    run here on the first max(cfg.eval_episodes, N_COMPARE) starts (about 3 s for 10 starts in
    pybullet). Memoised by arguments."""
    return _map2_results(str(policy_file), cfg, bool(from_files))


def baseline_verdicts(results: dict) -> dict:
    """{baseline: comparison row} of the policy against each baseline, paired by start
    (`compare.paired_comparison`; `compare.verdict` of a row says who explores more, "not
    decided", or "too few to decide" below intervals.MIN_PAIRED_SAMPLES starts)."""
    from explore_kit.evaluate import compare

    mine = [r["explored_m2"] for r in results[POLICY_LABEL][0]]
    return {name: compare.paired_comparison(mine, [r["explored_m2"] for r in results[name][0]], POLICY_LABEL, name)
            for name in results if name != POLICY_LABEL}


def greedy(policy_file):
    """obs (200 ranges / max range) -> the action of highest Q-value of the saved network."""
    import torch

    from explore_kit.learn.checkpoints import load_policy

    net = load_policy(policy_file)

    def act(obs):
        with torch.no_grad():
            return int(net(torch.from_numpy(np.asarray(obs, dtype=np.float32))).argmax())
    return act


def reference_verdicts(report: dict, policies=("curiosity", "extrinsic"),
                       others=("random", "spin", "reflex", "frontier")) -> list[str]:
    """One line per map and comparison of a compare report (the reference run's compare.json):
    'map: a − b: +4.5 m² [+2.2, +7.3] → a explores more', for each policy in `policies`
    against each of `others` and curiosity against extrinsic."""
    from explore_kit.evaluate import compare

    wanted = {(a, b) for a in policies for b in others} | {("curiosity", "extrinsic")}
    return [f"{c['map']}: {c['a']} − {c['b']}: {c['diff_m2']:+.1f} m² [{c['diff_ci_low']:+.1f}, "
            f"{c['diff_ci_high']:+.1f}] → {compare.verdict(c)}"
            for c in report["comparisons"] if (c["a"], c["b"]) in wanted]
