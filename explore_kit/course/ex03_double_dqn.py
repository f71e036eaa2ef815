"""The checks of notebooks/03_double_dqn.ipynb's exercises (`check_ex_03_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, check_prediction, is_number, wrong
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
    if answer is None or (isinstance(answer, (tuple, list)) and None in answer):
        return False, NOT_DONE
    if not isinstance(answer, (tuple, list)) or len(answer) != 2:
        return False, f"{answer!r}: give two numbers, (Y_DQN, Y_DDQN)"
    y_dqn, y_ddqn = answer
    lib_dqn, lib_ddqn = (float(v[0]) for v in library_targets(q_online, q_target, reward, gamma))
    target = (f"Y_DQN = R + gamma * max Q_target(s') = {lib_dqn:.4f}; Y_DDQN = R + gamma * "
              f"Q_target(s', argmax Q_online(s')) = {lib_ddqn:.4f}")
    hint = ("Eq. 6 takes the target net's largest value; Eq. 7 lets the online net pick the action "
            "and the target net value it; both add R and multiply by gamma")
    for name, eq, got, lib, other in (("DQN", "Eq. 6", y_dqn, lib_dqn, lib_ddqn),
                                      ("Double DQN", "Eq. 7", y_ddqn, lib_ddqn, lib_dqn)):
        if not is_number(got):
            return False, f"the {name} target {got!r} is not a number"
        if abs(got - lib) > 1e-4:
            swapped = abs(got - other) <= 1e-4
            return wrong(f"the {name} target: {got!r} is not what {eq} gives"
                         + (" (it is the other equation's target: swapped?)" if swapped else ""),
                         hint=hint, answer=target)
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
        return wrong(f"{answer:.3f} σ is off by more than {tolerance} σ (simulate it: max of 3 draws, many times)",
                     hint=("np.random.default_rng(0).standard_normal((100_000, 3)).max(axis=1).mean(): "
                           "the mean of the largest of 3 draws, in units of sigma; it is "
                           + ("smaller" if answer > truth else "larger") + " than your number"),
                     answer=f"{truth:.3f} σ (3 / (2 sqrt(pi)) = {3 / (2 * np.sqrt(np.pi)):.3f})")
    return True, f"{answer:.3f} σ; a simulation of 400,000 draws gives {truth:.3f} σ"


@exercise_check
def check_ex_03_2(answer, measured: str):
    """The prediction "dqn", "double" or "not decided" against the experiment's verdict."""
    return check_prediction(answer, ("dqn", "double", "not decided"), measured, "the experiment says",
                            hint=("read the interval of DQN's minus Double DQN's overestimation: if it holds 0 "
                                  "nothing is decided; else its sign says which overestimates more"))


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
            return wrong("its gaps are not Eq. 6 minus Eq. 7 of the library on random Q-values"
                         + (" (and not 0 where the two nets agree)" if a is same else ""),
                         hint=("per row: the target net's max, minus the target net's value at the action "
                               "the online net picks (argmax of q_online_next)"),
                         answer=("q_target_next.max(axis=1) - q_target_next[np.arange(len(q_online_next)), "
                                 "q_online_next.argmax(axis=1)]"))
    return True, "Eq. 6 − Eq. 7 of the library on 40 rows, 0 where the two nets are equal"
