"""The checks of notebooks/04_curiosity.ipynb's exercises (`check_ex_04_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, choice_error, is_number
from explore_kit.evaluate import intervals
from explore_kit.learn.curiosity import prediction_error


@exercise_check
def check_ex_04_1(my_mse: Callable, my_signed: Callable, pred, target, seed: int = 0):
    """Both forms of Eq. 9 in numpy, against `curiosity.prediction_error`."""
    rng = np.random.default_rng(seed)
    pairs = [(np.asarray(pred, dtype=np.float32), np.asarray(target, dtype=np.float32)),
             (rng.random(200, dtype=np.float32), rng.random(200, dtype=np.float32))]
    for p, t in pairs:
        for name, fn, error in (("my_eq9_mse", my_mse, "mse"), ("my_eq9_signed", my_signed, "signed")):
            got = fn(p, t)
            if got is None:
                return False, NOT_DONE
            expected = float(prediction_error(torch.from_numpy(p), torch.from_numpy(t), error))
            if not is_number(got) or not np.isclose(got, expected, rtol=1e-4, atol=1e-7):
                return False, f"{name} gives {got!r}, Eq. 9 ({error}) gives {expected:.6f}"
    return True, "both forms agree with prediction_error on two transitions"


@exercise_check
def check_ex_04_2(bad_pred, next_obs):
    """A prediction with squared error >= 0.04 whose signed Eq. 9 is 0."""
    if bad_pred is None:
        return False, NOT_DONE
    bad = torch.as_tensor(bad_pred, dtype=torch.float32)
    target = torch.as_tensor(next_obs, dtype=torch.float32)
    if bad.shape != target.shape:
        return False, f"bad_pred has shape {tuple(bad.shape)}; it needs {tuple(target.shape)} ranges"
    mse, signed = float(prediction_error(bad, target, "mse")), float(prediction_error(bad, target, "signed"))
    if mse < 0.04 - 1e-6:
        return False, f"its squared error is {mse:.4f}: not wrong enough (at least 0.04)"
    if abs(signed) >= 1e-5:
        return False, f"its signed error is {signed:+.5f}, not 0"
    return True, f"squared error {mse:.3f}, signed {signed:+.1e}: Eq. 9 as printed calls it perfect"


@exercise_check
def check_ex_04_3(answer, ratios: dict):
    """"grows" or "shrinks": the trend of the Map-2 / familiar error ratio (mean over seeds)
    from the smallest to the largest memory."""
    error = choice_error(answer, ("grows", "shrinks"))
    if error:
        return False, error
    sizes = sorted(ratios)
    small, large = float(np.mean(ratios[sizes[0]])), float(np.mean(ratios[sizes[-1]]))
    measured = "grows" if large > small else "shrinks"
    if answer != measured:
        return False, f"the ratio {measured}: {small:.1f}x with {sizes[0]} transitions, {large:.1f}x with {sizes[-1]}"
    return True, f"{small:.1f}x with {sizes[0]} transitions, {large:.1f}x with {sizes[-1]}"


def held_out_verdict(map2_error, unseen_error) -> str:
    """"map2", "unseen_map1" or "not decided": which held-out set the forward model errs more
    on, from the 95 % interval of the paired difference over seeds."""
    diff, lo, hi = intervals.difference_ci(np.asarray(map2_error, float), np.asarray(unseen_error, float), paired=True)
    if not intervals.decided(lo, hi):
        return "not decided"
    return "map2" if diff > 0 else "unseen_map1"


@exercise_check
def check_ex_04_4(answer, map2_error, unseen_error):
    """Which held-out set earns more curiosity at the end, with intervals over seeds."""
    error = choice_error(answer, ("map2", "unseen_map1", "not decided"))
    if error:
        return False, error
    measured = held_out_verdict(map2_error, unseen_error)
    if answer != measured:
        return False, f"you said {answer!r}; the interval over seeds says {measured!r}"
    return True, f"the interval over seeds says {measured!r}"
