"""The checks of notebooks/05_training.ipynb's exercises (`check_ex_05_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import tempfile
from pathlib import Path

import numpy as np

from explore_kit.evaluate import intervals
from explore_kit.course.scoreboard import NOT_DONE, exercise_check, check_prediction, is_int, is_number, wrong


@exercise_check
def check_ex_05_1(answer, train_runs: dict):
    """Fraction of training episodes that ended in a collision, per reward, over all seeds."""
    if answer is None or not isinstance(answer, dict) or None in answer.values():
        return False, NOT_DONE
    expected = {reward: float(np.mean([row["return_extrinsic"] < 0 for rows in runs for row in rows]))
                for reward, runs in train_runs.items()}
    for reward in train_runs:
        got = answer.get(reward)
        if not is_number(got):
            return False, f"{reward}: {got!r} is not a number"
        if not 0 <= got <= 1:
            return False, f"{reward}: {got!r} is not a fraction (in [0, 1]): divide by the number of episodes"
        if abs(got - expected[reward]) > 1e-9:
            return wrong(f"{reward}: {got!r} is not the fraction of its episodes that collided",
                         hint=("an episode collided when its return_extrinsic is below 0 (the -100); count "
                               "over every episode of every seed of the reward, then divide"),
                         answer=", ".join(f"{k} {v:.3f}" for k, v in expected.items()))
    return True, ", ".join(f"{k} {v:.3f}" for k, v in expected.items())


@exercise_check
def check_ex_05_2(answer, train_runs: dict, random_max_steps: int):
    """How many training runs have a longest episode no longer than the longest random one."""
    if answer is None:
        return False, NOT_DONE
    expected = sum(max(row["steps"] for row in rows) <= random_max_steps
                   for runs in train_runs.values() for rows in runs)
    total = sum(len(runs) for runs in train_runs.values())
    if not is_int(answer) or not 0 <= answer <= total:
        return False, f"{answer!r} is not a count of runs (an int from 0 to {total})"
    if answer != expected:
        return wrong(f"{answer!r} is not the count of such runs (of {total})",
                     hint=("per run (one reward, one seed): its longest episode, max of the rows' steps; "
                           "count the runs where that is at most the longest random episode"),
                     answer=f"{expected} of {total} runs")
    return True, f"{expected} of {total} runs"


@exercise_check
def check_ex_05_3(prediction, observed: str):
    """"identical", "similar" or "different" against what the two runs did."""
    return check_prediction(prediction, ("identical", "similar", "different"), observed, "the runs are",
                            hint="compare the two runs' steps and losses printed above, episode by episode")


@exercise_check
def check_ex_05_4(answer, checks):
    """What keeping the last checked weights instead of best.pt cost on the validation starts:
    the best check's mean explored m² minus the last check's (0 if the last is the best)."""
    if answer is None:
        return False, NOT_DONE
    best = max(c["explored_m2_mean"] for c in checks)
    expected = best - checks[-1]["explored_m2_mean"]
    if not is_number(answer):
        return False, f"{answer!r} is not a number of m²"
    if abs(answer - expected) > 1e-6:
        return wrong(f"{answer!r} m² is not the best check's score minus the last check's"
                     + (" (the sign: best minus last is never negative)" if answer < 0 else ""),
                     hint="the best check is the one with the largest explored_m2_mean; the last is checks[-1]",
                     answer=f"{expected:.2f} m²")
    return True, f"{expected:.2f} m² (best check {best:.2f}, last check {checks[-1]['explored_m2_mean']:.2f})"


# --- the runs the notebook's sections share: planned cheaply in the set-up, made once ----------


@dataclasses.dataclass(frozen=True)
class RunPlan:
    """Where the notebook's runs come from: `mode` (the header's table), the folder `out`, the
    `seeds` and the run's config `cfg`. Hashable, so the functions below memoise on it."""
    mode: str
    out: Path
    seeds: tuple
    cfg: object


_SCRATCH: list = []   # quick mode without a reference run: temporary folders, removed at exit


