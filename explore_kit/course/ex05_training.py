"""The checks of notebooks/05_training.ipynb's exercises (`check_ex_05_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import numpy as np

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, check_prediction, is_int, is_number


@exercise_check
def check_ex_05_1(answer, train_runs: dict):
    """Fraction of training episodes that ended in a collision, per reward, over all seeds."""
    if answer is None or not isinstance(answer, dict) or None in answer.values():
        return False, NOT_DONE
    parts = []
    for reward, runs in train_runs.items():
        expected = float(np.mean([row["return_extrinsic"] < 0 for rows in runs for row in rows]))
        got = answer.get(reward)
        if not is_number(got) or abs(got - expected) > 1e-9:
            return False, f"{reward}: {got!r} is not the fraction of episodes that collided"
        parts.append(f"{reward} {expected:.3f}")
    return True, ", ".join(parts)


@exercise_check
def check_ex_05_2(answer, train_runs: dict, random_max_steps: int):
    """How many training runs have a longest episode no longer than the longest random one."""
    if answer is None:
        return False, NOT_DONE
    expected = sum(max(row["steps"] for row in rows) <= random_max_steps
                   for runs in train_runs.values() for rows in runs)
    total = sum(len(runs) for runs in train_runs.values())
    if not is_int(answer) or answer != expected:
        return False, f"{answer!r} is not the count of such runs (of {total})"
    return True, f"{expected} of {total} runs"


@exercise_check
def check_ex_05_3(prediction, observed: str):
    """"identical", "similar" or "different" against what the two runs did."""
    return check_prediction(prediction, ("identical", "similar", "different"), observed, "the runs are")


@exercise_check
def check_ex_05_4(answer, checks):
    """What keeping the last checked weights instead of best.pt cost on the validation starts:
    the best check's mean explored m² minus the last check's (0 if the last is the best)."""
    if answer is None:
        return False, NOT_DONE
    best = max(c["explored_m2_mean"] for c in checks)
    expected = best - checks[-1]["explored_m2_mean"]
    if not is_number(answer) or abs(answer - expected) > 1e-6:
        return False, f"{answer!r} m² is not the best check's score minus the last check's"
    return True, f"{expected:.2f} m² (best check {best:.2f}, last check {checks[-1]['explored_m2_mean']:.2f})"
