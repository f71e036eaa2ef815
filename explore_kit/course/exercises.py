"""The checks of the notebooks' exercises, and the scoreboard that counts them.

Every exercise of `notebooks/NN_*.ipynb` is checked by one function here,
`check_ex_NN_K(answer, ...)`, which looks at the student's own answer (a value, a function,
a policy) and at the data the notebook computed, and returns `(passed, message)`. A check never
raises: an unchanged stub (None, or a function that raises NotImplementedError) and an answer
that crashes are reported as a failed exercise, so a notebook with every exercise undone still
runs top to bottom. `tests/test_exercises.py` feeds every check trivial answers (the stub,
`return 1`, a constant) and asserts that they fail, and the reference answers, which must pass.

In a notebook:

    EX = exercises.Scoreboard("01", count=4)
    EX.check(1, exercises.check_ex_01_1, turn_deg_per_step, robot, env_cfg, left_turn)
    ...
    EX.report()        # the last cell: "k of n exercises passed"

The checks compare with what the simulator or the library measures, not with a copy of the
answer, wherever that is possible.
"""

from __future__ import annotations

import functools
import math
from typing import Callable

import numpy as np

__all__ = ["Scoreboard", "NOT_DONE"]

NOT_DONE = "not done yet: fill in the stub, then run this cell again"


def exercise_check(fn: Callable) -> Callable:
    """Wrap a check so that it never raises: a NotImplementedError (the stub) or any other
    error of the student's code becomes (False, message)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            passed, message = fn(*args, **kwargs)
        except NotImplementedError:
            return False, NOT_DONE
        except Exception as error:  # the student's code crashed: report, do not stop the notebook
            return False, f"your answer raised {type(error).__name__}: {error}"
        return bool(passed), str(message)
    wrapper.is_exercise_check = True
    return wrapper


class Scoreboard:
    """The exercises of one notebook: `check` runs one check and prints its verdict, `report`
    prints "k of n exercises passed"."""

    def __init__(self, notebook: str, count: int):
        self.notebook, self.count = str(notebook), int(count)
        self.results: dict[int, tuple[bool, str]] = {}

    def check(self, number: int, check: Callable, *args, **kwargs) -> bool:
        passed, message = exercise_check(check)(*args, **kwargs)
        self.results[int(number)] = (passed, message)
        print(f"Exercise {number}: {'PASSED' if passed else 'not passed'}: {message}")
        return passed

    @property
    def passed(self) -> int:
        return sum(ok for ok, _ in self.results.values())

    def report(self) -> tuple[int, int]:
        """Print and return (k, n): how many of the notebook's n exercises passed."""
        lines = [f"{self.notebook}: {self.passed} of {self.count} exercises passed"]
        for number in range(1, self.count + 1):
            ok, message = self.results.get(number, (False, "its check cell has not run"))
            lines.append(f"  exercise {number}: {'passed' if ok else 'not passed'} ({message})")
        print("\n".join(lines))
        return self.passed, self.count


def _choice_error(answer, choices) -> str | None:
    """Why `answer` is not yet one of `choices` (the stub's None, or another word), or None."""
    if answer is None:
        return NOT_DONE
    if answer not in choices:
        names = [repr(c) for c in choices]
        return f"{answer!r}: answer {', '.join(names[:-1])} or {names[-1]}"
    return None


def _prediction(answer, choices, measured: str, source: str) -> tuple[bool, str]:
    """A predicted word (one of `choices`) against what was measured; `source` says who
    measured it ("the experiment says")."""
    error = _choice_error(answer, choices)
    if error:
        return False, error
    if answer != measured:
        return False, f"you predicted {answer!r}; {source} {measured!r}"
    return True, f"{source} {measured!r}"


def _is_int(x) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