@functools.lru_cache(maxsize=4)
def run_plan(quick: bool, retrain: bool = False, train_episodes: int = 150) -> RunPlan:
    """The plan of the header's table, without training: the reference run (quick: its first 2
    seeds) unless `retrain` or there is none; else 2 seeds of `config.quick()` in a temporary
    folder (quick) or `train_episodes` episodes of the paper's protocol in runs/ (full).
    Memoised, so that every section gets the same plan (and the same temporary folder)."""
    from explore_kit import config
    from explore_kit.store import reference

    if not is_int(train_episodes) or train_episodes < 1:
        raise ValueError(f"train_episodes must be an int >= 1, not {train_episodes!r}.")
    if reference.has_reference() and not retrain:
        out = reference.RESULTS_DIR
        seeds = tuple(json.loads((out / "summary.json").read_text())["seeds"])
        cfg = config.from_dict(json.loads((out / "manifest.json").read_text())["config"])   # the run's own preset
        if quick:                    # the tests: 2 of the reference run's seeds, fewer greedy re-runs
            return RunPlan("reference run (quick: 2 seeds)", out, seeds[:2], cfg)
        return RunPlan("reference run", out, seeds, cfg)
    if quick:
        _SCRATCH.append(tempfile.TemporaryDirectory(prefix="explore_kit_05_"))
        return RunPlan("quick", Path(_SCRATCH[-1].name), (0, 1), config.quick())
    paper = config.paper()
    decay = round(paper.agent.epsilon_decay_episodes * train_episodes / paper.episodes)
    cfg = dataclasses.replace(paper, episodes=train_episodes,
                              agent=dataclasses.replace(paper.agent, epsilon_decay_episodes=decay))
    digest = hashlib.sha1(json.dumps(cfg.to_dict(), sort_keys=True).encode()).hexdigest()[:8]
    return RunPlan("short training", Path("runs") / f"notebooks_{train_episodes}ep_{digest}", (0, 1), cfg)


@functools.lru_cache(maxsize=4)
def random_baseline(cfg, episodes: int, seed: int = 0) -> tuple:
    """`train.random_policy_baseline` on Map-1 with the runs' config: one row per episode
    (steps of 0.1 s, explored m², ...). Memoised by arguments."""
    from explore_kit.learn import train

    return tuple(train.random_policy_baseline("map1", episodes=episodes, seed=seed, config=cfg))


def last_mean(rows: list[dict], key: str, last: int) -> float:
    """Mean of `key` over the last `last` log rows of one run (steps, m², ...)."""
    if not is_int(last) or last < 1:
        raise ValueError(f"last must be an int >= 1, not {last!r}.")
    return float(np.mean([row[key] for row in rows[-last:]]))


def paper_pick(rows: list[dict]) -> dict:
    """The log row whose weights became best_paper.pt: the most steps, ties by explored area, the first such."""
    return max(rows, key=lambda r: (r["steps"], r["coverage"]))


def validation_pick(checks: list[dict]) -> dict:
    """The validation row whose weights became best.pt: the highest mean explored area, the first such."""
    return max(checks, key=lambda c: c["explored_m2_mean"])


MIN_PAIRED = intervals.MIN_PAIRED_SAMPLES
"""Fewer paired samples than this (seeds, or runs): no verdict, "too few to decide"."""


def verdict(x, y, name_x: str, name_y: str, what: str, paired: bool = False) -> str:
    """'name_x <what>' / 'name_y <what>' / 'not decided' from the 95 % bootstrap interval of
    mean(x) - mean(y) (paired or over independent samples), with the interval; 'too few to
    decide' with fewer than MIN_PAIRED samples on either side."""
    n = min(len(x), len(y))
    diff, lo, hi = intervals.difference_ci(np.asarray(x, float), np.asarray(y, float), paired=paired)
    word = intervals.too_few(n) or (f"{name_x if diff > 0 else name_y} {what}"
                                    if intervals.decided(lo, hi, n) else "not decided")
    return f"{word} ({diff:+.1f} [{lo:+.1f}, {hi:+.1f}])"
