"""The checks of notebooks/03_double_dqn.ipynb's exercises (`check_ex_03_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, check_prediction, is_number
from explore_kit.learn.agent import double_dqn_target, dqn_target
from explore_kit.learn.nets import QNetwork


def _table_net(q_rows):
    """A QNetwork without hidden layers whose output on one-hot input i is q_rows[i]."""
    q = torch.as_tensor(np.asarray(q_rows, dtype=np.float32))
    net = QNetwork(q.shape[0], q.shape[1], hidden_sizes=(), generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        net.layers[0].weight.copy_(q.T)
        net.layers[0].bias.zero_()
    return net


def library_targets(q_online, q_target, reward, gamma, done=0.0):
    """(Eq. 6, Eq. 7) from the library for rows of next-state Q-values."""
    q_online, q_target = np.atleast_2d(q_online), np.atleast_2d(q_target)
    n = len(q_online)
    eye = torch.eye(n)
    r, d = torch.full((n,), float(reward)), torch.full((n,), float(done))
    online, target = _table_net(q_online), _table_net(q_target)
    return (dqn_target(target, r, eye, d, gamma).numpy(),
            double_dqn_target(online, target, r, eye, d, gamma).numpy())


@exercise_check
def check_ex_03_3(answer, q_online=(5.0, 2.0, 4.0), q_target=(1.0, 6.0, 3.0), reward=-1.0, gamma=0.99):
    """(Y_DQN, Y_DDQN) by hand against the library."""
    if answer is None or None in answer:
        return False, NOT_DONE
    y_dqn, y_ddqn = answer
    lib_dqn, lib_ddqn = (float(v[0]) for v in library_targets(q_online, q_target, reward, gamma))
    if not is_number(y_dqn) or abs(y_dqn - lib_dqn) > 1e-4:
        return False, f"the DQN target: {y_dqn!r} is not what Eq. 6 gives"
    if not is_number(y_ddqn) or abs(y_ddqn - lib_ddqn) > 1e-4:
        return False, f"the Double DQN target: {y_ddqn!r} is not what Eq. 7 gives"
    return True, f"Eq. 6 gives {lib_dqn:.4f}, Eq. 7 gives {lib_ddqn:.4f}"


def expected_max_of_normals(k: int, draws: int = 400_000, seed: int = 1) -> float:
    """E[max of k independent N(0, 1)], by simulation."""
    return float(np.random.default_rng(seed).standard_normal((draws, k)).max(axis=1).mean())


@exercise_check
def check_ex_03_1(answer, tolerance: float = 0.05):
    """The predicted bias E[max of 3 N(0, 1)] in units of sigma."""
    if answer is None:
        return False, NOT_DONE
    if not is_number(answer):
        return False, f"{answer!r} is not a number"
    truth = expected_max_of_normals(3)
    if abs(answer - truth) > tolerance:
        return False, f"{answer:.3f} σ is off by more than {tolerance} σ (simulate it: max of 3 draws, many times)"
    return True, f"{answer:.3f} σ; a simulation of 400,000 draws gives {truth:.3f} σ"


@exercise_check
def check_ex_03_2(answer, measured: str):
    """The prediction "dqn", "double" or "not decided" against the experiment's verdict."""
    return check_prediction(answer, ("dqn", "double", "not decided"), measured, "the experiment says")


@exercise_check
def check_ex_03_4(target_gap: Callable, seed: int = 0):
    """target_gap(q_online_next, q_target_next) = Eq. 6 minus Eq. 7 per row (R = 0, gamma = 1,
    not terminal), on random Q-values and on a case where the nets agree."""
    rng = np.random.default_rng(seed)
    q_on, q_ta = rng.normal(size=(32, 3)), rng.normal(size=(32, 3))
    same = rng.normal(size=(8, 3))
    for a, b in ((q_on, q_ta), (same, same)):
        y6, y7 = library_targets(a, b, reward=0.0, gamma=1.0)
        got = np.asarray(target_gap(a, b), dtype=float)
        if got.shape != y6.shape:
            return False, f"it returned shape {got.shape}; one gap per row, {y6.shape}"
        if not np.allclose(got, y6 - y7, atol=1e-5):
            return False, "its gaps are not Eq. 6 minus Eq. 7 of the library on random Q-values"
    return True, "Eq. 6 − Eq. 7 of the library on 40 rows, 0 where the two nets are equal"
