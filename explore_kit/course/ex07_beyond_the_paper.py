"""The checks of notebooks/07_beyond_the_paper.ipynb's exercises (`check_ex_07_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import torch

from explore_kit.evaluate import intervals
from explore_kit.course.scoreboard import NOT_DONE, exercise_check, is_number, wrong


@exercise_check
def check_ex_07_1(my_rnd_reward: Callable, rnd, next_obs):
    """RND's reward by hand, my_rnd_reward(f_out, g_out) -> one value per transition, against
    `rnd.RND.errors` on the same next scans (B, 200)."""
    next_obs = torch.as_tensor(next_obs, dtype=torch.float32)
    with torch.no_grad():
        f_out, g_out = rnd.predictor(next_obs).numpy(), rnd.target(next_obs).numpy()
    answer = my_rnd_reward(f_out, g_out)
    if answer is None:
        return False, NOT_DONE
    answer = np.asarray(answer, dtype=np.float64)
    expected = rnd.errors(next_obs).numpy().astype(np.float64)
    if answer.shape != expected.shape:
        return False, f"one reward per transition: expected shape {expected.shape}, got {answer.shape}"
    if not np.all(np.isfinite(answer)):
        return False, "some of its rewards are NaN or infinite"
    if not np.allclose(answer, expected, rtol=1e-4, atol=1e-9):
        worst = int(np.argmax(np.abs(answer - expected)))
        ratio = float(np.nanmedian(answer / np.where(expected == 0, np.nan, expected)))
        why = (f" (about {ratio:.0f} times RND's: a sum where RND takes a mean?)" if ratio > 1.5 else
               " (mean or sum? of what, squared? over which axis?)")
        return wrong(f"transition {worst}: yours is {answer[worst]:.3g}, not RND.errors'{why}",
                     hint="per transition (row): the mean over the output features of (f_out - g_out) squared",
                     answer="((f_out - g_out) ** 2).mean(axis=1)")
    return True, f"equal to RND.errors on all {len(expected)} transitions (mean {expected.mean():.3g})"


def discounted_bonus(r_int: float, scale: float, gamma: float, steps: int = 20_000) -> float:
    """sum over t < steps of gamma^t * scale * r_int: the bonus a robot that never collides
    collects, summed term by term (what check_ex_07_2 compares with)."""
    return float(np.sum(scale * r_int * gamma ** np.arange(steps)))


@exercise_check
def check_ex_07_2(my_bonus: Callable, cases=((0.01, 10.0, 0.99), (0.02, 100.0, 0.9), (0.5, 1.0, 0.95))):
    """my_bonus(r_int, scale, gamma): the discounted value of a constant intrinsic reward over an
    endless collision-free life, against the term-by-term sum on three cases."""
    for r_int, scale, gamma in cases:
        answer = my_bonus(r_int, scale, gamma)
        if answer is None:
            return False, NOT_DONE
        expected = discounted_bonus(r_int, scale, gamma)
        if not is_number(answer):
            return False, f"r_int={r_int}, scale={scale}, gamma={gamma}: {answer!r} is not a number"
        if not math.isclose(answer, expected, rel_tol=1e-3):
            return wrong(f"r_int={r_int}, scale={scale}, gamma={gamma}: yours {answer!r} is not the sum of "
                         f"gamma^t * scale * r_int over an endless life (it is "
                         + ("smaller" if answer > expected else "larger") + ")",
                         hint="a geometric series: sum over t of gamma^t is 1 / (1 - gamma)",
                         answer="scale * r_int / (1 - gamma)")
    return True, f"for the paper's 0.01 per step, scale 10, gamma 0.99: {discounted_bonus(0.01, 10, 0.99):.2f}"


@exercise_check
def check_ex_07_3(answer, table, map_name: str = "map2", baseline: str = "reflex"):
    """(the study's arm with the highest IQM on map_name, whether its difference over the
    baseline is decided), against the study's table (study.json's "table")."""
    if answer is None or not isinstance(answer, (tuple, list)) or len(answer) != 2 or None in answer:
        return False, NOT_DONE
    arm, decided = answer
    if not isinstance(decided, (bool, np.bool_)):
        return False, f"the second part, {decided!r}, is not True or False"
    lines = [t for t in table if t["map"] == map_name and t["iqm_m2"] is not None]
    best = max(lines, key=lambda t: t["iqm_m2"])
    diff, low, high = best[f"diff_over_{baseline}"]
    is_decided = bool(best[f"decided_over_{baseline}"])
    answer_text = (f"{best['arm']}; {best['arm']} − {baseline} = {diff:+.1f} m² [{low:+.1f}, {high:+.1f}], "
                   f"{'decided' if is_decided else 'not decided'}")
    if arm != best["arm"]:
        return wrong(f"{arm!r} is not the arm with the highest IQM on {map_name}",
                     hint=f"the study's table, rows of {map_name}: the largest iqm_m2", answer=answer_text)
    if bool(decided) is not is_decided:
        return wrong(f"the arm is right; whether {arm} − {baseline} is decided is not",
                     hint=f"the interval of diff_over_{baseline}: decided means it does not hold 0",
                     answer=answer_text)
    return True, (f"{arm}; {arm} − {baseline} = {diff:+.1f} m² [{low:+.1f}, {high:+.1f}] is "
                  f"{'decided' if decided else 'not decided'}")


# --- the study's finding, printed from its intervals (section 3) -------------------------------

MIN_PAIRED = intervals.MIN_PAIRED_SAMPLES
"""Fewer seeds or fewer test starts than this: no verdict is printed ("too few to decide")."""


def too_few_to_decide(result: dict) -> str | None:
    """Why a study's differences must not be read as verdicts (fewer than MIN_PAIRED seeds or
    test starts per map), or None when there are enough."""
    seeds, starts = len(result["seeds"]), int(result["config"]["eval_episodes"])
    if seeds < MIN_PAIRED or starts < MIN_PAIRED:
        return f"too few to decide: {seeds} seeds x {starts} starts (a verdict needs at least {MIN_PAIRED} of each)"
    return None


def interval(values) -> str:
    """[difference, low, high] in m² as '+d m² [+lo, +hi]'."""
    d, lo, hi = values
    return f"{d:+.1f} m² [{lo:+.1f}, {hi:+.1f}]"


def finding(result: dict, other: str) -> list[str]:
    """Per map, one markdown line: the arms whose difference over `other` (an arm or a baseline)
    is decided and positive, then the best arm's (by IQM) difference with its 95 % interval.
    With too few seeds or starts the line says so instead of naming arms."""
    if other not in ("extrinsic", *result["baselines"]):
        raise ValueError(f"{other!r} is neither 'extrinsic' nor one of the study's baselines {result['baselines']}.")
    few = too_few_to_decide(result)
    lines = []
    for map_name in result["maps"]:
        table = [t for t in result["table"] if t["map"] == map_name and t["arm"] != other]
        ahead = [t["arm"] for t in table if t.get(f"decided_over_{other}") and t[f"diff_over_{other}"][0] > 0]
        best = max(table, key=lambda t: t["iqm_m2"] if t["iqm_m2"] is not None else t["mean_m2"])
        verdict = few or f"decidedly ahead of {other}: {', '.join(ahead) or 'no arm'}"
        lines.append(f"- {map_name}: {verdict}; the highest IQM, {best['arm']}, − {other} = "
                     f"{interval(best[f'diff_over_{other}'])}")
    return lines


def ahead_everywhere(result: dict, other: str = "reflex") -> list[str] | str:
    """The arms whose difference over `other` is decided and positive on every test map, or
    the too-few-to-decide sentence."""
    few = too_few_to_decide(result)
    if few:
        return few
    return [arm for arm in result["arms"] if all(
        t.get(f"decided_over_{other}") and t[f"diff_over_{other}"][0] > 0
        for t in result["table"] if t["arm"] == arm)]