def _is_number(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and math.isfinite(x)


# --- 00 quickstart ------------------------------------------------------------------------------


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
    if not _is_int(answer) or not 0 <= answer < len(explored):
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
    if not _is_int(answer) or not 0 <= answer < len(steps):
        return False, f"{answer!r} is not the number of one of the {len(steps)} recorded episodes"
    if steps[answer] > steps.min():
        return False, f"episode {answer} lasted {steps[answer]} steps; one is shorter"
    return True, f"episode {answer}: {steps[answer]} steps, the shortest"


# --- 01 environment -----------------------------------------------------------------------------


def measured_turn_deg(wheel_speed_rad_s: float, steps: int = 12) -> float:
    """Mean heading change [deg] per 'left' step the simulator gives at this wheel speed
    (after 3 steps of acceleration), in Map-1's open lower hall."""
    from explore_kit.config import EnvConfig
    from explore_kit.world.env import ExploreEnv

    env = ExploreEnv("map1", EnvConfig(wheel_speed_rad_s=wheel_speed_rad_s))
    env.reset(options={"pose": (3.875, 1.875, 0.0)})
    headings = [env.pose[2]]
    for _ in range(steps):
        _, _, terminated, _, info = env.step(1)
        headings.append(info["pose"][2])
        if terminated:
            break
    env.close()
    return float(np.degrees(np.diff(np.unwrap(headings))[3:]).mean())


@exercise_check
def check_ex_01_1(turn_deg_per_step: Callable, robot, env_cfg, measured_deg: float):
    """turn_deg_per_step(wheel speed, wheel radius, separation, period) against the simulator,
    at the kit's wheel speed and at half of it (so a constant cannot pass)."""
    for speed, measured in ((env_cfg.wheel_speed_rad_s, measured_deg),
                            (env_cfg.wheel_speed_rad_s / 2, None)):
        if measured is None:
            measured = measured_turn_deg(speed)
        answer = turn_deg_per_step(speed, robot.wheel_radius_m, robot.wheel_separation_m,
                                   env_cfg.control_period_s)
        if not _is_number(answer):
            return False, f"it returned {answer!r}, not a number of degrees"
        if abs(answer - measured) > 0.05 * abs(measured):
            return False, (f"at {speed} rad/s it says {answer:.2f} deg per step; the simulator "
                           f"turns {measured:.2f}")
    return True, f"{answer:.2f} deg per step at {speed} rad/s, as the simulator measures"


@exercise_check
def check_ex_01_2(answer, beam_angles_rad):
    """A beam within 1 degree of the heading."""
    if answer is None:
        return False, NOT_DONE
    if not _is_int(answer) or not 0 <= answer < len(beam_angles_rad):
        return False, f"{answer!r} is not a beam index in 0..{len(beam_angles_rad) - 1}"
    angle = math.degrees(beam_angles_rad[answer])
    if abs(angle) >= 1.0:
        return False, f"beam {answer} points {angle:+.1f} deg from the heading"
    return True, f"beam {answer} points {angle:+.2f} deg from the heading"


def _episodes(policy, seeds=(0, 1, 2)):
    """Steps and explored m² of `policy(obs)` on Map-1 from the random start poses of these
    seeds (the paper's 400-step limit)."""
    from explore_kit import config
    from explore_kit.learn import train

    env = train.make_env("map1", config.paper())
    rows = [train.run_episode(env, policy, seed=s) for s in seeds]
    env.close()
    return np.array([r["steps"] for r in rows]), np.array([r["coverage_m2"] for r in rows])


@exercise_check
def check_ex_01_3(reflex_policy: Callable, random_mean_steps: float, margin_m2: float = 2.0):
    """A reflex policy that lasts longer than random driving AND sees more than spinning on the
    spot (always 'left') from the same 3 random starts of Map-1."""
    action = reflex_policy(np.ones(200, dtype=np.float32))
    if not _is_int(action) or action not in (0, 1, 2):
        return False, f"it returned {action!r} for an empty scan; an action is 0, 1 or 2"
    steps, area = _episodes(lambda obs: int(reflex_policy(obs)))
    _, spin_area = _episodes(lambda obs: 1)
    if steps.mean() <= random_mean_steps:
        return False, f"{steps.mean():.0f} steps on average: no longer than random ({random_mean_steps:.0f})"
    if area.mean() <= spin_area.mean() + margin_m2:
        return False, (f"{area.mean():.1f} m² on average, spinning on the spot sees {spin_area.mean():.1f} m²: "
                       f"surviving is not exploring (needs {margin_m2:g} m² more than spin)")
    return True, (f"{steps.mean():.0f} steps (random {random_mean_steps:.0f}) and {area.mean():.1f} m² "
                  f"(spin {spin_area.mean():.1f} m²) on average over 3 starts")


def spin_area_from_start(map_name: str = "map1", seed: int = 0) -> float:
    """Explored m² of always-'left' for 400 steps from the map's own start pose."""
    from explore_kit.world.env import ExploreEnv

    env = ExploreEnv(map_name)
    env.reset(seed=seed)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(1)
        done = terminated or truncated
    area = env.coverage.area_m2
    env.close()
    return float(area)


@exercise_check
def check_ex_01_4(hand_env, min_steps: int = 100, margin_m2: float = 10.0):
    """Driving by hand: at least `min_steps` steps and `margin_m2` more than spinning sees."""
    spin = spin_area_from_start("map1")
    steps, area = hand_env.steps, hand_env.coverage.area_m2
    if steps < min_steps:
        return False, f"{steps} steps driven so far; drive at least {min_steps}"
    if area <= spin + margin_m2:
        return False, f"{area:.1f} m² seen; spinning at the start sees {spin:.1f} m², drive to new places"
    return True, f"{steps} steps, {area:.1f} m² seen (spinning at the start: {spin:.1f} m²)"


# --- 02 RL loop ---------------------------------------------------------------------------------


@exercise_check
def check_ex_02_1(discounted_return: Callable, rewards, gamma: float, g0: float):
    """discounted_return(rewards, gamma) on hand-made sequences and on the real episode."""
    cases = [([1, 1, 1], 0.5, 1.75), ([0, 0, -100], 0.9, -81.0), ([], 0.99, 0.0),
             ([2.0], 0.3, 2.0), (list(rewards), gamma, g0)]
    for seq, g, expected in cases:
        got = discounted_return(seq, g)
        if not _is_number(got):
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
    if not _is_int(answer) or answer < 0:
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
        if m not in answer or not _is_number(answer[m]):
            return False, f"no number for {m!r}"
        if abs(answer[m] - expected) > 0.05:
            return False, f"{m}: {answer[m]:+.1f} steps; the table gives {expected:+.1f}"
    return True, ", ".join(f"{m}: {answer[m]:+.1f} steps" for m in maps)


def _always_left(obs):
    return 1


def explorer(obs):
    """Drive on while nothing is within 0.75 m ahead (beams 80-119, about ±18°), else turn to
    the roomier side: lasts all 400 steps from Map-1's start (notebook 02, Exercise 4)."""
    if obs[80:120].min() >= 0.15:
        return 0
    return 1 if obs[100:].mean() > obs[:100].mean() else 2


def replay_return(env, act, reward_fn, seed: int = 0):
    """One episode of `act` from the env's start; (return under reward_fn, Eq. 8 return)."""
    obs, info = env.reset(seed=seed)
    ret, ret_eq8, done = 0.0, 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        r = reward_fn(info)
        if not _is_number(r):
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


# --- 03 Double DQN ------------------------------------------------------------------------------


def _table_net(q_rows):
    """A QNetwork without hidden layers whose output on one-hot input i is q_rows[i]."""
    import torch

    from explore_kit.learn.agent import QNetwork

    q = torch.as_tensor(np.asarray(q_rows, dtype=np.float32))
    net = QNetwork(q.shape[0], q.shape[1], hidden_sizes=(), generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        net.layers[0].weight.copy_(q.T)
        net.layers[0].bias.zero_()
    return net


def library_targets(q_online, q_target, reward, gamma, done=0.0):
    """(Eq. 6, Eq. 7) from the library for rows of next-state Q-values."""
    import torch

    from explore_kit.learn.agent import double_dqn_target, dqn_target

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
    if not _is_number(y_dqn) or abs(y_dqn - lib_dqn) > 1e-4:
        return False, f"the DQN target: {y_dqn!r} is not what Eq. 6 gives"
    if not _is_number(y_ddqn) or abs(y_ddqn - lib_ddqn) > 1e-4:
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
    if not _is_number(answer):
        return False, f"{answer!r} is not a number"
    truth = expected_max_of_normals(3)
    if abs(answer - truth) > tolerance:
        return False, f"{answer:.3f} σ is off by more than {tolerance} σ (simulate it: max of 3 draws, many times)"
    return True, f"{answer:.3f} σ; a simulation of 400,000 draws gives {truth:.3f} σ"


@exercise_check
def check_ex_03_2(answer, measured: str):
    """The prediction "dqn", "double" or "not decided" against the experiment's verdict."""
    return _prediction(answer, ("dqn", "double", "not decided"), measured, "the experiment says")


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


# --- 04 curiosity -------------------------------------------------------------------------------


@exercise_check
def check_ex_04_1(my_mse: Callable, my_signed: Callable, pred, target, seed: int = 0):
    """Both forms of Eq. 9 in numpy, against `curiosity.prediction_error`."""
    import torch

    from explore_kit.learn.curiosity import prediction_error

    rng = np.random.default_rng(seed)
    pairs = [(np.asarray(pred, dtype=np.float32), np.asarray(target, dtype=np.float32)),
             (rng.random(200, dtype=np.float32), rng.random(200, dtype=np.float32))]
    for p, t in pairs:
        for name, fn, error in (("my_eq9_mse", my_mse, "mse"), ("my_eq9_signed", my_signed, "signed")):
            got = fn(p, t)
            if got is None:
                return False, NOT_DONE
            expected = float(prediction_error(torch.from_numpy(p), torch.from_numpy(t), error))
            if not _is_number(got) or not np.isclose(got, expected, rtol=1e-4, atol=1e-7):
                return False, f"{name} gives {got!r}, Eq. 9 ({error}) gives {expected:.6f}"
    return True, "both forms agree with prediction_error on two transitions"


@exercise_check
def check_ex_04_2(bad_pred, next_obs):
    """A prediction with squared error >= 0.04 whose signed Eq. 9 is 0."""
    import torch

    from explore_kit.learn.curiosity import prediction_error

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
    error = _choice_error(answer, ("grows", "shrinks"))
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
    from explore_kit.evaluate import intervals

    diff, lo, hi = intervals.difference_ci(np.asarray(map2_error, float), np.asarray(unseen_error, float), paired=True)
    if not intervals.decided(lo, hi):
        return "not decided"
    return "map2" if diff > 0 else "unseen_map1"


@exercise_check
def check_ex_04_4(answer, map2_error, unseen_error):
    """Which held-out set earns more curiosity at the end, with intervals over seeds."""
    error = _choice_error(answer, ("map2", "unseen_map1", "not decided"))
    if error:
        return False, error
    measured = held_out_verdict(map2_error, unseen_error)
    if answer != measured:
        return False, f"you said {answer!r}; the interval over seeds says {measured!r}"
    return True, f"the interval over seeds says {measured!r}"


# --- 05 training --------------------------------------------------------------------------------


@exercise_check
def check_ex_05_1(answer, train_runs: dict):
    """Fraction of training episodes that ended in a collision, per reward, over all seeds."""
    if answer is None or not isinstance(answer, dict) or None in answer.values():
        return False, NOT_DONE
    parts = []
    for reward, runs in train_runs.items():
        expected = float(np.mean([row["return_extrinsic"] < 0 for rows in runs for row in rows]))
        got = answer.get(reward)
        if not _is_number(got) or abs(got - expected) > 1e-9:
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
    if not _is_int(answer) or answer != expected:
        return False, f"{answer!r} is not the count of such runs (of {total})"
    return True, f"{expected} of {total} runs"


@exercise_check
def check_ex_05_3(prediction, observed: str):
    """"identical", "similar" or "different" against what the two runs did."""
    return _prediction(prediction, ("identical", "similar", "different"), observed, "the runs are")


@exercise_check
def check_ex_05_4(answer, checks):
    """What keeping the last checked weights instead of best.pt cost on the validation starts:
    the best check's mean explored m² minus the last check's (0 if the last is the best)."""
    if answer is None:
        return False, NOT_DONE
    best = max(c["explored_m2_mean"] for c in checks)
    expected = best - checks[-1]["explored_m2_mean"]
    if not _is_number(answer) or abs(answer - expected) > 1e-6:
        return False, f"{answer!r} m² is not the best check's score minus the last check's"
    return True, f"{expected:.2f} m² (best check {best:.2f}, last check {checks[-1]['explored_m2_mean']:.2f})"


# --- 06 generalisation --------------------------------------------------------------------------


@exercise_check
def check_ex_06_1(answer, explored: dict):
    """The weights file whose episodes explored the most on average."""
    if answer is None:
        return False, NOT_DONE
    if answer not in explored:
        return False, f"{answer!r}: answer one of {sorted(explored)}"
    best = max(float(np.mean(v)) for v in explored.values())
    if float(np.mean(explored[answer])) < best:
        return False, f"{answer} explored {np.mean(explored[answer]):.1f} m² on average; another file explored {best:.1f}"
    return True, f"{answer}: {best:.1f} m² on average"


@exercise_check
def check_ex_06_2(answer, test_runs: dict):
    """The correlation of steps and explored area over all test episodes of both rewards."""
    if answer is None:
        return False, NOT_DONE
    episodes = [row for runs in test_runs.values() for rows in runs for row in rows]
    expected = float(np.corrcoef([r["steps"] for r in episodes], [r["explored_m2"] for r in episodes])[0, 1])
    if not _is_number(answer) or abs(answer - expected) > 1e-6:
        return False, f"{answer!r} is not the correlation over the {len(episodes)} episodes"
    return True, f"{expected:.2f} over {len(episodes)} episodes"


@exercise_check
def check_ex_06_3(answer, report: dict, baseline_names, map_name: str = "real/tb3_sandbox"):
    """(the baseline that explored the most on the real map, whether curiosity vs it is decided)."""
    if answer is None or None in answer:
        return False, NOT_DONE
    best_name, decided = answer
    rows = [r for r in report["rows"] if r["map"] == map_name and r["policy"] in baseline_names]
    expected = max(rows, key=lambda r: r["explored_m2_mean"])["policy"]
    if best_name != expected:
        return False, f"{best_name!r} is not the baseline that explored the most on {map_name}"
    c = next(c for c in report["comparisons"] if c["map"] == map_name and c["a"] == "curiosity" and c["b"] == expected)
    if decided is not bool(c["decided"]):
        return False, (f"curiosity − {expected}: {c['diff_m2']:+.1f} m² [{c['diff_ci_low']:+.1f}, "
                       f"{c['diff_ci_high']:+.1f}]: look at whether the interval holds 0")
    return True, f"{expected}; curiosity − {expected} is {'decided' if c['decided'] else 'not decided'}"


# --- 07 · beyond the paper --------------------------------------------------------------------


@exercise_check
def check_ex_07_1(my_rnd_reward: Callable, rnd, next_obs):
    """RND's reward by hand, my_rnd_reward(f_out, g_out) -> one value per transition, against
    `rnd.RND.errors` on the same next scans (B, 200)."""
    import torch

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
    if not np.allclose(answer, expected, rtol=1e-4, atol=1e-9):
        worst = int(np.argmax(np.abs(answer - expected)))
        return False, (f"transition {worst}: yours {answer[worst]:.3g}, RND.errors {expected[worst]:.3g} "
                       f"(mean or sum? over which axis?)")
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
        if not _is_number(answer) or not math.isclose(answer, expected, rel_tol=1e-3):
            return False, (f"r_int={r_int}, scale={scale}, gamma={gamma}: yours {answer!r}, the sum "
                           f"of gamma^t * scale * r_int over 20,000 steps is {expected:.3f}")
    return True, f"for the paper's 0.01 per step, scale 10, gamma 0.99: {discounted_bonus(0.01, 10, 0.99):.2f}"


@exercise_check
def check_ex_07_3(answer, table, map_name: str = "map2", baseline: str = "reflex"):
    """(the study's arm with the highest IQM on map_name, whether its difference over the
    baseline is decided), against the study's table (study.json's "table")."""
    if answer is None or not isinstance(answer, (tuple, list)) or len(answer) != 2 or None in answer:
        return False, NOT_DONE
    arm, decided = answer
    lines = [t for t in table if t["map"] == map_name and t["iqm_m2"] is not None]
    best = max(lines, key=lambda t: t["iqm_m2"])
    if arm != best["arm"]:
        return False, f"{arm!r} is not the arm with the highest IQM on {map_name}"
    diff, low, high = best[f"diff_over_{baseline}"]
    if decided is not bool(best[f"decided_over_{baseline}"]):
        return False, (f"{arm} − {baseline}: {diff:+.1f} m² [{low:+.1f}, {high:+.1f}]: look at whether "
                       f"the interval holds 0")
    return True, (f"{arm}; {arm} − {baseline} = {diff:+.1f} m² [{low:+.1f}, {high:+.1f}] is "
                  f"{'decided' if decided else 'not decided'}")
