"""The checks of notebooks/05_training.ipynb's exercises (`check_ex_05_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import numpy as np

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
