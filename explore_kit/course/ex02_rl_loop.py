"""The checks of notebooks/02_rl_loop.ipynb's exercises (`check_ex_02_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import functools
import math
from typing import Callable

import numpy as np

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, is_int, is_number, wrong


RETURN_ANSWER = "sum(gamma**k * r for k, r in enumerate(rewards)): the k-th reward discounted k times"


def _return_mistake(seq, gamma, got) -> str:
    """What a wrong discounted return most likely did (a hint that does not give the value)."""
    if seq and math.isclose(got, sum(seq), rel_tol=1e-6, abs_tol=1e-9):
        return "that is the plain sum: Eq. 1 discounts the k-th reward by gamma**k"
    if seq and math.isclose(got, sum(gamma ** (k + 1) * r for k, r in enumerate(seq)), rel_tol=1e-6, abs_tol=1e-9):
        return "off by one: the first reward is not discounted (gamma**0 = 1)"
    if seq and math.isclose(got, sum(gamma ** (len(seq) - 1 - k) * r for k, r in enumerate(seq)),
                            rel_tol=1e-6, abs_tol=1e-9):
        return "the discount runs the wrong way: the first reward is the least discounted"
    return "each reward r_k counts gamma**k times"


@exercise_check
def check_ex_02_1(discounted_return: Callable, rewards, gamma: float, g0: float):
    """discounted_return(rewards, gamma) on hand-made sequences and on the real episode."""
    cases = [([1, 1, 1], 0.5, 1.75), ([0, 0, -100], 0.9, -81.0), ([], 0.99, 0.0),
             ([2.0], 0.3, 2.0), ([3.0, -1.0, 0.0, 2.0], 0.8, 3.0 - 0.8 + 2.0 * 0.8 ** 3),
             (list(rewards), gamma, g0)]
    for seq, g, expected in cases:
        got = discounted_return(seq, g)
        if not is_number(got):
            return False, f"discounted_return({seq[:5]}..., {g}) returned {got!r}, not a number"
        if not math.isclose(got, expected, rel_tol=1e-6, abs_tol=1e-9):
            shown = seq if len(seq) <= 5 else f"the episode's {len(seq)} rewards"
            return wrong(f"discounted_return({shown}, {g}) = {got:.4f} is not Eq. 1: {_return_mistake(seq, g, got)}",
                         hint="write out G_0 = r_0 + gamma * r_1 + gamma**2 * r_2 + ... for [1, 1, 1] and gamma 0.5 by hand",
                         answer=RETURN_ANSWER)
    return True, f"Eq. 1 on 6 sequences, the episode's G_0 = {g0:.4f}"


@exercise_check
def check_ex_02_2(answer, gamma: float):
    """n with gamma**n >= 0.5 > gamma**(n + 1)."""
    if answer is None:
        return False, NOT_DONE
    if isinstance(answer, float) and answer.is_integer():
        return False, f"{answer!r}: give a whole number of steps as an int (int(...) or math.floor)"
    if not is_int(answer) or answer < 0:
        return False, f"{answer!r} is not a number of steps (an int >= 0)"
    if not gamma**answer >= 0.5 > gamma**(answer + 1):
        if gamma**answer < 0.5:
            why = f"{gamma}**{answer} = {gamma**answer:.3f} is already below 0.5: fewer steps"
        else:
            why = f"{gamma}**{answer + 1} = {gamma**(answer + 1):.3f} is still at least 0.5: more steps"
        n = math.floor(math.log(0.5) / math.log(gamma))
        return wrong(why, hint="solve gamma**n = 0.5 for n with logarithms, then round down",
                     answer=f"{n} (math.floor(math.log(0.5) / math.log(gamma)))")
    return True, f"{answer} steps = {answer * 0.1:.1f} s of driving"


@exercise_check
def check_ex_02_3(answer, mean_steps: dict):
    """answer[map] = mean steps from the map's start minus mean steps from random starts, as
    measured; mean_steps[(map, protocol)] with protocol "map start" or "random starts"."""
    if answer is None or not isinstance(answer, dict) or None in answer.values():
        return False, NOT_DONE
    maps = sorted({m for m, _ in mean_steps})
    expected = {m: mean_steps[(m, "map start")] - mean_steps[(m, "random starts")] for m in maps}
    for m in maps:
        if m not in answer or not is_number(answer[m]):
            return False, f"no number for {m!r}"
        if abs(answer[m] - expected[m]) > 0.05:
            flipped = abs(answer[m] + expected[m]) <= 0.05
            return wrong(f"{m}: {answer[m]:+.1f} steps is not the map start's mean minus the random starts' mean"
                         + (" (the sign is the other way round)" if flipped else ""),
                         hint="read both means of the map from the table of section 3: mean steps, not explored area",
                         answer=", ".join(f"{k}: {v:+.1f} steps" for k, v in expected.items()))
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


def replay_return(env, act, reward_fn, seed: int = 0, shift=(0.0, 0.0)):
    """One episode of `act` from the env's start; (return under reward_fn, Eq. 8 return).
    shift: added to info["pose"]'s x and y before reward_fn sees it (the map's origin moved)."""
    ret, ret_eq8, _ = _replay(env, act, reward_fn, seed, shift)
    return ret, ret_eq8


def _replay(env, act, reward_fn, seed: int = 0, shift=(0.0, 0.0)):
    """replay_return and, per step, (reward under reward_fn, m² newly explored at that step)."""
    obs, info = env.reset(seed=seed)
    ret, ret_eq8, done, steps, area = 0.0, 0.0, False, [], info["coverage_m2"]
    while not done:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        seen = dict(info)
        seen["pose"] = tuple(float(v) + d for v, d in zip(info["pose"], (shift[0], shift[1], 0.0)))
        r = reward_fn(seen)
        if not is_number(r):
            raise TypeError(f"the reward of a step is {r!r}, not a number")
        ret += r
        ret_eq8 += reward
        steps.append((float(r), info["coverage_m2"] - area))
        area = info["coverage_m2"]
        done = terminated or truncated
    return ret, ret_eq8, steps


REWARD_ANSWER = ("the m² newly explored at this step, info[\"coverage_m2\"] minus its value at the step "
                 "before (kept in last_area, reset when info[\"step\"] == 1), minus 100 on a collision")
SHIFT_M = (37.0, -23.0)


@exercise_check
def check_ex_02_4(r_explore: Callable, env):
    """Under r_explore the explorer's return beats always-left's (Eq. 8 gives both 0); a step
    that sees nothing new earns nothing (so no reward for standing or for where the robot is,
    and no cumulative area); moving the map's origin changes nothing."""
    spin, eq8_spin, spin_steps = _replay(env, _always_left, r_explore)
    ours, eq8_ours, _ = _replay(env, explorer, r_explore)
    hint = ("what tells exploring from spinning is what the robot sees for the first time: the increase "
            "of info[\"coverage_m2\"] over the step (keep last step's value in last_area)")
    if not ours > spin:
        return wrong(f"always left earns {spin:.2f}, the explorer {ours:.2f} (Eq. 8: {eq8_spin} and "
                     f"{eq8_ours}): your reward does not tell them apart", hint=hint, answer=REWARD_ANSWER)
    idle = [r for r, gain in spin_steps[1:] if gain <= 0.0]   # the first step may earn the first view
    idle_total = float(sum(idle))
    if idle and idle_total > 1e-6 * max(1.0, abs(ours)):
        return wrong(f"spinning on the spot earns {idle_total:.2f} from its {len(idle)} steps that see nothing "
                     f"new: a step that explores nothing must earn nothing (is your reward the area so far, "
                     f"a constant, or where the robot is?)", hint=hint, answer=REWARD_ANSWER)
    shifted, _, _ = _replay(env, explorer, r_explore, shift=SHIFT_M)
    if not math.isclose(shifted, ours, rel_tol=1e-6, abs_tol=1e-6):
        return wrong(f"with the map's origin moved by {SHIFT_M} m the explorer earns {shifted:.2f}, not "
                     f"{ours:.2f}: your reward pays for where the robot is, not for what it has seen",
                     hint=hint, answer=REWARD_ANSWER)
    return True, (f"always left {spin:.2f}, explorer {ours:.2f} (Eq. 8: {eq8_spin} and {eq8_ours}); "
                  f"nothing for the {len(idle)} steps that see nothing new")


