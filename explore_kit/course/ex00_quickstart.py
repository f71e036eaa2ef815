"""The checks of notebooks/00_quickstart.ipynb's exercises (`check_ex_00_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import numpy as np

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, is_int


@exercise_check
def check_ex_00_1(answer, trained_on: str):
    """The name of the map the policy was trained on (the run's config.json says it)."""
    if answer is None:
        return False, NOT_DONE
    if answer != trained_on:
        return False, f"the policy was not trained on {answer!r}: look at its run's config.json"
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
        return False, f"start {answer} explored {explored[answer]:.1f} m²; another explored less"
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
        return False, f"episode {answer} lasted {steps[answer]} steps; one is shorter"
    return True, f"episode {answer}: {steps[answer]} steps, the shortest"
