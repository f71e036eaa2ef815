"""The checks of notebooks/04_curiosity.ipynb's exercises (`check_ex_04_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, check_prediction, is_number, wrong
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
            if not is_number(got):
                return False, f"{name} gives {got!r}, not a number"
            if not np.isclose(got, expected, rtol=1e-4, atol=1e-7):
                return wrong(f"{name} gives {got:.6f}, which is not Eq. 9 ({error}) on "
                             + ("the notebook's transition" if p is pairs[0][0] else "a random transition"),
                             hint=("mse: the mean over the 200 beams of (pred - target) squared; signed: "
                                   "the sum over the beams of (pred - target), divided by the number of beams"),
                             answer=("np.mean((pred - target) ** 2) and np.sum(pred - target) / len(target)"))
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
    if not bool(torch.isfinite(bad).all()):
        return False, "bad_pred holds NaN or infinite ranges: a prediction is 200 finite numbers"
    mse, signed = float(prediction_error(bad, target, "mse")), float(prediction_error(bad, target, "signed"))
    answer = "next_obs + 0.2 * torch.where(torch.arange(200) < 100, 1.0, -1.0): +0.2 on half the beams, -0.2 on the others"
    if mse < 0.04 - 1e-6:
        return wrong(f"its squared error is {mse:.4f}: not wrong enough (at least 0.04)",
                     hint="be 0.2 off on every beam, too far on some and too short on as many others", answer=answer)
    if abs(signed) >= 1e-5:
        return wrong(f"its signed error is {signed:+.5f}, not 0",
                     hint="the signed errors must cancel: as much too far on some beams as too short on others",
                     answer=answer)
    return True, f"squared error {mse:.3f}, signed {signed:+.1e}: Eq. 9 as printed calls it perfect"


@exercise_check
def check_ex_04_3(answer, ratios: dict):
    """"grows" or "shrinks": the trend of the Map-2 / familiar error ratio (mean over seeds)
    from the smallest to the largest memory."""
    sizes = sorted(ratios)
    small, large = float(np.mean(ratios[sizes[0]])), float(np.mean(ratios[sizes[-1]]))
    measured = "grows" if large > small else "shrinks"
    verdict = check_prediction(answer, ("grows", "shrinks"), measured, "the ratio",
                               hint=(f"compare the mean ratio over seeds with {sizes[0]} transitions "
                                     f"and with {sizes[-1]}, in the table above"))
    if verdict[0]:
        return True, f"{small:.1f}x with {sizes[0]} transitions, {large:.1f}x with {sizes[-1]}"
    return verdict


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
    return check_prediction(answer, ("map2", "unseen_map1", "not decided"), held_out_verdict(map2_error, unseen_error),
                            "the interval over seeds says",
                            hint=("the 95 % interval of the paired difference over seeds (intervals.difference_ci): "
                                  "if it holds 0 nothing is decided, else its sign says which set"))