# --- what the notebook's sections share, memoised so that each section can bind it again -------


@functools.lru_cache(maxsize=8)
def random_episode(map_name: str = "map1", seed: int = 1) -> tuple[np.ndarray, bool]:
    """One episode of uniformly random actions from the map's start (env and action rng both
    seeded with `seed`): (the rewards r_1 ... r_T in the paper's units, terminated by a
    collision). Memoised: a second call with the same arguments costs nothing."""
    if not is_int(seed) or seed < 0:
        raise ValueError(f"seed must be an int >= 0, not {seed!r}.")
    from explore_kit.world.env import ExploreEnv

    env, rng = ExploreEnv(map_name), np.random.default_rng(seed)
    env.reset(seed=seed)
    rewards, done, terminated = [], False, False
    while not done:
        _, reward, terminated, truncated, _ = env.step(int(rng.integers(3)))
        rewards.append(float(reward))
        done = terminated or truncated
    out = np.array(rewards)
    out.setflags(write=False)
    return out, bool(terminated)


def collision_returns(steps: int, terminated: bool, gamma: float) -> np.ndarray:
    """G_0 ... G_T of an Eq. 8 episode of `steps` steps (paper's units): gamma**(T-t-1) * -100
    when it ended in a collision, else 0 everywhere; G_T = 0 (nothing after the end)."""
    if not is_int(steps) or steps < 1:
        raise ValueError(f"steps must be an int >= 1, not {steps!r}.")
    if not (is_number(gamma) and 0.0 <= gamma < 1.0):
        raise ValueError(f"gamma must be a number in [0, 1), not {gamma!r}.")
    t = np.arange(steps)
    head = gamma ** (steps - t - 1) * -100.0 if terminated else np.zeros(steps)
    return np.append(head, 0.0)


