"""The checks of notebooks/00_quickstart.ipynb's exercises (`check_ex_00_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import numpy as np

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, is_int, wrong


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
