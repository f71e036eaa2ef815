"""The checks of notebooks/02_rl_loop.ipynb's exercises (`check_ex_02_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import math
from typing import Callable



from explore_kit.course.scoreboard import NOT_DONE, exercise_check, is_int, is_number


@exercise_check
def check_ex_02_1(discounted_return: Callable, rewards, gamma: float, g0: float):
    """discounted_return(rewards, gamma) on hand-made sequences and on the real episode."""
    cases = [([1, 1, 1], 0.5, 1.75), ([0, 0, -100], 0.9, -81.0), ([], 0.99, 0.0),
             ([2.0], 0.3, 2.0), (list(rewards), gamma, g0)]
    for seq, g, expected in cases:
        got = discounted_return(seq, g)
        if not is_number(got):
            return False, f"discounted_return({seq[:5]}..., {g}) returned {got!r}, not a number"
        if not math.isclose(got, expected, rel_tol=1e-6, abs_tol=1e-9):
            shown = seq if len(seq) <= 5 else f"the episode's {len(seq)} rewards"
            return False, f"discounted_return({shown}, {g}) = {got:.4f}, Eq. 1 gives {expected:.4f}"
    return True, f"Eq. 1 on 5 sequences, the episode's G_0 = {g0:.4f}"


@exercise_check
def check_ex_02_2(answer, gamma: float):
    """n with gamma**n >= 0.5 > gamma**(n + 1)."""
    if answer is None:
        return False, NOT_DONE
    if not is_int(answer) or answer < 0:
        return False, f"{answer!r} is not a number of steps"
    if not gamma**answer >= 0.5 > gamma**(answer + 1):
        return False, f"{gamma}**{answer} = {gamma**answer:.3f}, {gamma}**{answer + 1} = {gamma**(answer + 1):.3f}"
    return True, f"{answer} steps = {answer * 0.1:.1f} s of driving"


@exercise_check
def check_ex_02_3(answer, mean_steps: dict):
    """answer[map] = mean steps from the map's start minus mean steps from random starts, as
    measured; mean_steps[(map, protocol)] with protocol "map start" or "random starts"."""
    if answer is None or not isinstance(answer, dict) or None in answer.values():
        return False, NOT_DONE
    maps = sorted({m for m, _ in mean_steps})
    for m in maps:
        expected = mean_steps[(m, "map start")] - mean_steps[(m, "random starts")]
        if m not in answer or not is_number(answer[m]):
            return False, f"no number for {m!r}"
        if abs(answer[m] - expected) > 0.05:
            return False, f"{m}: {answer[m]:+.1f} steps; the table gives {expected:+.1f}"
    return True, ", ".join(f"{m}: {answer[m]:+.1f} steps" for m in maps)


def _always_left(obs):
    return 1


def explorer(obs):
    """Drive on while nothing is within 1.0 m ahead (beams 80-119, about ±18°), else turn to
    the roomier side: lasts all 400 steps from Map-1's start in both worlds (notebook 02,
    Exercise 4; at 0.75 m it grazes a wall at step 329 in the twin, not in pybullet)."""
    if obs[80:120].min() >= 0.20:
        return 0
    return 1 if obs[100:].mean() > obs[:100].mean() else 2


def replay_return(env, act, reward_fn, seed: int = 0):
    """One episode of `act` from the env's start; (return under reward_fn, Eq. 8 return)."""
    obs, info = env.reset(seed=seed)
    ret, ret_eq8, done = 0.0, 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        r = reward_fn(info)
        if not is_number(r):
            raise TypeError(f"the reward of a step is {r!r}, not a number")
        ret += r
        ret_eq8 += reward
        done = terminated or truncated
    return ret, ret_eq8


@exercise_check
def check_ex_02_4(r_explore: Callable, env):
    """Under r_explore the explorer's return beats always-left's (Eq. 8 gives both 0)."""
    spin, eq8_spin = replay_return(env, _always_left, r_explore)
    ours, eq8_ours = replay_return(env, explorer, r_explore)
    if not ours > spin:
        return False, (f"always left earns {spin:.2f}, the explorer {ours:.2f} (Eq. 8: "
                       f"{eq8_spin} and {eq8_ours}): your reward does not tell them apart")
    return True, f"always left {spin:.2f}, explorer {ours:.2f} (Eq. 8: {eq8_spin} and {eq8_ours})"