PROTOCOLS = ("random starts", "map start")


@functools.lru_cache(maxsize=4)
def random_baselines(episodes: int, seed: int = 0) -> dict:
    """{(map, protocol): rows}: `train.random_policy_baseline` on Map-1 and Map-2, from random
    start poses ("random starts", the paper's config) and from the map's own start ("map
    start"); one row per episode (steps of 0.1 s, return, explored m²). Memoised by arguments;
    treat the result as read-only."""
    if not is_int(episodes) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, not {episodes!r}.")
    from explore_kit import config
    from explore_kit.learn import train

    configs = {"random starts": config.paper(),
               "map start": config.with_changes(config.paper(), random_start=False)}
    return {(m, p): train.random_policy_baseline(m, episodes=episodes, seed=seed, config=configs[p])
            for m in ("map1", "map2") for p in PROTOCOLS}


def episode_stats(rows: list[dict]) -> dict:
    """Steps (mean, median, max; 0.1 s each), mean explored m² ("area") and the share of
    episodes that ended in a collision ("collided", 0 to 1) of a list of episode rows."""
    if not rows:
        raise ValueError("episode_stats needs at least one episode row.")
    steps = np.array([r["steps"] for r in rows])
    return dict(mean=float(steps.mean()), median=float(np.median(steps)), max=int(steps.max()),
                area=float(np.mean([r["coverage_m2"] for r in rows])),
                collided=float(np.mean([r["collided"] for r in rows])))
